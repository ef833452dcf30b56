"""Task functions for the sweep tests, importable by worker processes (tests/ is on their path).

``slow_task`` leaves a marker file naming its task and process, sleeps, then solves like
``absgen.sweep.execute.solve_task``: long enough for a test to kill the worker while the task runs.
``counting_task`` refuses to run at all, so a test can show that nothing was solved.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

from absgen.sweep.execute import solve_task


def task_label(params: Any, seed: Any) -> str:
    return hashlib.sha256(json.dumps([params, seed], sort_keys=True).encode()).hexdigest()[:10]


def slow_task(marker_dir: str, delay: float, folder: str, params: Any, seed: Any, options: Any,
              warm: Any = None) -> dict[str, Any]:
    Path(marker_dir, f"{task_label(params, seed)}-{os.getpid()}").touch()
    time.sleep(delay)
    return solve_task(folder, params, seed, options, warm)


def refusing_task(*args: Any) -> dict[str, Any]:
    raise AssertionError("a solve started although the sweep should have been refused")


class WorkerKiller(threading.Thread):
    """Kills (SIGKILL) the first process that leaves a marker in ``marker_dir``: a worker in the
    middle of ``slow_task``. ``killed`` holds its pid; ``runs()`` maps task label → pids."""

    def __init__(self, marker_dir: Path, timeout: float = 60.0) -> None:
        super().__init__(daemon=True)
        self.marker_dir, self.timeout = Path(marker_dir), timeout
        self.killed: list[int] = []

    def run(self) -> None:
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline and not self.killed:
            started = sorted(self.marker_dir.iterdir())
            if started:
                pid = int(started[0].name.rsplit("-", 1)[1])
                os.kill(pid, signal.SIGKILL)
                self.killed.append(pid)
            time.sleep(0.01)

    def runs(self) -> dict[str, list[str]]:
        out: dict[str, list[str]] = {}
        for marker in self.marker_dir.iterdir():
            label, pid = marker.name.rsplit("-", 1)
            out.setdefault(label, []).append(pid)
        return out

    def victim_ran_again(self) -> bool:
        """True when the killed process's task started again in another process."""
        runs = self.runs()
        return any(str(self.killed[0]) in pids and len(pids) == 2 for pids in runs.values())
