"""``absgen compare`` says which solve of how many it is on (seed, formulation, iteration,
objective) on a terminal and when piped, and a killed run leaves nothing behind once run again.

The display is checked against a console writing into a string (a log, no terminal) with a
clock the test moves; the events against the tasks the run was given; the kill against a real
`absgen compare` process killed with SIGKILL half-way (tests/test_sweep_kill.py's style).
"""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO
from rich.console import Console

from absgen.analysis import timing
from absgen.cli.progress import RunDisplay
from absgen.model import chain_yaml


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _log_display(interval: float = 10.0) -> tuple[RunDisplay, io.StringIO, Clock]:
    text = io.StringIO()
    display = RunDisplay(Console(file=text, width=200), live=False, interval=interval)
    clock = Clock()
    display._clock = clock
    return display, text, clock


def test_a_piped_display_names_each_solve_and_its_progress_every_interval() -> None:
    display, text, clock = _log_display(interval=10.0)
    with display:
        task = display.add_task("solving 1 random starts × 2", total=2)
        display.solve_started(task, 0, "solve 1 of 2 (absolute, seed 0)")
        display.solve_iteration(0, 1, 12.5, 0.1)        # 0 s after the start: too soon
        clock.now = 10.5
        display.solve_iteration(0, 40, 3.25, 10.4)      # printed
        clock.now = 15.0
        display.solve_iteration(0, 55, 3.0, 14.9)       # 4.5 s after the last line: not
        display.solve_done(0, "Solve_Succeeded, 60 iterations, objective 2.5, 16.0 s")
        display.solve_iteration(0, 60, 2.5, 16.0)       # a worker's late event: ignored
    assert text.getvalue().splitlines() == [
        "solving 1 random starts × 2",
        "solve 1 of 2 (absolute, seed 0): started",
        "solve 1 of 2 (absolute, seed 0): iteration 40, objective 3.25, 10.4 s",
        "solve 1 of 2 (absolute, seed 0): Solve_Succeeded, 60 iterations, objective 2.5, 16.0 s",
    ]


def test_a_piped_display_prints_each_stage_change_once() -> None:
    display, text, _ = _log_display()
    with display:
        task = display.add_task("building both solvers")
        for stage in ("p absolute: derive", "p absolute: derive", "p absolute: compile 1/2"):
            display.update(task, description=stage)
        display.update(task, total=1, completed=1)
    assert text.getvalue().splitlines() == ["building both solvers", "p absolute: derive",
                                            "p absolute: compile 1/2"]


def test_a_terminal_display_shows_the_solve_in_flight_on_its_bar() -> None:
    text = io.StringIO()
    display = RunDisplay(Console(file=text, width=200, force_terminal=True), live=True)
    with display:
        task = display.add_task("solving 1 random starts × 2", total=2)
        display.solve_started(task, 0, "solve 1 of 2 (absolute, seed 0)")
        display.solve_iteration(0, 40, 3.25, 10.4)
        shown = display._progress.tasks[0].description
        assert shown == "solving 1 random starts × 2 — solve 1 of 2 (absolute, seed 0): iteration 40, " \
                        "objective 3.25, 10.4 s"
        display.solve_done(0, "Solve_Succeeded, 60 iterations, objective 2.5, 16.0 s")
        assert display._progress.tasks[0].description.endswith("Solve_Succeeded, 60 iterations, "
                                                               "objective 2.5, 16.0 s")


@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("jobs", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_every_solve_reports_its_start_iterations_and_end(built, jobs: int) -> None:
    folders = {f: built(2, f).path for f in ("absolute", "relative")}
    tasks = timing.solve_tasks(folders, [0, 1], timing.ipopt_options(), audit=False)
    events: list[timing.SolveEvent] = []
    records = timing.run_solves(tasks, jobs, on_event=events.append)
    for index, (formulation, folder, seed, _, _) in enumerate(tasks):
        mine = [e for e in events if e.index == index]
        assert {(e.formulation, e.seed, e.total, e.folder) for e in mine} == {(formulation, seed, 4, folder.rsplit("/", 1)[-1])}
        assert mine[0].kind == "started" and [e.kind for e in mine].count("done") == 1
        iterations = [e for e in mine if e.kind == "iteration"]
        assert iterations and iterations[0].iteration == 0
        done = next(e for e in mine if e.kind == "done")
        assert done.record == records[index] and done.objective == records[index].objective
        if jobs == 1:  # in this process every iteration is told, in order, before the end
            assert [e.iteration for e in iterations] == list(range(records[index].iterations + 1))
            assert mine[-1].kind == "done"


def _command(model: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "absgen.cli.main", "compare", str(model), "--out", str(out),
            "--seeds", "3", "--jobs", "1", "--no-audit", "--nodes", "12", *extra]


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    return env


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_a_killed_compare_leaves_no_partial_folder_once_run_again(tmp_path: Path) -> None:
    """SIGKILL (which nothing can catch) as the first of six solves starts, its start already
    in the piped log: the run's staging folder (with both builds) stays behind; the next run
    into the same --out removes it, succeeds, and leaves only the report (the rerun skips the
    solves to stay cheap: about 30 s in all, most of it the first run's two builds)."""
    model = tmp_path / "pendulum2.yaml"
    model.write_text(chain_yaml(2, torque_limit=25.0, nodes=12))
    out = tmp_path / "reports" / "p2"
    proc = subprocess.Popen(_command(model, out), env=_environment(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    seen = []
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        seen.append(line)
        if line.startswith("solve 1 of 6 (absolute, seed 0): started"):
            break
    assert proc.poll() is None, f"compare ended before it could be killed:\n{''.join(seen)}"
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    proc.stderr.close()
    left = [p.name for p in out.parent.iterdir()]
    partial = [name for name in left if name.endswith(".partial")]
    assert partial and (out.parent / partial[0] / "build").is_dir(), left  # the kill left it
    assert not out.exists()

    again = subprocess.run(_command(model, out, "--skip-solve"), env=_environment(),
                           capture_output=True, text=True, timeout=600, check=False)
    assert again.returncode == 0, again.stderr
    assert [p.name for p in out.parent.iterdir()] == ["p2"]  # no .partial, no lock file
    assert (out / "summary.json").is_file()


def test_a_second_compare_into_the_same_folder_is_refused_while_one_runs(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from absgen.build.staging import target_lock
    from absgen.cli.main import main

    out = tmp_path / "r"
    with target_lock(out):  # what a running compare holds
        result = CliRunner().invoke(main, ["compare", str(REPO / "examples" / "pendulum2.yaml"),
                                           "--out", str(out), "--skip-solve", "--nodes", "8"])
    assert result.exit_code == 1
    assert "another absgen is writing this folder" in " ".join(result.output.split())
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.endswith(".partial")]
