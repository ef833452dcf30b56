#!/usr/bin/env python3
"""Benchmark absgen's generated solvers on the monoped sprint against CasADi's nlpsol.

For a legged model (default ``examples/monoped2d_chapter.yaml``, the chapter's sprint on which
docs/benchmarks.md was measured: 50 nodes, variable time steps, contact-implicit ground
contact) and both formulations (absolute, relative), the script builds
the absgen solver and solves the NLP from K seeded random starts ``Solver.random_guess(seed)``,
seeds 0 … K − 1 (the same seed is the same physical start in both formulations), twice per
start, with identical Ipopt options:

* absgen: the compiled C solver of ``absgen.build.pipeline`` (per-node CasADi kernels + Ipopt driver);
* nlpsol: CasADi's ``nlpsol("ipopt")`` on ``Problem.flat_nlp()`` (one SX graph, evaluated by
  CasADi's SX virtual machine), from the identical start with the identical parameters and
  bounds (checked against absgen's ``layout.json``).

The two solves of one seed run back to back (absgen first for even seeds, nlpsol first for odd
ones), so a burst of load on the shared machine hits both alike. With ``--jobs 2`` two worker
processes each run whole seed pairs, so either solver always shares the machine with one other
solve. absgen's time is ``Result.solve_time`` (measured in C around ``IpoptSolve``); nlpsol's is
``stats()["t_wall_total"]``. Medians and quartiles are over the converged solves of each solver
(Solve_Succeeded or Solved_To_Acceptable_Level).

Helpers (timers, tables, environment, the same-data checks, the CasADi solve) come from
``bench_chain.py`` beside this file. Run ``python benchmarks/bench_monoped.py --help`` for the
options; docs/benchmarks.md ("Monoped sprint") records one full run.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))

# bench_chain pins OPENBLAS_NUM_THREADS=1 (unless set) before casadi loads; spawned workers
# inherit the environment.
import bench_chain as bc  # noqa: E402
import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

from absgen.analysis.timing import Quartiles  # noqa: E402
from absgen.build.pipeline import build  # noqa: E402
from absgen.model import load_model  # noqa: E402
from absgen.nlp.problem import Problem  # noqa: E402
from absgen.nlp.transcription import transcribe  # noqa: E402
from absgen.runtime import Solver, load  # noqa: E402

FORMULATIONS = bc.FORMULATIONS
SOLVERS = ("absgen", "nlpsol")
DEFAULT_MODEL = Path(__file__).resolve().parent.parent / "examples" / "monoped2d_chapter.yaml"

IPOPT_OPTIONS: dict[str, Any] = {"max_iter": 3000, "tol": 1e-8, "print_level": 0, "sb": "yes"}
"""The Ipopt options of every solve, absgen and CasADi alike."""

CASADI_OPTIONS: dict[str, Any] = {
    **{f"ipopt.{key}": value for key, value in IPOPT_OPTIONS.items()},
    **{key: value for key, value in bc.CASADI_OPTIONS.items() if not key.startswith("ipopt.")},
}
"""nlpsol's options: the Ipopt options above plus bench_chain's CasADi-side settings
(print_time off, record_time on, calc_lam_p off)."""

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
OBJECTIVE_RTOL = bc.OBJECTIVE_RTOL


# ----------------------------------------------------------------------------- measurements


@dataclass
class Side:
    """One formulation: its NLP, its absgen build, and the solves of both solvers by seed."""

    formulation: str
    n_x: int = 0
    n_g: int = 0
    nnz_jac: int = 0
    nnz_hess: int = 0
    nnz_hess_distinct: int = 0
    nnz_casadi: dict[str, int] = field(default_factory=dict)
    build: dict[str, float] = field(default_factory=dict)
    nlpsol_setup: float = float("nan")
    nlp_check: dict[str, float] = field(default_factory=dict)
    seeds: list[int] = field(default_factory=list)
    absgen: bc.Solves = field(default_factory=bc.Solves)
    nlpsol: bc.Solves = field(default_factory=bc.Solves)

    @property
    def label(self) -> str:
        return self.formulation[:3]

    def solves(self, which: str) -> bc.Solves:
        return getattr(self, which)

    def converged(self, which: str) -> list[bool]:
        return [s in SUCCESS for s in self.solves(which).statuses]

    def stats(self, which: str) -> dict[str, Any]:
        """Success count and quartiles over the converged solves of one solver."""
        s, ok = self.solves(which), self.converged(which)
        pick = lambda values: [v for v, good in zip(values, ok) if good]  # noqa: E731
        return {
            "converged": sum(ok), "solves": len(ok),
            "time": Quartiles.of(pick(s.times)),
            "iterations": Quartiles.of(pick(s.iterations)),
            "per_iteration": Quartiles.of(pick([t / max(i, 1) for t, i in zip(s.times, s.iterations)])),
            "eval_fraction": Quartiles.of(pick([e / t for e, t in zip(s.eval_times, s.times) if t > 0])),
            "best_objective": min(pick(s.objectives), default=float("nan")),
        }

    def relative_differences(self) -> list[float]:
        """|f_absgen − f_nlpsol| / max(|f_absgen|, |f_nlpsol|) per seed."""
        return [abs(a - b) / max(abs(a), abs(b), 1e-300)
                for a, b in zip(self.absgen.objectives, self.nlpsol.objectives)]

    def both_converged(self) -> list[bool]:
        return [a and b for a, b in zip(self.converged("absgen"), self.converged("nlpsol"))]

    def same_objective(self) -> int:
        """Seeds where both converged to the same objective (relative difference < 1e-6)."""
        return sum(both and d < OBJECTIVE_RTOL
                   for both, d in zip(self.both_converged(), self.relative_differences()))

    def paired(self) -> dict[str, float]:
        """Medians over the seeds where both converged of nlpsol / absgen, per seed."""
        a, n, both = self.absgen, self.nlpsol, self.both_converged()
        time_ratios = [tn / ta for tn, ta, ok in zip(n.times, a.times, both) if ok]
        it_ratios = [(tn / max(inn, 1)) / (ta / max(ia, 1))
                     for tn, inn, ta, ia, ok in zip(n.times, n.iterations, a.times, a.iterations, both) if ok]
        return {"seeds": len(time_ratios), "time": bc.median(time_ratios), "per_iteration": bc.median(it_ratios)}

    def ratios(self) -> dict[str, float]:
        """nlpsol / absgen of the medians (each over that solver's converged solves)."""
        a, n = self.stats("absgen"), self.stats("nlpsol")
        return {"time": bc.ratio(n["time"].median, a["time"].median),
                "per_iteration": bc.ratio(n["per_iteration"].median, a["per_iteration"].median)}


# ----------------------------------------------------------------------------- the solvers


def nlpsol_sx(problem: Problem) -> ca.Function:
    """CasADi's nlpsol on the flat SX graph of the NLP (the SX virtual machine)."""
    x, p, f, g = problem.flat_nlp()
    return ca.nlpsol(f"sx_{problem.name}", "ipopt", {"x": x, "p": p, "f": f, "g": g}, CASADI_OPTIONS)


def solve_absgen(solver: Solver, x0: np.ndarray, into: bc.Solves) -> None:
    """One cold absgen solve from x0 with IPOPT_OPTIONS; its C-side timings go into ``into``."""
    res, wall = bc.timed(lambda: solver.solve(guess=x0, options=IPOPT_OPTIONS))
    into.add(res.solve_time, res.iterations, res.objective, res.status_name, res.eval_time, wall)


@dataclass
class Pair:
    """What a worker holds for one formulation."""

    solver: Solver
    problem: Problem
    sx: ca.Function
    p: np.ndarray
    bounds: tuple[np.ndarray, ...]


_WORKER: dict[str, Pair] = {}
"""Per process: formulation → its loaded absgen solver and CasADi nlpsol."""


def worker_init(model_path: str, folders: dict[str, str]) -> None:
    """Load every formulation's absgen solver and set up its nlpsol in this process."""
    model = load_model(model_path)
    for formulation, folder in folders.items():
        solver = load(folder)
        problem = transcribe(model, formulation, name=solver.name)
        _WORKER[formulation] = Pair(solver, problem, nlpsol_sx(problem), solver.param_vector(),
                                    problem.bounds())


def solve_seed(task: tuple[str, int]) -> dict[str, bc.Solves]:
    """Both solvers from ``random_guess(seed)`` of one formulation, back to back (absgen first
    for even seeds, nlpsol first for odd ones)."""
    formulation, seed = task
    pair = _WORKER[formulation]
    x0 = pair.solver.random_guess(seed)
    out = {name: bc.Solves() for name in SOLVERS}
    runs = {"absgen": lambda: solve_absgen(pair.solver, x0, out["absgen"]),
            "nlpsol": lambda: bc.solve_casadi(pair.sx, x0, pair.p, pair.bounds, out["nlpsol"])}
    for name in (SOLVERS if seed % 2 == 0 else SOLVERS[::-1]):
        runs[name]()
    return out


# ----------------------------------------------------------------------------- one run


def prepare(model_path: Path, out: Path, stem: str) -> tuple[dict[str, Side], dict[str, str]]:
    """Build both formulations (always recompiling), check that CasADi gets absgen's data, and
    record sizes, build and set-up times; (sides, formulation → build folder)."""
    model = load_model(model_path)
    sides, folders = {}, {}
    for formulation in FORMULATIONS:
        side = sides[formulation] = Side(formulation)
        bc.log(f"[{formulation}] absgen build")
        report, total = bc.timed(lambda: build(model, formulation=formulation, out=out,
                                               name=f"{stem}_{formulation}", force=True))
        side.build = {**report.timings, "total": total}
        folders[formulation] = str(report.path)
        solver = load(report.path)
        problem = transcribe(model, formulation, name=report.name)
        layout = solver.layout
        side.n_x, side.n_g = layout["n_x"], layout["n_g"]
        side.nnz_jac, side.nnz_hess = layout["nnz_jac"], layout["nnz_hess"]
        rows, cols = solver._structure("hessian_structure", side.nnz_hess)
        side.nnz_hess_distinct = len(set(zip(rows.tolist(), cols.tolist())))
        p, bounds = solver.param_vector(), problem.bounds()
        bc._check_same_data(solver, problem, p, bounds)
        bc.log(f"[{formulation}] nlpsol set-up")
        sx, side.nlpsol_setup = bc.timed(lambda: nlpsol_sx(problem))
        side.nnz_casadi = bc.casadi_nnz(sx)
        x, ps, f, g = problem.flat_nlp()
        fg = ca.Function("fg", [x, ps], [f, g])
        side.nlp_check = bc.compare_nlp(solver, fg, [solver.random_guess(0), solver.initial_guess()], p)
    _check_same_start(sides, folders)
    return sides, folders


def _check_same_start(sides: dict[str, Side], folders: dict[str, str]) -> None:
    """random_guess(0) of both formulations is one physical start: the same joint angles, rates
    and accelerations (through each solver's compiled joints_of_q) and the same other variables."""
    starts = {}
    for formulation, folder in folders.items():
        solver = load(folder)
        lay = solver.layout
        nodes = solver.random_guess(0).reshape(lay["N"], lay["nz"])
        kinematic = []
        q = None
        for name in ("q", "v", "a"):
            block = next(b for b in lay["node"] if b["name"] == name)
            cols = slice(block["offset"], block["offset"] + block["size"])
            if q is None:
                q = nodes[:, cols]
                kinematic.append(solver.joints_of_q(q))
            else:
                kinematic.append(solver.joints_of_q(q, nodes[:, cols])[1])
        others = nodes[:, 3 * lay["nq"]:]
        starts[formulation] = (np.hstack(kinematic), others)
    (ka, oa), (kr, orr) = starts.values()
    if np.max(np.abs(ka - kr)) > 1e-9 * max(1.0, np.max(np.abs(ka))) or not np.array_equal(oa, orr):
        raise RuntimeError("random_guess(0) is not the same physical start in both formulations")


def solve_all(sides: dict[str, Side], folders: dict[str, str], model_path: Path, seeds: int,
              jobs: int) -> None:
    """All seeds × formulations, in ``jobs`` processes (1: in this one), into ``sides``."""
    tasks = [(formulation, seed) for seed in range(seeds) for formulation in FORMULATIONS]
    done = 0

    def record(task: tuple[str, int], out: dict[str, bc.Solves]) -> None:
        nonlocal done
        formulation, seed = task
        side = sides[formulation]
        side.seeds.append(seed)
        for name in SOLVERS:
            mine, new = side.solves(name), out[name]
            for key in ("times", "iterations", "objectives", "statuses", "eval_times", "walls"):
                getattr(mine, key).extend(getattr(new, key))
        done += 1
        a, n = out["absgen"], out["nlpsol"]
        bc.log(f"[{done}/{len(tasks)}] {formulation} seed {seed}: absgen {a.times[0]:.2f} s "
               f"{a.iterations[0]} it f={a.objectives[0]:.6g} {a.statuses[0]}; nlpsol {n.times[0]:.2f} s "
               f"{n.iterations[0]} it f={n.objectives[0]:.6g} {n.statuses[0]}")

    if jobs == 1:
        worker_init(str(model_path), folders)
        for task in tasks:
            record(task, solve_seed(task))
        return
    context = multiprocessing.get_context("spawn")  # no worker inherits CasADi state or threads
    with context.Pool(jobs, initializer=worker_init, initargs=(str(model_path), folders)) as pool:
        for task, out in zip(tasks, pool.imap(solve_seed, tasks)):
            record(task, out)


# ----------------------------------------------------------------------------- printing


def iqr_s(q: Quartiles) -> str:
    return "-" if not np.isfinite(q.median) else f"{q.q1:.2f}–{q.q3:.2f}"


def iqr_it(q: Quartiles) -> str:
    return "-" if not np.isfinite(q.median) else f"{q.q1:.0f}–{q.q3:.0f}"


def num(value: float, digits: int = 0) -> str:
    return "-" if not np.isfinite(value) else f"{value:.{digits}f}"


def size_table(sides: dict[str, Side]) -> str:
    header = ["form", "vars", "cons", "jac nnz", "hess triplets", "hess nnz", "= CasADi's",
              "derive s", "generate s", "compile s", "build s", "nlpsol set-up s", "|Δf|, |Δg| vs SX"]
    rows = []
    for s in sides.values():
        distinct = {"jac": s.nnz_jac, "hess": s.nnz_hess_distinct}
        same = "yes" if s.nnz_casadi == distinct else f"NO {s.nnz_casadi}"
        rows.append([s.label, str(s.n_x), str(s.n_g), str(s.nnz_jac), str(s.nnz_hess),
                     str(s.nnz_hess_distinct), same,
                     bc.sec(s.build["derive"]), bc.sec(s.build["generate"]), bc.sec(s.build["compile"]),
                     bc.sec(s.build["total"]), bc.sec(s.nlpsol_setup),
                     f"{s.nlp_check['f']:.0e}, {s.nlp_check['g']:.0e}"])
    return bc.table("A. NLP size, absgen build, nlpsol set-up", header, rows)


def solve_table(sides: dict[str, Side]) -> str:
    header = ["form", "solver", "converged", "median s", "IQR s", "median it", "IQR it", "ms/it",
              "eval %", "best objective"]
    rows = []
    for s in sides.values():
        for name in SOLVERS:
            st = s.stats(name)
            rows.append([s.label, name, f"{st['converged']}/{st['solves']}", num(st["time"].median, 2),
                         iqr_s(st["time"]), num(st["iterations"].median), iqr_it(st["iterations"]),
                         bc.ms(st["per_iteration"].median), num(100 * st["eval_fraction"].median, 1),
                         num(st["best_objective"], 4)])
    return bc.table("B. Solves from random starts (statistics over each solver's converged solves)",
                    header, rows)


def ratio_table(sides: dict[str, Side], seeds: int) -> str:
    header = ["form", "nlpsol/absgen", "per it", "paired: time", "per it", "both converged",
              f"same objective (of {seeds})"]
    rows = []
    for s in sides.values():
        r, p = s.ratios(), s.paired()
        rows.append([s.label, bc.factor(r["time"]), bc.factor(r["per_iteration"]), bc.factor(p["time"]),
                     bc.factor(p["per_iteration"]), str(sum(s.both_converged())), str(s.same_objective())])
    return bc.table("C. Ratios nlpsol / absgen (of the medians in B; paired = median of per-seed "
                    "ratios over seeds where both converged) and optima", header, rows)


def seed_table(sides: dict[str, Side]) -> str:
    header = ["form", "seed", "absgen s", "it", "objective", "nlpsol s", "it", "objective", "rel Δf"]
    rows = []
    for s in sides.values():
        for i, seed in enumerate(s.seeds):
            a, n = s.absgen, s.nlpsol
            mark = lambda solves: "" if solves.statuses[i] in SUCCESS else f" ({_short(solves.statuses[i])})"  # noqa: E731
            rows.append([s.label, str(seed), f"{a.times[i]:.2f}", str(a.iterations[i]),
                         f"{a.objectives[i]:.6f}{mark(a)}", f"{n.times[i]:.2f}", str(n.iterations[i]),
                         f"{n.objectives[i]:.6f}{mark(n)}", f"{s.relative_differences()[i]:.1e}"])
    return bc.table("D. Per seed (a status in brackets: that solve did not converge)", header, rows)


def _short(status: str) -> str:
    return {"Maximum_Iterations_Exceeded": "max iter", "Restoration_Failed": "restoration failed",
            "Infeasible_Problem_Detected": "infeasible"}.get(status, status)


def header_text(env: dict[str, str], args: argparse.Namespace, load_now: str, model_name: str) -> str:
    return "\n".join([
        f"absgen legged benchmark: {model_name} ({args.model}), seeds 0..{args.seeds - 1}, "
        f"{args.jobs} process(es), Ipopt options {IPOPT_OPTIONS}",
        f"absgen {env['absgen']} ({env['absgen_commit']}), casadi {env['casadi']}, Ipopt {env['ipopt']} "
        f"(MUMPS), {env['gcc']}, Python {env['python']}",
        f"{env['cpu']}, {env['cores']} cores, {env['platform']}; load average {load_now}; "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}",
        "Start: Solver.random_guess(seed), the same physical start in both formulations and for both "
        "solvers. Times: absgen = Result.solve_time (C, around IpoptSolve); nlpsol = "
        "stats()['t_wall_total']; build and set-up = time.perf_counter.",
        "",
    ])


# ----------------------------------------------------------------------------- main


def source_state() -> str:
    """The git tree of the absgen package at HEAD plus its uncommitted changes ("" outside git)."""
    import absgen

    folder = Path(absgen.__file__).resolve().parent
    try:
        tree = subprocess.run(["git", "rev-parse", "HEAD:./"], cwd=folder, check=True,
                              capture_output=True, text=True).stdout
        changes = subprocess.run(["git", "diff", "HEAD", "--", "."], cwd=folder, check=True,
                                 capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return ""
    return tree + changes


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--model", type=Path, default=DEFAULT_MODEL, help="legged model file (YAML)")
    parser.add_argument("--seeds", type=int, default=10, help="K: random starts (seeds 0 … K-1)")
    parser.add_argument("--jobs", type=int, default=1,
                        help="worker processes, each solving whole seed pairs (absgen + nlpsol)")
    parser.add_argument("--out-dir", type=Path, default=None,
                        help="where the builds go (kept); default: a temporary folder, removed at the end")
    parser.add_argument("--json", type=Path, default=None, help="also write every raw number here")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.jobs < 1:
        parser.error("--seeds and --jobs must be >= 1")
    if not args.model.is_file():
        parser.error(f"--model: no such file {args.model}")
    return args


def run(args: argparse.Namespace, out: Path) -> dict[str, Any]:
    env = bc.environment()
    source_before = source_state()
    started = time.perf_counter()
    load_before = bc.load_average()
    model_name = load_model(args.model).name
    print(header_text(env, args, load_before, model_name), flush=True)
    sides, folders = prepare(args.model.resolve(), out, model_name)
    solve_all(sides, folders, args.model.resolve(), args.seeds, args.jobs)
    print(size_table(sides))
    print(solve_table(sides))
    print(ratio_table(sides, args.seeds))
    print(seed_table(sides))
    wall = time.perf_counter() - started
    print(f"Run took {wall:.0f} s; load average before: {load_before}, after: {bc.load_average()}")
    if source_state() != source_before:  # the checkout may be shared: say if absgen/ moved
        print("WARNING: absgen's source (absgen/) changed during the run; the numbers may mix two versions")
    summary = {}
    for f, s in sides.items():
        summary[f] = {name: {k: (asdict(v) if isinstance(v, Quartiles) else v) for k, v in s.stats(name).items()}
                      for name in SOLVERS}
        summary[f].update(ratios=s.ratios(), paired=s.paired(), both_converged=sum(s.both_converged()),
                          same_objective=s.same_objective(), relative_differences=s.relative_differences())
    return {"environment": env, "model": str(args.model), "options": IPOPT_OPTIONS,
            "casadi_options": CASADI_OPTIONS, "seeds": list(range(args.seeds)), "jobs": args.jobs,
            "sides": {f: asdict(s) for f, s in sides.items()}, "summary": summary,
            "wall_seconds": wall, "load_before": load_before, "load_after": bc.load_average()}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark in ``--out-dir`` (or a temporary folder); exit status 0."""
    return bc.run_in_folder(parse_args(argv), run, "absgen-bench-monoped-")


if __name__ == "__main__":
    sys.exit(main())
