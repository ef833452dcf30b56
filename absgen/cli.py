"""The ``absgen`` command line: check, build, solve, schema (and compare, see analysis).

User mistakes (a bad model file, a bad parameter) end with a message and exit status 1, never
a traceback; a failed compilation ends with exit status 2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Iterable, Sequence

import click
from rich.console import Console
from rich.table import Table

from absgen import __version__

FORMULATION_CHOICES = ("absolute", "relative", "both")
err = Console(stderr=True, highlight=False, soft_wrap=True)
out = Console(highlight=False, soft_wrap=True)


class UsageProblem(click.ClickException):
    """A user error: printed as ``error: ...`` with exit status 1."""

    def show(self, file: Any = None) -> None:
        err.print(f"[bold red]error:[/] {self.format_message()}")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="absgen")
def main() -> None:
    """Generate fast C trajectory-optimisation solvers from a YAML robot model.

    \b
    Typical use:
      absgen check  examples/pendulum4.yaml            validate the model file
      absgen build  examples/pendulum4.yaml            derive, generate, compile
      absgen solve  examples/pendulum4.yaml --formulation both
      absgen solve  generated/pendulum4 --param q_final=3.1416,0,0,0

    The model format is in docs/model-format.md; `absgen schema` prints its JSON Schema.
    """


def _load(path: str) -> Any:
    from absgen.model import ModelError, load_model

    try:
        return load_model(path)
    except ModelError as exc:
        for problem in exc.problems:
            err.print(str(problem), markup=False)
        raise UsageProblem(f"{len(exc.problems)} problem(s) in {path}; fix them and run again") from None
    except FileNotFoundError:
        raise UsageProblem(f"{path}: no such file") from None


@main.command()
@click.argument("models", nargs=-1, required=True, type=click.Path(dir_okay=False))
def check(models: Sequence[str]) -> None:
    """Validate MODELS (YAML files) without writing anything.

    Every problem is reported at once as `file:line: field: what is wrong (allowed: ...)`.
    Exit status 0 when all files are valid, 1 otherwise.
    """
    failed = 0
    for path in models:
        try:
            model = _load(path)
        except UsageProblem as exc:
            exc.show()
            failed += 1
            continue
        out.print(f"{path}: ok ({model.name}: {len(model.bodies)} bodies, {model.n_joints} joints, "
                  f"{len(model.actuated_joints)} actuated, {model.task.nodes} nodes, "
                  f"default formulation {model.formulation})")
    if failed:
        sys.exit(1)


def _targets(model: Any, formulation: str | None, name: str | None) -> list[tuple[str, str]]:
    """(formulation, folder name) pairs to build: ``both`` gives <name>_absolute and <name>_relative."""
    base = name or model.name
    if formulation == "both":
        return [("absolute", f"{base}_absolute"), ("relative", f"{base}_relative")]
    return [(formulation or model.formulation, base)]


def _build_all(model_path: str, formulation: str | None, out_dir: str, nodes: int | None,
               name: str | None, force: bool) -> list[Any]:
    from absgen.build import BuildError, build

    model = _load(model_path)
    if nodes is not None and nodes < 2:
        raise UsageProblem(f"--nodes: expected an integer >= 2, got {nodes}")
    reports = []
    for form, folder in _targets(model, formulation, name):
        with err.status(f"{folder}: starting") as status:
            def progress(stage: str, folder: str = folder) -> None:
                status.update(f"{folder} ({form}): {_STAGE_TEXT[stage]}")
            try:
                report = build(model, form, out_dir, nodes, folder, progress=progress, force=force)
            except BuildError as exc:
                err.print(f"[bold red]build failed:[/] {exc}")
                sys.exit(2)
        reports.append(report)
        _print_build(report)
    return reports


_STAGE_TEXT = {
    "derive": "deriving the dynamics and per-node kernels",
    "generate": "generating C and rendering templates",
    "compile": "compiling the C solver",
}


def _print_build(report: Any) -> None:
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in report.timings.items())
    state = "up to date (reused)" if report.reused else "built"
    kb = sum(report.sizes.values()) / 1024
    err.print(f"[green]{state}[/] {report.path} ({report.formulation}; {kb:.0f} KiB of sources; {stages})")


_FORMULATION = click.option("--formulation", "-f", type=click.Choice(FORMULATION_CHOICES),
                            help="Orientation coordinates (default: the model file's). "
                                 "'both' builds <name>_absolute and <name>_relative.")
_OUT = click.option("--out", "-o", "out_dir", default="generated", show_default=True,
                    type=click.Path(file_okay=False), help="Folder that receives <name>/.")
_NODES = click.option("--nodes", "-n", type=int, help="Collocation nodes (default: the model file's).")
_NAME = click.option("--name", help="Folder name and C prefix (default: the model's name).")
_FORCE = click.option("--force", is_flag=True, help="Rebuild even if the folder is up to date.")


@main.command("build")
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@_FORMULATION
@_OUT
@_NODES
@_NAME
@_FORCE
def build_command(model: str, formulation: str | None, out_dir: str, nodes: int | None,
                  name: str | None, force: bool) -> None:
    """Derive, generate and compile MODEL into OUT/<name>/.

    \b
    The folder holds the C sources, the public header <name>.h, layout.json, a CMakeLists.txt
    and the compiled Python module; load it with absgen.load("OUT/<name>"). A failed build
    leaves any previous OUT/<name>/ untouched; an unchanged model is not recompiled.
    """
    _build_all(model, formulation, out_dir, nodes, name, force)


def _parse_assignments(items: Iterable[str], what: str) -> dict[str, str]:
    parsed = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageProblem(f"{what} {item!r}: expected NAME=VALUE")
        parsed[key.strip()] = value.strip()
    return parsed


def _parse_params(items: Iterable[str]) -> dict[str, list[float]]:
    params = {}
    for key, value in _parse_assignments(items, "--param").items():
        try:
            params[key] = [float(v) for v in value.split(",")]
        except ValueError:
            raise UsageProblem(f"--param {key}: expected comma-separated numbers, got {value!r}") from None
    return params


def _parse_option(value: str) -> Any:
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


@main.command()
@click.argument("target", type=click.Path(exists=True))
@_FORMULATION
@_OUT
@_NODES
@_NAME
@click.option("--param", "-p", "params", multiple=True, metavar="NAME=V1,V2,...",
              help="Override a runtime parameter (h, q_init, v_init, q_final, v_final, effort_weight).")
@click.option("--option", "options", multiple=True, metavar="KEY=VALUE",
              help="An Ipopt option, e.g. --option tol=1e-10 --option max_iter=200.")
@click.option("--save", type=click.Path(dir_okay=False), help="Write the result (.npz); with 'both', "
              "the formulation is appended to the file name.")
@click.option("--seeds", type=click.IntRange(min=1), help="Multi-start: solve from K seeded random "
              "guesses (seeds 0..K-1) and keep the best; the success rate is printed.")
@click.option("--verbose", "-v", is_flag=True, help="Show Ipopt's iteration log.")
def solve(target: str, formulation: str | None, out_dir: str, nodes: int | None, name: str | None,
          params: Sequence[str], options: Sequence[str], save: str | None, seeds: int | None,
          verbose: bool) -> None:
    """Solve TARGET: a generated folder, or a model file (built first if needed).

    \b
    Examples:
      absgen solve examples/pendulum4.yaml --formulation both
      absgen solve generated/pendulum4 --param h=0.04 --option max_iter=500 --save swing.npz
    """
    from absgen.runtime import load

    if Path(target).is_dir():
        folders = [Path(target)]
    else:
        folders = [r.path for r in _build_all(target, formulation, out_dir, nodes, name, False)]
    parsed_params = _parse_params(params)
    ipopt = {k: _parse_option(v) for k, v in _parse_assignments(options, "--option").items()}
    if verbose:
        ipopt.setdefault("print_level", 5)
    results = []
    for folder in folders:
        solver = load(folder)
        with err.status(f"solving {folder.name} ({solver.formulation})"):
            try:
                res = _solve_one(solver, parsed_params, ipopt, seeds)
            except (KeyError, ValueError, TypeError) as exc:
                raise UsageProblem(str(exc).strip("'\"")) from None
        results.append((solver, res))
        if solver.layout.get("contacts"):
            from absgen.consistency import consistency, format_report

            err.print(f"consistency of {folder.name}:\n{format_report(consistency(res))}", markup=False)
        if save:
            path = Path(save) if len(folders) == 1 else Path(save).with_stem(f"{Path(save).stem}_{solver.formulation}")
            res.save(path)
            err.print(f"saved {path}")
    _print_results(results)
    if not all(res.success for _, res in results):
        sys.exit(3)


def _solve_one(solver: Any, params: dict[str, Any], options: dict[str, Any], seeds: int | None) -> Any:
    """One solve from the straight-line guess, or the best of ``seeds`` random starts."""
    if not seeds:
        return solver.solve(params=params, options=options)
    ranked = solver.solve_many(range(seeds), params=params, options=options)
    wins = sum(r.success for r in ranked)
    err.print(f"{solver.name}: {wins}/{seeds} starts succeeded; best seed {ranked[0].seed}")
    return ranked[0]


def _print_results(results: list[tuple[Any, Any]]) -> None:
    table = Table(title="solve results")
    table.add_column("")
    for solver, _ in results:
        table.add_column(f"{solver.name} ({solver.formulation})", justify="right")
    rows = [
        ("status", lambda s, r: r.status_name),
        ("objective", lambda s, r: f"{r.objective:.6g}"),
        ("iterations", lambda s, r: str(r.iterations)),
        ("solve time", lambda s, r: f"{1e3 * r.solve_time:.1f} ms"),
        ("time per iteration", lambda s, r: f"{1e3 * r.solve_time / max(r.iterations, 1):.2f} ms"),
        ("function evaluations", lambda s, r: f"{100 * r.eval_time / max(r.solve_time, 1e-12):.0f} % of solve"),
        ("max violation", lambda s, r: f"{r.constr_viol:.1e}"),
        ("variables / constraints", lambda s, r: f"{s.layout['n_x']} / {s.layout['n_g']}"),
        ("Jacobian / Hessian nnz", lambda s, r: f"{s.layout['nnz_jac']} / {s.layout['nnz_hess_distinct']}"),
        ("final joint angles", lambda s, r: _final_joint_angles(s, r)),
    ]
    for label, cell in rows:
        table.add_row(label, *[cell(s, r) for s, r in results])
    out.print(table)


def _final_joint_angles(solver: Any, res: Any) -> str:
    return ", ".join(f"{v:.3f}" for v in res.joint_angles[-1])


@main.command()
def schema() -> None:
    """Print the JSON Schema of the model file format (for editors and validators)."""
    from absgen.model import schema as model_schema

    out.print_json(json.dumps(model_schema()))


def _register_compare() -> None:
    """`absgen compare` lives with the analysis stage; it imports matplotlib only when run."""
    from absgen.analysis.command import compare

    main.add_command(compare)


_register_compare()


if __name__ == "__main__":
    main()
