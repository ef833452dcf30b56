"""``absgen solve``: build if needed, solve with live progress, print a table, save.

Everything the user gives is checked before the first (possibly long) solve: --param and
--option values, the --guess file, and that --save can be written.
"""

from __future__ import annotations

import inspect
import math
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import click
from rich.table import Table

from absgen.model.types import FORMULATIONS, PAIR
from absgen.cli.build import FORMULATION, NAME, NODES, OUT, SCHEME, SEVERAL, build_all
from absgen.cli.common import (
    EXIT_NOT_CONVERGED,
    UsageProblem,
    check_writable_file,
    err,
    error_text,
    load_result_file,
    load_solver_folder,
    out,
    refuse_inputs_as_outputs,
    write_atomically,
)
from absgen.cli.progress import solve_display
from absgen.cli.refine import check_refine_tol, refine_and_report
from absgen.runtime.violations import DEFAULT_TOLERANCE


def parse_assignments(items: Iterable[str], what: str) -> dict[str, str]:
    """``NAME=VALUE`` items as a dict (last one wins), or a UsageProblem naming ``what``."""
    parsed = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageProblem(f"{what} {item!r}: expected NAME=VALUE")
        parsed[key.strip()] = value.strip()
    return parsed


def parse_params(items: Iterable[str]) -> dict[str, list[float]]:
    """``--param NAME=V1,V2,...`` as name → finite floats."""
    params = {}
    for key, value in parse_assignments(items, "--param").items():
        try:
            numbers = [float(v) for v in value.split(",")]
        except ValueError:
            raise UsageProblem(f"--param {key}: expected comma-separated numbers, got {value!r}") from None
        if not all(math.isfinite(v) for v in numbers):
            raise UsageProblem(f"--param {key}: expected finite numbers, got {value!r}")
        params[key] = numbers
    return params


def parse_option(value: str) -> Any:
    """An Ipopt option value: int, else float, else the string."""
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def save_paths(save: str | None, several: bool, formulations: Sequence[str]) -> dict[str, Path]:
    """formulation → file for --save (formulation appended to the name when there are several),
    every one checked writable now, before any solve."""
    if not save:
        return {}
    base = Path(save)
    if not several:
        return {f: check_writable_file(base, "--save") for f in formulations}
    return {f: check_writable_file(base.with_stem(f"{base.stem}_{f}"), "--save") for f in formulations}


def check_guess(guess: Any, solver: Any, path: str) -> None:
    """A --guess result must come from the same problem: formulation, nodes and variables."""
    lay, theirs = solver.layout, guess.layout
    ours = (lay.get("formulation"), lay["N"], lay["n_x"], lay["n_g"])
    got = (theirs.get("formulation"), theirs.get("N"), theirs.get("n_x"), theirs.get("n_g"))
    if ours != got:
        raise UsageProblem(
            f"--guess {path}: solved with a different problem ({got[0]}, {got[1]} nodes, "
            f"{got[2]} variables, {got[3]} constraints) than {solver.name} ({ours[0]}, {ours[1]} "
            f"nodes, {ours[2]} variables, {ours[3]} constraints); use a result of this solver")


def _accepts_progress(method: Any) -> bool:
    """Whether a (possibly older, folder-local) runtime's solve takes ``progress=``."""
    try:
        return "progress" in inspect.signature(method).parameters
    except (TypeError, ValueError):
        return False


def solve_one(solver: Any, params: dict[str, Any], options: dict[str, Any], seeds: int | None,
              guess: Any, progress: Any) -> Any:
    """One solve from the guess (straight line by default), or the best of ``seeds`` starts."""
    method = solver.solve_many if seeds else solver.solve
    extra = {"progress": progress} if progress is not None and _accepts_progress(method) else {}
    if not seeds:
        return solver.solve(params=params, options=options, guess=guess, **extra)
    ranked = solver.solve_many(range(seeds), params=params, options=options, **extra)
    wins = sum(r.success for r in ranked)
    err.print(f"{solver.name}: {wins}/{seeds} starts succeeded; best seed {ranked[0].seed}")
    return ranked[0]


def _folders(target: str, formulation: str | None, out_dir: str, nodes: int | None,
             name: str | None, quiet: bool, scheme: str | None = None) -> list[Path]:
    if Path(target).is_dir():
        if scheme is not None:
            raise UsageProblem(f"--scheme applies to a model file; {target} was built with its own "
                               "scheme (see its layout.json), so build the model again with --scheme")
        return [Path(target)]
    return [r.path for r in build_all(target, formulation, out_dir, nodes, name, False, quiet, scheme=scheme)]


@click.command()
@click.argument("target", type=click.Path(exists=True))
@FORMULATION
@OUT
@NODES
@SCHEME
@NAME
@click.option("--param", "-p", "params", multiple=True, metavar="NAME=V1,V2,...",
              help="Override a runtime parameter (h, q_init, v_init, q_final, v_final, effort_weight; "
                   "where the model has them time_weight, distance, penalty_weight, contact_penalties, "
                   "ground_height).")
@click.option("--option", "options", multiple=True, metavar="KEY=VALUE",
              help="An Ipopt option, e.g. --option tol=1e-10 --option max_iter=200.")
@click.option("--save", type=click.Path(dir_okay=False), help="Write the result (.npz); with 'both' or 'all', "
              "the formulation is appended to the file name. Checked writable before solving.")
@click.option("--guess", "guess_file", type=click.Path(dir_okay=False), metavar="RESULT.npz",
              help="Warm start from a saved result (--save) of the same solver: primal and dual "
                   "solution.")
@click.option("--seeds", type=click.IntRange(min=1), help="Multi-start: solve from K seeded random "
              "guesses (seeds 0..K-1) and keep the best; the success rate is printed.")
@click.option("--intervals", type=int, metavar="M",
              help="Solve on M uniform intervals instead of the build's, without rebuilding, over "
                   "the same horizon: h becomes h·m/M (m the build's intervals) unless --param h "
                   "is given.")
@click.option("--no-audit", "no_audit", is_flag=True, help="Skip the physics audit (a re-simulation of "
              "every interval with an accurate integrator; docs/architecture.md, The audit).")
@click.option("--refine", "refine_tol", type=float, metavar="TOL", help="Mesh refinement: audit, split "
              "the failing intervals, solve again from the interpolated result, until every interval's "
              "position error is <= TOL (m or rad) and its energy error <= 1 %; prints a round table "
              "(docs/refinement.md).")
@click.option("--refine-rounds", type=click.IntRange(min=1), default=6, show_default=True,
              help="With --refine: the most re-solves.")
@click.option("--refine-uniform", is_flag=True, help="With --refine: split every interval, not only "
              "the failing ones.")
@click.option("--quiet", "-q", is_flag=True, help="No progress display (the result table stays).")
@click.option("--verbose", "-v", is_flag=True, help="Show Ipopt's iteration log.")
def solve(target: str, formulation: str | None, out_dir: str, nodes: int | None, scheme: str | None,
          name: str | None,
          params: Sequence[str], options: Sequence[str], save: str | None, guess_file: str | None,
          seeds: int | None, intervals: int | None, no_audit: bool, refine_tol: float | None,
          refine_rounds: int, refine_uniform: bool, quiet: bool, verbose: bool) -> None:
    """Solve TARGET: a generated folder, or a model file (built first if needed).

    \b
    Progress (iteration, objective, infeasibility, elapsed time) is shown live on a terminal
    and as a line per second when piped; --quiet silences it.

    \b
    Examples:
      absgen solve examples/pendulum4.yaml --formulation both
      absgen solve generated/pendulum4_absolute --param h=0.04 --option max_iter=500 --save swing.npz
      absgen solve generated/pendulum4_absolute --param q_final=3,0,0,0 --guess swing.npz
      absgen solve examples/pendulum2.yaml --scheme hermite_simpson
      absgen solve generated/pendulum2 --intervals 100
      absgen solve examples/pendulum2.yaml --refine 1e-3

    \b
    After each solve the physics audit prints two lines (PASS/FAIL, the worst position and
    energy errors and their intervals); it does not change the exit status. With --refine TOL
    the mesh is refined until that audit passes or --refine-rounds is reached, the rounds are
    printed as a table, and the last round's result is the one reported and saved; not
    reaching TOL does not change the exit status either (the table says so).

    \b
    Exit status: 0 solved, 1 user error (bad folder, file, --param, --option, --guess or
    --save; checked before solving), 2 the build failed, 3 a solve did not converge (the
    table and --save still show its last iterate, and the constraint rows it leaves violated
    are listed by block, row name and node).
    """
    if guess_file and seeds:
        raise UsageProblem("--guess and --seeds both choose the starting point; give one of them")
    check_refine_tol(refine_tol)
    parsed_params = parse_params(params)
    ipopt = {k: parse_option(v) for k, v in parse_assignments(options, "--option").items()}
    if verbose:
        ipopt.setdefault("print_level", 5)
    several = not Path(target).is_dir() and formulation in SEVERAL
    saves = save_paths(save, several, (PAIR if formulation == "both" else FORMULATIONS) if several else ["*"])
    refuse_inputs_as_outputs({"--save" if form == "*" else f"--save ({form})": path for form, path in saves.items()},
                             {"TARGET": target, "--guess": guess_file})
    guess = load_result_file(guess_file, "--guess") if guess_file else None
    results = []
    for index, folder in enumerate(_folders(target, formulation, out_dir, nodes, name, quiet, scheme)):
        solver = load_solver_folder(folder)
        if index == 0:
            report_tuning(verbose)
        if intervals is not None:
            solver, run_params = at_intervals(solver, intervals, parsed_params)
        else:
            run_params = parsed_params
        if guess is not None:
            check_guess(guess, solver, guess_file or "")
        with solve_display(err, f"{folder.name} ({solver.formulation})", quiet or verbose) as show:
            try:
                res = solve_one(solver, run_params, ipopt, seeds, guess, show)
            except (KeyError, ValueError, TypeError) as exc:
                raise UsageProblem(error_text(exc)) from None
        if refine_tol is not None:
            solver, res = refine_and_report(solver, res, refine_tol, refine_rounds, refine_uniform, ipopt, quiet)
        if not Path(target).is_dir():
            res.model_file = str(Path(target).resolve())  # for view, export and plot without --model
        results.append((solver, res))
        if not no_audit and refine_tol is None:
            print_audit(solver, res)
        _report_one(solver, res, saves.get(solver.formulation, saves.get("*")))
    print_results(results)
    if not all(res.success for _, res in results):
        sys.exit(EXIT_NOT_CONVERGED)


def report_tuning(verbose: bool) -> None:
    """Tune this process for the solves (absgen.runtime.tuning, unless ABSGEN_TUNE=0), after the first
    folder's library is loaded, and print, once: what of the user's environment was kept instead
    (and the warning that more BLAS threads may change the iteration path), and with --verbose
    the whole tuning."""
    from absgen.runtime import tuning

    state = tuning.ensure_tuned()
    for note in state.notes:
        err.print(f"note: {note}", markup=False)
    if verbose:
        err.print(f"process: {state.describe()}", markup=False)


def at_intervals(solver: Any, intervals: int, params: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    """The solver on ``intervals`` uniform intervals (``Solver.with_mesh``) and the parameters
    to solve it with: the same horizon as the build's mesh (h·m/M) unless --param h is given."""
    if not hasattr(solver, "with_mesh"):
        raise UsageProblem(f"--intervals: {solver.name} was built before run-time meshes existed; "
                           "rebuild it with `absgen build`")
    built = solver.intervals
    try:
        meshed = solver.with_mesh(intervals=intervals)
    except (ValueError, TypeError) as exc:
        raise UsageProblem(f"--intervals: {error_text(exc)}") from None
    if "h" in params:
        return meshed, params
    h = float(solver.default_params()["h"][0]) * built / intervals
    return meshed, {**params, "h": [h]}


def _report_one(solver: Any, res: Any, save: Path | None) -> None:
    """Consistency checks for legged models, warnings near the Euler-angle singularity of a
    spatial model, and the saved file."""
    if solver.layout.get("contacts"):
        from absgen.analysis.consistency import consistency, format_report

        err.print(f"consistency of {solver.name}:\n{format_report(consistency(res))}", markup=False)
    if solver.layout.get("dimension") == 3:
        from absgen.analysis.consistency import (
            roll_bound_warnings,
            singularity_warnings,
        )

        for line in [*singularity_warnings(res), *roll_bound_warnings(res)]:
            err.print(f"warning: {solver.name}: {line}", markup=False)
    if not res.success and hasattr(res, "violated_rows"):
        print_violations(solver, res)
    if save is not None:
        write_atomically(save, res.save, "--save")
        err.print(f"saved {save}", markup=False)


def print_violations(solver: Any, res: Any, limit: int = 10) -> None:
    """After a solve that did not converge: the constraint rows its last iterate leaves violated,
    worst first, by block, row name and node (Result.violated_rows), or that there are none."""
    rows = res.violated_rows(limit=None)
    if not rows:
        err.print(f"{solver.name}: {res.status_name}, but no constraint row is violated by more than "
                  f"{DEFAULT_TOLERANCE:g} at the last iterate (Ipopt stopped on optimality or its "
                  "limits, not feasibility)", markup=False)
        return
    shown = "\n  ".join(v.describe() for v in rows[:limit])
    more = f"\n  ... and {len(rows) - limit} more" if len(rows) > limit else ""
    err.print(f"{solver.name}: {res.status_name}; {len(rows)} constraint row{'s' if len(rows) > 1 else ''} "
              f"still violated at the last iterate, worst first:\n  {shown}{more}", markup=False)


def print_audit(solver: Any, res: Any) -> None:
    """The physics audit of one result in two lines (``Audit.short``), or why there is none."""
    if not hasattr(res, "audit"):
        err.print(f"audit of {solver.name}: not available, the folder was built before the audit "
                  "existed; rebuild it", markup=False)
        return
    try:
        lines = res.audit().short()
    except (ValueError, RuntimeError) as exc:
        err.print(f"audit of {solver.name}: not run: {error_text(exc)}", markup=False)
        return
    err.print(f"audit of {solver.name}: {lines[0]}\n  " + "\n  ".join(lines[1:]), markup=False)


def print_results(results: list[tuple[Any, Any]]) -> None:
    """The results table, one column per solve."""
    table = Table(title="solve results")
    table.add_column("")
    for solver, _ in results:
        table.add_column(f"{solver.name} ({solver.formulation})", justify="right")
    rows = [
        ("status", lambda s, r: r.status_name),
        ("objective", lambda s, r: f"{r.objective:.6g}"),
        ("objective terms", lambda s, r: ", ".join(t.describe() for t in r.objective_terms())
         if hasattr(r, "objective_terms") else "(rebuild the folder to see them)"),
        ("iterations", lambda s, r: str(r.iterations)),
        ("solve time", lambda s, r: f"{1e3 * r.solve_time:.1f} ms"),
        ("time per iteration", lambda s, r: f"{1e3 * r.solve_time / max(r.iterations, 1):.2f} ms"),
        ("function evaluations", lambda s, r: f"{100 * r.eval_time / max(r.solve_time, 1e-12):.0f} % of solve"),
        ("max violation", lambda s, r: f"{r.constr_viol:.1e}"),
        ("variables / constraints", lambda s, r: f"{s.layout['n_x']} / {s.layout['n_g']}"),
        ("Jacobian / Hessian nnz", lambda s, r: f"{s.layout['nnz_jac']} / {s.layout['nnz_hess_distinct']}"),
        ("final joint angles", lambda s, r: ", ".join(f"{v:.3f}" for v in r.joint_angles[-1])),
    ]
    for label, cell in rows:
        table.add_row(label, *[cell(s, r) for s, r in results])
    out.print(table)
