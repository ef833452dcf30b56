"""The ``absgen compare`` command: measure both formulations of a model and write a report.

Order of work: symbolic measurements (operation counts, Coriolis Hessian sparsity, NLP sizes;
no compiler needed), then — unless ``--skip-solve`` — build both solvers into ``DIR/build/``,
solve them from K seeded random starts (in ``--jobs`` processes), solve each once from the
straight-line guess for the motion pictures, optionally sweep the n-link chain, and finally draw
the figures and write ``report.md`` and ``summary.json``.

Everything is written into a hidden staging folder beside ``DIR`` and moved into place only
when complete, so an error or Ctrl-C never leaves a half-written ``DIR`` (a previous ``DIR``
stays as it was). Builds from a previous ``DIR/build/`` are copied in first and reused when
unchanged. This module imports matplotlib only inside the command, so ``absgen --help`` stays
fast and absgen's core never needs it.
"""

from __future__ import annotations

import dataclasses
import inspect
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click

from absgen.analysis.timing import SWEEP_FAMILIES
from absgen.model.types import PAIR, Model, formulations_for
from absgen.nlp.schemes import SCHEMES


@click.command("compare")
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@click.option("--out", "-o", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Report folder, e.g. reports/pendulum4/ (replaced as a whole at the end).")
@click.option("--seeds", "-k", default=10, show_default=True, type=click.IntRange(min=1),
              help="K: random starts per formulation (seeds 0 … K-1).")
@click.option("--jobs", "-j", default=1, show_default=True, type=click.IntRange(min=1),
              help="Solver processes in parallel (each loads its own solver handle).")
@click.option("--sweep", type=click.Choice(SWEEP_FAMILIES),
              help="Also time a model family: 'chain' is the n-link pendulum, n = 2 … --sweep-max.")
@click.option("--sweep-max", default=8, show_default=True, type=click.IntRange(2, 12),
              help="Largest n of the sweep.")
@click.option("--nodes", "-n", type=click.IntRange(min=2),
              help="Collocation nodes (default: the model file's; the sweep uses it too).")
@click.option("--scheme", type=click.Choice(tuple(SCHEMES)),
              help="Collocation scheme of both formulations and of the --sweep chains (default: "
                   "the model file's task.collocation; the chains' own is implicit Euler).")
@click.option("--skip-solve", is_flag=True,
              help="Only the symbolic measurements: no compiler, no Ipopt, no timing or motion.")
@click.option("--no-audit", is_flag=True,
              help="Do not audit the solves (the audit re-simulates every interval of every "
                   "returned motion: Result.audit()).")
@click.option("--formulation", "-f", "formulation", type=click.Choice(("both", "all")), default="both",
              show_default=True,
              help="'both': absolute and relative (the chapter's question); 'all': also maximal "
                   "coordinates in a 3D model, side by side in the tables, the bar and timing "
                   "figures and summary.json (the verdict, ratios, spy figures and motion pictures "
                   "stay absolute vs relative; a planar model has only the two).")
@click.option("--option", "ipopt", multiple=True, metavar="KEY=VALUE",
              help="An Ipopt option for every solve, over the model's own (e.g. --option "
                   "max_wall_time=300 caps each solve); checked before anything is built.")
def compare(model: str, out_dir: str, seeds: int, jobs: int, sweep: str | None, sweep_max: int,
            nodes: int | None, scheme: str | None, skip_solve: bool, no_audit: bool,
            ipopt: tuple[str, ...] = (), formulation: str = "both") -> None:
    """Compare absolute and relative coordinates for MODEL; write a report into --out.

    \b
    Answers the seed chapter's question for MODEL with numbers and pictures:
      1. operations of M, C q̇, G, B (and the compiled kernels)      figures/operation_counts.png
      2. per-link sparsity of the Coriolis Hessians                   figures/coriolis_spy.png
      3. NLP variables, constraints, Jacobian/Hessian non-zeros       figures/problem_sizes.png
      4. solve time from K random starts, median and IQR              figures/solve_times.png
      5. (--sweep chain) the same for n-link chains                   figures/sweep_times.png
      6. one solve per formulation: trajectories, a GIF and poses     figures/trajectories.png,
                                                                      figures/motion.gif,
                                                                      figures/filmstrip.png
      7. (models with contacts) J_L and contact-height Hessians       figures/contact_spy.png
    and writes report.md (figures, tables, machine, versions and, last, the answer with the
    rule behind its verdict) and summary.json (every number). Every solve (each seed, both
    formulations, the motion, the sweep) is audited unless --no-audit (Result.audit(): each
    interval re-simulated): its worst position, velocity and energy errors and PASS/FAIL go
    into report.md (sections 4 and 6) and summary.json. Solvers are built into
    --out/build/. --out must be new, empty, or an earlier report: it is replaced as a whole,
    and only once everything is written.

    \b
    Examples:
      absgen compare examples/pendulum4.yaml --out reports/pendulum4
      absgen compare examples/pendulum4.yaml --out reports/p4 --seeds 20 --jobs 2
      absgen compare examples/pendulum4.yaml --out reports/sweep --sweep chain --jobs 2
      absgen compare examples/pendulum2.yaml --out reports/p2 --skip-solve
      absgen compare examples/quadruped3d.yaml --out reports/q --option max_wall_time=300
      absgen compare examples/monoped3d.yaml --out reports/m3 --formulation all

    Timings are wall-clock: use --jobs up to the number of idle CPUs (more, or other load on
    the machine, makes them noisier). Iteration counts and all symbolic numbers are exact.

    Progress: every solve is named as it runs (solve 3 of 20 (relative, seed 1), its iteration
    and objective) on the terminal's bar, or in plain lines when piped (its start, every 10 s,
    its end). A second compare into the same --out is refused while one runs; a run killed
    outright leaves a hidden .partial folder beside --out, which the next run removes.

    \b
    Exit status: 0 ok, 1 user error (bad file, option or value; nothing written), 2 build failed.
    """
    from rich.markup import escape

    from absgen.cli.common import (
        UsageProblem,
        build_errors,
        err,
        load_model_file,
        refuse_inputs_as_outputs,
        require_matplotlib,
    )

    if sweep and skip_solve:
        raise UsageProblem("--sweep times solves, so it cannot be combined with --skip-solve")
    extra = checked_ipopt_options(ipopt)
    require_matplotlib("absgen compare draws its figures")
    loaded = load_model_file(model)
    if scheme is not None:
        loaded = dataclasses.replace(loaded, task=dataclasses.replace(loaded.task, collocation=scheme))
    out = Path(out_dir)
    refuse_inputs_as_outputs({}, {"MODEL": model}, folders={"--out": out})  # replaced as a whole
    if not is_replaceable(out):
        raise UsageProblem(f"--out {out}: exists and is not an absgen compare report (no "
                           "summary.json); it would be replaced as a whole, so choose a new folder")
    options = _run_options(seeds, jobs, nodes if nodes is not None else loaded.task.nodes,
                           sweep, sweep_max, nodes, skip_solve, loaded.dimension,
                           dict(loaded.task.ipopt_options), extra)
    options["collocation"] = loaded.task.collocation
    options["audit"] = not no_audit
    if formulation == "all" and formulations_for(loaded.dimension) != PAIR:
        options["formulations"] = list(formulations_for(loaded.dimension))  # recorded only when not the two
    with build_errors(model), staging(out) as stage:
        comparison = run_comparison(loaded, stage, options)
    err.print(f"[green]wrote[/] {escape(str(out / 'report.md'))} and {escape(str(out / 'summary.json'))}")
    print_answer(comparison)


def print_answer(comparison: Any) -> None:
    """The report's answer (section 8) on the terminal: headline numbers and the verdict."""
    from absgen.analysis import audit_report, report
    from absgen.cli.common import out

    sentence = report.answer_sentence(comparison).replace("**", "")
    out.print(f"{comparison.model.name}: {sentence}", markup=False)
    line = audit_report.terminal_line(comparison)
    if line:
        out.print(line, markup=False)


def _run_options(seeds: int, jobs: int, nodes: int, sweep: str | None, sweep_max: int,
                 sweep_nodes: int | None, skip_solve: bool, dimension: int = 2,
                 task_ipopt: dict[str, Any] | None = None,
                 extra_ipopt: dict[str, Any] | None = None) -> dict[str, Any]:
    """Every option of this run, as recorded in the report. nodes: the model's (effective);
    sweep_nodes: ``--nodes`` as given (None: the chain's own default); task_ipopt: the model
    file's task.ipopt, which every solve starts from; extra_ipopt: --option, over it."""
    from absgen.analysis.timing import ipopt_options
    from absgen.runtime import Solver

    spread = inspect.signature(Solver.random_guess).parameters["spread"].default
    return {
        "seeds_count": seeds, "seeds": list(range(seeds)), "jobs": jobs, "nodes": nodes,
        "random_guess_spread_rad": spread, "ipopt": ipopt_options(extra_ipopt, dimension=dimension, task=task_ipopt),
        "motion_guess": "straight line (Solver.initial_guess)", "sweep": sweep,
        "sweep_sizes": list(range(2, sweep_max + 1)) if sweep else [],
        "sweep_nodes": sweep_nodes, "skip_solve": skip_solve,
    }


def checked_ipopt_options(items: tuple[str, ...]) -> dict[str, Any]:
    """--option KEY=VALUE items as Ipopt options, each checked against the casadi wheel's Ipopt
    (the rule every solve's options meet, absgen.runtime.checked_option) so that a misspelt name
    stops the run before any build, not in the first of many solves."""
    from absgen.cli.common import UsageProblem
    from absgen.cli.solve import parse_assignments, parse_option
    from absgen.model.ipopt_options import casadi_ipopt_options
    from absgen.runtime import checked_option

    options = {k: parse_option(v) for k, v in parse_assignments(items, "--option").items()}
    table = casadi_ipopt_options() if options else None
    checked = {}
    for key, value in options.items():
        try:
            _, _, checked[key] = checked_option(key, value, table)
        except (TypeError, ValueError) as exc:
            raise UsageProblem(f"--option {key}: {exc}") from None
    return checked


def is_replaceable(out: Path) -> bool:
    """True when ``out`` is absent, an empty folder, or a previous report (has summary.json)."""
    if not out.exists():
        return True
    return out.is_dir() and (not any(out.iterdir()) or (out / "summary.json").is_file())


@contextmanager
def staging(out: Path) -> Iterator[Path]:
    """A hidden folder beside ``out`` that replaces ``out`` on success and vanishes on failure.

    The run holds ``out``'s lock throughout (a second compare into the same folder is refused),
    so the ``.partial`` folders of ``out`` found when it starts are a killed run's (SIGKILL
    cannot be caught) and are removed. A previous ``out/build/`` is copied in first so unchanged
    solvers are not recompiled.
    """
    from absgen.build.pipeline import replace_folder, staging_folder
    from absgen.build.staging import clean_staging, target_lock
    from absgen.cli.common import UsageProblem

    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        lock = target_lock(out, wait=False)
        lock.__enter__()
    except BlockingIOError:
        raise UsageProblem(f"--out {out}: another absgen is writing this folder now; wait for it "
                           "to finish or choose another --out") from None
    try:
        clean_staging(out, ".partial")
        stage = staging_folder(out, suffix=".partial")
        try:
            if (out / "build").is_dir():
                shutil.copytree(out / "build", stage / "build", symlinks=True)
            yield stage
            replace_folder(out, stage)
        except BaseException:
            shutil.rmtree(stage, ignore_errors=True)
            raise
    finally:
        lock.__exit__(None, None, None)


def run_comparison(model: Model, folder: Path, options: dict[str, Any]) -> Any:
    """All measurements, figures and the report of one run, written into ``folder``; returns
    the Comparison."""
    from absgen.analysis import report
    from absgen.analysis.comparison import machine, versions
    from absgen.cli.common import err

    with _progress(err) as bar:
        comparison = measure_symbolic(model, options, bar)
        build_folder = None
        if not options["skip_solve"]:
            build_folder = measure_solves(comparison, folder / "build", options, bar)
        if options["sweep"]:
            comparison.sweep = measure_sweep(folder / "build" / "sweep", options, bar)
        task = bar.add_task("figures and report", total=None)
        comparison.run["versions"] = versions(build_folder)
        comparison.run["machine"]["load_average_at_end"] = machine()["load_average_1_5_15min"]
        comparison.figures = draw_figures(comparison, folder)
        report.write_report(comparison, folder)
        bar.update(task, total=1, completed=1)
    return comparison


def _progress(console: Any) -> Any:
    """The run's progress display on ``console`` (``absgen.cli.progress.RunDisplay``): rich bars on
    a terminal, plain lines when piped; each solve named (which of how many, seed, formulation)
    with its iteration and objective as it runs."""
    from absgen.cli.progress import RunDisplay

    return RunDisplay(console)


def solve_label(event: Any, by_folder: bool = False) -> str:
    """``solve 3 of 20 (relative, seed 1)`` for a SolveEvent; ``by_folder``: the build's name
    instead of the formulation (``chain4_relative``: a sweep's solves span several models)."""
    which = event.folder if by_folder else event.formulation
    return f"solve {event.index + 1} of {event.total} ({which}, seed {event.seed})"


def record_text(record: Any) -> str:
    """How a solve ended: status, iterations, objective, time."""
    return (f"{record.status_name}, {record.iterations} iterations, objective "
            f"{record.objective:.6g}, {record.solve_time:.1f} s")


def solve_events(bar: Any, task: Any, prefix: str = "") -> Any:
    """The ``on_event`` of ``timing.run_solves`` that shows each SolveEvent on ``bar``."""
    def show(event: Any) -> None:
        key = (prefix, event.index)
        if event.kind == "started":
            bar.solve_started(task, key, prefix + solve_label(event, by_folder=bool(prefix)))
        elif event.kind == "iteration":
            bar.solve_iteration(key, event.iteration, event.objective, event.elapsed)
        else:
            bar.solve_done(key, record_text(event.record))
    return show


def measure_symbolic(model: Model, options: dict[str, Any], bar: Any) -> Any:
    """Operation counts, Coriolis Hessians and NLP sizes of both formulations (no compiling).

    Each formulation's kernels (``kernel_functions``, the symbolic Jacobians and Hessians of every
    block) are built once and shared by the kernel counts and the problem sizes."""
    from absgen.analysis import counts, sizes, sparsity
    from absgen.analysis.comparison import Comparison, machine
    from absgen.nlp.kernels import kernel_functions
    from absgen.nlp.transcription import transcribe

    forms = formulations(options)
    task = bar.add_task("symbolic measurements", total=len(forms))
    found: dict[str, dict[str, Any]] = {
        k: {} for k in ("terms", "kernels", "hessians", "contact_patterns", "sizes", "coordinates",
                        "variables")}
    for form in forms:
        problem = transcribe(model, form, options["nodes"])
        functions = kernel_functions(problem)
        found["terms"][form] = counts.term_counts(problem.dynamics)
        found["kernels"][form] = counts.kernel_counts(problem, functions)
        found["hessians"][form] = sparsity.coriolis_hessians(problem.dynamics)
        found["contact_patterns"][form] = sparsity.contact_patterns(problem.dynamics)
        found["sizes"][form] = sizes.problem_size(problem, functions=functions)
        found["coordinates"][form] = list(problem.dynamics.coords.names)
        found["variables"][form] = sparsity.variable_names(problem.dynamics)
        bar.advance(task)
    return Comparison(
        model=model, contact_note=sparsity.contact_note(problem.dynamics),
        run={"machine": machine(), "versions": {}, "options": options}, formulations=forms, **found)


def measure_solves(c: Any, build_dir: Path, options: dict[str, Any], bar: Any) -> Path:
    """Build both solvers, time the K random starts, solve once each for the motion.

    Returns one build folder (to read the linked Ipopt's version from).
    """
    from absgen.analysis import motion, timing

    forms = formulations(options)
    what = "both solvers" if forms == PAIR else f"{len(forms)} solvers"
    build_task = bar.add_task(f"building {what}", total=None)
    folders = timing.build_pair(c.model, build_dir, options["nodes"], c.model.name,
                                progress=lambda text: bar.update(build_task, description=text),
                                formulations=forms)
    bar.update(build_task, description=f"built {what}", total=1, completed=1)
    audit = options.get("audit", True)
    tasks = timing.solve_tasks(folders, options["seeds"], options["ipopt"], audit)
    solve_task = bar.add_task(f"solving {options['seeds_count']} random starts × {len(forms)}", total=len(tasks))
    c.records = timing.run_solves(tasks, options["jobs"], lambda _: bar.advance(solve_task),
                                  solve_events(bar, solve_task))
    c.timing = {f: timing.summarise(c.records, f) for f in forms}
    motion_task = bar.add_task("solving the motion of each formulation", total=len(PAIR))
    c.motions = {}
    for form in PAIR:  # the motion pictures compare the chapter's two
        key = ("motion", form)
        bar.solve_started(motion_task, key, f"motion ({form}, straight-line start)")
        c.motions[form] = motion.solve_motion(
            folders[form], options["ipopt"], c.model, audit,
            progress=lambda it, key=key: bar.solve_iteration(key, it.iteration, it.objective, it.elapsed))
        m = c.motions[form]
        bar.solve_done(key, f"{m.status_name}, {m.iterations} iterations, objective {m.objective:.6g}, "
                            f"{m.solve_time:.1f} s")
        bar.advance(motion_task)
    return folders["absolute"]


def formulations(options: dict[str, Any]) -> tuple[str, ...]:
    """The formulations this run measures: ``options["formulations"]`` (``--formulation all`` on
    a 3D model), else the chapter's two."""
    return tuple(options.get("formulations", PAIR))


def measure_sweep(build_dir: Path, options: dict[str, Any], bar: Any) -> list[Any]:
    """Build, time and measure every member of the sweep family."""
    from absgen.analysis import timing

    models = timing.sweep_models(options["sweep"], options["sweep_sizes"], options.get("collocation"))
    build_task = bar.add_task("sweep: building", total=None)
    folders = timing.build_sweep(models, build_dir, options["sweep_nodes"],
                                 lambda text: bar.update(build_task, description=f"sweep: {text}"))
    bar.update(build_task, description="sweep: built", total=1, completed=1)
    solve_task = bar.add_task("sweep: solving", total=len(models) * 2 * options["seeds_count"])
    points, _ = timing.run_sweep(models, folders, options["seeds"], options["jobs"],
                                 options["ipopt"], lambda _: bar.advance(solve_task),
                                 options.get("audit", True), solve_events(bar, solve_task, "sweep: "))
    return [sweep_row(p, options["sweep_nodes"]) for p in points]


def sweep_row(point: Any, nodes: int | None) -> Any:
    """Operation counts, sizes and Coriolis non-zeros of one sweep member, with its timing."""
    from absgen.analysis import counts, sparsity
    from absgen.analysis.comparison import SweepRow
    from absgen.analysis.summary import coriolis_total
    from absgen.nlp.kernels import kernel_functions
    from absgen.nlp.layout import layout_of
    from absgen.nlp.transcription import transcribe

    row: dict[str, dict[str, int]] = {k: {} for k in ("cv_ops", "hess_ops", "n_x", "nnz_hess",
                                                      "coriolis_nnz")}
    for form in PAIR:
        problem = transcribe(point.model, form, nodes)
        dyn, functions = problem.dynamics, kernel_functions(problem)
        row["cv_ops"][form] = counts.count_expression("Cv", [dyn.q, dyn.v], dyn.Cv)[0]
        row["hess_ops"][form] = counts.count_function(functions["dynamics"]["hess"])[0]
        row["n_x"][form] = problem.n_x
        row["nnz_hess"][form] = layout_of(problem, functions)["nnz_hess_distinct"]
        row["coriolis_nnz"][form] = coriolis_total(sparsity.coriolis_hessians(dyn))
    return SweepRow(n=point.n, stats=point.stats, **row)


def draw_figures(c: Any, folder: Path) -> dict[str, str]:
    """Every figure the measurements allow, as name → path relative to ``folder``."""
    from absgen.analysis import figures, motion

    d = folder / "figures"
    paths = {
        "operation_counts": figures.operation_counts(c.terms, c.kernels, d / "operation_counts.png"),
        "coriolis_spy": figures.coriolis_spy(c.hessians, c.variables, d / "coriolis_spy.png",
                                             c.coordinates),
        "problem_sizes": figures.problem_sizes(c.sizes, d / "problem_sizes.png"),
    }
    if c.contact_patterns["absolute"]:
        paths["contact_spy"] = figures.contact_spy(c.contact_patterns, d / "contact_spy.png",
                                                   c.coordinates)
    if c.timing:
        paths["solve_times"] = figures.solve_times(c.timing, c.records, d / "solve_times.png")
    if c.sweep:
        paths["sweep_times"] = figures.sweep_times(c.sweep, d / "sweep_times.png")
    if c.motions:
        paths["trajectories"] = motion.plot_trajectories(c.motions, d / "trajectories.png")
        paths["animation"] = motion.write_animation(c.motions, d / "motion.gif")
        paths["filmstrip"] = motion.write_filmstrip(c.motions, d / "filmstrip.png")
    return {k: p.relative_to(folder).as_posix() for k, p in paths.items()}
