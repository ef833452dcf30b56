"""Python overhead of one solve: ``Solver.solve`` wall time minus the C solve's own time.

    PYTHONPATH=$PWD python benchmarks/bench_overhead.py [--out /tmp/overhead] [--repeat 200]
    PYTHONPATH=$PWD python benchmarks/bench_overhead.py --folder generated/monoped3d

Builds the 2-link pendulum (absolute, the tests' chain: 40 nodes) into ``--out`` with the absgen
on PYTHONPATH (or takes the built ``--folder``), solves it once cold, then ``--repeat`` times warm
from that result (a tiny warm solve: one iteration) and reports medians of two parts of each
solve's wall time beyond IpoptSolve itself (``res.solve_time``):

- Python: ``Solver.solve``'s wall time outside the C ``<name>_solve`` call: checking and
  converting inputs, setting options and parameters, reading the solution and statistics back,
  building the Result (before 2026-12-22 also evaluating g again at the returned x);
- C outside IpoptSolve: CreateIpoptProblem (Ipopt registers its options), passing the options,
  FreeIpoptProblem.

Run it once with the old tree on PYTHONPATH and once with the new one (each builds its own
folder); the difference is the change's.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import absgen
from absgen.model import chain_model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="/tmp/absgen-overhead")
    parser.add_argument("--folder", help="a built folder to use instead of building the pendulum")
    parser.add_argument("--repeat", type=int, default=200)
    args = parser.parse_args()
    if args.folder is None:
        args.folder = absgen.build(chain_model(2, torque_limit=25.0), formulation="absolute", out=args.out,
                                   name="overhead_pendulum2").path
    solver = absgen.load(args.folder)
    cold = solver.solve()
    c_solve, c_times = solver._fn["solve"], []

    def timed(*arguments: object) -> int:
        began = time.perf_counter()
        status = c_solve(*arguments)
        c_times.append(time.perf_counter() - began)
        return status

    solver._fn["solve"] = timed  # time the C call alone
    python, outside, walls, iterations = [], [], [], set()
    for _ in range(args.repeat):
        c_times.clear()
        began = time.perf_counter()
        res = solver.solve(guess=cold)
        wall = time.perf_counter() - began
        python.append(wall - c_times[0])
        outside.append(c_times[0] - res.solve_time)
        walls.append(wall)
        iterations.add(res.iterations)
    q1, median, q3 = statistics.quantiles(python, n=4)
    print(f"{Path(absgen.__file__).parent.parent} on {Path(args.folder).name}: warm solve {sorted(iterations)} "
          f"iterations, wall median {statistics.median(walls) * 1e3:.3f} ms; Python median {median * 1e3:.3f} ms "
          f"(quartiles {q1 * 1e3:.3f}-{q3 * 1e3:.3f}), C outside IpoptSolve {statistics.median(outside) * 1e3:.3f} ms; "
          f"{args.repeat} solves")


if __name__ == "__main__":
    main()
