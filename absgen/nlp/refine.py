"""Mesh refinement: solve, audit, split where the audit fails, warm start, repeat.

``refine(solver, result, tol)`` (also ``Solver.refine(result, tol=...)`` and
``absgen solve --refine TOL``) runs rounds of

1. audit the current result (``Result.audit``, absgen.runtime.audit) with position tolerance ``tol``
   (m or rad, joint space) and ``energy_tolerance`` (fraction of the motion's energy scale;
   the audit's default, 1 %, unless given);
2. stop if it passes, if ``rounds`` re-solves have been made, or if nothing can be split within
   ``max_intervals``;
3. split every failing mesh interval and its ``neighbours`` on either side into ``pieces``
   equal parts (worst first while the total stays within ``max_intervals``; ``uniform=True``
   splits every interval instead), keeping the
   total duration: the NLP's step parameter becomes h · m_old / m_new, since interval k lasts
   h · m · f_k (docs/refinement.md);
4. carry the result onto the new mesh by the scheme's own interpolation (absgen.nlp.refine_mesh)
   and solve there from it (a primal warm start: Ipopt's multipliers start afresh).

Every round is recorded (intervals, points, objective, worst errors, iterations, times) in a
``RefineReport``, whose ``text()`` is a table and ``summary()`` one line. The loop needs a
solver that can change its mesh at run time (``Solver.with_mesh``); this module itself needs only
numpy.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from absgen.runtime import mesh as _mesh
from absgen.nlp import refine_mesh as rm

POSITION_TOLERANCE = 1e-3
"""Default ``tol``: the audit's own position tolerance (absgen.runtime.audit.POSITION_TOLERANCE)."""

DEFAULT_ROUNDS = 6
"""Re-solves allowed by default."""

DEFAULT_NEIGHBOURS = 2
"""Intervals on either side of a failing one that are split with it (``refine_mesh.split_pieces``):
on pendulum2 at N = 40 two reached the tolerance in the fewest rounds (docs/refinement.md)."""

MAX_NEIGHBOURS = 100

DEFAULT_MAX_INTERVALS = 2000
"""Most mesh intervals refinement makes by default (a solver's own limit, layout.json
``max_intervals``, when smaller, wins; a larger ``max_intervals`` than that limit is refused)."""


# ---------------------------------------------------------------------- argument checks


def _describe(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def _positive(name: str, value: Any) -> float:
    """A finite real number > 0, else a ValueError naming ``name`` (bool is not a number here)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a finite number > 0, got {_describe(value)}")
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name}: expected a finite number > 0, got {value!r}")
    return float(value)


def _count(name: str, value: Any, lowest: int, highest: int | None = None) -> int:
    """An int in [lowest, highest], else a ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name}: expected an integer >= {lowest}, got {_describe(value)}")
    if value < lowest or (highest is not None and value > highest):
        allowed = f">= {lowest}" if highest is None else f"in {lowest} … {highest}"
        raise ValueError(f"{name}: expected an integer {allowed}, got {value}")
    return int(value)


@dataclass(frozen=True)
class Settings:
    """The checked arguments of one refinement (see ``refine``)."""

    tol: float
    energy_tolerance: float | None
    rounds: int
    max_intervals: int
    pieces: int
    uniform: bool
    neighbours: int = 0


def check_settings(tol: Any, energy_tolerance: Any, rounds: Any, max_intervals: Any, pieces: Any,
                   uniform: Any, ceiling: int | None = None, neighbours: Any = 0) -> Settings:
    """Every argument of ``refine`` checked before anything is solved; ``ceiling`` is the
    largest mesh the solver can make (its documented maximum), if it has one."""
    if max_intervals is None:
        max_intervals = DEFAULT_MAX_INTERVALS if ceiling is None else min(DEFAULT_MAX_INTERVALS, int(ceiling))
    if not isinstance(uniform, bool):
        raise TypeError(f"uniform: expected True or False, got {_describe(uniform)}")
    return Settings(
        tol=_positive("tol", tol),
        energy_tolerance=None if energy_tolerance is None else _positive("energy_tolerance", energy_tolerance),
        rounds=_count("rounds", rounds, 1),
        max_intervals=_count("max_intervals", max_intervals, 1, None if ceiling is None else int(ceiling)),
        pieces=_count("pieces", pieces, 2, rm.MAX_PIECES),
        uniform=uniform,
        neighbours=_count("neighbours", neighbours, 0, MAX_NEIGHBOURS),
    )


# ------------------------------------------------------------------------------- report


@dataclass(frozen=True)
class RefineRound:
    """One round: the mesh it solved on and what the solve and the audit found.

    round 0 is the starting result. position_error (m or rad) and energy_error (|J|) are the
    worst over the intervals; worst_score the worst of position / tol and |energy| / limit
    (> 1 fails); failing counts failing point-to-point intervals; solve_time is Ipopt's,
    round_time the whole round (new handle, interpolation, solve, audit), s.
    """

    round: int
    intervals: int
    nodes: int
    status: str
    objective: float
    iterations: int
    position_error: float
    energy_error: float
    worst_score: float
    failing: int
    passed: bool
    solve_time: float
    audit_time: float
    round_time: float

    def row(self) -> dict[str, Any]:
        """This round as a plain dict (the report's ``table()`` rows)."""
        return dict(self.__dict__)


COLUMNS = (("round", "round", "{}"), ("intervals", "intervals", "{}"), ("nodes", "nodes", "{}"),
           ("objective", "objective", "{:.6g}"), ("iterations", "iter", "{}"),
           ("position_error", "pos err", "{:.3g}"), ("energy_error", "|dE| J", "{:.3g}"),
           ("failing", "fail", "{}"), ("solve_time", "solve s", "{:.3f}"),
           ("round_time", "round s", "{:.2f}"), ("passed", "audit", "{}"))
"""(field, heading, format) of every column of the round table (text and the CLI's rich table)."""


def cell(r: RefineRound, key: str, fmt: str) -> str:
    """One cell of the round table."""
    value = getattr(r, key)
    if key == "passed":
        return "PASS" if value else "FAIL"
    return fmt.format(value)


@dataclass
class RefineReport:
    """Every round of one refinement, the final result and its solver, and why it stopped
    (``reason``: "passed", "rounds" (limit reached), "max_intervals" (nothing more could be split
    within it) or "not converged" (a round's solve failed))."""

    rounds: list[RefineRound]
    result: Any
    solver: Any
    tol: float
    energy_tolerance: float
    reason: str
    audit: Any = field(default=None, repr=False)

    @property
    def passed(self) -> bool:
        """True when the final result's audit passes at the requested tolerances."""
        return self.reason == "passed"

    def table(self) -> list[dict[str, Any]]:
        """One dict per round (``RefineRound`` fields)."""
        return [r.row() for r in self.rounds]

    def text(self) -> str:
        """The round table as fixed-width text."""
        rows = [[heading for _, heading, _ in COLUMNS]]
        rows += [[cell(r, key, fmt) for key, _, fmt in COLUMNS] for r in self.rounds]
        widths = [max(len(row[i]) for row in rows) for i in range(len(COLUMNS))]
        return "\n".join("  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in rows)

    def summary(self) -> str:
        """One line: reached or not, the tolerances, the final mesh and the total time."""
        last = self.rounds[-1]
        total = sum(r.round_time for r in self.rounds[1:])
        why = {"passed": "reached", "rounds": "not reached: round limit",
               "max_intervals": "not reached: interval limit",
               "not converged": "not reached: a solve did not converge"}[self.reason]
        return (f"refinement {why} (position <= {self.tol:g}, energy <= {100 * self.energy_tolerance:g} %) "
                f"after {len(self.rounds) - 1} round(s): {last.intervals} intervals, {last.nodes} nodes, "
                f"objective {last.objective:.6g}, worst position error {last.position_error:.3g}, worst "
                f"energy error {last.energy_error:.3g} J, {last.failing} failing intervals, {total:.2f} s")

    def __str__(self) -> str:
        return f"{self.text()}\n{self.summary()}"


# --------------------------------------------------------------------------------- loop


def params_of(result: Any) -> dict[str, np.ndarray]:
    """Every parameter block of a result's solve, by name."""
    return {b["name"]: result.param(b["name"]).copy() for b in result.layout["params"]}


def _same_problem(solver: Any, result: Any) -> None:
    """The result must be this solver's problem at some mesh: same model, formulation, scheme
    and node blocks."""
    def key(lay: Mapping[str, Any]) -> tuple[Any, ...]:
        entry = lay.get("collocation")
        return (lay.get("model"), lay.get("formulation"), lay.get("nz"),
                entry.get("scheme") if isinstance(entry, Mapping) else None,
                tuple((b["name"], b["size"]) for b in lay.get("node", ())))
    if not isinstance(getattr(result, "layout", None), Mapping) or not hasattr(result, "x"):
        raise TypeError(f"result: expected a Result of this solver, got {_describe(result)}")
    if key(result.layout) != key(solver.layout):
        raise ValueError(f"result: it belongs to model {result.layout.get('model')!r} "
                         f"({result.layout.get('formulation')}), not to this solver's problem "
                         f"(model {solver.layout.get('model')!r}, {solver.layout.get('formulation')}); "
                         "refine a result of this solver")


def _audit(result: Any, s: Settings) -> Any:
    given = {"position_tolerance": s.tol}
    if s.energy_tolerance is not None:
        given["energy_tolerance"] = s.energy_tolerance
    return result.audit(**given)


def _record(index: int, result: Any, audit: Any, round_time: float) -> RefineRound:
    with np.errstate(invalid="ignore"):
        pos = float(np.nanmax(audit.position_error)) if np.any(np.isfinite(audit.position_error)) else math.nan
        energy = float(np.nanmax(np.abs(audit.energy_error))) if np.any(np.isfinite(audit.energy_error)) else math.nan
    lay = result.layout
    return RefineRound(
        round=index, intervals=_mesh.build_intervals(lay), nodes=int(lay["N"]), status=result.status_name,
        objective=float(result.objective), iterations=int(result.iterations), position_error=pos,
        energy_error=energy, worst_score=float(np.max(audit.score())), failing=int(audit.failing.size),
        passed=bool(audit.passed), solve_time=float(result.solve_time), audit_time=float(audit.elapsed),
        round_time=round_time)


def next_mesh(audit: Any, layout: Mapping[str, Any], s: Settings) -> np.ndarray | None:
    """The fractions of the next round's mesh, or None when nothing can be split (every
    interval passes, or the next split would exceed ``max_intervals``)."""
    scores = rm.interval_scores(audit.score(), _mesh.stride_of(layout))
    pieces = rm.split_pieces(scores, uniform=s.uniform, pieces=s.pieces, neighbours=s.neighbours,
                             budget=s.max_intervals)
    if np.all(pieces == 1):
        return None
    return rm.split_fractions(rm.fractions_of(layout), pieces)


def solve_on_mesh(solver: Any, result: Any, fractions: np.ndarray,
                  options: Mapping[str, Any] | None = None, progress: Callable[..., object] | None = None
                  ) -> tuple[Any, Any]:
    """(new solver, its result): ``result`` carried onto the mesh ``fractions`` and solved there,
    with the result's parameters but h scaled so that the horizon keeps its duration."""
    m_old, m_new = _mesh.build_intervals(result.layout), fractions.size
    uniform = rm.is_uniform(fractions)
    new_solver = solver.with_mesh(m_new, None if uniform else [float(f) for f in fractions])
    params = params_of(result)
    params["h"] = params["h"] * m_old / m_new
    x0 = rm.interpolate_x(result, np.full(m_new, 1.0 / m_new) if uniform else fractions)
    extra = {"progress": progress} if progress is not None else {}
    return new_solver, new_solver.solve(params=params, guess=x0, options=options, **extra)


def refine(solver: Any, result: Any = None, tol: float = POSITION_TOLERANCE, *,
           energy_tolerance: float | None = None, rounds: int = DEFAULT_ROUNDS,
           max_intervals: int | None = None, pieces: int = 2, neighbours: int = DEFAULT_NEIGHBOURS,
           uniform: bool = False,
           params: Mapping[str, Any] | None = None, options: Mapping[str, Any] | None = None,
           progress: Callable[..., object] | None = None,
           on_round: Callable[[RefineRound], object] | None = None) -> RefineReport:
    """Refine ``result`` (a Result of ``solver``'s problem at any mesh; None: solve first, with
    ``params``) until its audit passes at position tolerance ``tol`` and ``energy_tolerance``
    (see the module docstring), at most ``rounds`` re-solves and ``max_intervals`` intervals.

    pieces: parts each failing interval is cut into (2 … 16), with ``neighbours`` intervals on
    either side of it (0 … 100); uniform: cut every interval instead.
    options, progress: for every solve (``Solver.solve``). on_round: called with each
    ``RefineRound`` as soon as it is known (round 0 first). Raises TypeError / ValueError for
    bad arguments before any solve.
    """
    s = check_settings(tol, energy_tolerance, rounds, max_intervals, pieces, uniform, _ceiling(solver),
                       neighbours)
    if not hasattr(solver, "with_mesh"):
        raise TypeError("refine: this solver cannot change its mesh at run time (no with_mesh); "
                        "rebuild its folder with this version of absgen")
    start = time.perf_counter()
    if result is None:
        extra = {"progress": progress} if progress is not None else {}
        result = solver.solve(params=params, options=options, **extra)
    elif params is not None:
        raise ValueError("refine: params apply only when refine solves first (result=None); a given "
                         "result keeps its own parameters")
    _same_problem(solver, result)
    audit = _audit(result, s)
    current = getattr(result, "solver", None) or solver          # the result's own mesh
    report = RefineReport([_record(0, result, audit, time.perf_counter() - start)], result, current,
                          s.tol, audit.energy_tolerance, "passed" if audit.passed else "rounds", audit)
    _notify(on_round, report.rounds[-1])
    for index in range(1, s.rounds + 1):
        if audit.passed:
            break
        fractions = next_mesh(audit, result.layout, s)
        if fractions is None:
            report.reason = "max_intervals"
            break
        start = time.perf_counter()
        current, result = solve_on_mesh(current, result, fractions, options, progress)
        audit = _audit(result, s)
        report.rounds.append(_record(index, result, audit, time.perf_counter() - start))
        report.result, report.solver, report.audit = result, current, audit
        _notify(on_round, report.rounds[-1])
        if not result.success:
            report.reason = "not converged"
            break
        report.reason = "passed" if audit.passed else "rounds"
    return report


def _ceiling(solver: Any) -> int | None:
    """The largest mesh the solver's compiled sizes allow (layout.json ``max_intervals``), if known."""
    layout = getattr(solver, "layout", None)
    value = layout.get("max_intervals") if isinstance(layout, Mapping) else None
    return int(value) if value is not None else None


def _notify(on_round: Callable[[RefineRound], object] | None, r: RefineRound) -> None:
    if on_round is not None:
        on_round(r)
