#!/usr/bin/env python3
"""Kernels written with the work vector where gcc's full register allocators would be slow
(absgen.codegen.gcc_cost), against all kernels with locals, in one interleaved run.

Subcommands (run with the worktree's absgen on PYTHONPATH):

* ``shape FILE.c...``: each CasADi C file's statements and conditionals (gcc_cost.kernel_shape),
  their product against gcc 12's 2^26, and whether the rule writes it with the work vector.
* ``run [--cases solo12:relative,...] [--rounds 2] [--no-solve] [--rules locals,rule]``: for
  each case and round, a cold build (``absgen.build.pipeline.build``, forced,
  ``ABSGEN_OBJECT_CACHE=0``) under each rule, their order flipping every round (``locals``: gcc_cost.WORK_VECTOR_MIN_STATEMENTS set out of
  reach, which is the rule before 2026-12-22; ``rule``: as shipped), then a solve from the model's
  default start. Printed per build: the kernels written with the work vector, the build's CPU
  seconds (this process, ``RUSAGE_SELF``, plus gcc, ``RUSAGE_CHILDREN``), the solve's CPU seconds
  (``time.process_time``), iterations, status, objective and the share of the solve in function
  evaluations (the driver's eval_time / solve_time); then medians per case and rule.

The machine is shared: CPU seconds and the ratios within a run are the steadier figures
(docs/benchmarks.md, "What predicts gcc's time on a kernel").
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import bench_rnea  # noqa: E402  (the same models and CPU clock as the Newton–Euler benchmark)

MODELS = {**bench_rnea.MODELS, "bolt": REPO / "examples" / "urdf" / "bolt_drop.yaml"}
RULES = ("locals", "rule")


def shape(paths: list[str]) -> None:
    from absgen.codegen import gcc_cost

    for path in paths:
        statements, conditionals = gcc_cost.kernel_shape(Path(path).read_text())
        print(json.dumps({"file": Path(path).name, "statements": statements, "conditionals": conditionals,
                          "product_over_2^26": round(statements * conditionals / 2 ** 26, 3),
                          "work_vector": gcc_cost.uses_work_vector(statements, conditionals)}))


def build_and_solve(name: str, formulation: str, rule: str, out: Path, solve: bool) -> dict:
    from absgen.build.pipeline import build
    from absgen.codegen import gcc_cost
    from absgen.model import load_model

    os.environ["ABSGEN_OBJECT_CACHE"] = "0"
    saved = gcc_cost.WORK_VECTOR_MIN_STATEMENTS
    if rule == "locals":
        gcc_cost.WORK_VECTOR_MIN_STATEMENTS = 1 << 62
    try:
        model = load_model(MODELS[name])
        own0, kids0 = bench_rnea.cpu_times()
        start = time.perf_counter()
        report = build(model, formulation=formulation, out=out / rule, name=f"{name}_{formulation[:3]}", force=True)
        wall = time.perf_counter() - start
        own1, kids1 = bench_rnea.cpu_times()
    finally:
        gcc_cost.WORK_VECTOR_MIN_STATEMENTS = saved
    work = sorted(p.name for p in report.path.glob("*_kernels*.c") if "\n  w[" in p.read_text())
    row = {"model": name, "formulation": formulation, "rule": rule, "work_vector": work,
           "python_cpu_s": own1 - own0, "gcc_cpu_s": kids1 - kids0, "build_cpu_s": own1 - own0 + kids1 - kids0,
           "build_wall_s": wall,
           "kernel_bytes": sum(s for n, s in report.sizes.items() if "_kernels" in n)}
    if solve:
        row.update(bench_rnea.solve_row(report.path)[0])
    return row


def run(cases: list[tuple[str, str]], rounds: int, solve: bool, rules: tuple[str, ...] = RULES) -> None:
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for k in range(rounds):
            for name, formulation in cases:
                for rule in (rules if k % 2 == 0 else rules[::-1]):
                    row = build_and_solve(name, formulation, rule, Path(folder) / f"{name}_{formulation}", solve)
                    rows.append(row)
                    print(json.dumps(row), flush=True)
    keys = ["gcc_cpu_s", "build_cpu_s", "solve_cpu_s", "eval_share", "iterations"]
    print(f"\nmedians over {rounds} round(s)")
    for name, formulation in cases:
        for rule in rules:
            mine = [r for r in rows if (r["model"], r["formulation"], r["rule"]) == (name, formulation, rule)]
            medians = {key: round(statistics.median(r[key] for r in mine), 4) for key in keys if key in mine[0]}
            print(json.dumps({"model": name, "formulation": formulation, "rule": rule, **medians}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_shape = sub.add_parser("shape")
    p_shape.add_argument("files", nargs="+")
    p_run = sub.add_parser("run")
    p_run.add_argument("--cases", default="solo12:relative,anymal_c:relative",
                       help=f"model:formulation, comma-separated; models: {', '.join(MODELS)}")
    p_run.add_argument("--rounds", type=int, default=2)
    p_run.add_argument("--no-solve", action="store_true")
    p_run.add_argument("--rules", default=",".join(RULES),
                       help="which rules to build (a case whose C the rule leaves alone needs only 'rule')")
    args = parser.parse_args()
    if args.command == "shape":
        shape(args.files)
    else:
        cases = [tuple(case.split(":")) for case in args.cases.split(",")]
        run(cases, args.rounds, not args.no_solve, tuple(args.rules.split(",")))  # type: ignore[arg-type]


if __name__ == "__main__":
    main()
