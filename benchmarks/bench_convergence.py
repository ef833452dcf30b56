"""Benchmark (not a test): how often the spatial drop tests converge from seeded random starts.

For each model (default examples/monoped3d.yaml and examples/quadruped3d.yaml) and each
formulation, builds the solver (an unchanged build is reused) and solves it from
``Solver.random_guess(seed)`` for seeds 0 … K−1 (the same seed is the same joint-space start in
both formulations) with the runtime's default options and ``max_iter`` (1000 by default), one
solve at a time. Prints, per model and formulation, how many converged (Solve_Succeeded or
Solved_To_Acceptable_Level), the median iterations with quartiles and range over every solve
(a failed solve counts with its iterations, at most max_iter), and the median CPU seconds of a
solve (``time.process_time`` around it: the machine is shared, so no wall times), then the
per-seed statuses.

``--start`` chooses the random start: ``default`` (``random_guess(seed)`` as a user gets it: the
smooth, lifted start in space), ``smooth`` or ``white`` (``random_guess(seed, smooth=True/False)``;
white is independent N(0, 0.5²) noise per node, the start of the measurements before
2026-12-22 13:00 UTC; docs/benchmarks.md, "A smooth, lifted random start").

``--roll-bound R`` replaces the bounds on every ZXY Euler triple's roll in q (every body's
world roll in absolute coordinates, a floating base's and a ball joint's own roll in relative
ones; ``absgen.analysis.consistency.euler_rolls``) by ±R through ``Solver.set_bounds`` (no
rebuild), ``--roll-bound none`` removes them: how the margin of the default roll bound
(``absgen.model.types.DEFAULT_ROLL_LIMIT``) was chosen (docs/benchmarks.md, "Drop tests from
ten seeds").

    PYTHONPATH=. python benchmarks/bench_convergence.py --out /tmp/conv --models monoped3d
    PYTHONPATH=. python benchmarks/bench_convergence.py --models monoped3d --roll-bound 1.2 --formulations absolute
    PYTHONPATH=. python benchmarks/bench_convergence.py --models monoped3d --start white --first-seed 10
    PYTHONPATH=. python benchmarks/bench_convergence.py --straight-line --option min_hessian_perturbation=1e-4
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from absgen.analysis.consistency import euler_rolls
from absgen.build.pipeline import build
from absgen.cli.solve import parse_option
from absgen.model import load_model
from absgen.runtime import Solver, load

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
MODELS = ("monoped3d", "quadruped3d")
FORMULATIONS = ("absolute", "relative")
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def roll_bounds(solver: Solver, bound: float | None) -> None:
    """Every Euler triple's roll in q bounded by ±bound (None: unbounded), through set_bounds."""
    lay = solver.layout
    lower, upper = solver.bounds()
    q = next(b for b in lay["node"] if b["name"] == "q")
    value = np.inf if bound is None else bound
    for node in range(lay["N"]):
        for index in euler_rolls(lay).values():
            at = node * lay["nz"] + q["offset"] + index
            lower[at], upper[at] = -value, value
    solver.set_bounds(lower, upper)


def phi_at_start(solver: Solver, x: np.ndarray) -> float | None:
    """max |φ(q)| over the joint_constraint rows at x (None without joint constraints)."""
    block = next((c for c in solver.layout["constraints"] if c["name"] == "joint_constraint"), None)
    if block is None:
        return None
    _, g = solver.evaluate(x)
    return float(np.max(np.abs(g[block["offset"]:block["offset"] + block["count"] * block["rows"]])))


STARTS = {"default": None, "smooth": True, "white": False}


def run_one(solver: Solver, seeds: int, max_iter: int, first: int = 0, start: str = "default",
            options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Seeds first … first + seeds − 1 of one solver from the ``start`` kind of random start
    (STARTS), with Ipopt ``options`` on top of the runtime's: statuses, iterations, CPU
    seconds, start residuals."""
    runs = []
    for seed in range(first, first + seeds):
        guess = solver.random_guess(seed, smooth=STARTS[start])
        phi = phi_at_start(solver, guess)
        t0 = time.process_time()
        res = solver.solve(guess=guess, options={**(options or {}), "max_iter": max_iter, "print_level": 0})
        cpu = time.process_time() - t0
        runs.append({"seed": seed, "status": res.status_name, "iterations": res.iterations,
                     "cpu_s": cpu, "objective": res.objective, "start_phi": phi,
                     "success": res.status_name in SUCCESS})
        print(f"  seed {seed}: {res.status_name} {res.iterations} it {cpu:.1f} s CPU "
              f"f={res.objective:.4g} |phi0|={phi if phi is None else f'{phi:.1e}'}", flush=True)
    its = [r["iterations"] for r in runs]
    q1, med, q3 = np.percentile(its, [25, 50, 75]) if its else (None, None, None)
    ok_its = [r["iterations"] for r in runs if r["success"]]
    return {"runs": runs, "converged": sum(r["success"] for r in runs), "seeds": seeds,
            "median_iterations": med, "quartiles": (q1, q3), "range": (min(its), max(its)) if its else None,
            "median_iterations_converged": statistics.median(ok_its) if ok_its else None,
            "median_cpu_s": statistics.median(r["cpu_s"] for r in runs) if runs else None}


def run_line(solver: Solver, max_iter: int, options: dict[str, Any] | None = None) -> dict[str, Any]:
    """One solve from the default (straight-line) start, with ``options`` on top of the runtime's."""
    t0 = time.process_time()
    res = solver.solve(options={**(options or {}), "max_iter": max_iter, "print_level": 0})
    cpu = time.process_time() - t0
    print(f"  straight line: {res.status_name} {res.iterations} it {cpu:.1f} s CPU f={res.objective:.4g}",
          flush=True)
    return {"status": res.status_name, "iterations": res.iterations, "cpu_s": cpu, "objective": res.objective}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_convergence"))
    parser.add_argument("--models", nargs="+", default=list(MODELS))
    parser.add_argument("--formulations", nargs="+", default=list(FORMULATIONS), choices=FORMULATIONS)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0, help="run seeds FIRST … FIRST + SEEDS − 1")
    parser.add_argument("--max-iter", type=int, default=1000)
    parser.add_argument("--roll-bound", default=None,
                        help="replace the roll bounds by ±R (rad), or 'none' to remove them")
    parser.add_argument("--start", default="default", choices=sorted(STARTS),
                        help="the random start: default (random_guess's own), smooth or white")
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                        help="an Ipopt option for every solve (repeatable), e.g. bound_relax_factor=0")
    parser.add_argument("--straight-line", action="store_true",
                        help="also solve from the default (straight-line) start, before the seeds")
    parser.add_argument("--json", type=Path, help="also write every number here")
    args = parser.parse_args()
    options = {k: parse_option(v) for k, v in (item.split("=", 1) for item in args.option)}
    record: dict[str, Any] = {"seeds": args.seeds, "max_iter": args.max_iter, "roll_bound": args.roll_bound,
                              "start": args.start, "options": options, "results": {}}
    for name in args.models:
        model = load_model(EXAMPLES / f"{name}.yaml")
        for form in args.formulations:
            report = build(model, formulation=form, out=args.out, name=f"{name}_{form}")
            solver = load(report.path)
            if args.roll_bound is not None:
                roll_bounds(solver, None if args.roll_bound == "none" else float(args.roll_bound))
            print(f"{name} {form}:", flush=True)
            line = run_line(solver, args.max_iter, options) if args.straight_line else None
            record["results"][f"{name} {form}"] = run_one(solver, args.seeds, args.max_iter, args.first_seed,
                                                                 args.start, options)
            record["results"][f"{name} {form}"]["straight_line"] = line
    print(f"\nseeds {args.first_seed}..{args.first_seed + args.seeds - 1}, max_iter {args.max_iter}, roll bound "
          f"{'default' if args.roll_bound is None else args.roll_bound}, start {args.start}, options {options}")
    print(f"{'model, formulation':<24} {'converged':>9} {'median it':>9} {'IQR':>11} {'range':>10} "
          f"{'median it (conv.)':>17} {'median CPU s':>12}")
    for key, r in record["results"].items():
        (q1, q3), (lo, hi) = r["quartiles"], r["range"]
        conv = r["median_iterations_converged"]
        print(f"{key:<24} {r['converged']:>4}/{r['seeds']:<4} {r['median_iterations']:>9.0f} "
              f"{f'{q1:.0f}-{q3:.0f}':>11} {f'{lo}-{hi}':>10} "
              f"{'-' if conv is None else f'{conv:.0f}':>17} {r['median_cpu_s']:>12.1f}"
              + ("" if r["straight_line"] is None else
                 f"   line: {r['straight_line']['status']} {r['straight_line']['iterations']}"))
    if args.json:
        args.json.write_text(json.dumps(record, indent=1, default=str))


if __name__ == "__main__":
    main()
