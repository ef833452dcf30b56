#!/usr/bin/env python3
"""The relative formulation's inverse dynamics, closed form against Newton–Euler (issue 20 part 5).

For each model, in one interleaved run (the two methods alternate, their order flipping every
round), both ways of building ``Dynamics.inverse`` (``absgen.physics.dynamics.INVERSE_DYNAMICS``:
``lagrange``, the closed form body by body, and ``newton-euler``, ``absgen.physics.rnea``):

* sizes: CasADi SX instructions of M q̈ + C q̇ + G, of the dynamics residual's Jacobian in
  (q, v, a, u, λ) and of the Hessian of λᵀ·residual (what the per-node kernels compile), and
  their structural non-zeros;
* a cold build (``absgen.build.pipeline.build``, forced, relative, ``ABSGEN_OBJECT_CACHE=0``): the kernels' C bytes, the CPU
  seconds of this process (derive + generate) and of gcc (``RUSAGE_CHILDREN``), and the wall;
* a solve from the model's default start: status, iterations, objective, wall and CPU seconds,
  the share of the solve spent in function evaluations (the driver's ``eval_time`` over
  ``solve_time``), and the largest |Δq| between the two methods' optimal
  trajectories and their objectives' relative difference.

Then the medians over rounds and the ratios closed form / Newton–Euler. Run
``python benchmarks/bench_rnea.py [--models monoped3d,quadruped3d,solo12,anymal_c] [--rounds 1]
[--no-solve]``; docs/benchmarks.md ("Relative dynamics by Newton–Euler") records a run. Solo-12
and ANYmal C need example-robot-data (the test extra). The machine is shared: CPU seconds and the
ratios within one run are the steadier figures.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

MODELS = {
    "monoped3d": REPO / "examples" / "monoped3d.yaml",
    "quadruped3d": REPO / "examples" / "quadruped3d.yaml",
    "solo12": REPO / "examples" / "urdf" / "solo12_drop.yaml",
    "anymal_c": REPO / "examples" / "urdf" / "anymal_c_drop.yaml",
}
METHODS = ("lagrange", "newton-euler")


def cpu_times() -> tuple[float, float]:
    """(CPU seconds of this process, of its finished children) so far."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, kids.ru_utime + kids.ru_stime


def sizes(model, method: str) -> dict:
    """SX instructions and structural non-zeros of the inverse dynamics and the residual's derivatives."""
    from absgen.physics.dynamics import derive

    dyn = derive(model, "relative", inverse=method)
    r = dyn.residual()
    x = ca.vertcat(dyn.q, dyn.v, dyn.a, dyn.u, dyn.lam)
    lam = ca.SX.sym("lam", r.numel())
    J = ca.jacobian(r, x)
    H = ca.hessian(ca.dot(lam, r), x)[0]

    def count(inputs: list, out: ca.SX) -> int:
        return ca.Function("f", inputs, [out]).n_instructions()

    return {"inverse_ops": count([dyn.q, dyn.v, dyn.a], dyn.inverse), "jacobian_ops": count([x], J),
            "hessian_ops": count([x, lam], H), "jacobian_nnz": J.nnz(), "hessian_nnz": H.nnz()}


def build_and_solve(name: str, method: str, out: Path, solve: bool) -> dict:
    """One cold build (the object cache off: every file compiled) and solve of ``name``."""
    from absgen.build.pipeline import build
    from absgen.model import load_model

    os.environ["ABSGEN_INVERSE_DYNAMICS"] = method
    os.environ["ABSGEN_OBJECT_CACHE"] = "0"  # a cold build: no object reused from an earlier one
    model = load_model(MODELS[name])
    row = {"model": name, "method": method, **sizes(model, method)}
    own0, kids0 = cpu_times()
    start = time.perf_counter()
    report = build(model, formulation="relative", out=out / method, name=f"{name}_relative", force=True)
    row["build_wall_s"] = time.perf_counter() - start
    own1, kids1 = cpu_times()
    row["python_cpu_s"], row["gcc_cpu_s"] = own1 - own0, kids1 - kids0
    row["build_cpu_s"] = row["python_cpu_s"] + row["gcc_cpu_s"]
    row["kernel_bytes"] = sum(s for n, s in report.sizes.items() if "_kernels" in n)
    if solve:
        solved, res, layout = solve_row(report.path)
        row.update(solved, q=joint_trajectory(layout, np.asarray(res.x)))
    return row


def solve_row(folder: Path) -> tuple[dict, object, dict]:
    """(the numbers of one default solve of the build in ``folder``: status, iterations, CPU
    seconds, the share in function evaluations; the Result; the layout)."""
    from absgen.runtime import load

    solver = load(folder)
    cpu = time.process_time()
    res = solver.solve()
    row = {"solve_cpu_s": time.process_time() - cpu, "status": res.status_name, "iterations": res.iterations,
           "objective": res.objective, "solve_s": res.solve_time, "eval_s": res.eval_time,
           "eval_share": res.eval_time / res.solve_time if res.solve_time > 0 else float("nan")}
    return row, res, solver.layout


def joint_trajectory(layout: dict, x: np.ndarray) -> np.ndarray:
    """The q of every point (N × nq) of a solution vector (the layout's per-node blocks)."""
    q = next(b for b in layout["node"] if b["name"] == "q")
    nodes = x[:layout["N"] * layout["nz"]].reshape(layout["N"], layout["nz"])
    return nodes[:, q["offset"]:q["offset"] + q["size"]]


def median(rows: list[dict], key: str) -> float:
    values = [r[key] for r in rows if isinstance(r.get(key), (int, float))]
    return statistics.median(values) if values else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default=",".join(MODELS), help=f"comma-separated, from {', '.join(MODELS)}")
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--no-solve", action="store_true", help="sizes and builds only")
    parser.add_argument("--first-round", type=int, default=0,
                        help="number the rounds from here (an odd number starts with newton-euler)")
    args = parser.parse_args()
    names = args.models.split(",")
    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as folder:
        for k in range(args.first_round, args.first_round + args.rounds):
            for name in names:
                for method in (METHODS if k % 2 == 0 else METHODS[::-1]):
                    row = build_and_solve(name, method, Path(folder) / name, not args.no_solve)
                    rows.append(row)
                    print(json.dumps({key: value for key, value in row.items() if key != "q"}, default=str),
                          flush=True)
    keys = ["inverse_ops", "jacobian_ops", "hessian_ops", "jacobian_nnz", "hessian_nnz", "kernel_bytes",
            "python_cpu_s", "gcc_cpu_s", "build_cpu_s", "build_wall_s"]
    if not args.no_solve:
        keys += ["iterations", "objective", "solve_s", "solve_cpu_s", "eval_s", "eval_share"]
    print(f"\nmedians over {args.rounds} round(s); ratio = lagrange / newton-euler")
    print(f"{'model':<12} {'figure':<14} {'lagrange':>14} {'newton-euler':>14} {'ratio':>8}")
    for name in names:
        by = {m: [r for r in rows if r["model"] == name and r["method"] == m] for m in METHODS}
        for key in keys:
            a, b = median(by["lagrange"], key), median(by["newton-euler"], key)
            ratio = a / b if b else float("nan")
            print(f"{name:<12} {key:<14} {a:>14.6g} {b:>14.6g} {ratio:>8.2f}")
        if not args.no_solve:
            pairs = list(zip(by["lagrange"], by["newton-euler"]))
            dq = max(float(np.abs(x["q"] - y["q"]).max()) for x, y in pairs)
            df = max(abs(x["objective"] - y["objective"]) / max(abs(x["objective"]), 1e-300) for x, y in pairs)
            statuses = sorted({r["status"] for r in by["lagrange"] + by["newton-euler"]})
            print(f"{name:<12} {'max |Δq|':<14} {dq:>14.3g}   relative Δobjective {df:.2g}; "
                  f"statuses: {', '.join(statuses)}")


if __name__ == "__main__":
    main()
