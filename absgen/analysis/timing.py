"""Solve-time statistics of both compiled formulations from seeded random starts (seed fig. 3.5).

Both formulations are built (``build_pair``), then each is solved from the same K seeded random
guesses ``Solver.random_guess(seed)`` (the straight-line guess with N(0, 0.5²) rad noise on the
interior joint angles; the same seed gives the same joint-space perturbation in both
formulations). With ``jobs > 1`` the solves run in a ``multiprocessing`` pool ("spawn" start
method, so no worker inherits threads or CasADi state); every worker loads its own solver handle
per folder on first use. Tasks are interleaved (absolute seed 0, relative seed 0, absolute seed
1, …) so both formulations see the same machine load.

Times are Ipopt's own wall-clock solve time as the generated C reports it (``Result.solve_time``),
not including process start-up or loading. Statistics (median, quartiles) are over the
successful solves only; the success rate says how many that is.

Every solve is also audited (``Result.audit()``: re-simulation of every interval, numpy, in the
worker after the solve, outside the timed solve) unless the task says not to; its worst
figures and verdict ride on the record (``absgen.analysis.audits.AuditSummary``).
"""

from __future__ import annotations

import math
import multiprocessing
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from absgen.analysis.audits import AuditSummary
from absgen.model.types import PAIR, Model
from absgen.runtime import DEFAULT_OPTIONS, SPATIAL_OPTIONS, Solver, load

SWEEP_FAMILIES = ("chain",)
"""Model families ``--sweep`` accepts: ``chain`` is the n-link pendulum swing-up."""

SWEEP_SIZES = tuple(range(2, 9))
"""n = 2 … 8 links for ``--sweep chain``."""


@dataclass(frozen=True)
class SolveRecord:
    """One solve of one formulation from one seeded random start; ``folder`` is the build's name;
    ``audit``: the physics audit of the returned motion (None when not audited)."""

    folder: str
    formulation: str
    seed: int
    status_name: str
    success: bool
    iterations: int
    objective: float
    solve_time: float
    eval_time: float
    audit: AuditSummary | None = None


@dataclass(frozen=True)
class Quartiles:
    """Median and interquartile range of a sample (NaN when the sample is empty)."""

    median: float
    q1: float
    q3: float

    @classmethod
    def of(cls, values: Iterable[float]) -> Quartiles:
        """Quartiles of ``values`` (numpy's linear interpolation)."""
        arr = np.asarray(list(values), dtype=float)
        if arr.size == 0:
            return cls(float("nan"), float("nan"), float("nan"))
        q1, median, q3 = np.percentile(arr, [25, 50, 75])
        return cls(float(median), float(q1), float(q3))


@dataclass(frozen=True)
class TimingStats:
    """Success rate and quartiles of solve time, iterations, time per iteration, the share of
    solve time spent evaluating the generated functions (the part simpler dynamics can shrink;
    the rest is Ipopt itself, mostly its sparse linear algebra) and the objective (random starts
    reach different local optima, so it varies too)."""

    formulation: str
    solves: int
    successes: int
    solve_time: Quartiles
    iterations: Quartiles
    time_per_iteration: Quartiles
    eval_fraction: Quartiles
    objective: Quartiles
    best_objective: float
    audited: int = 0
    """Converged solves that were audited; the audit figures below are over them."""
    audit_passed: int = 0
    audit_position_error: Quartiles = Quartiles(math.nan, math.nan, math.nan)
    """Worst position error of each audited solve (rad or m)."""
    audit_energy_percent: Quartiles = Quartiles(math.nan, math.nan, math.nan)
    """|Worst energy error| of each audited solve, % of its energy scale."""

    @property
    def success_rate(self) -> float:
        """Converged solves / solves."""
        return self.successes / self.solves if self.solves else float("nan")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready, with the success rate."""
        return {**asdict(self), "success_rate": self.success_rate}


def build_pair(model: Model, out: Path, nodes: int | None, stem: str,
               progress: Callable[[str], None] = lambda _: None,
               formulations: Sequence[str] = PAIR) -> dict[str, Path]:
    """Build ``model`` in ``formulations`` (default the chapter's two) into
    ``out/<stem>_<formulation>``; return the folders."""
    from absgen.build.pipeline import build

    folders = {}
    for form in formulations:
        report = build(model, form, out, nodes, f"{stem}_{form}",
                       progress=lambda stage, form=form: progress(f"{stem} {form}: {stage}"))
        folders[form] = report.path
    return folders


_WORKER_SOLVERS: dict[str, Solver] = {}
"""Per-process cache: folder → solver handle, so each worker loads each folder once."""


Task = tuple[str, str, int, dict[str, Any], bool]
"""(formulation, folder, seed, Ipopt options, audit?): one solve of ``solve_one``."""


def solve_one(task: Task, progress: Callable[[Any], object] | None = None) -> SolveRecord:
    """Solve (formulation, folder, seed, options, audit) from its seeded random guess, then audit
    it if asked; ``progress`` receives each Ipopt ``Iteration``. Runs in a worker."""
    formulation, folder, seed, options, audit = task
    solver = _WORKER_SOLVERS.get(folder)
    if solver is None:
        solver = _WORKER_SOLVERS[folder] = load(folder)
    res = solver.solve(guess=solver.random_guess(seed), options=options, progress=progress)
    return SolveRecord(Path(folder).name, formulation, seed, res.status_name, bool(res.success), int(res.iterations),
                       float(res.objective), float(res.solve_time), float(res.eval_time),
                       AuditSummary.of(res.audit()) if audit else None)


@dataclass(frozen=True)
class SolveEvent:
    """What a run of solves reports as it goes: solve ``index`` (0-based) of ``total`` (its
    seed, formulation and build folder's name) ``started``, reached an ``iteration`` (its
    objective, s since the solve began), or is ``done`` (its record)."""

    kind: str
    index: int
    total: int
    formulation: str
    seed: int
    folder: str = ""
    iteration: int = 0
    objective: float = math.nan
    elapsed: float = 0.0
    record: SolveRecord | None = None


EVENT_INTERVAL = 0.5
"""Seconds between two iteration events a worker sends (the first one always goes)."""


def solve_tasks(folders: Mapping[str, Path], seeds: Iterable[int], options: Mapping[str, Any],
                audit: bool = True) -> list[Task]:
    """Interleaved (formulation, folder, seed, options, audit) tasks: every seed in every formulation."""
    return [(form, str(folder), seed, dict(options), audit) for seed in seeds
            for form, folder in folders.items()]


def run_solves(tasks: list[Task], jobs: int,
               on_done: Callable[[SolveRecord], None] = lambda _: None,
               on_event: Callable[[SolveEvent], None] | None = None) -> list[SolveRecord]:
    """Run ``tasks`` in this process (jobs = 1) or a pool of ``jobs`` processes; keep task order.

    on_event, if given, hears every solve start, its iterations (from a pool's workers at most
    every EVENT_INTERVAL s each) and its end (``SolveEvent``), always from one thread at a time."""
    lock = threading.Lock()

    def tell(event: SolveEvent) -> None:
        if on_event is not None:
            with lock:
                on_event(event)

    def done(index: int, record: SolveRecord) -> None:
        task = tasks[index]
        tell(SolveEvent("done", index, len(tasks), task[0], task[2], Path(task[1]).name,
                        record.iterations, record.objective, record.solve_time, record))
        on_done(record)

    if jobs <= 1:
        records = []
        for index, task in enumerate(tasks):
            tell(SolveEvent("started", index, len(tasks), task[0], task[2], Path(task[1]).name))
            progress = None if on_event is None else _Reporter(tell, index, len(tasks), task, 0.0)
            records.append(solve_one(task, progress))
            done(index, records[-1])
        return records
    finished: dict[int, SolveRecord] = {}
    context = multiprocessing.get_context("spawn")
    events = context.Queue() if on_event is not None else None
    reader = threading.Thread(target=_read_events, args=(events, tell), daemon=True) if events else None
    if reader is not None:
        reader.start()
    try:
        with context.Pool(jobs, initializer=_set_events, initargs=(events, len(tasks))) as pool:
            for index, record in pool.imap_unordered(_indexed_solve, list(enumerate(tasks))):
                finished[index] = record
                done(index, record)
    finally:
        if events is not None:
            events.put(None)
            reader.join(5)
    return [finished[i] for i in range(len(tasks))]


class _Reporter:
    """The ``progress`` of one solve: an iteration event at the first iteration and then at most
    every ``interval`` s."""

    def __init__(self, tell: Callable[[SolveEvent], None], index: int, total: int, task: Task,
                 interval: float) -> None:
        self.tell, self.index, self.total, self.task, self.interval = tell, index, total, task, interval
        self.sent: float | None = None

    def __call__(self, it: Any) -> bool:
        if self.sent is None or it.elapsed - self.sent >= self.interval:
            self.sent = it.elapsed
            self.tell(SolveEvent("iteration", self.index, self.total, self.task[0], self.task[2],
                                 Path(self.task[1]).name, int(it.iteration), float(it.objective),
                                 float(it.elapsed)))
        return True


_WORKER_EVENTS: Any = None
"""In a pool worker: the queue its solves report their events on (None: no one listens)."""
_WORKER_TOTAL = 0


def _set_events(events: Any, total: int) -> None:
    global _WORKER_EVENTS, _WORKER_TOTAL
    _WORKER_EVENTS, _WORKER_TOTAL = events, total


def _read_events(events: Any, tell: Callable[[SolveEvent], None]) -> None:
    """In the parent: pass the workers' events on until the None that ends the run."""
    while True:
        event = events.get()
        if event is None:
            return
        tell(event)


def _indexed_solve(item: tuple[int, Task]) -> tuple[int, SolveRecord]:
    """``solve_one`` that returns its task's index, for unordered pool results (and tells the
    parent its start and iterations when it listens)."""
    index, task = item
    if _WORKER_EVENTS is None:
        return index, solve_one(task)
    _WORKER_EVENTS.put(SolveEvent("started", index, _WORKER_TOTAL, task[0], task[2], Path(task[1]).name))
    return index, solve_one(task, _Reporter(_WORKER_EVENTS.put, index, _WORKER_TOTAL, task, EVENT_INTERVAL))


def summarise(records: Iterable[SolveRecord], formulation: str, folder: str | None = None
              ) -> TimingStats:
    """Statistics of ``formulation``'s records (of build ``folder`` if given); quartiles over
    the successful solves (the audit's: over the successful audited ones)."""
    mine = [r for r in records if r.formulation == formulation and folder in (None, r.folder)]
    ok = [r for r in mine if r.success]
    audits = [r.audit for r in ok if r.audit is not None]
    return TimingStats(
        formulation=formulation, solves=len(mine), successes=len(ok),
        solve_time=Quartiles.of(r.solve_time for r in ok),
        iterations=Quartiles.of(r.iterations for r in ok),
        time_per_iteration=Quartiles.of(r.solve_time / max(r.iterations, 1) for r in ok),
        eval_fraction=Quartiles.of(r.eval_time / r.solve_time for r in ok if r.solve_time > 0),
        objective=Quartiles.of(r.objective for r in ok),
        best_objective=min((r.objective for r in ok), default=float("nan")),
        audited=len(audits), audit_passed=sum(a.passed for a in audits),
        audit_position_error=Quartiles.of(a.position_error for a in audits if math.isfinite(a.position_error)),
        audit_energy_percent=Quartiles.of(a.energy_percent for a in audits if math.isfinite(a.energy_percent)),
    )


def ipopt_options(extra: Mapping[str, Any] | None = None, dimension: int = 2,
                  task: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The Ipopt options every timing solve uses, as a solve of the generated solver would
    start from them: the runtime's defaults, for a spatial model the runtime's cold-start
    SPATIAL_OPTIONS (every timing solve is a cold start from a seeded guess), then the task's
    own (the model file's task.ipopt, e.g. a sprint's monotone barrier), plus ``extra``."""
    spatial = SPATIAL_OPTIONS if dimension == 3 else {}
    return {**DEFAULT_OPTIONS, **spatial, **(task or {}), **(extra or {})}


SWEEP_TORQUE_LIMIT = 25.0
"""N·m on every joint of the sweep's chains, as in examples/pendulum4.yaml."""


@dataclass(frozen=True)
class SweepPoint:
    """One member of a sweep: its size n, build folders and statistics per formulation."""

    n: int
    model: Model
    folders: dict[str, Path]
    stats: dict[str, TimingStats]


def sweep_models(family: str, sizes: Iterable[int] = SWEEP_SIZES,
                 collocation: str | None = None) -> list[tuple[int, Model]]:
    """(n, model) of every member of ``family``: the n-link chain swing-up for ``chain``, with
    the collocation scheme ``collocation`` (None: the chain's own, implicit Euler)."""
    if family not in SWEEP_FAMILIES:
        raise ValueError(f"unknown sweep family {family!r} (allowed: {', '.join(SWEEP_FAMILIES)})")
    import dataclasses

    from absgen.model.chain import chain_model

    models = [(n, chain_model(n, torque_limit=SWEEP_TORQUE_LIMIT)) for n in sizes]
    if collocation is None:
        return models
    return [(n, dataclasses.replace(m, task=dataclasses.replace(m.task, collocation=collocation)))
            for n, m in models]


def build_sweep(models: list[tuple[int, Model]], out: Path, nodes: int | None,
                progress: Callable[[str], None]) -> dict[int, dict[str, Path]]:
    """Build every sweep member in both formulations into ``out/chain<n>_<formulation>``."""
    return {n: build_pair(model, out, nodes, f"chain{n}", progress) for n, model in models}


def run_sweep(models: list[tuple[int, Model]], folders: dict[int, dict[str, Path]],
              seeds: list[int], jobs: int, options: Mapping[str, Any],
              on_done: Callable[[SolveRecord], None], audit: bool = True,
              on_event: Callable[[SolveEvent], None] | None = None
              ) -> tuple[list[SweepPoint], list[SolveRecord]]:
    """Solve every built sweep member from ``seeds`` in one pool; statistics per n.

    Tasks run seed by seed across all n (seed 0 of every n and formulation, then seed 1, …), so
    a burst of other load on the machine spreads over all n instead of distorting a few.
    """
    tasks = [t for seed in seeds for n, _ in models for t in solve_tasks(folders[n], [seed], options, audit)]
    records = run_solves(tasks, jobs, on_done, on_event)
    points = [
        SweepPoint(n, model, folders[n],
                   {f: summarise(records, f, folders[n][f].name) for f in PAIR})
        for n, model in models
    ]
    return points, records
