#!/usr/bin/env python3
"""Benchmark absgen's generated solvers on n-link pendulum swing-ups against CasADi.

For every chain size n and both formulations (absolute, relative) the script builds the absgen
solver and, in the same process, solves the identical NLP from the identical start with the
identical Ipopt options three ways:

* absgen: the compiled C solver of ``absgen.build.pipeline`` (per-node CasADi kernels + Ipopt driver);
* nlpsol: CasADi's ``nlpsol("ipopt")`` on ``Problem.flat_nlp()`` (one SX graph, evaluated by
  CasADi's SX virtual machine);
* casadi-codegen ("cg" in the tables): CasADi's own generated C. The NLP is an MX graph calling the per-node kernels
  through ``kernel.map(count)``; ``generate_dependencies("nlp.c")`` writes the NLP functions and
  their derivatives, ``gcc -O2 -shared -fPIC`` compiles them, and ``nlpsol(name, "ipopt",
  "nlp.so")`` loads them.

Solve times are medians over ``--repeats`` cold solves (straight-line start of
``Solver.initial_guess``, no warm start); repeats of the three solvers are interleaved so a
burst of load on the (shared) machine hits all of them alike. absgen's time is
``Result.solve_time`` (measured in C around ``IpoptSolve``); CasADi's is
``solver.stats()["t_wall_total"]``. Build, set-up and compile times are ``time.perf_counter``
around the Python call.

Run ``python benchmarks/bench_chain.py --help`` for the options; docs/benchmarks.md explains
every column and records one full run.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

# All three solvers use the Ipopt, MUMPS and OpenBLAS of the casadi wheel. OpenBLAS threads only
# add noise on MUMPS's small fronts on a shared 2-core machine, so use one unless the environment
# says otherwise. This must happen before casadi loads OpenBLAS.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

from absgen import __version__ as absgen_version  # noqa: E402
from absgen.build.pipeline import BuildReport, build  # noqa: E402
from absgen.codegen.generate import kernel_functions  # noqa: E402
from absgen.model import chain_model  # noqa: E402
from absgen.model.types import Model  # noqa: E402
from absgen.nlp.problem import Problem  # noqa: E402
from absgen.nlp.transcription import transcribe  # noqa: E402
from absgen.runtime import Solver, load  # noqa: E402

FORMULATIONS = ("absolute", "relative")
TORQUE_LIMIT = 25.0
"""N·m on every joint, as in the tests' benchmark chain."""

IPOPT_OPTIONS: dict[str, Any] = {"tol": 1e-8, "print_level": 0, "sb": "yes"}
"""The Ipopt options of every solve, absgen and CasADi alike."""

CASADI_OPTIONS: dict[str, Any] = {
    **{f"ipopt.{key}": value for key, value in IPOPT_OPTIONS.items()},
    "print_time": False,   # no timing table on stdout ...
    "record_time": True,   # ... but keep t_wall_* in stats()
    "calc_lam_p": False,   # absgen computes no parameter multipliers either
}

OBJECTIVE_RTOL = 1e-6
"""Objectives within this relative difference count as the same optimum."""

COMPILE_NODES = (20, 200)
"""Node counts of the compile-time scaling check (n = 4, absolute)."""

COMPILE_CHECK_LINKS = 4
TARGET_LINKS = 8


# ----------------------------------------------------------------------------- small helpers


def median(values: Sequence[float]) -> float:
    """Median of a non-empty sequence (NaN when empty)."""
    return float(statistics.median(values)) if values else float("nan")


def ratio(numerator: float, denominator: float) -> float:
    """numerator / denominator, NaN when either is missing or the denominator is zero."""
    if not (np.isfinite(numerator) and np.isfinite(denominator)) or denominator == 0.0:
        return float("nan")
    return numerator / denominator


@contextlib.contextmanager
def inside(folder: Path) -> Iterator[None]:
    """Run the body with ``folder`` as the working directory (CasADi writes code there)."""
    previous = Path.cwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(previous)


def timed(call: Callable[[], Any]) -> tuple[Any, float]:
    """(call(), wall seconds by ``time.perf_counter``)."""
    start = time.perf_counter()
    value = call()
    return value, time.perf_counter() - start


def log(message: str) -> None:
    """Progress on stderr, so stdout holds only the report."""
    print(message, file=sys.stderr, flush=True)


def chain(n: int) -> Model:
    """The benchmark chain: n links of 1 kg and 0.5 m, ±25 N·m, 40 nodes of 0.05 s."""
    return chain_model(n, torque_limit=TORQUE_LIMIT)


# ----------------------------------------------------------------------------- measurements


@dataclass
class Solves:
    """Repeated cold solves of one solver on one case."""

    times: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    objectives: list[float] = field(default_factory=list)
    statuses: list[str] = field(default_factory=list)
    eval_times: list[float] = field(default_factory=list)
    walls: list[float] = field(default_factory=list)
    note: str = ""

    def add(self, solve_time: float, iterations: int, objective: float, status: str,
            eval_time: float, wall: float) -> None:
        """Record one solve; ``wall`` is perf_counter around the whole Python call."""
        self.walls.append(wall)
        self.times.append(solve_time)
        self.iterations.append(iterations)
        self.objectives.append(objective)
        self.statuses.append(status)
        self.eval_times.append(eval_time)

    @property
    def ran(self) -> bool:
        return bool(self.times)

    @property
    def median_time(self) -> float:
        return median(self.times)

    @property
    def median_iterations(self) -> float:
        return median(self.iterations)

    @property
    def median_per_iteration(self) -> float:
        """Median over repeats of solve time / iterations."""
        return median([t / max(i, 1) for t, i in zip(self.times, self.iterations)])

    @property
    def eval_fraction(self) -> float:
        """Median over repeats of eval time / solve time."""
        return median([e / t for e, t in zip(self.eval_times, self.times) if t > 0])

    @property
    def objective(self) -> float:
        return self.objectives[0] if self.objectives else float("nan")

    @property
    def status(self) -> str:
        return self.statuses[0] if self.statuses else self.note or "not run"

    @property
    def deterministic(self) -> bool:
        """Every repeat took the same iterations to the same objective (bit for bit)."""
        return len(set(self.iterations)) <= 1 and len(set(self.objectives)) <= 1


@dataclass
class Case:
    """Everything measured for one chain size and formulation."""

    n: int
    formulation: str
    n_x: int = 0
    n_g: int = 0
    nnz_jac: int = 0
    nnz_hess: int = 0
    nnz_casadi: dict[str, int] = field(default_factory=dict)
    ops: dict[str, int] = field(default_factory=dict)
    build: dict[str, float] = field(default_factory=dict)
    nlpsol_setup: float = float("nan")
    codegen: dict[str, Any] = field(default_factory=dict)
    nlp_check: dict[str, float] = field(default_factory=dict)
    absgen: Solves = field(default_factory=Solves)
    nlpsol: Solves = field(default_factory=Solves)
    casadi_c: Solves = field(default_factory=Solves)

    @property
    def label(self) -> str:
        return f"{self.n} {self.formulation[:3]}"

    @property
    def ops_total(self) -> int:
        return sum(self.ops.get(role, 0) for role in ("value", "jac", "hess"))

    def objective_spread(self) -> float:
        """Largest relative difference between the objectives of the solvers that ran."""
        values = [s.objective for s in (self.absgen, self.nlpsol, self.casadi_c) if s.ran]
        if len(values) < 2:
            return float("nan")
        scale = max(1.0, max(abs(v) for v in values))
        return (max(values) - min(values)) / scale


# ----------------------------------------------------------------------------- absgen side


def build_absgen(n: int, formulation: str, out: Path, nodes: int | None = None,
                 tag: str = "") -> tuple[BuildReport, float]:
    """Build (always recompiling) the chain; (report, total wall seconds of build())."""
    name = f"pendulum{n}_{formulation}{tag}"
    return timed(lambda: build(chain(n), formulation=formulation, out=out, nodes=nodes,
                               name=name, force=True))


def dynamics_ops(problem: Problem) -> dict[str, int]:
    """``n_instructions()`` of the dynamics kernel's value, jac and hess Functions (as generated,
    with CSE), plus ``arithmetic``: the same three without input, output and constant
    instructions."""
    functions = kernel_functions(problem)["dynamics"]
    counts = {role: int(f.n_instructions()) for role, f in functions.items()}
    counts["arithmetic"] = sum(_arithmetic_instructions(f) for f in functions.values())
    return counts


def _arithmetic_instructions(f: ca.Function) -> int:
    """Instructions of an SX Function that compute something (not input/output/constant)."""
    bookkeeping = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST}
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) not in bookkeeping)


def solve_absgen(solver: Solver, x0: np.ndarray, into: Solves) -> None:
    """One cold absgen solve from x0; its C-side timings go into ``into``."""
    res, wall = timed(lambda: solver.solve(guess=x0, options=IPOPT_OPTIONS))
    into.add(res.solve_time, res.iterations, res.objective, res.status_name, res.eval_time, wall)


# ----------------------------------------------------------------------------- CasADi side


def nlpsol_sx(problem: Problem) -> ca.Function:
    """CasADi's nlpsol on the flat SX graph of the NLP (the SX virtual machine)."""
    x, p, f, g = problem.flat_nlp()
    return ca.nlpsol(f"sx_{problem.name}", "ipopt", {"x": x, "p": p, "f": f, "g": g}, CASADI_OPTIONS)


def mapped_nlp(problem: Problem) -> dict[str, ca.MX]:
    """The NLP as an MX graph: each block is one call of ``kernel.map(count)``.

    Instance i of a block reads nodes first + i … first + i + arity − 1; with X the nz × N
    matrix of node variables, its input is the vertical stack of ``arity`` shifted column
    ranges of X. The map's output columns are instances, so ``vec`` gives g in block order.
    """
    x = ca.MX.sym("x", problem.n_x)
    p = ca.MX.sym("p", problem.n_p)
    nodes = ca.reshape(x, problem.nz, problem.N)

    def inputs(first: int, arity: int, count: int) -> ca.MX:
        """Columns i = 0 … count − 1: the stacked nodes first + i … first + i + arity − 1."""
        return ca.vertcat(*[nodes[:, first + j:first + j + count] for j in range(arity)])

    g = [ca.vec(c.kernel.map(c.count)(inputs(c.first, c.arity, c.count), p)) for c in problem.constraints]
    f = sum(ca.sum2(c.kernel.map(c.count)(inputs(c.first, c.arity, c.count), p)) for c in problem.costs)
    return {"x": x, "p": p, "f": f, "g": ca.vertcat(*g)}


def casadi_codegen(problem: Problem, folder: Path, timeout: float
                   ) -> tuple[ca.Function | None, ca.Function, dict[str, Any]]:
    """CasADi's own generated C for the mapped NLP: (loaded solver or None, MX (x, p) → (f, g),
    timings and notes).

    Stages, each timed with perf_counter: ``setup`` (MX graph + nlpsol, which derives the
    Jacobian and Hessian), ``generate`` (generate_dependencies), ``compile`` (gcc), ``load``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    info: dict[str, Any] = {}
    nlp = mapped_nlp(problem)
    fg = ca.Function("fg", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
    solver, info["setup"] = timed(lambda: ca.nlpsol("nlp", "ipopt", nlp, CASADI_OPTIONS))
    with inside(folder):
        _, info["generate"] = timed(lambda: solver.generate_dependencies("nlp.c"))
    info["c_bytes"] = (folder / "nlp.c").stat().st_size
    info["compile"], info["note"] = compile_shared(folder, "nlp.c", "nlp.so", timeout)
    if info["note"]:
        return None, fg, info
    loaded, info["load"] = timed(lambda: ca.nlpsol(f"cg_{problem.name}", "ipopt",
                                                   str(folder / "nlp.so"), CASADI_OPTIONS))
    return loaded, fg, info


def compile_shared(folder: Path, source: str, target: str, timeout: float) -> tuple[float, str]:
    """``gcc -O2 -shared -fPIC source -o target -lm`` in ``folder``: (wall seconds, "" or what
    went wrong). On timeout gcc's whole process group (gcc and its cc1) is stopped."""
    command = ["gcc", "-O2", "-shared", "-fPIC", source, "-o", target, "-lm"]
    start = time.perf_counter()
    process = subprocess.Popen(command, cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, start_new_session=True)
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        return time.perf_counter() - start, f"gcc did not finish within {timeout:g} s (stopped)"
    elapsed = time.perf_counter() - start
    if process.returncode != 0:
        return elapsed, f"gcc failed (exit {process.returncode}): {output.strip()[:300]}"
    return elapsed, ""


def solve_casadi(solver: ca.Function, x0: np.ndarray, p: np.ndarray,
                 bounds: tuple[np.ndarray, ...], into: Solves) -> None:
    """One cold solve of a CasADi nlpsol; t_wall_total and the t_wall_nlp_* sum go into ``into``."""
    lbx, ubx, lbg, ubg = bounds
    sol, wall = timed(lambda: solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg))
    stats = solver.stats()
    evals = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))
    into.add(float(stats["t_wall_total"]), int(stats["iter_count"]), float(sol["f"]),
             str(stats["return_status"]), float(evals), wall)


def casadi_nnz(solver: ca.Function) -> dict[str, int]:
    """Non-zeros of CasADi's own Jacobian of g and (upper-triangular) Hessian of the Lagrangian."""
    return {"jac": int(solver.get_function("nlp_jac_g").sparsity_out(1).nnz()),
            "hess": int(solver.get_function("nlp_hess_l").sparsity_out(0).nnz())}


def compare_nlp(solver: Solver, fg: ca.Function, points: Sequence[np.ndarray], p: np.ndarray
                ) -> dict[str, float]:
    """Largest |f| and |g| differences between the generated C and CasADi's MX graph."""
    df = dg = 0.0
    for x in points:
        f_c, g_c = solver.evaluate(x)
        f_mx, g_mx = fg(x, p)
        df = max(df, abs(f_c - float(f_mx)))
        dg = max(dg, float(np.max(np.abs(g_c - np.asarray(g_mx).ravel()))))
    return {"f": df, "g": dg}


# ----------------------------------------------------------------------------- one case


def run_case(n: int, formulation: str, out: Path, repeats: int, with_codegen: bool,
             codegen_timeout: float) -> Case:
    """Build, set up and solve one chain in one formulation with all solvers."""
    case = Case(n, formulation)
    log(f"[n={n} {formulation}] absgen build")
    report, total = build_absgen(n, formulation, out)
    case.build = {**report.timings, "total": total}
    solver = load(report.path)
    problem = transcribe(chain(n), formulation, name=report.name)
    layout = solver.layout
    case.n_x, case.n_g = layout["n_x"], layout["n_g"]
    case.nnz_jac, case.nnz_hess = layout["nnz_jac"], layout["nnz_hess"]
    case.ops = dynamics_ops(problem)

    x0, p = solver.initial_guess(), solver.param_vector()
    bounds = problem.bounds()
    _check_same_data(solver, problem, p, bounds)

    log(f"[n={n} {formulation}] nlpsol set-up")
    sx_solver, case.nlpsol_setup = timed(lambda: nlpsol_sx(problem))
    case.nnz_casadi = casadi_nnz(sx_solver)

    cg_solver = None
    if with_codegen:
        log(f"[n={n} {formulation}] CasADi codegen (generate + gcc -O2)")
        cg_solver, fg, case.codegen = casadi_codegen(problem, out / f"casadi_{report.name}", codegen_timeout)
        case.nlp_check = compare_nlp(solver, fg, [x0, solver.random_guess(0)], p)
        case.casadi_c.note = case.codegen.get("note", "")

    log(f"[n={n} {formulation}] {repeats} interleaved solves")
    for _ in range(repeats):
        solve_absgen(solver, x0, case.absgen)
        solve_casadi(sx_solver, x0, p, bounds, case.nlpsol)
        if cg_solver is not None:
            solve_casadi(cg_solver, x0, p, bounds, case.casadi_c)
    return case


def _check_same_data(solver: Solver, problem: Problem, p: np.ndarray,
                     bounds: tuple[np.ndarray, ...]) -> None:
    """The CasADi solves get exactly the parameters, variable bounds and constraint bounds of the
    generated C (as its layout.json records them; null there means unbounded)."""
    lbx, ubx = solver.default_bounds()
    lbg, ubg = _layout_constraint_bounds(solver.layout)
    same = (np.array_equal(p, problem.param_defaults())
            and all(np.array_equal(a, b) for a, b in zip((lbx, ubx, lbg, ubg), bounds)))
    if not same:
        raise RuntimeError(f"{problem.name}: parameters or bounds differ between absgen and CasADi")


def _layout_constraint_bounds(layout: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(lbg, ubg) of the whole NLP from the constraint blocks of a layout."""
    def tiled(block: dict[str, Any], key: str, infinity: float) -> np.ndarray:
        row = np.array([infinity if v is None else v for v in block[key]], dtype=float)
        return np.tile(row, block["count"])

    blocks = sorted(layout["constraints"], key=lambda b: b["offset"])
    return (np.concatenate([tiled(b, "lower", -np.inf) for b in blocks]),
            np.concatenate([tiled(b, "upper", np.inf) for b in blocks]))


# ----------------------------------------------------------------------------- compile scaling


def compile_scaling(out: Path, repeats: int) -> dict[int, list[float]]:
    """Compile-stage seconds of the n = 4 absolute chain at each of COMPILE_NODES, builds
    interleaved, ``repeats`` of each."""
    times: dict[int, list[float]] = {nodes: [] for nodes in COMPILE_NODES}
    for _ in range(repeats):
        for nodes in COMPILE_NODES:
            log(f"[compile scaling] n={COMPILE_CHECK_LINKS} absolute, {nodes} nodes")
            report, _ = build_absgen(COMPILE_CHECK_LINKS, "absolute", out, nodes, f"_N{nodes}")
            times[nodes].append(report.timings["compile"])
    return times


# ----------------------------------------------------------------------------- environment


def environment() -> dict[str, str]:
    """Versions and machine facts for the report."""
    return {
        "python": platform.python_version(),
        "absgen": absgen_version,
        "absgen_commit": _git_commit(),
        "casadi": ca.__version__,
        "ipopt": _ipopt_version(),
        "gcc": _first_line(["gcc", "--version"]),
        "cpu": _cpu_model(),
        "cores": str(os.cpu_count()),
        "platform": platform.platform(),
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", ""),
    }


def _git_commit() -> str:
    """Short commit of the absgen checkout in use, "+changes" when tracked files differ from it."""
    import absgen

    folder = Path(absgen.__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=folder, check=True,
                                capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "."],
                               cwd=folder, check=True, capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("+changes" if dirty else "")


def _ipopt_version() -> str:
    """IPOPT_VERSION of the Ipopt shipped in the casadi wheel (the one both sides link)."""
    config = Path(ca.__file__).parent / "include" / "coin-or" / "IpoptConfig.h"
    if config.exists():
        for line in config.read_text().splitlines():
            if line.startswith("#define IPOPT_VERSION "):
                return line.split()[-1].strip('"')
    return "unknown"


def _first_line(command: list[str]) -> str:
    """First line of a command's output ("unknown" if it cannot run)."""
    try:
        return subprocess.run(command, capture_output=True, text=True, check=True).stdout.splitlines()[0]
    except (OSError, subprocess.CalledProcessError, IndexError):
        return "unknown"


def _cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux) or platform."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def load_average() -> str:
    """1-, 5- and 15-minute load averages (a noise indicator on a shared machine)."""
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "unavailable"


# ----------------------------------------------------------------------------- printing


def table(title: str, header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A plain-text (Markdown-compatible) table with right-aligned cells."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(c.rjust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    rule = "|" + "|".join("-" * (w + 1) + ":" for w in widths) + "|"
    return "\n".join([title, "", line(header), rule, *(line(r) for r in rows), ""])


def ms(seconds: float) -> str:
    """Seconds as milliseconds with one decimal ("-" when missing)."""
    return "-" if not np.isfinite(seconds) else f"{1e3 * seconds:.1f}"


def sec(seconds: float) -> str:
    """Seconds with two decimals ("-" when missing)."""
    return "-" if not np.isfinite(seconds) else f"{seconds:.2f}"


def factor(value: float) -> str:
    """A ratio as "1.23x" ("-" when missing)."""
    return "-" if not np.isfinite(value) else f"{value:.2f}x"


def iters(s: Solves) -> str:
    """Median iterations, marked "*" when the repeats did not all agree."""
    if not s.ran:
        return "-"
    text = f"{s.median_iterations:.0f}"
    return text if s.deterministic else text + "*"


def size_table(cases: Sequence[Case]) -> str:
    """Table A: the NLP and the absgen build, one row per case."""
    header = ["n form", "vars", "cons", "jac nnz", "hess nnz", "ops/node", "(v+j+h)",
              "derive s", "generate s", "compile s", "build s"]
    rows = [[c.label, str(c.n_x), str(c.n_g), str(c.nnz_jac), str(c.nnz_hess), str(c.ops_total),
             f"{c.ops['value']}+{c.ops['jac']}+{c.ops['hess']}", sec(c.build["derive"]),
             sec(c.build["generate"]), sec(c.build["compile"]), sec(c.build["total"])] for c in cases]
    return table("A. NLP size and absgen build", header, rows)


def solve_table(cases: Sequence[Case]) -> str:
    """Table B: median solve times of the three solvers, one row per case."""
    header = ["n form", "absgen ms", "it", "ms/it", "eval %", "nlpsol set-up s", "nlpsol ms", "it",
              "ms/it", "cg compile s", "cg ms", "it", "ms/it"]
    rows = []
    for c in cases:
        a, s, g = c.absgen, c.nlpsol, c.casadi_c
        compile_s = c.codegen.get("compile", float("nan"))
        rows.append([c.label, ms(a.median_time), iters(a), ms(a.median_per_iteration),
                     f"{100 * a.eval_fraction:.1f}", sec(c.nlpsol_setup), ms(s.median_time), iters(s),
                     ms(s.median_per_iteration),
                     sec(compile_s) + ("!" if c.codegen.get("note") else ""),
                     ms(g.median_time), iters(g), ms(g.median_per_iteration)])
    return table("B. Solve time (median of repeats, cold start)", header, rows)


def ratio_table(cases: Sequence[Case]) -> str:
    """Table C: speed-ups of absgen and agreement of the three optima, one row per case."""
    header = ["n form", "nlpsol/absgen", "per it", "cg/absgen", "per it", "same objective",
              "objective", "max rel diff"]
    rows = []
    for c in cases:
        spread = c.objective_spread()
        same = "-" if not np.isfinite(spread) else ("yes" if spread <= OBJECTIVE_RTOL else "NO")
        rows.append([c.label, *speedups(c, c.nlpsol), *speedups(c, c.casadi_c), same,
                     f"{c.absgen.objective:.6f}", "-" if not np.isfinite(spread) else f"{spread:.1e}"])
    return table("C. Ratios (other solver's median time / absgen's) and optima", header, rows)


def speedups(case: Case, other: Solves) -> list[str]:
    """[total-time ratio, per-iteration ratio] of ``other`` over absgen."""
    return [factor(ratio(other.median_time, case.absgen.median_time)),
            factor(ratio(other.median_per_iteration, case.absgen.median_per_iteration))]


def detail_lines(cases: Sequence[Case]) -> str:
    """Statuses, cross-checks and notes that do not fit the tables."""
    lines = ["Details:"]
    for c in cases:
        statuses = {c.absgen.status, c.nlpsol.status}
        if c.casadi_c.ran:
            statuses.add(c.casadi_c.status)
        nnz = "matches" if c.nnz_casadi == {"jac": c.nnz_jac, "hess": c.nnz_hess} else f"differs {c.nnz_casadi}"
        parts = [f"status {'/'.join(sorted(statuses))}", f"nnz vs CasADi nlpsol: {nnz}",
                 f"nlpsol eval {100 * c.nlpsol.eval_fraction:.0f} %"]
        if c.codegen:
            cg_eval = f", eval {100 * c.casadi_c.eval_fraction:.0f} %" if c.casadi_c.ran else ""
            parts.append(f"cg: {c.codegen['c_bytes'] / 1e6:.1f} MB of C, set-up {sec(c.codegen['setup'])} s"
                         f" + generate {sec(c.codegen['generate'])} s{cg_eval}")
            parts.append(f"|Δf|,|Δg| absgen C vs MX graph {c.nlp_check['f']:.0e}, {c.nlp_check['g']:.0e}")
            if c.codegen.get("note"):
                parts.append("cg NOTE: " + c.codegen["note"])
        if not all(s.deterministic for s in (c.absgen, c.nlpsol, c.casadi_c)):
            parts.append("* iterations or objective varied between repeats")
        lines.append(f"  {c.label}: " + "; ".join(parts))
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- targets


@dataclass
class Target:
    """One goal, the number measured for it, and whether it was met."""

    goal: str
    measured: float | None
    met: bool | None
    unit: str = "x"

    def row(self) -> list[str]:
        """[goal, measured, verdict] for the targets table."""
        if self.measured is None or not np.isfinite(self.measured):
            return [self.goal, "not measured", "-"]
        shown = f"{self.measured:.2f}{self.unit}" if self.unit != "%" else f"{self.measured:.1f} %"
        return [self.goal, shown, "MET" if self.met else "NOT MET"]


def targets(cases: Sequence[Case], scaling: dict[int, list[float]] | None) -> list[Target]:
    """The project's performance targets against this run's numbers."""
    by_key = {(c.n, c.formulation): c for c in cases}
    out: list[Target] = []
    for formulation, needed in (("absolute", 2.0), ("relative", 3.0)):
        case = by_key.get((TARGET_LINKS, formulation))
        for per_it in (False, True):
            value = _speedup(case, "nlpsol", per_it)
            what = "per iteration" if per_it else "solve time"
            out.append(Target(f"n=8 {formulation}: >= {needed:g}x faster than nlpsol ({what})",
                              value, value is not None and value >= needed))
    for formulation in FORMULATIONS:
        case = by_key.get((TARGET_LINKS, formulation))
        for per_it in (False, True):
            value = _speedup(case, "casadi_c", per_it)
            what = "per iteration" if per_it else "solve time"
            out.append(Target(f"n=8 {formulation}: no slower than CasADi's generated C ({what})",
                              value, value is not None and value >= 1.0))
    for formulation in FORMULATIONS:
        case = by_key.get((TARGET_LINKS, formulation))
        value = 100 * case.absgen.eval_fraction if case else None
        out.append(Target(f"n=8 {formulation}: eval_time/solve_time < 10 %", value,
                          value is not None and value < 10.0, "%"))
    if scaling:
        value = ratio(median(scaling[COMPILE_NODES[1]]), median(scaling[COMPILE_NODES[0]]))
        out.append(Target(f"n=4 absolute: compile({COMPILE_NODES[1]})/compile({COMPILE_NODES[0]}) <= 1.2",
                          value, value <= 1.2))
    else:
        out.append(Target("n=4 absolute: compile(200)/compile(20) <= 1.2", None, None))
    for formulation in FORMULATIONS:
        case = by_key.get((TARGET_LINKS, formulation))
        value = case.build["total"] if case else None
        out.append(Target(f"n=8 {formulation}: absgen build < 20 s", value,
                          value is not None and value < 20.0, " s"))
    return out


def _speedup(case: Case | None, other: str, per_iteration: bool) -> float | None:
    """Median time of solver ``other`` over absgen's on ``case`` (None when not measured)."""
    if case is None:
        return None
    theirs: Solves = getattr(case, other)
    if not theirs.ran:
        return None
    if per_iteration:
        return ratio(theirs.median_per_iteration, case.absgen.median_per_iteration)
    return ratio(theirs.median_time, case.absgen.median_time)


def scaling_text(scaling: dict[int, list[float]] | None) -> str:
    """One line on the compile-time scaling check (every build's time and the ratio of medians)."""
    if not scaling:
        return "Compile scaling: not measured (n=4 not in --n)\n"
    parts = [f"{nodes} nodes: median {sec(median(ts))} s ({', '.join(sec(t) for t in ts)})"
             for nodes, ts in scaling.items()]
    value = ratio(median(scaling[COMPILE_NODES[1]]), median(scaling[COMPILE_NODES[0]]))
    return (f"Compile scaling, n=4 absolute, compile stage of absgen build: {'; '.join(parts)};"
            f" ratio {value:.2f}\n")


# ----------------------------------------------------------------------------- main


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The command line (see the module docstring and docs/benchmarks.md)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--n", type=int, nargs="+", default=[2, 4, 6, 8], help="chain sizes (links)")
    parser.add_argument("--repeats", type=int, default=5, help="cold solves per solver and case")
    parser.add_argument("--out-dir", type=Path, default=None,
                        help="where builds go (kept); default: a temporary folder, removed at the end")
    parser.add_argument("--skip-casadi-codegen", action="store_true",
                        help="leave out CasADi's generated C (its gcc run dominates the run time)")
    parser.add_argument("--casadi-compile-timeout", type=float, default=900.0,
                        help="seconds before gcc on CasADi's nlp.c is stopped and reported")
    parser.add_argument("--json", type=Path, default=None, help="also write every raw number here")
    args = parser.parse_args(argv)
    if args.repeats < 1 or any(n < 1 for n in args.n):
        parser.error("--repeats and every --n must be >= 1")
    return args


def run(args: argparse.Namespace, out: Path) -> dict[str, Any]:
    """Every measurement of one benchmark run, printed as it completes."""
    env = environment()
    started = time.perf_counter()
    load_before = load_average()
    print(header_text(env, args, load_before), flush=True)
    cases = [run_case(n, f, out, args.repeats, not args.skip_casadi_codegen, args.casadi_compile_timeout)
             for n in args.n for f in FORMULATIONS]
    scaling = compile_scaling(out, args.repeats) if COMPILE_CHECK_LINKS in args.n else None
    print(size_table(cases))
    print(solve_table(cases))
    print(ratio_table(cases))
    print(detail_lines(cases))
    print(scaling_text(scaling))
    goals = targets(cases, scaling)
    print(table("Targets", ["target", "measured", "verdict"], [t.row() for t in goals]))
    wall = time.perf_counter() - started
    print(f"Run took {wall:.0f} s; load average before: {load_before}, after: {load_average()}")
    return {"environment": env, "options": IPOPT_OPTIONS, "repeats": args.repeats,
            "cases": [asdict(c) for c in cases], "compile_scaling": scaling,
            "targets": [asdict(t) for t in goals], "wall_seconds": wall}


def header_text(env: dict[str, str], args: argparse.Namespace, load_now: str) -> str:
    """What was run, on what, and how the times are taken."""
    return "\n".join([
        f"absgen chain benchmark: n = {' '.join(map(str, args.n))}, {args.repeats} repeats, "
        f"Ipopt options {IPOPT_OPTIONS}",
        f"absgen {env['absgen']} ({env['absgen_commit']}), casadi {env['casadi']}, Ipopt {env['ipopt']} (MUMPS), {env['gcc']}, "
        f"Python {env['python']}",
        f"{env['cpu']}, {env['cores']} cores, {env['platform']}; load average {load_now}; "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}",
        "Times: absgen = Result.solve_time (C, around IpoptSolve); nlpsol and cg = "
        "stats()['t_wall_total']; build, set-up and compile = time.perf_counter.",
        "ops/node = sum of n_instructions() of the dynamics kernel's value, jac and hess Functions "
        "(as generated, CSE on; every SX instruction incl. inputs, outputs, constants).",
        "",
    ])


def run_in_folder(args: argparse.Namespace, run_fn: Callable[[argparse.Namespace, Path], Any],
                  prefix: str) -> int:
    """Run ``run_fn`` in ``args.out_dir`` (kept) or a temporary folder (removed), then write
    ``args.json`` if asked; exit status 0. Shared by the benchmark scripts."""
    if args.out_dir is not None:
        args.out_dir.mkdir(parents=True, exist_ok=True)
        result = run_fn(args, args.out_dir.resolve())
    else:
        folder = Path(tempfile.mkdtemp(prefix=prefix))
        try:
            result = run_fn(args, folder)
        finally:
            shutil.rmtree(folder, ignore_errors=True)
    if args.json is not None:
        args.json.write_text(json.dumps(json_ready(result), indent=2, allow_nan=False) + "\n")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark in ``--out-dir`` (or a temporary folder); exit status 0."""
    return run_in_folder(parse_args(argv), run, "absgen-bench-")


def json_ready(value: Any) -> Any:
    """``value`` with numpy scalars made Python numbers and NaN / inf made None (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


if __name__ == "__main__":
    sys.exit(main())
