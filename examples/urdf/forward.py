#!/usr/bin/env python3
"""Solve a URDF robot's forward-travel task (examples/urdf/*_forward.yaml) by continuation.

From the straight-line guess (standing, the base carried forward, the feet sliding with it)
the 0.5 m task does not converge in thousands of iterations (docs/urdf.md). A solver finds
it through neighbours: each stage is the same built solver with other runtime parameters
(``distance`` and ``penalty_weight``; no rebuild), warm-started from the stage before it
without falling back to the straight line. The default stages first lower the contact
penalty so the feet may slide (the problem is then nearly smooth) and step the distance up to
the task's, each stage from the previous x alone (as absgen warm-starts a spatial model's
neighbour), then raise the penalty back to the model file's, the last stage being the task
itself, each from the previous primal and dual solution (``--x-alone``: from x alone too; on
an earlier Solo-12 task that took 2677 iterations from penalty 3 to 10 and failed in 3000 from 100 to 300,
where the multipliers took 150). Each stage's status, iterations and CPU seconds are printed; the last stage's result
is saved (``--save``) and audited.

    PYTHONPATH=. python examples/urdf/forward.py examples/urdf/solo12_forward.yaml \\
        --formulation relative --save /tmp/solo12_forward_relative.npz

``--guess FILE.npz`` starts the first stage from a result of the other formulation
(``Solver.guess_from``: the relative solution carried into absolute coordinates).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from absgen.analysis.consistency import consistency, format_report  # noqa: E402
from absgen.build.pipeline import build  # noqa: E402
from absgen.cli.solve import parse_option  # noqa: E402
from absgen.runtime import Result, load  # noqa: E402


def stages(distance: float, penalty: float, distances: list[float], penalties: list[float]) -> list[dict]:
    """The runtime parameters of every stage: the distances at the lowest penalty, then the
    penalties at the full distance; the last stage is (distance, penalty), the task."""
    low = penalties[0] if penalties else penalty
    out = [{"distance": d, "penalty_weight": low} for d in distances]
    out += [{"distance": distance, "penalty_weight": p} for p in penalties[1:]]
    if not out or out[-1] != {"distance": distance, "penalty_weight": penalty}:
        out.append({"distance": distance, "penalty_weight": penalty})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path)
    parser.add_argument("--formulation", "-f", choices=("relative", "absolute"), default="relative")
    parser.add_argument("--out", type=Path, default=Path("generated"))
    parser.add_argument("--distances", default="0.1,0.2,0.3,0.4,0.5",
                        help="comma-separated distances (m) solved at the lowest penalty")
    parser.add_argument("--penalties", default="1,3,10,30,100,300,1000",
                        help="comma-separated penalty weights, lowest first; '' for none")
    parser.add_argument("--max-iter", type=int, default=3000, help="per stage")
    parser.add_argument("--option", action="append", default=[], help="KEY=VALUE, an Ipopt option")
    parser.add_argument("--guess", type=Path, help="a result (.npz) to start the first stage from")
    parser.add_argument("--guess-solver", type=Path, help="the folder of the solver that wrote --guess")
    parser.add_argument("--save", type=Path)
    parser.add_argument("--solver", type=Path, help="a folder already built from MODEL (no build)")
    parser.add_argument("--penalty", type=float,
                        help="the last stage's penalty weight instead of the model file's")
    parser.add_argument("--x-alone", action="store_true",
                        help="warm-start the penalty stages from the previous x alone too (default: with its multipliers)")
    parser.add_argument("--stages-to", type=Path, help="save every stage's result in this folder")
    args = parser.parse_args()

    if args.solver is None:
        args.solver = build(args.model, formulation=args.formulation, out=args.out,
                            name=f"{args.model.stem}_{args.formulation}").path
    solver = load(args.solver)
    defaults = solver.default_params()
    distance, penalty = float(defaults["distance"][0]), float(defaults["penalty_weight"][0])
    if args.penalty is not None:
        penalty = args.penalty
    plan = stages(distance, penalty, [float(d) for d in args.distances.split(",") if d],
                  [float(p) for p in args.penalties.split(",") if p])
    options = {"max_iter": args.max_iter, "print_level": 0}
    for item in args.option:
        key, _, value = item.partition("=")
        options[key] = parse_option(value)
    guess = None
    if args.guess is not None:
        source = load(args.guess_solver) if args.guess_solver else None
        previous = Result.load(args.guess, solver=source)
        guess = solver.guess_from(previous) if source is not None and source.layout != solver.layout else previous
    total_cpu, total_it = 0.0, 0
    res = None
    for k, params in enumerate(plan):
        started = time.process_time()
        raising = k > 0 and params["distance"] == plan[k - 1]["distance"]
        warm = None if guess is None or not isinstance(guess, Result) else raising and not args.x_alone
        res = solver.solve(params=params, guess=guess, options=options, warm_start=warm)
        cpu = time.process_time() - started
        total_cpu, total_it = total_cpu + cpu, total_it + res.iterations
        print(f"stage {k}: distance {params['distance']:g} penalty {params['penalty_weight']:g}: "
              f"{res.status_name} {res.iterations} it {cpu:.1f} s CPU objective {res.objective:.6g}", flush=True)
        if args.stages_to is not None:
            args.stages_to.mkdir(parents=True, exist_ok=True)
            res.save(args.stages_to / f"stage{k}.npz")
        if res.success:
            guess = res
    assert res is not None
    base_x = res["q"][:, 0]
    print(f"total: {total_it} iterations, {total_cpu:.1f} s CPU; last stage {res.status_name}, objective "
          f"{res.objective:.6g}, base x {base_x[0]:.3f} -> {base_x[-1]:.3f} m, duration {res.t[-1]:.3f} s")
    print(res.audit().summary())
    print(format_report(consistency(res)))
    if args.save is not None:
        res.save(args.save)
        print(f"saved {args.save}")
    sys.exit(0 if res.success else 3)


if __name__ == "__main__":
    main()
