#!/usr/bin/env python3
"""Benchmark the four collocation schemes on the n-link chains and the monoped (issue 10).

For every model (examples/pendulum2.yaml, pendulum4.yaml, monoped2d.yaml; monoped3d.yaml with
``--with-3d``) in its file's own formulation, and every scheme (implicit_euler, trapezoidal,
hermite_simpson, radau3), the script

1. builds the solver under ``--out`` (a temporary folder by default) and solves it at the
   model's own mesh from the straight-line guess, ``--repeats`` times (repeats interleaved over
   the schemes, so a burst of machine load hits all alike): variables, constraints, Jacobian
   non-zeros, iterations, median solve time, and the physics audit of the motion (worst
   position error, worst energy error in % of the motion's energy scale, PASS/FAIL at the
   audit's tolerances, 1e-3 rad or m and 1 %);
2. measures the cost of reaching the audit tolerance two ways:

   * **uniform meshes**: the same compiled solver at ⌈1.5 m⌉, ⌈1.5² m⌉, ... intervals
     (``Solver.with_mesh``: no rebuild; a uniform run-time mesh is exactly the NLP of a build
     with that many intervals) with the step h scaled by m / m' so the motion keeps its
     duration, each solved cold from the straight-line guess, until the audit
     passes, the mesh exceeds ``--max-points`` or the case's ``--budget`` of solve time is
     spent; the passing mesh is solved ``--repeats`` times in all for a median;
   * **refinement**: ``Solver.refine(result, tol)`` from the step-1 result (audit, split the
     failing intervals, warm start from the interpolated result, repeat; at most ``--rounds``
     re-solves), ``--repeats`` times for a median of its total solve time (and of the wall
     time of the whole ``refine()`` call, which adds the audits and the interpolation).

Costs are Ipopt's own solve times (``Result.solve_time``, C around ``IpoptSolve``) summed over
what a user must solve, and each scheme's cost is also given as a ratio to the cheapest scheme
that reached the tolerance on that model, measured in the same run. Everything is printed as
Markdown tables on stdout (progress on stderr); ``--json FILE`` writes every number.

    python benchmarks/bench_schemes.py            # the full run (~10 min on 2 shared cores)
    python benchmarks/bench_schemes.py --quick    # pendulum2 only, 1 repeat (~1 min)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as bench_chain.py: less noise on 2 cores

from absgen.analysis.audits import AuditSummary
from absgen.build.pipeline import build
from absgen.runtime import Result, Solver, load

ROOT = Path(__file__).resolve().parent.parent
SCHEMES = ("implicit_euler", "trapezoidal", "hermite_simpson", "radau3")
MODELS = {"pendulum2": "pendulum2.yaml", "pendulum4": "pendulum4.yaml", "monoped2d": "monoped2d.yaml",
          "monoped3d": "monoped3d.yaml"}
GROWTH = 1.5
"""Each uniform mesh has ⌈GROWTH · m⌉ intervals of the previous one's m."""
LEGGED = ("monoped2d", "monoped3d")
"""Models whose cold solves take 10-60 s here (hundreds of iterations through contact): by
default only step 1, solved once; ``--legged-cost`` adds their refinement (uniform meshes too
with ``--legged-uniform``)."""


# ----------------------------------------------------------------------------- records


@dataclass
class Solve:
    """One solve: statistics and the audit of its motion."""

    intervals: int
    points: int
    n_x: int
    n_g: int
    nnz_jac: int
    status: str
    success: bool
    iterations: int
    objective: float
    solve_time: float
    audit: AuditSummary | None = None


@dataclass
class Uniform:
    """The uniform-mesh search of one case: every mesh tried, the passing one's repeated times."""

    tried: list[Solve] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    stop: str = ""

    @property
    def passing(self) -> Solve | None:
        """The first mesh whose solve converged and passed the audit."""
        return next((s for s in self.tried if passes(s)), None)

    @property
    def cost(self) -> float:
        """Median solve time at the passing mesh (NaN when none passed)."""
        return median(self.times) if self.passing else math.nan

    @property
    def search_time(self) -> float:
        """Solve time of every mesh tried once (what finding the mesh cost)."""
        return sum(s.solve_time for s in self.tried)


@dataclass
class Refined:
    """Mesh refinement of one case: the rounds of the first run, the repeats' total times."""

    rounds: list[dict[str, Any]] = field(default_factory=list)
    totals: list[float] = field(default_factory=list)
    walls: list[float] = field(default_factory=list)
    reached: bool = False
    summary: str = ""

    @property
    def cost(self) -> float:
        """Median over repeats of the summed solve time of every round (round 0: the step-1 solve)."""
        return median(self.totals) if self.reached else math.nan


@dataclass
class Case:
    """One model with one scheme."""

    model: str
    scheme: str
    formulation: str = ""
    build_time: float = math.nan
    base: list[Solve] = field(default_factory=list)
    uniform: Uniform = field(default_factory=Uniform)
    refined: Refined = field(default_factory=Refined)

    @property
    def first(self) -> Solve:
        return self.base[0]

    @property
    def base_time(self) -> float:
        return median([s.solve_time for s in self.base])


def passes(s: Solve) -> bool:
    """Converged, and the motion passes the audit."""
    return s.success and s.audit is not None and s.audit.passed


def median(values: Sequence[float]) -> float:
    return float(statistics.median(values)) if values else math.nan


def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- measuring


def solve_once(solver: Solver, audit: bool = True, params: dict[str, Any] | None = None,
               options: dict[str, Any] | None = None) -> tuple[Solve, Result]:
    """A cold solve from the straight-line guess (the runtime's default options, plus
    ``options``), audited."""
    res = solver.solve(params=params, options=options)
    lay = solver.layout
    summary = AuditSummary.of(res.audit()) if audit else None
    return Solve(intervals=solver.intervals, points=int(lay["N"]), n_x=int(lay["n_x"]), n_g=int(lay["n_g"]),
                 nnz_jac=int(lay["nnz_jac"]), status=res.status_name, success=bool(res.success),
                 iterations=int(res.iterations),
                 objective=float(res.objective), solve_time=float(res.solve_time), audit=summary), res


def build_case(case: Case, out: Path) -> Solver:
    """Build (or reuse an unchanged build of) the case's model with its scheme."""
    began = time.perf_counter()
    report = build(ROOT / "examples" / MODELS[case.model], out=out, name=f"{case.model}_{case.scheme}",
                   scheme=case.scheme)
    case.build_time = time.perf_counter() - began
    solver = load(report.path)
    case.formulation = solver.formulation
    return solver


def uniform_search(case: Case, solver: Solver, args: argparse.Namespace) -> None:
    """Cold solves at growing uniform meshes until the audit passes (see the module docstring)."""
    m0 = m = solver.intervals
    h0 = float(solver.default_params()["h"][0])
    spent = 0.0
    u = case.uniform
    while True:
        m = math.ceil(GROWTH * m)
        mesh = solver.with_mesh(m)
        if mesh.layout["N"] > args.max_points:
            u.stop = f"next mesh ({m} intervals, {mesh.layout['N']} points) above --max-points"
            return
        params = {"h": [h0 * m0 / m]}  # interval k lasts h·m·f_k: keep the motion's duration
        # Ipopt stops a solve at what is left of the budget (Maximum_WallTime_Exceeded: not passed)
        s, _ = solve_once(mesh, params=params, options={"max_wall_time": max(args.budget - spent, 5.0)})
        u.tried.append(s)
        spent += s.solve_time
        log(f"  uniform {case.model} {case.scheme}: m = {m}, {s.status}, {s.iterations} iterations, "
            f"{s.solve_time:.2f} s, worst position error {s.audit.position_error:.3g}, {s.audit.verdict}")
        if passes(s):
            u.times = [s.solve_time] + [solve_once(mesh, audit=False, params=params)[0].solve_time
                                        for _ in range(args.repeats - 1)]
            u.stop = "passed"
            return
        if spent > args.budget:
            u.stop = f"budget of {args.budget:g} s solve time spent"
            return


def refine_case(case: Case, solver: Solver, result: Result, args: argparse.Namespace, repeats: int) -> None:
    """Solver.refine from the step-1 result, ``repeats`` times."""
    r = case.refined
    for k in range(repeats):
        began = time.perf_counter()
        report = solver.refine(result, tol=args.tol, rounds=args.rounds)
        r.walls.append(time.perf_counter() - began)
        r.totals.append(sum(x.solve_time for x in report.rounds))
        if k == 0:
            r.rounds = [x.row() for x in report.rounds]
            last_ok = report.rounds[-1].status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
            r.reached, r.summary = bool(report.passed) and last_ok, report.summary()
            log(f"  refine {case.model} {case.scheme}: {r.summary}")
            if not r.reached:
                return  # a refinement that does not reach the tolerance has no cost to repeat


def run(args: argparse.Namespace, out: Path) -> list[Case]:
    cases = [Case(model, scheme) for model in args.models for scheme in args.schemes]
    by_model: dict[str, list[Case]] = {}
    for c in cases:
        by_model.setdefault(c.model, []).append(c)
    for model, group in by_model.items():
        solvers = {}
        for c in group:
            log(f"build {model} {c.scheme}")
            solvers[c.scheme] = build_case(c, out)
        legged = model in LEGGED
        results = {}
        for k in range(1 if legged else args.repeats):  # interleaved over the schemes
            for c in group:
                s, res = solve_once(solvers[c.scheme], audit=(k == 0))
                c.base.append(s)
                results.setdefault(c.scheme, res)
        for c in group:
            a = c.first.audit
            log(f"{model} {c.scheme}: {c.first.iterations} iterations, {c.base_time:.2f} s, "
                f"worst position error {a.position_error:.3g}, {a.verdict}")
            if not args.skip_uniform and (not legged or args.legged_uniform):
                uniform_search(c, solvers[c.scheme], args)
            if not args.skip_refine and (not legged or args.legged_cost):
                refine_case(c, solvers[c.scheme], results[c.scheme], args, 1 if legged else args.repeats)
    return cases


# ----------------------------------------------------------------------------- printing


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)]

    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.rjust(w) for c, w in zip(cells, widths)) + " |"

    rule = "|" + "|".join("-" * (w + 1) + ":" for w in widths) + "|"
    return "\n".join([line(header), rule, *(line(r) for r in rows), ""])


def g3(value: float) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.3g}"


def secs(value: float) -> str:
    return "-" if not math.isfinite(value) else (f"{1e3 * value:.0f} ms" if value < 1 else f"{value:.2f} s")


def energy(a: AuditSummary) -> str:
    return "-" if not math.isfinite(a.energy_percent) else f"{a.energy_percent:.2g} %"


def base_table(cases: Sequence[Case]) -> str:
    """Step 1 per case, with the solve time as a ratio to implicit Euler's on the same model."""
    euler = {c.model: c.base_time for c in cases if c.scheme == "implicit_euler"}
    rows = []
    for c in cases:
        s, a = c.first, c.first.audit
        rows.append([c.model, c.formulation[:3], c.scheme, str(s.intervals), str(s.points), str(s.n_x), str(s.n_g),
                     str(s.nnz_jac), "yes" if s.success else s.status, str(s.iterations), secs(c.base_time),
                     _ratio(c.base_time, euler.get(c.model, math.nan)), g3(a.position_error), energy(a),
                     a.verdict])
    return table(["model", "form.", "scheme", "intervals", "points", "variables", "constraints", "Jacobian nnz",
                  "converged", "iterations", "solve (median)", "x implicit Euler", "worst position error", "worst energy error",
                  "audit"], rows)


def _ratio(value: float, best: float) -> str:
    return "-" if not (math.isfinite(value) and math.isfinite(best) and best > 0) else f"{value / best:.2f}x"


def cost_table(cases: Sequence[Case]) -> str:
    """Per case: the uniform mesh that passes and refinement, each cost also as a ratio to the
    model's cheapest way (any scheme, either route) of reaching the tolerance."""
    best: dict[str, float] = {}
    for c in cases:
        for value in (c.uniform.cost, c.refined.cost):
            if math.isfinite(value):
                best[c.model] = min(best.get(c.model, math.inf), value)
    rows = []
    for c in cases:
        u, r = c.uniform, c.refined
        if not (u.tried or r.rounds):
            continue
        p = u.passing
        last = r.rounds[-1] if r.rounds else {}
        uniform_cells = ([f"{p.intervals} ({p.points})", str(p.iterations), secs(u.cost),
                          _ratio(u.cost, best.get(c.model, math.nan)), secs(u.search_time)] if p else
                         [f"not by {u.tried[-1].intervals}" if u.tried else "-", "-", "-", "-",
                          secs(u.search_time) if u.tried else "-"])
        refine_cells = ([f"{last.get('intervals')} ({last.get('nodes')})", str(len(r.rounds) - 1),
                         str(sum(int(x["iterations"]) for x in r.rounds)), secs(r.cost),
                         _ratio(r.cost, best.get(c.model, math.nan)), secs(median(r.walls))] if r.reached else
                        [f"not reached ({last.get('intervals', '-')})" if r.rounds else "-", str(max(len(r.rounds) - 1, 0)),
                         str(sum(int(x["iterations"]) for x in r.rounds)) if r.rounds else "-", "-", "-",
                         secs(median(r.walls))])
        rows.append([c.model, c.scheme, *uniform_cells, *refine_cells])
    return table(["model", "scheme", "uniform: intervals (points)", "iterations", "solve (median)", "x cheapest",
                  "search (all meshes)", "refined: intervals (points)", "rounds", "iterations (all rounds)",
                  "solve, all rounds (median)", "x cheapest", "refine() wall (median)"], rows)


def load_text() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "unavailable"


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="pendulum2 only, 1 repeat, smaller budget")
    p.add_argument("--models", nargs="+", choices=tuple(MODELS), default=None,
                   help="models (default: pendulum2 pendulum4 monoped2d)")
    p.add_argument("--with-3d", action="store_true", help="also the spatial monoped (examples/monoped3d.yaml)")
    p.add_argument("--schemes", nargs="+", choices=SCHEMES, default=list(SCHEMES))
    p.add_argument("--repeats", type=int, default=3, help="solves per timing (median), default 3")
    p.add_argument("--tol", type=float, default=1e-3, help="audit position tolerance (rad or m), default 1e-3")
    p.add_argument("--rounds", type=int, default=10, help="most refinement re-solves, default 10")
    p.add_argument("--max-points", type=int, default=2000, help="largest uniform mesh in points, default 2000")
    p.add_argument("--budget", type=float, default=30.0,
                   help="solve seconds one uniform search may spend, default 30")
    p.add_argument("--legged-cost", action="store_true",
                   help="also refine the monopeds (slow: minutes per scheme under load)")
    p.add_argument("--legged-uniform", action="store_true", help="also uniform meshes for the monopeds")
    p.add_argument("--skip-uniform", action="store_true")
    p.add_argument("--skip-refine", action="store_true")
    p.add_argument("--out", type=Path, help="build folder (default: a new temporary folder under /tmp)")
    p.add_argument("--json", type=Path, help="also write every number to this file")
    args = p.parse_args(argv)
    if args.models is None:
        args.models = ["pendulum2"] if args.quick else ["pendulum2", "pendulum4", "monoped2d"]
        if args.with_3d:
            args.models.append("monoped3d")
    if args.quick:
        args.repeats, args.budget = 1, min(args.budget, 10.0)
    if args.repeats < 1:
        p.error("--repeats must be >= 1")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="absgen-bench-schemes-"))
    load_before, began = load_text(), time.perf_counter()
    cases = run(args, out)
    elapsed = time.perf_counter() - began
    print(f"# bench_schemes: {' '.join(args.models)}; repeats {args.repeats}; audit tolerance "
          f"{args.tol:g} rad or m and 1 % energy\n")
    print(f"Machine: {platform.platform()}, {os.cpu_count()} CPUs; load average (1, 5, 15 min) "
          f"{load_before} before, {load_text()} after; {elapsed:.0f} s in all; builds in {out}\n")
    print("## The model's own mesh, straight-line start\n")
    print(base_table(cases))
    if any(c.uniform.tried or c.refined.rounds for c in cases):
        print("## Cost of reaching the audit tolerance\n")
        print(cost_table(cases))
    if args.json:
        args.json.write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()},
                                         "load_before": load_before, "load_after": load_text(),
                                         "elapsed": elapsed, "cases": [asdict(c) for c in cases]},
                                        indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
