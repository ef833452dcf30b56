"""Benchmark (not a test): the spatial monoped's drop test (examples/monoped3d.yaml), both formulations.

Builds (derive, generate, compile; an unchanged build is reused unless --force) and solves each
formulation with the generated solver: once from the straight-line guess (``absgen solve``'s
default start) and from K seeded random starts (``Solver.random_guess(seed)``, seeds 0 … K−1),
with the runtime's default options (SPATIAL_OPTIONS on a cold start) and ``max_iter``. Prints
sizes, non-zeros, iterations, solve times (medians over the seeds) and the ratio to the seed
library's 124 s (37 s derive + 10 s Pyomo + 77 s solve, 196 iterations; issue 9).

    PYTHONPATH=. python benchmarks/bench_spatial.py --out /tmp/bench3d --seeds 5
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from absgen.build.pipeline import build
from absgen.model import load_model
from absgen.runtime import load

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "monoped3d.yaml"
SEED_LIBRARY_S = {"derive": 37.0, "pyomo": 10.0, "solve": 77.0, "iterations": 196}


def run(out: Path, seeds: int, max_iter: int, force: bool) -> dict:
    """Build and solve both formulations; every number in one dict."""
    model = load_model(EXAMPLE)
    record: dict = {"seed_library_s": SEED_LIBRARY_S, "formulations": {}}
    for form in ("absolute", "relative"):
        t0 = time.perf_counter()
        report = build(model, formulation=form, out=out, name=f"monoped3d_{form}", force=force)
        build_s = time.perf_counter() - t0
        solver = load(report.path)
        lay = solver.layout
        options = {"max_iter": max_iter}
        cold = solver.solve(options=options)
        runs = [solver.solve(guess=solver.random_guess(k), options=options) for k in range(seeds)]
        ok = [r for r in runs if r.success]
        entry = {
            "build_s": build_s, "build_reused": report.reused, "build_timings": report.timings,
            "n_x": lay["n_x"], "n_g": lay["n_g"], "jac_nnz": lay.get("nnz_jac"), "hess_nnz": lay.get("nnz_hess"),
            "cold": {"status": cold.status_name, "iterations": cold.iterations, "solve_s": cold.solve_time,
                     "objective": cold.objective},
            "seeds": [{"seed": k, "status": r.status_name, "iterations": r.iterations, "solve_s": r.solve_time,
                       "objective": r.objective} for k, r in enumerate(runs)],
            "successes": len(ok),
            "median_iterations": statistics.median(r.iterations for r in runs) if runs else None,
            "median_solve_s": statistics.median(r.solve_time for r in runs) if runs else None,
        }
        entry["end_to_end_cold_s"] = build_s + cold.solve_time
        record["formulations"][form] = entry
        print(form, json.dumps(entry, indent=1, default=str), flush=True)
    seed_total = SEED_LIBRARY_S["derive"] + SEED_LIBRARY_S["pyomo"] + SEED_LIBRARY_S["solve"]
    for form, e in record["formulations"].items():
        reused = " (REUSED: not a build time; pass --force)" if e["build_reused"] else ""
        print(f"{form}: build {e['build_s']:.1f} s{reused} + cold solve {e['cold']['solve_s']:.2f} s "
              f"({e['cold']['iterations']} it) = {e['end_to_end_cold_s']:.1f} s; "
              f"{seed_total / e['end_to_end_cold_s']:.1f}x faster than the seed's {seed_total:.0f} s"
              + (f"; seeds: {e['successes']}/{seeds} solved, median {e['median_iterations']} it, "
                 f"{e['median_solve_s']:.2f} s" if seeds else ""))
    return record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_spatial"))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--max-iter", type=int, default=1000)
    parser.add_argument("--force", action="store_true", help="rebuild even if unchanged")
    parser.add_argument("--json", type=Path, help="also write every number here")
    args = parser.parse_args()
    record = run(args.out, args.seeds, args.max_iter, args.force)
    if args.json:
        args.json.write_text(json.dumps(record, indent=1, default=str))


if __name__ == "__main__":
    main()
