"""``absgen check`` warns, with file and line, about valid models that probably mean something else
(absgen/physics/pose_warnings.py): a contact below the ground at the initial pose, a floating
base with gravity and no contact, angles that look like degrees, and a straight-line start that
passes near an Euler singularity. The examples get none of them."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner
from ruamel.yaml import YAML

from absgen.cli.main import main
from absgen.model import load_model
from absgen.physics.pose_warnings import model_warnings

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _edited(tmp_path: Path, example: str, edit) -> Path:
    """A copy of an example with ``edit`` applied to its YAML tree (comments and lines kept)."""
    yaml = YAML()
    data = yaml.load((EXAMPLES / example).read_text())
    edit(data)
    path = tmp_path / example
    with path.open("w") as f:
        yaml.dump(data, f)
    return path


def _check(path: Path) -> tuple[int, list[str]]:
    result = CliRunner().invoke(main, ["check", str(path)], catch_exceptions=False)
    lines = [line for line in result.output.splitlines() if "warning:" in line]
    return result.exit_code, lines


def _line_of(path: Path, text: str) -> int:
    """1-based line of the first line of ``path`` containing ``text``."""
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if text in line)


@pytest.mark.parametrize("example", sorted(p.name for p in EXAMPLES.glob("*.yaml") if p.stem != "bad"))
def test_the_examples_get_no_warning(example: str) -> None:
    assert model_warnings(load_model(EXAMPLES / example)) == []


def test_a_contact_below_the_ground_at_the_initial_pose(tmp_path: Path) -> None:
    # the monoped's leg is 0.5 m long under the trunk: 0.3 m up puts the foot 0.2 m below
    path = _edited(tmp_path, "monoped3d.yaml", lambda d: d["task"]["initial"]["q"].__setitem__(2, 0.3))
    status, lines = _check(path)
    assert status == 0
    assert len(lines) == 1
    assert lines[0].startswith(f"{path}:{_line_of(path, '    q: [')}: task.initial.q: warning:")
    assert "contact 'foot'" in lines[0] and "0.2 m below the ground" in lines[0]


def test_a_floating_base_with_gravity_and_no_contact(tmp_path: Path) -> None:
    def edit(d):
        del d["contacts"]
        d["task"]["objective"]["penalty"] = 0.0

    path = _edited(tmp_path, "monoped3d.yaml", edit)
    status, lines = _check(path)
    assert status == 0
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{path}:{_line_of(path, 'base: {type: floating')}: joints.base: warning:")
    assert "no contacts" in lines[0] and "gravity: 0" in lines[0]
    # without gravity a free-floating base is a meaningful model
    path = _edited(tmp_path, "monoped3d.yaml", lambda d: (edit(d), d.__setitem__("gravity", 0.0)))
    assert _check(path) == (0, [])


def test_angles_that_look_like_degrees(tmp_path: Path) -> None:
    def edit(d):
        d["task"]["final"]["q"][0] = 180
        d["joints"]["elbow"]["range"] = [-90, 90]

    path = _edited(tmp_path, "pendulum2.yaml", edit)
    status, lines = _check(path)
    assert status == 0
    assert len(lines) == 2, lines
    range_line, final_line = lines
    assert range_line.startswith(f"{path}:{_line_of(path, 'range:')}: joints.elbow.range: warning:")
    assert "90 deg is 1.571 rad" in range_line
    assert re.match(rf"{re.escape(str(path))}:\d+: task\.final\.q\[0\]: warning: shoulder = 180 looks like degrees",
                    final_line)


def test_a_base_x_of_ten_metres_is_no_angle(tmp_path: Path) -> None:
    # translations are metres: a long way to go is no sign of degrees
    path = _edited(tmp_path, "monoped3d.yaml", lambda d: d["task"]["initial"]["q"].__setitem__(0, 10.0))
    assert _check(path) == (0, [])


def test_a_straight_line_start_near_the_euler_singularity(tmp_path: Path) -> None:
    # the final posture abducts the hip by 1.4 rad: the thigh and shank pass world roll 1.3 (their
    # default roll_limit) on the straight line from the level start
    def edit(d):
        d["task"]["final"]["q"] = [0, 0, 1.0, 0.2, 0, 0, 1.4, 0, 0]

    path = _edited(tmp_path, "monoped3d.yaml", edit)
    status, lines = _check(path)
    assert status == 0
    assert len(lines) == 2, lines
    for line, body in zip(lines, ("thigh", "shank")):
        assert line.startswith(f"{path}:{_line_of(path, 'final:') + 1}: task.final.q: warning:")
        assert f"body {body!r} to world roll +1.3" in line and "beyond its roll_limit 1.3 rad" in line
    # a body without a roll limit is reported near the singularity itself, not before
    def unlimited(d):
        edit(d)
        for body in ("thigh", "shank"):
            d["bodies"][body]["roll_limit"] = None

    path = _edited(tmp_path, "monoped3d.yaml", unlimited)
    assert _check(path) == (0, [])
    path = _edited(tmp_path, "monoped3d.yaml",
                   lambda d: (unlimited(d), d["task"]["final"]["q"].__setitem__(6, 1.55)))
    status, lines = _check(path)
    assert len(lines) == 2 and all("|cos roll| < 0.1" in line for line in lines)
