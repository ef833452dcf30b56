"""The ``absgen`` command line: check, build, solve, sweep, plot, view, export, schema, urdf (and compare, see analysis).

User mistakes (a bad model file, folder, parameter, option or output path) end with a message
and exit status 1, never a traceback; a failed compilation ends with exit status 2, a solve that
did not converge with 3. The commands live in this package's build, solve, refine,
sweep, plot, view, export, urdf and compare modules; what they share is in common.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence

import click

from absgen._version import __version__
from absgen.cli.build import build_command
from absgen.cli.common import (
    EXIT_USER,
    AbsgenGroup,
    UsageProblem,
    err,
    load_model_file,
    out,
)
from absgen.cli.export import export_command
from absgen.cli.plot import plot
from absgen.cli.solve import solve
from absgen.cli.sweep import sweep_command
from absgen.cli.urdf import urdf_command
from absgen.cli.view import view_command


@click.group(cls=AbsgenGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="absgen")
def main() -> None:
    """Generate fast C trajectory-optimisation solvers from a YAML robot model.

    \b
    Typical use:
      absgen check  examples/pendulum4.yaml            validate the model file
      absgen build  examples/pendulum4.yaml            derive, generate, compile
      absgen solve  examples/pendulum4.yaml --formulation both
      absgen solve  generated/pendulum4 --param q_final=3.1416,0,0,0 --save swing.npz
      absgen sweep  generated/pendulum4 --param 'q_final[0]=2.6:3.4:0.2' --seeds 4 -j 2
      absgen plot   swing.npz --solver generated/pendulum4 --animate swing.gif
      absgen view   swing.npz --model examples/pendulum4.yaml --html swing.html
      absgen export swing.npz --solver generated/pendulum4 --rate 100 --out swing.csv

    The model format is in docs/model-format.md; `absgen schema` prints its JSON Schema.
    Exit status: 0 ok, 1 user error, 2 build failed, 3 a solve did not converge.
    """


@main.command()
@click.argument("models", nargs=-1, required=True, type=click.Path(dir_okay=False))
def check(models: Sequence[str]) -> None:
    """Validate MODELS (YAML files) without writing anything.

    Every problem is reported at once as `file:line: field: what is wrong (allowed: ...)`.
    A valid file may still get warnings, `file:line: field: warning: ...` (a contact below the
    ground at the initial pose, a floating base with gravity and no contact, angles that look
    like degrees, a straight-line start near an Euler singularity); they do not change the
    exit status.

    Exit status 0 when all files are valid, 1 otherwise.
    """
    from absgen.model.loader import locate
    from absgen.physics.pose_warnings import model_warnings

    failed = 0
    for path in models:
        try:
            model = load_model_file(path)
        except UsageProblem as exc:
            exc.show()
            failed += 1
            continue
        out.print(f"{path}: ok ({model.name}: {len(model.bodies)} bodies, {model.n_joints} joints, "
                  f"{sum(len(j.coordinate_torque_limits) for j in model.joints)} actuated coordinates, "
                  f"{model.task.nodes} nodes, "
                  f"default formulation {model.formulation})", markup=False)
        sys.stdout.flush()  # the ok line before the warnings when both streams go to one place
        for warning in locate(model_warnings(model), path):
            err.print(str(warning), markup=False)
    if failed:
        sys.exit(EXIT_USER)


@main.command()
def schema() -> None:
    """Print the JSON Schema of the model file format (for editors and validators). Exit status 0."""
    from absgen.model import schema as model_schema

    out.print_json(json.dumps(model_schema()))


main.add_command(build_command)
main.add_command(solve)
main.add_command(plot)
main.add_command(export_command)
main.add_command(sweep_command)
main.add_command(urdf_command)
main.add_command(view_command)


def _register_compare() -> None:
    """`absgen compare` lives with the analysis stage; it imports matplotlib only when run."""
    from absgen.cli.compare import compare

    main.add_command(compare)


_register_compare()


if __name__ == "__main__":
    main()
