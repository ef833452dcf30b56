"""Many solves of one generated solver: parameter sweeps, gait libraries and multi-start.

    table = absgen.sweep("generated/monoped2d_absolute", grid={"distance": np.arange(1, 5.5, 0.5)},
                         seeds=range(5), out="sweeps/monoped")

One task per grid point and seed (``grid``: the grid is checked against the layout's
parameter ranges before anything is solved). Tasks run on a backend (``execute``: this
thread, a thread or process pool of ``jobs`` workers, or a Dask cluster through ``client`` or
``scheduler``), and every finished task is committed to ``out`` as it arrives
(``store``), so calling ``sweep`` again with the same arguments resumes a killed sweep:
finished tasks are read back, not solved again.

Continuation (``continuation=True``): the task of a point and seed starts from the solution of
the same seed at the point's parent (``Grid.parent``: one grid step back), primal and dual, when
that solve succeeded; otherwise, and at the first point, it starts cold. A task is submitted
only once its parent is finished, so the table does not depend on the backend.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from absgen.analysis.audits import SWEEP_COLUMNS
from absgen.sweep.execute import Backend, make_backend, solve_task
from absgen.sweep.grid import Grid, GridError, check_grid, check_task_count, seeds_list
from absgen.sweep.store import SweepStore, SweepStoreError
from absgen.sweep.table import SweepTable

__all__ = ["GridError", "SweepStoreError", "SweepTable", "sweep"]

REFRESH = 0.2
"""Seconds between checks of running tasks (and progress updates) while waiting."""

RESTARTS = 3
"""How many times a process pool whose worker died is replaced before the sweep gives up."""

COMPACT_EVERY = 5.0
"""Seconds between rewrites of the table file while a sweep runs (rows/ is written at once)."""


def sweep(folder: str | Path, grid: Mapping[str, Any], seeds: int | Sequence[int] | None = None, *,
          params: Mapping[str, Any] | None = None, options: Mapping[str, Any] | None = None,
          out: str | Path | None = None, jobs: int = 1, backend: str | None = None,
          client: Any = None, scheduler: str | None = None, continuation: bool = False,
          progress: Callable[[int, int, Mapping[str, Any] | None], object] | None = None,
          audit: bool = True, task_function: Callable[..., dict[str, Any]] = solve_task) -> SweepTable:
    """Solve the generated solver in ``folder`` at every point of ``grid`` from every seed.

    grid: parameter → values (see ``absgen.sweep.grid``); seeds: None (one straight-line start),
    a count n (seeds 0..n−1) or the seeds; params: other parameters, fixed at every point;
    options: Ipopt options for every solve; out: the sweep folder (default: a new temporary one);
    jobs, backend ("serial", "threads", "processes", "dask"), client / scheduler: where the
    solves run (default: serial for jobs = 1, processes otherwise, Dask given a client or an
    address); progress(done, total, row): called once at the start (row None) and after every
    task; audit: audit every solve (``Result.audit()``, in the worker after the solve) into the
    row's audit columns (``absgen.analysis.audits.SWEEP_COLUMNS``; None when off). Returns the
    table of every task. task_function: what a worker runs (tests replace it).
    """
    from absgen.runtime import load, load_layout

    folder = Path(folder).resolve()
    solver = load(folder)  # checks the folder, and is the reference for every check below
    layout = load_layout(folder / "layout.json")
    checked = check_grid(grid, layout, params)
    starts = seeds_list(seeds)
    check_task_count(checked, starts)
    merged_options = _check_points(solver, checked, options)
    spec = _spec(folder, checked, starts, merged_options, continuation, audit)
    plan = _Plan(checked, starts, continuation)
    runner = make_backend(backend, jobs, client, scheduler)  # before anything is written: it may fail
    try:
        store = SweepStore(Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="absgen-sweep-")),
                           spec, checked.columns)
    except BaseException:
        runner.close(cancel=True)
        raise
    try:
        _run(plan, store, runner, str(folder), merged_options, layout, progress, task_function, audit)
    finally:
        store.write_table()
    return SweepTable(store.out, [store.rows[k] for k in sorted(store.rows)], checked.columns)


def _check_points(solver: Any, grid: Grid, options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Every point's parameter vector and the options, checked as ``solve`` would check them,
    before any solve; returns the options (a plain dict)."""
    if options is not None and not isinstance(options, Mapping):
        raise GridError(f"options: expected a mapping of Ipopt option name to value, got {type(options).__name__}")
    merged = dict(options or {})
    for point in range(grid.size):
        try:
            solver.param_vector(grid.params(point))
        except (KeyError, TypeError, ValueError) as exc:
            raise GridError(f"grid point {point} ({grid.coordinates(point)}): {exc}") from None
    try:
        from absgen.runtime import DEFAULT_OPTIONS

        solver._checked_options({**DEFAULT_OPTIONS, **merged})  # the runtime's own option check
    except (TypeError, ValueError) as exc:
        raise GridError(str(exc)) from None
    return merged


def _spec(folder: Path, grid: Grid, seeds: list[int | None], options: Mapping[str, Any],
          continuation: bool, audit: bool = True) -> dict[str, Any]:
    """What identifies a sweep on disk: resuming requires the same spec. ``audit`` is recorded
    only when off, so a folder written before the audit existed still resumes."""
    build = json.loads((folder / "build.json").read_text())
    return {**({} if audit else {"audit": False}), "version": 1, "solver": build.get("hash") or hashlib.sha256((folder / "layout.json").read_bytes()).hexdigest(),
            "folder": str(folder), "grid": grid.to_json(), "seeds": seeds,
            "options": json.loads(json.dumps(options, sort_keys=True, default=str)),
            "continuation": bool(continuation)}


class _Plan:
    """The tasks of a sweep (point-major: task = point · n_seeds + seed index) and their order."""

    def __init__(self, grid: Grid, seeds: list[int | None], continuation: bool) -> None:
        self.grid, self.seeds, self.continuation = grid, seeds, continuation
        self.total = grid.size * len(seeds)

    def point_seed(self, task: int) -> tuple[int, int | None]:
        point, k = divmod(task, len(self.seeds))
        return point, self.seeds[k]

    def parent(self, task: int) -> int | None:
        """The task whose solution warm-starts ``task`` under continuation (None: a cold start)."""
        if not self.continuation:
            return None
        point, k = divmod(task, len(self.seeds))
        up = self.grid.parent(point)
        return None if up is None else up * len(self.seeds) + k

    def ready(self, done: set[int], queued: set[int]) -> list[int]:
        """Tasks not finished nor queued whose parent (if any) is finished, in task order."""
        return [t for t in range(self.total) if t not in done and t not in queued
                and ((p := self.parent(t)) is None or p in done)]


def _run(plan: _Plan, store: SweepStore, runner: Backend, folder: str, options: Mapping[str, Any],
         layout: Mapping[str, Any], progress: Callable[..., object] | None,
         task_function: Callable[..., dict[str, Any]], audit: bool = True) -> None:
    """Submit ready tasks (at most two per worker slot in flight), commit each as it finishes.
    A process pool that lost a worker (killed, out of memory) is replaced and its tasks queued
    again; a Dask scheduler does that by itself."""
    done = set(store.rows)
    running: dict[Any, tuple[int, int | None]] = {}
    queued: set[int] = set()
    if progress is not None:
        progress(len(done), plan.total, None)
    last_compact = time.monotonic()
    restarts = 0
    ok = False
    try:
        while len(done) < plan.total:
            for task in plan.ready(done, queued)[: max(0, 2 * runner.slots - len(running))]:
                warm_from = _warm_source(plan, store, task)
                point, seed = plan.point_seed(task)
                warm = store.solution(warm_from) if warm_from is not None else None
                # audit=False is passed only when off: a task function need not know the argument
                extra = () if audit else (False,)
                future = runner.submit(task_function, folder, plan.grid.params(point), seed, dict(options), warm,
                                       *extra)
                running[future] = (task, warm_from)
                queued.add(task)
            if not running:
                raise RuntimeError("sweep: no task can start (internal error: a parent never finishes)")
            for future in runner.wait(set(running), REFRESH):
                task, warm_from = running.pop(future)
                try:
                    result = future.result()  # a worker's exception stops the sweep here
                except BrokenProcessPool:
                    restarts += 1
                    if restarts > RESTARTS:
                        raise
                    runner.restart()  # every task in flight was lost with the pool: queue them again
                    queued.difference_update(t for t, _ in running.values())
                    queued.discard(task)
                    running.clear()
                    break
                row = store.commit(_row(plan, task, warm_from, result), result, layout, plan.point_seed(task)[1])
                done.add(task)
                queued.discard(task)
                if progress is not None:
                    progress(len(done), plan.total, row)
            if time.monotonic() - last_compact > COMPACT_EVERY:
                store.write_table()
                last_compact = time.monotonic()
        ok = True
    finally:
        runner.close(cancel=not ok)


def _warm_source(plan: _Plan, store: SweepStore, task: int) -> int | None:
    """The finished parent to warm-start from, if its solve succeeded."""
    parent = plan.parent(task)
    if parent is None or not store.rows[parent]["success"]:
        return None
    return parent


def _row(plan: _Plan, task: int, warm_from: int | None, result: Mapping[str, Any]) -> dict[str, Any]:
    point, seed = plan.point_seed(task)
    row: dict[str, Any] = {"task": task, "point": point, "seed": seed,
                           "start": "warm" if warm_from is not None else ("random" if seed is not None else "line")}
    row.update(plan.grid.coordinates(point))
    row.update({k: result[k] for k in ("status", "status_name", "objective", "iterations", "solve_time",
                                        "wall_time", "constr_viol", "dual_inf", "worker")})
    row.update({k: result.get(k) for k in SWEEP_COLUMNS})
    row["success"] = int(result["status"]) in (0, 1)
    row["warm_from"] = warm_from
    return row
