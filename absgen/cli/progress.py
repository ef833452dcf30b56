"""Live progress of a solve: iteration, objective, infeasibility and elapsed time.

``SolveProgress`` is the ``progress=`` callback of ``Solver.solve`` (contract: it receives an
``absgen.runtime.Iteration`` with iteration, objective, inf_pr, inf_du, mu, elapsed). On a
terminal it rewrites one rich status line; otherwise (piped, CI logs) it prints a plain line
at the first iteration and then at most once per ``interval`` seconds of solve time, so a
17-second solve is not 17 seconds of silence and a log is not flooded.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from rich.console import Console
from rich.markup import escape


def iteration_text(it: Any) -> str:
    """One line for people: ``iteration 12  objective 3.21e+01  inf_pr 4.0e-03  inf_du ...  1.3 s``."""
    return (f"iteration {it.iteration:4d}  objective {it.objective:.6g}  "
            f"inf_pr {it.inf_pr:.1e}  inf_du {it.inf_du:.1e}  {it.elapsed:.1f} s")


def compact_text(it: Any) -> str:
    """The live line, short enough for an 80-column terminal beside a label."""
    return (f"it {it.iteration}  obj {it.objective:.5g}  inf_pr {it.inf_pr:.1e}  "
            f"inf_du {it.inf_du:.1e}  {it.elapsed:.1f} s")


class SolveProgress:
    """Callable progress display for one solve labelled ``label`` (e.g. "pendulum4 (absolute)").

    live: rewrite a status line (a terminal); else print plain lines every ``interval`` s.
    Always returns True (never stops the solve).
    """

    def __init__(self, console: Console, label: str, live: bool, interval: float = 1.0) -> None:
        self.console = console
        self.label = label
        self.live = live
        self.interval = interval
        self.status: Any = None
        self.last: Any = None
        self._printed_at: float | None = None

    def __call__(self, it: Any) -> bool:
        self.last = it
        if self.live:
            if self.status is not None:
                self.status.update(f"{escape(self.label)}  {compact_text(it)}")
        elif (self._printed_at is None or it.elapsed < self._printed_at  # a new solve began
              or it.elapsed - self._printed_at >= self.interval):
            self._printed_at = it.elapsed
            self.console.print(f"{self.label}: {iteration_text(it)}", markup=False, highlight=False)
        return True

    def finish(self) -> None:
        """In plain mode, print the last iteration if it was not printed (the final state)."""
        if not self.live and self.last is not None and self._printed_at != self.last.elapsed:
            self.console.print(f"{self.label}: {iteration_text(self.last)}", markup=False,
                               highlight=False)


@contextmanager
def solve_display(console: Console, label: str, quiet: bool,
                  live: bool | None = None) -> Iterator[SolveProgress | None]:
    """The progress callback for one solve (None when ``quiet``), with its status line open.

    live defaults to whether ``console`` may animate (an interactive terminal).
    """
    if quiet:
        yield None
        return
    show = SolveProgress(console, label, console.is_interactive if live is None else live)
    if show.live:
        with console.status(f"solving {escape(label)}") as status:
            show.status = status
            yield show
    else:
        console.print(f"solving {label}", markup=False, highlight=False)
        yield show
        show.finish()


class RunDisplay:
    """The progress of a long command (``absgen compare``): its stages and each of its solves,
    on a terminal and in a log alike.

    The stage API is rich's ``Progress`` (``add_task``, ``update``, ``advance``). On a terminal
    (``live``) it is a rich Progress whose solve bar names the solve in flight and its latest
    iteration. Otherwise (piped, CI logs, where rich would print nothing until the end) it
    prints plain lines: each stage as it starts or changes, each solve as it starts and ends,
    and a running solve's iteration and objective at most every ``interval`` seconds, so a
    28-minute run never goes silent for long.

    Solves are keyed by the caller (any hashable) and labelled by it ("solve 3 of 20 (relative,
    seed 1)"); events of a solve that has ended are ignored (a worker's late iteration)."""

    def __init__(self, console: Console, live: bool | None = None, interval: float = 10.0) -> None:
        import time

        self.console = console
        self.live = console.is_interactive if live is None else live
        self.interval = interval
        self._clock = time.monotonic
        self._progress: Any = None
        self._descriptions: dict[Any, str] = {}
        self._tasks = 0
        self._running: dict[Any, tuple[str, float, str]] = {}  # key -> (label, printed at, latest)
        self._ended: set[Any] = set()
        self._solve_tasks: dict[Any, Any] = {}

    def __enter__(self) -> RunDisplay:  # noqa: PYI034 (as SweepDisplay)
        if self.live:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                SpinnerColumn,
                TextColumn,
                TimeElapsedColumn,
            )

            self._progress = Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                                      MofNCompleteColumn(), TimeElapsedColumn(), console=self.console)
            self._progress.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def _line(self, text: str) -> None:
        self.console.print(text, markup=False, highlight=False)

    # ---- stages (rich Progress's API)

    def add_task(self, description: str, total: float | None = None) -> Any:
        if self._progress is not None:
            task = self._progress.add_task(escape(description), total=total)
        else:
            task = self._tasks
            self._tasks += 1
            self._line(description)
        self._descriptions[task] = description
        return task

    def update(self, task: Any, description: str | None = None, **fields: Any) -> None:
        if self._progress is not None:
            given = {"description": escape(description)} if description is not None else {}
            self._progress.update(task, **given, **fields)
        elif description is not None and description != self._descriptions.get(task):
            self._line(description)
        if description is not None:
            self._descriptions[task] = description

    def advance(self, task: Any, amount: float = 1.0) -> None:
        if self._progress is not None:
            self._progress.advance(task, amount)

    # ---- solves

    def solve_started(self, task: Any, key: Any, label: str) -> None:
        """Solve ``key`` (shown as ``label``) began; ``task`` is its stage's bar."""
        self._running[key] = (label, self._clock(), "started")
        self._solve_tasks[key] = task
        if self._progress is not None:
            self._show(task, f"{label}: started")
        else:
            self._line(f"{label}: started")

    def solve_iteration(self, key: Any, iteration: int, objective: float, elapsed: float) -> None:
        """Solve ``key`` reached Ipopt iteration ``iteration`` after ``elapsed`` s."""
        if key in self._ended or key not in self._running:
            return
        label, printed, _ = self._running[key]
        text = f"iteration {iteration}, objective {objective:.6g}, {elapsed:.1f} s"
        if self._progress is not None:
            self._running[key] = (label, printed, text)
            self._show(self._solve_tasks[key], f"{label}: {text}")
        elif self._clock() - printed >= self.interval:
            self._running[key] = (label, self._clock(), text)
            self._line(f"{label}: {text}")

    def solve_done(self, key: Any, text: str) -> None:
        """Solve ``key`` ended (``text``: its status, iterations, objective, time)."""
        label, _, _ = self._running.pop(key, (str(key), 0.0, ""))
        self._ended.add(key)
        if self._progress is not None:
            task = self._solve_tasks.get(key)
            running = [k for k in self._running if self._solve_tasks.get(k) == task]
            if running:  # another solve of this stage is still in flight: show it
                other, _, latest = self._running[running[-1]]
                self._show(task, f"{other}: {latest}")
            else:
                self._show(task, f"{label}: {text}")
        else:
            self._line(f"{label}: {text}")

    def _show(self, task: Any, text: str) -> None:
        stage = self._descriptions.get(task, "")
        self._progress.update(task, description=escape(f"{stage} — {text}" if stage else text))
