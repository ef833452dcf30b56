"""``absgen plot``: the trajectories of a saved result as a PNG, and optionally a GIF."""

from __future__ import annotations

from pathlib import Path

import click

from absgen.cli.common import (
    UsageProblem,
    check_writable_file,
    err,
    error_text,
    load_model_file,
    load_result_file,
    load_solver_folder,
    recorded_model,
    refuse_inputs_as_outputs,
    refuse_unnamed_overwrite,
    replaced_or_wrote,
    require_matplotlib,
    write_all_atomically,
)


@click.command()
@click.argument("result_file", metavar="RESULT.npz", type=click.Path(dir_okay=False))
@click.option("--out", "-o", "png", type=click.Path(dir_okay=False), metavar="FILE.png",
              help="Where the trajectories go (default: RESULT.png beside the result, written only "
                   "when neither --animate nor --filmstrip is given, and never over an existing "
                   "file: name it with --out to replace it).")
@click.option("--animate", "gif", type=click.Path(dir_okay=False), metavar="FILE.gif",
              help="Also write an animated stick figure (needs the body geometry: --solver, --model, "
                   "or the model file RESULT records).")
@click.option("--filmstrip", "strip", type=click.Path(dir_okay=False), metavar="FILE.png",
              help="Also write a still of several poses overlaid, the earliest faintest (needs "
                   "the body geometry, as --animate).")
@click.option("--solver", type=click.Path(exists=True, file_okay=False), metavar="DIR",
              help="The generated folder that solved RESULT: its compiled kinematics place the bodies.")
@click.option("--model", type=click.Path(exists=True, dir_okay=False), metavar="MODEL.yaml",
              help="The model file of RESULT instead of --solver: bodies from the model, and a "
                   "floating trunk drawn through its centre of mass.")
def plot(result_file: str, png: str | None, gif: str | None, strip: str | None,
         solver: str | None, model: str | None) -> None:
    """Plot a result saved by `absgen solve --save`: angles, base, torques, contact forces.

    Spatial (3D) models are drawn in 3D axes: bodies, the ground plane and, with --model, the
    feet and their contact-force arrows. A legged robot's legs are told apart: left warm, right
    cool, front solid, hind dashed, with a legend.

    Writes what is asked: --animate and --filmstrip write only their files (add --out for the
    trajectories too). A file is replaced only when it is named (the message says "replaced");
    the default RESULT.png is never written over an existing file.

    \b
    Examples:
      absgen solve generated/pendulum4 --save swing.npz
      absgen plot swing.npz                                   writes swing.png (if absent)
      absgen plot swing.npz --solver generated/pendulum4 --animate swing.gif
      absgen plot hop.npz --model examples/monoped2d.yaml --animate hop.gif
      absgen plot hop.npz --model examples/monoped2d.yaml --filmstrip hop_poses.png

    \b
    Needs matplotlib: pip install 'absgen[plot]' (in a source checkout: pip install '.[plot]').
    Exit status: 0 ok, 1 user error (bad or missing file, folder or option; nothing written).
    """
    require_matplotlib("absgen plot draws")
    if solver and model:
        raise UsageProblem("--solver and --model both give the body geometry; give one of them")
    want_png = png is not None or not (gif or strip)
    png_path = check_writable_file(png or Path(result_file).with_suffix(".png"), "--out") if want_png else None
    if want_png and png is None:
        refuse_unnamed_overwrite(png_path, "--out", "RESULT.png")
    gif_path = check_writable_file(gif, "--animate") if gif else None
    strip_path = check_writable_file(strip, "--filmstrip") if strip else None
    refuse_inputs_as_outputs({"--out": png_path, "--animate": gif_path, "--filmstrip": strip_path},
                             {"RESULT": result_file, "--solver": solver, "--model": model},
                             defaults=None if png is not None else {"--out": "RESULT.png"})
    result = load_result_file(result_file, "RESULT")
    if (gif_path is not None or strip_path is not None) and not (solver or model):
        option = "--animate" if gif_path is not None else "--filmstrip"
        model, recorded = recorded_model(result, result_file, option, " or --solver DIR")
    else:
        recorded = None
    from absgen.view import plot as plots

    try:
        handle = load_solver_folder(solver) if solver else None
        if handle is not None:
            result.attach(handle)  # its joint-space maps: joint angles rather than world angles
        writes = [(png_path, lambda tmp: plots.plot_result(result, tmp), "--out")] if png_path else []
        if gif_path is not None or strip_path is not None:
            source = (handle if handle is not None else recorded if recorded is not None
                      else _model_for(model or "", result))
            motion = plots.stick_motion(result, source)
        if gif_path is not None:
            writes.append((gif_path, lambda tmp: plots.write_gif([motion], tmp), "--animate"))
        if strip_path is not None:
            writes.append((strip_path, lambda tmp: plots.filmstrip_figure([motion]).savefig(
                tmp, dpi=100, format="png"), "--filmstrip"))
        existed = {p for p, _, _ in writes if p.exists()}
        write_all_atomically(writes)  # all or none: a refusal half-way leaves no file behind
    except (KeyError, ValueError) as exc:
        raise UsageProblem(f"{result_file}: {error_text(exc)}") from None
    err.print(replaced_or_wrote([p for p, _, _ in writes], existed), markup=False)


def _model_for(path: str, result: object) -> object:
    """The model of ``path``, which must be the one ``result`` was solved for."""
    model = load_model_file(path)
    solved = getattr(result, "layout", {}).get("model")
    if solved and model.name != solved:
        raise UsageProblem(f"--model {path}: is model {model.name!r}, but the result was solved "
                           f"for {solved!r}")
    return model
