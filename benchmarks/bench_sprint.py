"""Benchmark (not a test): the quadruped's 5 m sprint (examples/quadruped3d_sprint.yaml) from the
default start, one solve per run, in CPU seconds (``time.process_time`` around the solve: the
machine is shared, so wall time says little) and iterations.

Builds FOLDER/quadruped3d_sprint_<formulation> (an unchanged build is reused), then solves it
with the file's own options under ``--option NAME=VALUE`` (repeatable; a number is read as one),
Ipopt capped at ``--max-cpu`` CPU seconds (default 600, the issue's 10 minutes) and ``--max-iter``
iterations (20000). Prints one line: formulation, options, status, iterations, CPU s, CPU s per
iteration, objective; ``--json`` appends it to a file.

    PYTHONPATH=. python benchmarks/bench_sprint.py --formulation relative
    PYTHONPATH=. python benchmarks/bench_sprint.py --formulation relative --option mu_strategy=adaptive
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from absgen.build.pipeline import build
from absgen.cli.solve import parse_option
from absgen.model import load_model
from absgen.runtime import load

SPRINT = Path(__file__).resolve().parent.parent / "examples" / "quadruped3d_sprint.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_sprint"))
    parser.add_argument("--formulation", choices=("absolute", "relative"), default="relative")
    parser.add_argument("--option", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--max-cpu", type=float, default=600.0)
    parser.add_argument("--max-iter", type=int, default=20000)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    options = {k: parse_option(v) for k, _, v in (o.partition("=") for o in args.option)}
    report = build(load_model(SPRINT), formulation=args.formulation, out=args.out,
                   name=f"quadruped3d_sprint_{args.formulation}")
    solver = load(report.path)
    started = time.process_time()
    res = solver.solve(options={"max_iter": args.max_iter, "max_cpu_time": args.max_cpu, **options})
    cpu = time.process_time() - started
    row = {"formulation": args.formulation, "options": {**solver.task_options(), **options},
           "status": res.status_name, "iterations": res.iterations, "cpu_s": round(cpu, 1),
           "cpu_s_per_iteration": round(cpu / max(res.iterations, 1), 4), "objective": res.objective}
    print(json.dumps(row), flush=True)
    if args.json:
        with args.json.open("a") as f:
            f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
