"""``absgen view``: a saved result as an interactive 3D motion in the browser (Meshcat)."""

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
    recorded_model,
    refuse_inputs_as_outputs,
    write_atomically,
)


@click.command("view")
@click.argument("result_file", metavar="RESULT.npz", type=click.Path(dir_okay=False))
@click.option("--model", "model_file", type=click.Path(dir_okay=False), metavar="MODEL.yaml",
              help="The model file RESULT was solved for: it gives the bodies' shapes, the feet and "
                   "(for a URDF robot) the meshes. Default: the file `absgen solve MODEL.yaml --save` "
                   "recorded in RESULT, if it still describes the same robot.")
@click.option("--html", "html_file", type=click.Path(dir_okay=False), metavar="FILE.html",
              help="Write one self-contained page there (every script inlined: opens offline, no "
                   "server) instead of opening a browser.")
@click.option("--force", is_flag=True, help="Replace FILE.html if it exists (otherwise refused).")
@click.option("--no-meshes", is_flag=True,
              help="Draw a URDF robot's links as cylinders between its joints, as for any model, "
                   "instead of its visual meshes (a smaller page).")
def view_command(result_file: str, model_file: str | None, html_file: str | None, force: bool,
                 no_meshes: bool) -> None:
    """Show a result saved by `absgen solve --save` as a 3D motion in the web browser.

    Every body is drawn as the model's shape (a cylinder from its joint to its tip, as thick as
    its inertia says; a URDF robot's own meshes), with the joints, the feet, their contact
    forces as arrows (an arrow of one body weight m·g₀ is a quarter of the motion's box), the
    ground, a time slider with play/pause at real time (space bar too), and a camera you rotate
    (drag), pan (right-drag) and zoom (wheel). Planar models show in the same viewer, in their
    x-z plane. Between nodes the motion follows the cubic through both nodes' q and q̇.

    \b
    Examples:
      absgen solve examples/quadruped3d.yaml --save drop.npz
      absgen view drop.npz                                                   opens a browser
      absgen view drop.npz --html drop.html
      absgen view old.npz --model examples/quadruped3d.yaml --html old.html  solved from a folder
      absgen view hop.npz --model examples/monoped2d.yaml --html hop.html --force

    \b
    The page takes options after '?': drop.html?t=0.4 opens paused at t = 0.4 s.
    Needs meshcat: pip install 'absgen[view]' (in a source checkout: pip install '.[view]').
    Exit status: 0 ok, 1 user error (bad or missing file or option, FILE.html exists without
    --force; nothing written).
    """
    try:
        from absgen.view import browser
        browser.viewer_script()
    except ImportError:
        raise UsageProblem("absgen view draws with meshcat, which is not installed: "
                           "pip install 'absgen[view]' (in a source checkout: pip install '.[view]')") from None
    target = None
    if html_file is not None:
        target = check_writable_file(html_file, "--html")
        if target.exists() and not force:
            raise UsageProblem(f"--html {target}: exists; pass --force to replace it, or give another file")
    result = load_result_file(result_file, "RESULT")
    if model_file is None:
        model_file, model = recorded_model(result, result_file, "absgen view")
    else:
        model = load_model_file(model_file)
    if target is not None:
        refuse_inputs_as_outputs({"--html": target}, {"RESULT": result_file, "--model": model_file})
    try:
        shown = browser.view_result(result, model, meshes=not no_meshes, open_browser=False)
    except (KeyError, ValueError) as exc:
        raise UsageProblem(f"{result_file}: {error_text(exc)}") from None
    for problem in shown.info.get("visual_problems", []):
        err.print(f"warning: {problem}; that body is drawn as a cylinder", markup=False)
    if target is not None:
        write_atomically(target, lambda tmp: Path(tmp).write_text(shown.html, encoding="utf-8"), "--html")
        err.print(f"wrote {target} ({len(shown.html.encode()) / 1e6:.1f} MB; open it in any browser)", markup=False)
        return
    page = shown.open()
    if shown.opened:
        err.print(f"opened {page} in the browser (it stays there; --html FILE keeps a copy where you want it)",
                  markup=False)
    else:
        err.print(f"no web browser to open here (no display?); the page is {page}: copy it to a machine "
                  "with one, or write it where you want with --html FILE", markup=False)
