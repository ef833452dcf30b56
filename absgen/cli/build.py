"""``absgen build`` and the build step ``absgen solve MODEL.yaml`` runs first.

Every way a build can fail on the user's input ends in a UsageProblem (exit status 1): a bad
model file, a bad --name, a model or --nodes too big for this machine (ModelError from the
size limits), an --out that cannot be written. A failed compilation exits with status 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click
from rich.markup import escape

from absgen.cli.common import UsageProblem, build_errors, err, load_model_file, refuse_inputs_as_outputs
from absgen.model.types import PAIR, formulations_for
from absgen.nlp.schemes import SCHEMES

FORMULATION_CHOICES = ("absolute", "relative", "maximal", "both", "all")

FORMULATION = click.option("--formulation", "-f", type=click.Choice(FORMULATION_CHOICES),
                           help="Orientation coordinates (default: the model file's). "
                                "'both' builds <name>_absolute and <name>_relative; 'maximal' (3D "
                                "models only: docs/architecture.md, \"Maximal coordinates\") gives "
                                "every body a position and a quaternion; 'all' builds every "
                                "formulation the model can take (<name>_<formulation>: three in 3D, "
                                "the two of 'both' in the plane).")
SEVERAL = ("both", "all")
"""--formulation values that build more than one folder."""
OUT = click.option("--out", "-o", "out_dir", default="generated", show_default=True,
                   type=click.Path(file_okay=False), help="Folder that receives <name>/.")
NODES = click.option("--nodes", "-n", type=int, help="Collocation nodes (default: the model file's).")
SCHEME = click.option("--scheme", type=click.Choice(tuple(SCHEMES)),
                      help="Collocation scheme (default: the model file's task.collocation, else "
                           "implicit_euler); --nodes still counts mesh nodes.")
NAME = click.option("--name", help="Folder name and C prefix (default: the model's name).")
FORCE = click.option("--force", is_flag=True, help="Rebuild even if the folder is up to date.")
BUNDLE = click.option("--bundle", is_flag=True,
                      help="Copy Ipopt and the libraries it links (from the casadi wheel) into the "
                           "folder, with their licences, so it runs on a machine without casadi "
                           "(numpy and cffi only; Linux). See docs/c-api.md on METIS's licence.")

_STAGE_TEXT = {
    "derive": "deriving the dynamics and per-node kernels",
    "generate": "generating C and rendering templates",
    "compile": "compiling the C solver",
}


def checked_name(name: str | None) -> str | None:
    """``--name`` as given when it is a valid C/Python identifier per the model's name rule."""
    if name is None:
        return None
    from absgen.model.names import check_name

    try:
        return check_name(name, "--name")
    except ValueError as exc:
        raise UsageProblem(str(exc)) from None


def targets(model: Any, formulation: str | None, name: str | None) -> list[tuple[str, str]]:
    """(formulation, folder name) pairs to build: ``both`` gives <name>_absolute and <name>_relative,
    ``all`` one <name>_<formulation> per formulation the model's dimension allows."""
    base = name or model.name
    if formulation in SEVERAL:
        forms = PAIR if formulation == "both" else formulations_for(model.dimension)
        return [(form, f"{base}_{form}") for form in forms]
    return [(formulation or model.formulation, base)]


def build_all(model_path: str, formulation: str | None, out_dir: str, nodes: int | None,
              name: str | None, force: bool, quiet: bool = False, bundle: bool = False,
              scheme: str | None = None) -> list[Any]:
    """Build every target of ``model_path``; a report per target, printed as it finishes."""
    name = checked_name(name)
    model = load_model_file(model_path)
    if nodes is not None and nodes < 2:
        raise UsageProblem(f"--nodes: expected an integer >= 2, got {nodes}")
    if formulation == "maximal" and model.dimension != 3:
        raise UsageProblem(f"--formulation maximal: {model_path} is a planar model (dimension "
                           f"{model.dimension}); maximal coordinates are written for 3D models: use "
                           "absolute or relative, or write the model with dimension: 3")
    reports = []
    for form, folder in targets(model, formulation, name):
        refuse_inputs_as_outputs({}, {"MODEL": model_path}, folders={"--out": Path(out_dir) / folder})
        reports.append(_build_one(model, form, out_dir, nodes, folder, force, quiet, bundle, scheme))
        if not quiet:
            print_build(reports[-1])
    return reports


def _build_one(model: Any, form: str, out_dir: str, nodes: int | None, folder: str, force: bool,
               quiet: bool, bundle: bool = False, scheme: str | None = None) -> Any:
    """One build with a live stage line; user errors become UsageProblem, compiler errors exit 2."""
    from absgen.build.pipeline import build

    with err.status(f"{folder}: starting") as status:
        def progress(stage: str) -> None:
            if not quiet:
                status.update(f"{folder} ({form}): {_STAGE_TEXT.get(stage, stage)}")
        try:
            with build_errors(folder):
                return build(model, form, out_dir, nodes, folder, progress=progress, force=force,
                             bundle=bundle, scheme=scheme)
        except ValueError as exc:
            raise UsageProblem(str(exc)) from None
        except OSError as exc:
            where = exc.filename or out_dir
            raise UsageProblem(f"--out {out_dir}: cannot write {where}: {exc.strerror or exc}") from None


def print_build(report: Any) -> None:
    """One line per build: built or reused, where, sizes, stage times, and what it replaced."""
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in report.timings.items())
    state = "up to date (reused)" if report.reused else "built"
    kb = sum(report.sizes.values()) / 1024
    err.print(f"[green]{state}[/] {escape(str(report.path))} ({report.formulation}; {kb:.0f} KiB of "
              f"sources; {stages})")
    replaced = getattr(report, "replaced", None)
    if replaced:
        err.print(f"[yellow]replaced[/] the {escape(replaced)} build in {escape(str(report.path))} "
                  f"with the {report.formulation} one", highlight=False)


@click.command("build")
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@FORMULATION
@OUT
@NODES
@SCHEME
@NAME
@FORCE
@BUNDLE
def build_command(model: str, formulation: str | None, out_dir: str, nodes: int | None,
                  scheme: str | None, name: str | None, force: bool, bundle: bool) -> None:
    """Derive, generate and compile MODEL into OUT/<name>/.

    \b
    The folder holds the C sources, the public header <name>.h, layout.json, a CMakeLists.txt
    and the compiled Python module; load it with absgen.load("OUT/<name>"). A failed build
    leaves any previous OUT/<name>/ untouched; an unchanged model is not recompiled.

    \b
    Exit status: 0 ok, 1 user error (bad model file, --name, --nodes or --out; nothing
    written), 2 the C compilation failed (the previous folder, if any, is untouched).
    """
    build_all(model, formulation, out_dir, nodes, name, force, bundle=bundle, scheme=scheme)

