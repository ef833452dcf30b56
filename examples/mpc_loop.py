"""A receding-horizon (MPC-style) loop on the 2-link pendulum's swing-up, warm-started by shifting.

Solve the swing-up once; then, at every step, pretend the controller applied the first
``--every`` intervals of the last solution: the next problem starts from that solution's state
there (q_init, v_init at node ``every``) with the same horizon and goal, and is solved three
ways: cold (the straight line), warm from the last solution as it is, and warm from it shifted
forward (``Solver.shifted``: node i takes node i + every, the last nodes held). Prints the
iterations of each, step by step, and their medians.

    python examples/mpc_loop.py                 # builds examples/pendulum2.yaml into generated/
    python examples/mpc_loop.py --steps 20 --every 2 --formulation absolute
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import absgen

MODEL = Path(__file__).resolve().parent / "pendulum2.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--every", type=int, default=1, help="intervals applied per step")
    parser.add_argument("--formulation", default="relative", choices=("absolute", "relative"))
    parser.add_argument("--out", default="generated")
    args = parser.parse_args()
    solver = absgen.load(absgen.build(MODEL, formulation=args.formulation, out=args.out).path)
    last = solver.solve()
    print(f"{solver.name} ({solver.formulation}): first solve {last.iterations} iterations, {last.status_name}")
    print(f"{'step':>4} {'cold':>5} {'warm, as is':>11} {'warm, shifted':>13}")
    counts: dict[str, list[int]] = {"cold": [], "as is": [], "shifted": []}
    for step in range(1, args.steps + 1):
        params = {"q_init": last.joint_angles[args.every], "v_init": last.joint_rates[args.every]}
        runs = {"cold": solver.solve(params=params),
                "as is": solver.solve(params=params, guess=last),
                "shifted": solver.solve(params=params, guess=solver.shifted(last, args.every))}
        for name, res in runs.items():
            counts[name].append(res.iterations if res.success else -1)
        print(f"{step:4d} {runs['cold'].iterations:5d} {runs['as is'].iterations:11d} "
              f"{runs['shifted'].iterations:13d}" + ("" if all(r.success for r in runs.values()) else "  (a solve failed)"))
        last = runs["shifted"]
    print("median " + ", ".join(f"{name} {statistics.median(n)}" for name, n in counts.items()))


if __name__ == "__main__":
    main()
