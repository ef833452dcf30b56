#!/usr/bin/env python3
"""The spatial quadruped of issue 9 (examples/quadruped3d.yaml): build, solve, seeds, against the seed library.

Subcommands (run with the worktree's absgen on PYTHONPATH):

* ``build [--formulation F] [--out DIR]``: ``absgen.build.pipeline`` the example (forced) per formulation and
  print the stages' wall times (derive, generate, compile), the build's total wall time, the CPU
  seconds of this process (derive + generate) and of the compiler children (getrusage), the
  kernels' C size, and whether the kernels' files generated at N = 10 and N = 40 are
  byte-identical (the generated C is flat in N).
* ``solve FOLDER [--seeds 0-9] [--no-default] [--save DIR]``: the default start, then the seeds
  (``Solver.random_guess``): status, iterations, solve time (wall, and CPU seconds of this
  process) and objective of each, the NLP's sizes and non-zeros, the consistency report and the
  singularity warnings; then the median over the solved seeds.

Build rows carry the ratio against the seed library's build, the seeds' summary the ratio against
its solve, measured on the same 2-core machine (issue 9): 788 s derive + 104 s build, 717 s solve,
163 iterations, 6,409 variables, 95,579 Jacobian non-zeros. The machine is shared
(load 5-10 on 2 cores): wall seconds are inflated; CPU seconds are the steadier measure.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import time
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "quadruped3d.yaml"
SEED = {"derive_s": 788.0, "model_build_s": 104.0, "solve_s": 717.0, "iterations": 163,
        "variables": 6409, "jacobian_nnz": 95579}


def cpu_times() -> tuple[float, float]:
    """(CPU seconds of this process, of its finished children) so far."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, kids.ru_utime + kids.ru_stime


def kernel_files(model_path: Path, formulation: str, nodes: int) -> dict[str, bytes]:
    """The generated kernels' files (names containing '_kernels') at ``nodes`` nodes, no compile."""
    from absgen.codegen import generate as codegen
    from absgen.model import load_model
    from absgen.nlp.transcription import transcribe

    model = load_model(model_path)
    problem = transcribe(model, formulation=formulation, nodes=nodes, name=f"quadruped3d_{formulation}")
    return {k: v for k, v in codegen.generated_files(problem).items() if "_kernels" in k}


def run_build(model_path: Path, formulation: str, out: Path) -> dict:
    """Build once (forced): stages, wall, CPU (own and compiler), kernel sizes, flat-in-N check."""
    from absgen.build.pipeline import build

    own0, kids0 = cpu_times()
    start = time.perf_counter()
    report = build(model_path, formulation=formulation, out=out, name=f"quadruped3d_{formulation}", force=True)
    wall = time.perf_counter() - start
    own1, kids1 = cpu_times()
    kernels = {n: s for n, s in report.sizes.items() if "_kernels" in n}
    flat = kernel_files(model_path, formulation, 10) == kernel_files(model_path, formulation, 40)
    derive_generate = report.timings.get("derive", 0.0) + report.timings.get("generate", 0.0)
    return {"formulation": formulation, "wall_s": round(wall, 1),
            "stages_s": {k: round(v, 1) for k, v in report.timings.items()},
            "python_cpu_s": round(own1 - own0, 1), "compile_cpu_s": round(kids1 - kids0, 1),
            "kernel_bytes": sum(kernels.values()), "kernel_files": len(kernels),
            "kernels_same_at_N10_and_N40": flat,
            "vs_seed_build": round((SEED["derive_s"] + SEED["model_build_s"]) / wall, 1),
            "vs_seed_build_derive_generate": round((SEED["derive_s"] + SEED["model_build_s"]) / derive_generate, 1)}


def sizes_of(solver) -> dict:
    """Variables, constraints and non-zeros of a loaded solver's NLP (from its layout)."""
    layout = solver.layout
    return {key: layout[key] for key in ("nz", "n_x", "n_g", "nnz_jac", "nnz_hess", "nnz_hess_distinct")}


def report_progress(label: str):
    """A progress callback printing every 25th Ipopt iteration to stderr (long solves on a loaded machine)."""
    def progress(it) -> None:
        if it.iteration % 25 == 0:
            print(f"{label}: iteration {it.iteration} objective {it.objective:.4g} inf_pr {it.inf_pr:.2e} "
                  f"elapsed {it.elapsed:.0f} s", file=sys.stderr, flush=True)
    return progress


def run_solve(folder: Path, seeds: list[int], options: dict, default: bool, save: Path | None) -> list[dict]:
    """The default start (unless ``default`` is False) then the random starts ``seeds``: one JSON
    line each with the consistency report and singularity warnings; each result saved into ``save``."""
    from absgen.analysis import consistency
    from absgen.runtime import load

    solver = load(folder)
    rows = []
    starts = ([("default", None)] if default else []) + [(f"seed {s}", s) for s in seeds]
    for label, seed in starts:
        guess = None if seed is None else solver.random_guess(seed)
        cpu0 = time.process_time()
        res = solver.solve(guess=guess, options=options, progress=report_progress(f"{solver.formulation} {label}"))
        cpu = time.process_time() - cpu0
        row = {"formulation": solver.formulation, "start": label, "status": res.status,
               "success": res.success, "iterations": res.iterations, "solve_s": round(res.solve_time, 2),
               "solve_cpu_s": round(cpu, 2), "objective": res.objective, **sizes_of(solver),
               "consistency": consistency.consistency(res),
               "singularity_warnings": consistency.singularity_warnings(res)}
        if save is not None:
            save.mkdir(parents=True, exist_ok=True)
            res.save(save / f"{solver.formulation}_{label.replace(' ', '')}.npz")
        print(json.dumps(row, default=str), flush=True)
        rows.append(row)
    solved = [r for r in rows if r["start"] != "default" and r["success"]]
    if solved:
        median = {key: statistics.median(r[key] for r in solved) for key in ("solve_s", "solve_cpu_s", "iterations")}
        print(json.dumps({"formulation": solver.formulation, "seeds": seeds, "solved": len(solved),
                          **{f"median_{k}": v for k, v in median.items()},
                          "vs_seed_solve_wall": round(SEED["solve_s"] / median["solve_s"], 1),
                          "vs_seed_solve_cpu": round(SEED["solve_s"] / median["solve_cpu_s"], 1)}), flush=True)
    return rows


def parse_seeds(text: str) -> list[int]:
    """'0-9' → [0, …, 9]; '3,5' → [3, 5]; '' → []."""
    if not text:
        return []
    if "-" in text:
        first, last = text.split("-")
        return list(range(int(first), int(last) + 1))
    return [int(s) for s in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build")
    b.add_argument("--model", type=Path, default=EXAMPLE)
    b.add_argument("--formulation", choices=["absolute", "relative", "both"], default="both")
    b.add_argument("--out", type=Path, default=Path("/tmp/absgen-quadruped"))
    s = sub.add_parser("solve")
    s.add_argument("folder", type=Path)
    s.add_argument("--seeds", default="0-9", help="random starts: 'a-b' (inclusive) or 'a,b,c'; '' for none")
    s.add_argument("--no-default", action="store_true", help="skip the default (straight-line) start")
    s.add_argument("--save", type=Path, default=None, help="folder receiving every Result (.npz)")
    s.add_argument("--max-iter", type=int, default=3000)
    s.add_argument("--max-wall-time", type=float, default=None, help="Ipopt's max_wall_time per solve, s")
    args = parser.parse_args(argv)
    if args.command == "build":
        forms = ["absolute", "relative"] if args.formulation == "both" else [args.formulation]
        for form in forms:
            print(json.dumps(run_build(args.model, form, args.out)), flush=True)
    else:
        options = {"max_iter": args.max_iter}
        if args.max_wall_time is not None:
            options["max_wall_time"] = args.max_wall_time
        run_solve(args.folder, parse_seeds(args.seeds), options, not args.no_default, args.save)
    return 0


if __name__ == "__main__":
    sys.exit(main())
