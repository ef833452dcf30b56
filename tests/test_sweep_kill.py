"""A real `absgen sweep` process killed with SIGKILL half-way, then run again: nothing finished is
solved again, nothing is missing, and no file of the sweep folder is ever half-written."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import pytest
import sweep_tasks
from conftest import REPO
from test_sweep import GRID, SEEDS, assert_same_as, serial_loop

import absgen
from absgen.runtime import Result, load
from absgen.sweep.store import read_table

pytestmark = [pytest.mark.compile, pytest.mark.solve]

TOTAL = 5 * 6


def command(folder: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "absgen.cli.main", "sweep", str(folder), "-p", "q_final[0]=2.9:3.3:0.1",
            "--seeds", "6", "--out", str(out), "-q", *extra]


def environment() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    return env


def snapshot(out: Path) -> dict[str, tuple[bytes, int]]:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in (out / "rows").glob("t*.json")}


def assert_consistent(out: Path, solver) -> None:
    """Every row is a whole JSON row and its solution a whole result; the table, if written,
    holds only committed rows."""
    rows = read_table(out)
    for row in rows:
        res = Result.load(out / row["solution"], solver=solver)
        assert res.objective == row["objective"] or (row["objective"] is None)
    table = out / "results.parquet"
    if table.exists():
        import pyarrow.parquet as pq

        written = pq.read_table(table).to_pylist()
        committed = {r["task"]: r for r in rows}
        for r in written:
            assert committed[r["task"]]["objective"] == r["objective"]


@pytest.mark.slow
@pytest.mark.parametrize("extra", [(), ("-j", "2", "--backend", "threads")], ids=["serial", "threads"])
def test_a_killed_sweep_resumes_without_redoing_or_losing_a_solve(built, tmp_path: Path, extra) -> None:
    folder = built(2, "relative").path
    out = tmp_path / "sweep"
    proc = subprocess.Popen(command(folder, out, *extra), env=environment(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "rows").is_dir() and len(list((out / "rows").glob("t*.json"))) >= 5:
            break
        time.sleep(0.005)
    assert proc.poll() is None, f"the sweep ended before it could be killed: {proc.stderr.read().decode()}"
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    killed_at = time.time_ns()
    proc.stderr.close()
    before = snapshot(out)
    assert 5 <= len(before) < TOTAL
    solver = load(folder)
    assert_consistent(out, solver)

    again = subprocess.run(command(folder, out, *extra), check=False, env=environment(), capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{TOTAL} solves" in again.stdout
    after = snapshot(out)
    assert sorted(after) == [f"t{t:06d}.json" for t in range(TOTAL)]  # nothing missing, nothing twice
    for name, (content, mtime) in before.items():  # nothing finished was solved (or written) again
        assert after[name] == (content, mtime), name
    # the rows of the resumed run were written by it, after the kill (a process id would not
    # tell: this machine wraps its 32768 ids under load, and one was reused once)
    later = {n: mtime for n, (_, mtime) in after.items() if n not in before}
    assert later and min(later.values()) >= killed_at
    assert_consistent(out, solver)
    import pyarrow.parquet as pq

    assert [r["task"] for r in pq.read_table(out / "results.parquet").to_pylist()] == list(range(TOTAL))


@pytest.mark.slow
def test_a_process_pool_worker_killed_mid_task_does_not_lose_the_task(built, tmp_path: Path) -> None:
    folder = built(2, "relative").path
    markers = tmp_path / "markers"
    markers.mkdir()
    killer = sweep_tasks.WorkerKiller(markers)
    killer.start()
    try:
        table = absgen.sweep(folder, GRID, SEEDS, out=tmp_path / "p", jobs=2, backend="processes",
                             task_function=partial(sweep_tasks.slow_task, str(markers), 0.3))
    finally:
        killer.join()
    assert killer.killed, "no task started"
    assert [r["task"] for r in table.rows] == list(range(6))
    assert_same_as(table, serial_loop(folder, GRID["q_final[0]"], SEEDS))
    assert killer.victim_ran_again()
