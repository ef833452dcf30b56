#!/usr/bin/env python3
"""Compile time as models grow: the spatial quadruped end to end, and gcc levels per kernel.

Subcommands (run with the worktree's absgen on PYTHONPATH):

* ``quad [--formulation F] [--out DIR]``: build the 12-body spatial quadruped (hooke hips,
  revolute knees, 4 point feet; defined below) with ``absgen.build.pipeline``, N = 20, and print the
  stages' wall times, the CPU time of the compile stage (the compiler processes, summed), the
  kernels' C size and every translation unit with its flags. Then generate (no compile) at
  N = 10 and N = 40 and check that the kernels' files are byte-identical.
* ``levels FOLDER UNIT... [--flags O0,O1,O2]``: compile each listed C file of a generated
  folder at each level, and time its functions through ctypes (best of 5 × 200 calls): gcc
  wall and CPU seconds, evaluation µs per call, and a checksum of the outputs (equal across
  levels: the levels compute the same numbers).
* ``solve2d REFERENCE_FOLDER NEW_FOLDER [--repeats K]``: solve two builds of one model (e.g.
  examples/monoped2d.yaml built by the previous and by this absgen) K times each, alternating,
  and print the median solve times and the largest difference of their optima.

The machine these numbers come from has 2 cores shared with other jobs: compare ratios from one
run, and CPU seconds (getrusage of the children) rather than wall seconds.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import re
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def quadruped(formulation: str, nodes: int = 20):  # noqa: ANN201
    """The quadruped-like spatial model: a two-part trunk with a hooke spine and a two-link tail,
    four legs of hooke hip + revolute knee, point feet in contact (13/12.9 kg trunk halves)."""
    from absgen.model import WORLD, Body, Contact, Joint, Model, State, Task

    def cyl(name: str, m: float, length: float, r: float, along: str = "z") -> Body:
        axial, transverse = 0.5 * m * r * r, m * (3 * r * r + length * length) / 12
        inertia = (transverse, transverse, axial) if along == "z" else (axial, transverse, transverse)
        com = (0.0, 0.0, -length / 2) if along == "z" else (length / 2, 0.0, 0.0)
        tip = None if along == "z" else (length, 0.0, 0.0)
        return Body(name, m, length, com, inertia, tip_point=tip)

    hooke_zy = ((0, 0, 1.0), (0, 1.0, 0))
    bodies = [cyl("front", 13, 0.31, 0.08, "x"), cyl("back", 13, 0.31, 0.08, "x"),
              cyl("tail1", 0.4, 0.38, 0.01, "x"), cyl("tail2", 0.2, 0.38, 0.01, "x")]
    joints = [Joint("base", "floating", WORLD, "front", (0, 0, 0), (0, 0, 0), False, None, None, dimension=3),
              Joint("spine", "hooke", "front", "back", (0, 0, 0), (0.31, 0, 0), True, 100, None, dimension=3,
                    axes=hooke_zy),
              Joint("tail_base", "hooke", "back", "tail1", (0, 0, 0), (0.38, 0, 0), True, 20, None, dimension=3,
                    axes=hooke_zy),
              Joint("tail_mid", "hooke", "tail1", "tail2", (0, 0, 0), (0.38, 0, 0), True, 20, None, dimension=3,
                    axes=hooke_zy)]
    contacts = []
    for side, y in (("l", 0.08), ("r", -0.08)):
        for end, parent, px, (mt, lt, mc, lc) in (("f", "front", 0.31, (0.171, 0.254, 0.068, 0.247)),
                                                  ("h", "back", 0.0, (0.21, 0.281, 0.16, 0.287))):
            thigh, calf = f"{end}{side}_thigh", f"{end}{side}_calf"
            bodies += [cyl(thigh, mt, lt, 0.01), cyl(calf, mc, lc, 0.01)]
            joints += [Joint(f"{end}{side}_hip", "hooke", parent, thigh, (px, y, 0), (0, 0, 0), True, 50, None,
                             dimension=3),
                       Joint(f"{end}{side}_knee", "revolute", thigh, calf, (0, 0, -lt), (0, 0, 0), True, 50, None,
                             dimension=3)]
            contacts.append(Contact(f"{end}{side}_foot", calf, (0, 0, -lc), 1.3))
    nq = sum(j.dofs for j in joints)
    rest, free = State((0.0,) * nq, (0.0,) * nq), State((None,) * nq, (None,) * nq)
    task = Task(nodes, 0.05, rest, free, effort_weight=0.0, time_scaling=(0.8, 1.2))
    return Model("quad", 3, formulation, 9.81, tuple(bodies), tuple(joints), task, tuple(contacts))


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_quad(formulation: str, out: Path) -> dict:
    """Build the quadruped once (forced) and report stages, CPU, sizes and units."""
    from absgen.codegen import generate as codegen
    from absgen.build.pipeline import build
    from absgen.nlp.transcription import transcribe

    model = quadruped(formulation)
    stages: list[tuple[str, float]] = []
    cpu0, start = children_cpu(), time.perf_counter()
    report = build(model, out=out, name=f"quad_{formulation}", force=True,
                   progress=lambda s: stages.append((s, round(time.perf_counter() - start, 1))))
    total = time.perf_counter() - start
    kernels = {n: s for n, s in report.sizes.items() if "_kernels" in n}
    script = (report.path / "build_cffi.py").read_text()
    units = re.findall(r'^    \("([\w.]+)", \[([^\]]*)\]\),', script, re.M)
    same = {}
    for n in (10, 40):
        files = codegen.generated_files(transcribe(quadruped(formulation, n), name=f"quad_{formulation}"))
        same[n] = {k: v for k, v in files.items() if "_kernels" in k}
    return {"formulation": formulation, "total_s": round(total, 1),
            "stages_s": {k: round(v, 1) for k, v in report.timings.items()},
            "compile_cpu_s": round(children_cpu() - cpu0, 1), "progress": stages,
            "kernel_bytes": sum(kernels.values()), "units": units,
            "kernels_same_at_N10_and_N40": same[10] == same[40]}


def nnz(pattern: ctypes.POINTER(ctypes.c_int)) -> int:
    """Nonzeros of a CasADi compressed sparsity pattern (nrow, ncol, 1 when dense, else colind...)."""
    ncol = pattern[1]
    return pattern[0] * ncol if pattern[2] == 1 else pattern[2 + ncol]


def eval_us(so: Path, name: str, calls: int = 200) -> tuple[float, float]:
    """(best µs per call over 5 × calls, checksum of the outputs) of one CasADi function."""
    lib = ctypes.CDLL(str(so))
    part = lambda s: getattr(lib, f"{name}_{s}")  # noqa: E731
    sp_in, sp_out = part("sparsity_in"), part("sparsity_out")
    sp_in.restype = sp_out.restype = ctypes.POINTER(ctypes.c_int)
    rng = np.random.default_rng(1)
    ins = [rng.normal(size=max(1, nnz(sp_in(i)))) for i in range(part("n_in")())]
    outs = [np.zeros(max(1, nnz(sp_out(i)))) for i in range(part("n_out")())]
    sizes = [ctypes.c_int() for _ in range(4)]
    part("work")(*[ctypes.byref(s) for s in sizes])
    D = ctypes.POINTER(ctypes.c_double)
    arg = (D * max(1, sizes[0].value))(*[a.ctypes.data_as(D) for a in ins])
    res = (D * max(1, sizes[1].value))(*[o.ctypes.data_as(D) for o in outs])
    iw, w = (ctypes.c_int * max(1, sizes[2].value))(), (ctypes.c_double * max(1, sizes[3].value))()
    f = getattr(lib, name)
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(calls):
            f(arg, res, iw, w, 0)
        best = min(best, (time.perf_counter() - t) / calls)
    return best * 1e6, float(sum(np.abs(o).sum() for o in outs))


def run_levels(folder: Path, units: list[str], levels: list[str], work: Path) -> list[dict]:
    rows = []
    work.mkdir(parents=True, exist_ok=True)
    for unit in units:
        src = folder / unit
        names = re.findall(r"^CASADI_SYMBOL_EXPORT int (\w+)\(const casadi_real\*\* arg", src.read_text(), re.M)
        for level in levels:
            obj, so = work / f"{src.stem}.{level}.o", work / f"{src.stem}.{level}.so"
            cpu0, t = children_cpu(), time.perf_counter()
            subprocess.run(["gcc", f"-{level}", "-g0", "-fPIC", "-c", str(src), "-o", str(obj)], check=True)
            wall, cpu = time.perf_counter() - t, children_cpu() - cpu0
            subprocess.run(["gcc", "-shared", str(obj), "-o", str(so), "-lm"], check=True)
            evals = {n: eval_us(so, n) for n in names}
            row = {"unit": unit, "bytes": src.stat().st_size, "level": level, "gcc_wall_s": round(wall, 2),
                   "gcc_cpu_s": round(cpu, 2), "eval_us": {n: round(v[0], 2) for n, v in evals.items()},
                   "checksum": {n: v[1] for n, v in evals.items()}}
            print(json.dumps(row), flush=True)
            rows.append(row)
    return rows


def run_solve2d(reference: Path, new: Path, repeats: int) -> dict:
    from absgen.runtime import load

    times: dict[str, list[float]] = {"reference": [], "new": []}
    results = {}
    solvers = {"reference": load(reference), "new": load(new)}
    for _ in range(repeats):
        for key, solver in solvers.items():
            res = solver.solve(options={"tol": 1e-10})
            times[key].append(res.solve_time)
            results[key] = res
    diff = float(np.max(np.abs(results["reference"].x - results["new"].x)))
    return {"median_solve_s": {k: round(statistics.median(v), 3) for k, v in times.items()},
            "iterations": {k: r.iterations for k, r in results.items()}, "max_abs_x_difference": diff}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    quad = sub.add_parser("quad")
    quad.add_argument("--formulation", choices=["absolute", "relative", "both"], default="both")
    quad.add_argument("--out", type=Path, default=Path("/tmp/absgen-compile-benchmark"))
    levels = sub.add_parser("levels")
    levels.add_argument("folder", type=Path)
    levels.add_argument("units", nargs="+")
    levels.add_argument("--flags", default="O0,O1,O2")
    levels.add_argument("--work", type=Path, default=Path("/tmp/absgen-compile-levels"))
    solve2d = sub.add_parser("solve2d")
    solve2d.add_argument("reference", type=Path)
    solve2d.add_argument("new", type=Path)
    solve2d.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    if args.command == "quad":
        forms = ["absolute", "relative"] if args.formulation == "both" else [args.formulation]
        for form in forms:
            print(json.dumps(run_quad(form, args.out)), flush=True)
    elif args.command == "levels":
        run_levels(args.folder, args.units, args.flags.split(","), args.work)
    else:
        print(json.dumps(run_solve2d(args.reference, args.new, args.repeats)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
