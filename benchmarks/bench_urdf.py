#!/usr/bin/env python3
"""Time loading and checking URDF robots of example-robot-data (issue 20's target: ≤ 2 s).

For each robot a model file naming its URDF (the feet as contacts, a drop from rest; written to
a temporary folder, the URDF itself is read where the package installed it) is checked three ways:

* ``absgen check`` in a fresh process (wall time of the whole command: Python start, imports of
  casadi, yourdfpy and lxml, reading and mapping the URDF, every check of the model file);
* ``load_model`` in this process, first call (imports already done: the URDF reading and checks);
* the median of ``--repeats`` further ``load_model`` calls (warm).

Run ``python benchmarks/bench_urdf.py [--robots solo12,anymal_c] [--repeats 5]``; docs/benchmarks.md
("URDF robots") records a run. Needs example-robot-data and yourdfpy (the test extra).

With ``--seeds K`` it instead measures convergence from seeded random starts (issue 20's target:
the drop tests converge from >= 8 of 10): each model file of ``--models`` (default the drop
tests of examples/urdf/) is built in each of ``--formulations`` (an unchanged build is reused)
and solved from ``Solver.random_guess(seed)`` for seeds 0 … K−1 by bench_convergence.run_one
(the same table: converged, iterations, CPU seconds). Each model and formulation is
first solved from the default start (the straight-line guess, as ``absgen solve`` does);
``--option KEY=VALUE`` (repeatable) adds an Ipopt option to every solve, e.g. the floor on
Ipopt's Hessian perturbation that the degenerate drop optimum needs (docs/benchmarks.md, "URDF
drop tests with a floor on the Hessian perturbation"):

    PYTHONPATH=. python benchmarks/bench_urdf.py --seeds 10 --models examples/urdf/solo12_drop.yaml \
        --formulations relative --out /tmp/urdf_seeds --option min_hessian_perturbation=1e-4
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO))

from urdf_robots import ROBOTS, model_text, robot_path  # noqa: E402 (tests/ on the path first)


DROPS = [REPO / "examples" / "urdf" / f"{name}_drop.yaml" for name in ("solo12", "bolt", "anymal_c")]


def convergence(args: argparse.Namespace) -> None:
    """Seeded starts of every model and formulation (see the module docstring)."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    from bench_convergence import run_one

    from absgen.build.pipeline import build
    from absgen.cli.solve import parse_option
    from absgen.runtime import load

    options = {k: parse_option(v) for k, v in (item.split("=", 1) for item in args.option)}
    rows = []
    for path in args.models:
        for form in args.formulations:
            solver = load(build(path, formulation=form, out=args.out, name=f"{path.stem}_{form}").path)
            print(f"{path.stem} {form} {options}:", flush=True)
            started = time.process_time()
            res = solver.solve(options={**options, "max_iter": args.max_iter, "print_level": 0})
            default = f"{res.status_name} {res.iterations} it {time.process_time() - started:.1f} s"
            print(f"  default start: {default} f={res.objective:.6g}", flush=True)
            rows.append((f"{path.stem} {form}", default,
                         run_one(solver, args.seeds, args.max_iter, options=options)))
    print(f"\n{'model, formulation':<28} {'default start':>36} {'converged':>9} {'median it':>9} {'range':>10} "
          f"{'median CPU s':>12}")
    for key, default, r in rows:
        lo, hi = r["range"]
        print(f"{key:<28} {default:>36} {r['converged']:>4}/{r['seeds']:<4} {r['median_iterations']:>9.0f} "
              f"{f'{lo}-{hi}':>10} {r['median_cpu_s']:>12.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="solo12,anymal_b,anymal_c",
                        help=f"comma-separated, from {', '.join(ROBOTS)}")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seeds", type=int, default=0, help="convergence from K seeded starts instead")
    parser.add_argument("--models", nargs="+", type=Path, default=DROPS)
    parser.add_argument("--formulations", nargs="+", default=["relative", "absolute"])
    parser.add_argument("--max-iter", type=int, default=1000)
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_urdf"))
    parser.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                        help="an Ipopt option for every solve of --seeds (repeatable)")
    args = parser.parse_args()
    if args.seeds:
        convergence(args)
        return
    from absgen.model import load_model

    print(f"{'robot':<12} {'bodies':>6} {'coords':>6} {'absgen check (s)':>17} {'first load (s)':>15} "
          f"{'warm load (s)':>14}")
    with tempfile.TemporaryDirectory() as folder:
        for name in args.robots.split(","):
            if robot_path(name) is None:
                sys.exit(f"{name}: example-robot-data is not installed (pip install example-robot-data)")
            path = Path(folder) / f"{name}.yaml"
            path.write_text(model_text(name))
            env = {**os.environ, "PYTHONPATH": str(REPO)}
            started = time.perf_counter()
            subprocess.run([sys.executable, "-m", "absgen.cli", "check", str(path)], check=True, env=env,
                           capture_output=True)
            command = time.perf_counter() - started
            started = time.perf_counter()
            model = load_model(path)
            first = time.perf_counter() - started
            warm = []
            for _ in range(args.repeats):
                started = time.perf_counter()
                load_model(path)
                warm.append(time.perf_counter() - started)
            print(f"{name:<12} {len(model.bodies):>6} {model.n_coordinates:>6} {command:>17.2f} {first:>15.3f} "
                  f"{statistics.median(warm):>14.3f}")


if __name__ == "__main__":
    main()
