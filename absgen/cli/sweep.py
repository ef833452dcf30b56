"""``absgen sweep``: many solves of one generated folder over a grid of parameters and seeds.

The grid, seeds, options and output folder are all checked before the first solve; each solve
is committed to --out as it finishes (``absgen.sweep.store``), so running the same command
again after a kill resumes where it stopped. Progress is a rich bar with an ETA on a terminal,
and a plain line every few seconds otherwise.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import click
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from absgen.cli.common import (
    UsageProblem,
    check_writable_file,
    err,
    error_text,
    load_solver_folder,
    out,
    refuse_inputs_as_outputs,
    require_matplotlib,
)
from absgen.cli.solve import parse_assignments, parse_option, parse_params

EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C: what finished is on disk, the same command resumes."""


class SweepDisplay:
    """The ``progress`` callback of ``absgen.sweep``: a bar with ETA, or plain lines when piped."""

    def __init__(self, label: str, live: bool, interval: float = 5.0) -> None:
        self.label, self.live, self.interval = label, live, interval
        self.failed = 0
        self._progress: Progress | None = None
        self._task: Any = None
        self._printed = 0.0
        self._began = time.monotonic()
        self._first_done: int | None = None

    def __enter__(self) -> SweepDisplay:
        if self.live:
            self._progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                      TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                                      TextColumn("{task.fields[note]}"), console=err, transient=False)
            self._progress.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def __call__(self, done: int, total: int, row: Mapping[str, Any] | None) -> None:
        if row is not None and not row["success"]:
            self.failed += 1
        note = f"{self.failed} not converged" if self.failed else ""
        if self._progress is not None:
            if self._task is None:
                self._task = self._progress.add_task(self.label, total=total, completed=done, note=note)
            self._progress.update(self._task, completed=done, note=note)
            return
        if self._first_done is None:
            self._first_done = done
            err.print(f"{self.label}: {done}/{total} already finished", markup=False)
            return
        now = time.monotonic()
        if now - self._printed >= self.interval or done == total:
            self._printed = now
            err.print(f"{self.label}: {done}/{total}{self._eta(done, total, now)}"
                      + (f", {note}" if note else ""), markup=False)

    def _eta(self, done: int, total: int, now: float) -> str:
        new = done - (self._first_done or 0)
        if new <= 0 or done == total:
            return ""
        return f", ETA {(total - done) * (now - self._began) / new:.0f} s"


def _grid(axes: Sequence[str]) -> dict[str, Any]:
    from absgen.sweep.grid import GridError, parse_axis

    grid: dict[str, Any] = {}
    for text in axes:
        try:
            key, values = parse_axis(text)
        except GridError as exc:
            raise UsageProblem(str(exc)) from None
        if key in grid:
            raise UsageProblem(f"--param {key}: given twice; give each swept parameter once")
        grid[key] = values
    return grid


@click.command(name="sweep")
@click.argument("folder", type=click.Path(exists=True, file_okay=False))
@click.option("--param", "-p", "axes", multiple=True, required=True, metavar="NAME=START:STOP:STEP",
              help="A swept parameter: START:STOP:STEP (STOP included), V1,V2,... or rows A,B;C,D; "
                   "NAME[i] sweeps one element of a vector parameter. Repeat for a product grid.")
@click.option("--fix", "fixed", multiple=True, metavar="NAME=V1,V2,...",
              help="A parameter held at this value at every point.")
@click.option("--seeds", type=click.IntRange(min=1), help="K seeded random starts (0..K-1) per point; "
              "default: one straight-line start.")
@click.option("--option", "options", multiple=True, metavar="KEY=VALUE", help="An Ipopt option for every solve.")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), help="Sweep folder (table, solutions); "
              "default sweeps/<folder name>. Run the same command again to resume.")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=1, show_default=True,
              help="Local workers.")
@click.option("--backend", type=click.Choice(["serial", "threads", "processes"]),
              help="Local workers as threads or processes (default: processes when --jobs > 1).")
@click.option("--scheduler", metavar="ADDRESS", help="Run on a Dask cluster (tcp://HOST:8786); needs "
              "absgen[dask], and the folder at the same path on every worker.")
@click.option("--continuation", is_flag=True, help="Warm-start each point from the solution of its "
              "neighbour one grid step back (same seed), and report the iterations.")
@click.option("--plot", "plot_file", is_flag=False, flag_value="", default=None, metavar="[FILE.png]",
              help="Draw objective, time and success over the grid (default OUT/sweep.png).")
@click.option("--no-audit", is_flag=True, help="Do not audit the solves (by default every solve's motion "
              "is re-simulated, Result.audit(), and the table gets its verdict and worst errors).")
@click.option("--quiet", "-q", is_flag=True, help="No progress display.")
def sweep_command(folder: str, axes: Sequence[str], fixed: Sequence[str], seeds: int | None,
                  options: Sequence[str], out_dir: str | None, jobs: int, backend: str | None,
                  scheduler: str | None, continuation: bool, plot_file: str | None, no_audit: bool,
                  quiet: bool) -> None:
    """Solve the generated FOLDER at every point of a parameter grid, from every seed.

    \b
    Examples:
      absgen sweep generated/monoped2d_absolute --param distance=1:5:0.5 --seeds 5 --out sweeps/monoped
      absgen sweep generated/pendulum2_absolute -p 'q_final[0]=2.6:3.4:0.2' -j 2 --continuation --plot
      absgen sweep generated/monoped2d_absolute -p distance=1:5:0.5 --scheduler tcp://127.0.0.1:8786

    \b
    Writes OUT/results.parquet (OUT/results.csv without pyarrow): one row per solve with the
    parameters, seed, start, status, objective, iterations, times, violations and the physics
    audit (PASS/FAIL, worst position, velocity and energy errors); each
    solution as OUT/solutions/tNNNNNN.npz (absgen plot reads it). A killed sweep resumes
    when the same command runs again; a different sweep in the same OUT is refused.

    \b
    Exit status: 0 every solve finished (converged or not: see the table), 1 user error
    (bad folder, grid, --option or --out; checked before any solve), 130 interrupted.
    """
    from absgen.sweep.grid import GridError
    from absgen.sweep.run import sweep
    from absgen.sweep.store import SweepStoreError

    if plot_file is not None:
        require_matplotlib("--plot draws")
    grid = _grid(axes)
    params = parse_params(fixed)
    ipopt = {k: parse_option(v) for k, v in parse_assignments(options, "--option").items()}
    load_solver_folder(folder)  # a clear message for a folder that is not a (sound) build
    target = Path(out_dir) if out_dir else Path("sweeps") / Path(folder).resolve().name
    plot_path = _checked_outputs(folder, target, plot_file)
    display = SweepDisplay(f"sweep {Path(folder).name}", live=err.is_interactive)
    try:
        with display if not quiet else _Null():
            table = sweep(folder, grid, seeds, params=params, options=ipopt, out=target, jobs=jobs,
                          backend=backend, scheduler=scheduler, continuation=continuation,
                          progress=None if quiet else display, audit=not no_audit)
    except (GridError, SweepStoreError) as exc:
        raise UsageProblem(str(exc)) from None
    except KeyboardInterrupt:
        err.print(f"interrupted: the finished solves are in {target}; run the same command to resume",
                  markup=False)
        sys.exit(EXIT_INTERRUPTED)
    except (ValueError, OSError, RuntimeError) as exc:
        if scheduler and isinstance(exc, OSError):
            raise UsageProblem(f"--scheduler {scheduler}: cannot reach it ({error_text(exc)})") from None
        raise UsageProblem(error_text(exc)) from None
    _report(table, plot_path, target)


class _Null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def _checked_outputs(folder: str, target: Path, plot_file: str | None) -> Path | None:
    """The --plot path (None without --plot), checked before the first solve: writable (the
    default OUT/sweep.png in an OUT not yet made is checked when the sweep makes OUT), not one
    of the generated folder's files, and not the table; and --out not the generated folder or
    one holding it."""
    from absgen.sweep.store import CSV, PARQUET

    path = None if plot_file is None else Path(plot_file) if plot_file else target / "sweep.png"
    if path is not None and not (path.parent == target and not target.exists()):
        check_writable_file(path, "--plot")  # a new OUT is created (and checked) by the sweep itself
    refuse_inputs_as_outputs({"--out (its table)": target / PARQUET, "--out (its CSV table)": target / CSV,
                              "--plot": path}, {"FOLDER": folder}, folders={"--out": target})
    return path


def _report(table: Any, plot_path: Path | None, target: Path) -> None:
    from absgen.sweep.store import CSV, PARQUET

    out.print(table.summary(), markup=False)
    name = PARQUET if (target / PARQUET).exists() else CSV
    out.print(f"table: {target / name}; solutions: {target / 'solutions'}", markup=False)
    if plot_path is not None:
        try:
            table.plot(plot_path)
        except OSError as exc:
            raise UsageProblem(f"--plot {plot_path}: cannot write: {exc.strerror or exc}") from None
        out.print(f"plot: {plot_path}", markup=False)
