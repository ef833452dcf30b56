"""Benchmark (not a test): warm starts against cold starts after a parameter change, Ipopt iterations.

For each built FOLDER: solve once with the defaults (the source), then change one parameter
entry (``--param q_init --index 2``: the drop height of the drop tests) by each ``--change``
(a factor) and solve that problem cold (``absgen solve``'s start) and warm from the source with
each of a set of warm-start settings. Prints iterations and their ratio to the cold solve's.
Iterations, not seconds: they do not depend on the machine's load.

The settings compared (SETTINGS; "primal" starts from the source's x alone, "primal-dual" from x
and its multipliers with ``warm_start_init_point``):

    python benchmarks/bench_warm_start.py generated/monoped3d --change 0.9 0.99 1.01 1.1
    python benchmarks/bench_warm_start.py generated/monoped3d --settings default
    python benchmarks/bench_warm_start.py generated/monoped3d_relative --source-from generated/monoped3d_absolute
"""

from __future__ import annotations

import argparse
import statistics
from typing import Any

import numpy as np

import absgen

PUSH = ("warm_start_bound_push", "warm_start_mult_bound_push", "warm_start_slack_bound_push")
SETTINGS: dict[str, tuple[dict[str, Any], bool | None]] = {
    "default": ({}, None),
    "primal-dual, pushes 1e-9": (dict.fromkeys(PUSH, 1e-9), True),
    "primal-dual, pushes 1e-3": (dict.fromkeys(PUSH, 1e-3), True),
    "primal": ({}, False),
    "primal, multipliers 1": ({"bound_mult_init_method": "constant", "mu_init": 0.1}, False),
    "primal, bound_push 1e-5": ({"bound_push": 1e-5, "bound_frac": 1e-5}, False),
    "primal, mu-based, mu_init 1e-4": ({"bound_mult_init_method": "mu-based", "mu_init": 1e-4}, False),
}
"""name → (options over absgen's, warm_start argument of Solver.solve: None is absgen's default
for a Result: runtime.warm's policy). Every start gets the model's barrier (the adaptive one for a
spatial model) under these. "primal" (x alone) gets runtime.options.PRIMAL_WARM_START_OPTIONS
(bound multipliers mu-based from mu_init 1e-3); "primal, multipliers 1" is x alone with Ipopt's
defaults (the default for a spatial neighbour before 2026-12-22 13:00)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", nargs="+")
    parser.add_argument("--param", default="q_init")
    parser.add_argument("--index", type=int, default=2)
    parser.add_argument("--change", type=float, nargs="+", default=[0.9, 0.99, 1.01, 1.1])
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    parser.add_argument("--max-iter", type=int, default=3000)
    parser.add_argument("--source-from", help="solve this folder (the other formulation) first and start "
                        "each source solve from its result carried over (guess_from): a source that converged")
    args = parser.parse_args()
    for folder in args.folders:
        solver = absgen.load(folder)
        guess = None
        if args.source_from:
            other = absgen.load(args.source_from)
            guess = solver.guess_from(other.solve(options={"max_iter": args.max_iter}))
        source = solver.solve(guess=guess, options={"max_iter": args.max_iter})
        print(f"\n{solver.name} ({solver.formulation}): source {source.iterations} iterations, {source.status_name}")
        ratios: dict[str, list[float]] = {name: [] for name in args.settings}
        for change in args.change:
            value = np.array(solver.default_params()[args.param], dtype=float)
            value[args.index] *= change
            params = {args.param: value}
            cold = solver.solve(params=params, options={"max_iter": args.max_iter})
            row = [f"x{change:g}: cold {cold.iterations}"]
            for name in args.settings:
                options, warm = SETTINGS[name]
                res = solver.solve(params=params, guess=source, warm_start=warm,
                                   options={"max_iter": args.max_iter, **options})
                ratios[name].append(res.iterations / max(cold.iterations, 1))
                row.append(f"{name} {res.iterations}{'' if res.success else ' (failed)'}")
            print("  " + "; ".join(row), flush=True)
        for name, values in ratios.items():
            print(f"  {name:36s} warm/cold iterations: median {statistics.median(values):.2f}, "
                  f"max {max(values):.2f}")


if __name__ == "__main__":
    main()
