"""Tests for the model file format: loading, defaults, ordering, errors and the JSON Schema."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
from ruamel.yaml import YAML

from absgen.model import (
    WORLD,
    Model,
    ModelError,
    ModelProblem,
    chain_model,
    chain_yaml,
    load_model,
    parse_model,
    schema,
)

ROOT = Path(__file__).resolve().parents[1]
BAD = ROOT / "tests" / "models" / "bad"
EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.yaml") if p.name != "bad.yaml")  # bad.yaml: a demo of errors

# file stem -> (expected line, substring of the problem incl. its field path, number of problems)
BAD_CASES: dict[str, tuple[int | None, str, int]] = {
    "negative_mass": (7, "bodies.thigh.mass: expected a number > 0, got -1.0", 1),
    "unknown_field": (10, "bodies.shank.mas: unknown field 'mas' (allowed: mass, length, com, inertia)", 2),
    "unknown_parent": (17, "joints.knee.parent: unknown body 'thig' (allowed: world, thigh, shank)", 1),
    "two_parents": (21, "joints.ankle.child: body 'shank' is already the child of joint 'knee'", 1),
    "cycle": (13, "joints.hip: joints hip, knee form a cycle: thigh -> shank -> thigh", 1),
    "wrong_q_length": (18, "task.initial.q: expected 4 values (one per joint: j1, j2, j3, j4), got 3", 1),
    "range_order": (19, "joints.knee.range: expected [lower, upper] with lower < upper, got [1.5, -1.5]", 1),
    "nodes_one": (20, "task.nodes: expected an integer >= 2, got 1", 1),
    "non_numeric_length": (11, "bodies.shank.length: expected a number, got 'half a metre'", 1),
    "bad_syntax": (23, "invalid YAML: expected ',' or ']'", 1),
    "bad_name": (2, "name: expected a name of ASCII letters and digits", 1),
    "keyword_name": (2, "got 'double' (a C or Python keyword)", 1),
    "bad_formulation": (4, "formulation: unknown value 'polar' (allowed: absolute, relative, maximal)", 1),
    "missing_task": (None, "task: missing required field 'task'", 1),
    "dimension3": (6, "bodies.thigh: a 3D body needs its inertia: give inertia: [Ixx, Iyy, Izz]", 2),
    "zero_time_step": (21, "task.time_step: expected a number >= 1e-06, got 0 (allowed: >= 1e-06 and <= 10)", 1),
    "negative_torque_limit": (16, "joints.hip.torque_limit: expected a number > 0, got -5", 1),
    "unattached_body": (9, "bodies.shank: body 'shank' is not attached", 1),
    "yes_for_boolean": (19, "joints.knee.actuated: expected true or false, got 'yes'", 1),
    "point_3d": (9, "bodies.thigh.com: expected 2 values [x, z], got 3", 1),
    "duplicate_key": (12, "invalid YAML: found duplicate key \"mass\"", 1),
    "world_as_child": (21, "joints.knee.child: the world cannot be a child (allowed: thigh, shank)", 1),
    "final_q_outside_range": (24, "task.final.q[0]: 3.14159 is outside the range of joint 'hip'", 1),
    # floating base, contacts and the richer task
    "floating_not_at_world": (12, "joints.base.parent: a floating joint must have parent 'world'", 1),
    "actuated_floating": (10, "joints.base.actuated: a floating joint is never actuated", 1),
    "two_floating": (14, "joints.lid.type: a second floating joint (the first is 'base')", 1),
    "floating_torque_limit": (10, "joints.base.torque_limit: 'torque_limit' is not allowed on a floating joint", 1),
    "floating_parent_point": (10, "joints.base.parent_point: 'parent_point' is not allowed on a floating joint", 1),
    "floating_range_unknown_coordinate": (16, "joints.base.range.y: unknown field 'y' (allowed: x, z, pitch)", 1),
    "floating_range_order": (16, "joints.base.range.z: expected [lower, upper] with lower < upper, got [0.6, 0.3]", 1),
    "floating_q_outside_range": (19, "task.initial.q[1]: 0.5 is outside the range of coordinate 'base.z' (allowed: 0.55 to .inf)", 1),
    "floating_not_root": (14, "joints.pivot.parent: the floating joint 'base' must be the only joint on the world", 1),
    "max_speed_without_torque_limit": (11, "joints.hip.max_speed: max_speed needs a finite torque_limit", 1),
    "contact_unknown_body": (14, "contacts.foot.body: unknown body 'shin' (allowed: body, thigh, shank)", 1),
    "negative_friction": (14, "contacts.foot.friction: expected a number >= 0, got -0.5", 1),
    "distance_without_floating": (14, "task.distance: needs a floating base", 1),
    "distance_unreachable": (18, "task.distance: the fixed final base.x (1) is less than 2.0 beyond", 1),
    "bad_time_scaling": (18, "task.time_scaling: expected [lower, upper] with 0 < lower <= 1 <= upper, got [1.2, 0.8]", 1),
    "unknown_boundary_word": (19, "task.final.v: unknown word 'stop' (allowed: rest, free, or a list", 1),
    "boundary_entry_typo": (18, "task.initial.q[3]: unknown word 'fre' (allowed: a number or free)", 1),
    "rest_for_q": (18, "task.initial.q: unknown word 'rest' (allowed: free, or a list", 1),
    "floating_state_length": (18, "task.initial.q: expected 5 values (one per coordinate: base.x, base.z, base.pitch, hip, knee), got 3", 1),
    "final_q_missing": (19, "task.final.q: missing required field 'q' (required unless task.distance is given)", 1),
}

MINIMAL = """\
name: leg
dimension: 2
formulation: relative
bodies:
  thigh: {mass: 2.0, length: 0.4}
  shank: {mass: 1.5, length: 0.6, inertia: 0.1}
joints:
  hip: {parent: world, child: thigh}
  knee: {parent: thigh, child: shank}
task:
  nodes: 10
  time_step: 0.1
  initial: {q: [0, 0]}
  final: {q: [1, 2], v: [3, 4]}
"""

HOPPER = """\
name: hopper
dimension: 2
formulation: relative
bodies:
  body: {mass: 5.0, length: 0.3}
  thigh: {mass: 0.6, length: 0.25}
  shank: {mass: 0.4, length: 0.25}
joints:
  base: {type: floating, parent: world, child: body}
  hip: {parent: body, child: thigh, parent_point: [0, 0], range: [-1.6, 1.6]}
  knee: {parent: thigh, child: shank}
contacts:
  foot: {body: shank}
task:
  nodes: 10
  time_step: 0.1
  torque_limit: 20
  distance: 1.0
  initial: {q: [0, 0.5, 0, 0.4, -0.8]}
  final: {v: free}
"""

SEVERAL_MISTAKES = """\
name: leg
dimension: 2
formulation: relative
bodies:
  thigh: {mass: -2.0, length: 0.4}
  shank: {mass: 1.5, length: 0.6}
joints:
  hip: {parent: world, child: thigh, torque_limt: 5}
  knee: {parent: thig, child: shank}
task:
  nodes: 1
  time_step: 0.1
  initial: {q: [0, 0, 0]}
  final: {q: [1, 2]}
"""


def _problems(text: str) -> tuple[ModelProblem, ...]:
    with pytest.raises(ModelError) as info:
        parse_model(text, source="test.yaml")
    return info.value.problems


# --------------------------------------------------------------------------------------------
# Bad files


def test_every_bad_file_has_an_expected_error() -> None:
    assert {p.stem for p in BAD.glob("*.yaml")} == set(BAD_CASES)


@pytest.mark.parametrize("stem", sorted(BAD_CASES))
def test_bad_file_reports_its_mistake(stem: str) -> None:
    line, expected, count = BAD_CASES[stem]
    path = BAD / f"{stem}.yaml"
    with pytest.raises(ModelError) as info:
        load_model(path)
    problems = info.value.problems
    matching = [p for p in problems if expected in str(p)]
    assert matching, f"no problem contains {expected!r}:\n{info.value}"
    assert matching[0].line == line
    assert matching[0].file == str(path)
    assert len(problems) == count, str(info.value)


def test_several_mistakes_are_reported_at_once() -> None:
    found = {(p.line, p.path) for p in _problems(SEVERAL_MISTAKES)}
    assert found == {
        (5, "bodies.thigh.mass"),
        (8, "joints.hip.torque_limt"),
        (9, "joints.knee.parent"),
        (11, "task.nodes"),
        (13, "task.initial.q"),
    }


def test_error_text_is_one_problem_per_line() -> None:
    error = ModelError([ModelProblem("model.yaml", 42, "bodies.thigh.mass", "expected > 0, got -1.0"),
                        ModelProblem("model.yaml", None, "task", "missing")])
    assert str(error) == "model.yaml:42: bodies.thigh.mass: expected > 0, got -1.0\nmodel.yaml: task: missing"


@pytest.mark.parametrize("text, expected", [
    ("", "expected a mapping, got nothing (null)"),
    ("- 1\n- 2\n", "expected a mapping"),
    (MINIMAL.replace("mass: 2.0", "mass: .nan"), "bodies.thigh.mass: expected a finite number, got .nan"),
    (MINIMAL.replace("thigh: {", "world: {").replace("child: thigh", "child: world"),
     "bodies.world: the name 'world' is reserved"),
])
def test_other_mistakes(text: str, expected: str) -> None:
    assert any(expected in str(p) for p in _problems(text))


# --------------------------------------------------------------------------------------------
# Names (absgen.model.names: one rule for every name that becomes a C or Python identifier)

BAD_NAMES = ["acro__bot", "acro_", "_acro", "1bad", "a b", "../escape", ".", "robot\n", "a" * 300,
             "int", "class", "rob\u00f6t", "\u0440\u043e\u0431\u043e\u0442", "", "a" * 49]
GOOD_NAMES = ["pendulum4", "a1_b2", "A", "x" * 48, "left_knee2"]


def _quoted(name: str) -> str:
    """``name`` as a YAML double-quoted scalar (escapes keep a newline a newline)."""
    return '"' + name.encode("unicode_escape").decode("ascii").replace('"', '\\"') + '"'


@pytest.mark.parametrize("name", BAD_NAMES, ids=repr)
def test_name_rule_rejects(name: str) -> None:
    from absgen.model.names import check_name, name_problem

    problem = name_problem(name)
    assert problem is not None and problem.startswith("expected a name of ASCII letters")
    with pytest.raises(ValueError, match=r"^--name: expected"):
        check_name(name, "--name")


@pytest.mark.parametrize("name", GOOD_NAMES)
def test_name_rule_accepts(name: str) -> None:
    from absgen.model.names import check_name, name_problem

    assert name_problem(name) is None
    assert check_name(name) == name
    parse_model(MINIMAL.replace("name: leg", f"name: {_quoted(name)}"))


def _named(where: str, name: str) -> str:
    """MINIMAL with the model name, the body 'thigh' or the joint 'hip' renamed to ``name``."""
    quoted = _quoted(name)
    if where == "name":
        return MINIMAL.replace("name: leg", f"name: {quoted}")
    if where == "bodies":
        return MINIMAL.replace("  thigh: {", f"  {quoted}: {{").replace("child: thigh", f"child: {quoted}") \
            .replace("parent: thigh", f"parent: {quoted}")
    return MINIMAL.replace("  hip: {", f"  {quoted}: {{")


@pytest.mark.parametrize("name", BAD_NAMES, ids=repr)
@pytest.mark.parametrize("where, line, path", [("name", 1, "name"), ("bodies", 5, "bodies.{}"),
                                               ("joints", 8, "joints.{}")])
def test_bad_names_in_a_file_are_reported_with_line(name: str, where: str, line: int, path: str) -> None:
    problems = _problems(_named(where, name))
    shown = name if name.isprintable() else repr(name)
    assert [(p.line, p.path) for p in problems] == [(line, path.format(shown))], problems
    assert problems[0].message.startswith("expected a name of ASCII letters"), problems[0]


def test_bad_contact_name_is_reported() -> None:
    text = HOPPER.replace("  foot: {body: shank}", '  "foot\\n": {body: shank}')
    problems = _problems(text)
    assert [(p.line, p.path) for p in problems] == [(13, "contacts.'foot\\n'")]
    assert "\n" not in str(problems[0])  # one problem per line, even for a name with a newline


def test_name_rule_matches_the_schema_pattern() -> None:
    import re

    from absgen.model.names import NAME_PATTERN, name_problem

    for name in [*BAD_NAMES, *GOOD_NAMES]:
        if "\n" not in name and len(name) <= 48 and name not in ("int", "class"):
            assert (re.search(NAME_PATTERN, name) is not None) == (name_problem(name) is None), name


# --------------------------------------------------------------------------------------------
# Numbers: finite and inside a physical range, reported like every other field

HUGE_INT = "9" * 400


@pytest.mark.parametrize("old, new, line, expected", [
    # these three crashed the builder (OverflowError), float() or MUMPS before
    ("length: 0.6", "length: 1e308", 6, "bodies.shank.length: expected a number <= 100, got 1e+308"),
    ("mass: 2.0", f"mass: {HUGE_INT}", 5, "bodies.thigh.mass: expected a number <= 10000, got an integer of 400 digits"),
    ("mass: 2.0", "mass: 1e308", 5, "bodies.thigh.mass: expected a number <= 10000, got 1e+308 (allowed: > 0 and <= 10000)"),
    ("inertia: 0.1", "inertia: 1e300", 6, "bodies.shank.inertia: expected a number <= 1e+07"),
    ("nodes: 10", f"nodes: {HUGE_INT}", 11, "task.nodes: expected an integer <= 10000"),
    ("time_step: 0.1", "time_step: 1e-300", 12, "task.time_step: expected a number >= 1e-06"),
    ("time_step: 0.1", "time_step: .inf", 12, "task.time_step: expected a finite number, got .inf"),
    ("q: [1, 2]", "q: [1e300, 2]", 14, "task.final.q[0]: expected a number <= 10000, got 1e+300"),
    ("q: [1, 2]", f"q: [1, -{HUGE_INT}]", 14, "task.final.q[1]: expected a number >= -10000"),
    ("v: [3, 4]", "v: [3, .nan]", 14, "task.final.v[1]: expected a finite number, got .nan"),
    ("child: thigh}", "child: thigh, parent_point: [0, 1e200]}", 8, "joints.hip.parent_point[1]: expected a number <= 100"),
    ("child: thigh}", "child: thigh, torque_limit: 1e30}", 8, "joints.hip.torque_limit: expected a number <= 1e+06"),
    ("child: thigh}", "child: thigh, range: [-1e9, 1]}", 8, "joints.hip.range[0]: expected a number >= -100"),
    ("dimension: 2", "dimension: 2\ngravity: 1e308", 3, "gravity: expected a number <= 100, got 1e+308"),
    ("dimension: 2", "dimension: 2\ngravity: -.inf", 3, "gravity: expected a finite number, got -.inf"),
])
def test_numbers_out_of_range(old: str, new: str, line: int, expected: str) -> None:
    text = MINIMAL.replace(old, new, 1)
    assert text != MINIMAL
    problems = _problems(text)
    assert [p.line for p in problems] == [line], problems
    assert expected in str(problems[0])


@pytest.mark.parametrize("old, new", [
    ("child: thigh}", "child: thigh, torque_limit: .inf}"),
    ("child: thigh}", "child: thigh, range: [-.inf, .inf]}"),
    ("child: thigh}", "child: thigh, range: [-.inf, 1.5]}"),
    ("mass: 2.0", "mass: 10000"),
    ("length: 0.6", "length: 100"),
])
def test_numbers_at_the_edge_of_their_range_load(old: str, new: str) -> None:
    model = parse_model(MINIMAL.replace(old, new, 1))
    assert all(math.isfinite(x) for b in model.bodies for x in (b.mass, b.length, *b.com, *b.inertia))


def test_negative_infinite_torque_limit_is_refused() -> None:
    problems = _problems(MINIMAL.replace("child: thigh}", "child: thigh, torque_limit: -.inf}"))
    assert [str(p) for p in problems] == ["test.yaml:8: joints.hip.torque_limit: expected a finite number or .inf (no limit), got -.inf"]


def _number_fields(node: Any, where: str = "") -> list[tuple[str, dict[str, Any]]]:
    """(location, schema) of every number or integer field in the schema."""
    found = []
    if isinstance(node, dict):
        if node.get("type") in ("number", "integer"):
            found.append((where, node))
        for key, value in node.items():
            found += _number_fields(value, f"{where}/{key}")
    elif isinstance(node, list):
        for i, value in enumerate(node):
            found += _number_fields(value, f"{where}/{i}")
    return found


def test_every_number_in_the_schema_has_a_range() -> None:
    fields = _number_fields(schema())
    assert len(fields) > 20
    unbounded = [where for where, f in fields
                 if not ({"minimum", "exclusiveMinimum"} & set(f) and {"maximum", "exclusiveMaximum"} & set(f))
                 and not where.endswith("dimension")]
    assert not unbounded


def test_unreadable_file_is_a_model_error(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="cannot read model file"):
        load_model(tmp_path / "missing.yaml")


# --------------------------------------------------------------------------------------------
# Valid models and defaults


def test_defaults() -> None:
    model = parse_model(MINIMAL, source="minimal")
    thigh, shank = model.bodies
    hip, knee = model.joints
    assert (model.gravity, model.source, model.task.effort_weight) == (9.81, "minimal", 1.0)
    assert thigh.com == (0.0, 0.0, -0.2)
    assert thigh.inertia == pytest.approx((2.0 * 0.4**2 / 12, 2.0 * 0.4**2 / 12, 0.0))
    assert shank.inertia == (0.1, 0.1, 0.0)
    assert hip.parent_point == (0.0, 0.0, 0.0) and knee.parent_point == (0.0, 0.0, -0.4)
    assert hip.child_point == knee.child_point == (0.0, 0.0, 0.0)
    assert all(j.actuated and j.type == "revolute" for j in model.joints)
    assert all(j.torque_limit is None and j.range is None for j in model.joints)
    assert model.task.initial.v == (0.0, 0.0) and model.task.final.v == (3.0, 4.0)


def test_points_are_stored_in_the_xz_plane() -> None:
    text = MINIMAL.replace("shank: {", "shank: {com: [0.1, -0.3], ").replace(
        "knee: {", "knee: {parent_point: [0.05, -0.35], child_point: [0, 0.02], ")
    model = parse_model(text)
    assert model.body("shank").com == (0.1, 0.0, -0.3)
    assert model.joint_of("shank").parent_point == (0.05, 0.0, -0.35)
    assert model.joint_of("shank").child_point == (0.0, 0.0, 0.02)


def test_torque_limits() -> None:
    text = MINIMAL.replace("time_step: 0.1", "time_step: 0.1\n  torque_limit: 30").replace(
        "hip: {", "hip: {torque_limit: 5, ").replace("knee: {", "knee: {actuated: false, ")
    hip, knee = parse_model(text).joints
    assert (hip.torque_limit, knee.torque_limit, knee.actuated) == (5.0, None, False)
    assert parse_model(text.replace("actuated: false, ", "")).joints[1].torque_limit == 30.0


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples_load(path: Path) -> None:
    model = load_model(path)
    assert model.source == str(path) and model.name == path.stem
    assert len(model.task.initial.q) == len(model.task.final.v) == model.n_coordinates


def test_bad_example_reports_its_mistakes() -> None:
    with pytest.raises(ModelError) as info:
        load_model(ROOT / "examples" / "bad.yaml")
    assert len(info.value.problems) == 6


def test_pendulum4_example_is_chain_model_4() -> None:
    example = load_model(ROOT / "examples" / "pendulum4.yaml")
    assert example == chain_model(4, torque_limit=25)
    assert example.formulation == "absolute" and example.task.nodes == 40
    assert all(j.torque_limit == 25.0 for j in example.joints)


# --------------------------------------------------------------------------------------------
# Floating base, contacts and the richer task


def test_fixed_base_models_have_one_coordinate_per_joint() -> None:
    model = parse_model(MINIMAL)
    assert model.n_coordinates == model.n_joints == 2
    assert model.coordinate_names == ("hip", "knee")
    assert [j.dofs for j in model.joints] == [1, 1]
    assert model.floating_base is None and model.contacts == ()
    assert model.total_mass == pytest.approx(3.5)
    assert all(j.max_speed is None for j in model.joints)
    task = model.task
    assert (task.distance, task.time_scaling, task.time_weight, task.penalty_weight) == (None, None, 0.0, 1000.0)
    assert (task.contact_penalties, task.ground_height) == ((1.0, 0.1, 0.1), 0.0)


def test_floating_base_defaults() -> None:
    model = parse_model(HOPPER)
    base, hip, knee = model.joints
    assert model.floating_base is base and base.type == "floating" and base.dofs == 3
    assert base.coordinate_names == ("base.x", "base.z", "base.pitch")
    assert model.coordinate_names == ("base.x", "base.z", "base.pitch", "hip", "knee")
    assert model.n_coordinates == 5 and model.n_joints == 3
    assert model.coordinate_slice("base") == slice(0, 3) and model.coordinate_slice("knee") == slice(4, 5)
    # never actuated, no limits (task.torque_limit only reaches the revolute joints), at the origin
    assert (base.actuated, base.torque_limit, base.range, base.max_speed) == (False, None, None, None)
    assert base.parent == WORLD and base.parent_point == base.child_point == (0.0, 0.0, 0.0)
    assert [j.name for j in model.actuated_joints] == ["hip", "knee"]
    assert hip.torque_limit == knee.torque_limit == 20.0
    assert model.total_mass == pytest.approx(6.0)
    (foot,) = model.contacts
    assert (foot.name, foot.body, foot.point, foot.friction) == ("foot", "shank", (0.0, 0.0, -0.25), 1.0)
    task = model.task
    assert task.distance == 1.0
    assert task.initial.q == (0.0, 0.5, 0.0, 0.4, -0.8) and task.initial.v == (0.0,) * 5
    assert task.final.q == task.final.v == (None,) * 5  # final q defaults to free given a distance


def test_floating_joint_listed_last_still_comes_first() -> None:
    text = HOPPER.replace("  base: {type: floating, parent: world, child: body}\n", "").replace(
        "  knee: {parent: thigh, child: shank}\n",
        "  knee: {parent: thigh, child: shank}\n  base: {type: floating, parent: world, child: body}\n")
    model = parse_model(text)
    assert model.coordinate_names == ("base.x", "base.z", "base.pitch", "hip", "knee")
    assert model.floating_base is model.joints[0]


@pytest.mark.parametrize("initial, final, q0, v0, q1, v1", [
    ("{q: [0, 0.5, free, ~, 0]}", "{q: free, v: rest}",
     (0.0, 0.5, None, None, 0.0), (0.0,) * 5, (None,) * 5, (0.0,) * 5),
    ("{q: [0, 0.5, 0, 0, 0], v: [1, free, 0, ~, 0]}", "{q: [free, free, 0, free, free]}",
     (0.0, 0.5, 0.0, 0.0, 0.0), (1.0, None, 0.0, None, 0.0), (None, None, 0.0, None, None), (0.0,) * 5),
    ("{q: [0, 0.5, 0, 0, 0], v: free}", "{q: [2, 0.5, 0, 0, 0], v: [1, 0, 0, 0, 0]}",
     (0.0, 0.5, 0.0, 0.0, 0.0), (None,) * 5, (2.0, 0.5, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0, 0.0)),
])
def test_boundary_words(initial: str, final: str, q0: tuple, v0: tuple, q1: tuple, v1: tuple) -> None:
    text = HOPPER.replace("initial: {q: [0, 0.5, 0, 0.4, -0.8]}", f"initial: {initial}").replace(
        "final: {v: free}", f"final: {final}")
    task = parse_model(text).task
    assert (task.initial.q, task.initial.v, task.final.q, task.final.v) == (q0, v0, q1, v1)


def test_range_check_skips_free_entries_and_the_floating_base() -> None:
    text = HOPPER.replace("[0, 0.5, 0, 0.4, -0.8]", "[-100, 50, 9, free, -0.8]")
    assert parse_model(text).task.initial.q == (-100.0, 50.0, 9.0, None, -0.8)
    problems = _problems(HOPPER.replace("[0, 0.5, 0, 0.4, -0.8]", "[0, 0.5, 0, 2.0, -0.8]"))
    assert [(p.path, p.line) for p in problems] == [("task.initial.q[3]", 19)]
    assert "2.0 is outside the range of joint 'hip' (allowed: -1.6 to 1.6)" in problems[0].message


def test_floating_base_range_per_coordinate() -> None:
    """range on a floating joint maps coordinates to [lower, upper]; the others stay unlimited."""
    text = HOPPER.replace("child: body}", "child: body, range: {z: [0.3, .inf], pitch: [-0.5, 0.5]}}")
    base = parse_model(text).floating_base
    assert base.range is None and base.base_range == (None, (0.3, math.inf), (-0.5, 0.5))
    assert parse_model(HOPPER).floating_base.base_range == (None, None, None)
    both = HOPPER.replace("child: body}", "child: body, range: {x: [-.inf, 10], z: [-1, 2]}}")
    assert parse_model(both).floating_base.base_range == ((-math.inf, 10.0), (-1.0, 2.0), None)
    assert parse_model(HOPPER).joint_of("thigh").base_range == ()


BASE_RANGE = "range: {z: [0.3, .inf], pitch: [-0.5, 0.5]}"


@pytest.mark.parametrize("range_text, expected", [
    ("range: {z: [0.3, .inf], roll: [0, 1]}", "joints.base.range.roll: unknown field 'roll' (allowed: x, z, pitch)"),
    ("range: {z: [0.3, 0.3]}", "joints.base.range.z: expected [lower, upper] with lower < upper, got [0.3, 0.3]"),
    ("range: {z: [.inf, .inf]}", "joints.base.range.z: expected [lower, upper] with lower < upper, got [inf, inf]"),
    ("range: {z: [.nan, 1]}", "joints.base.range.z[0]: expected a finite number or .inf or -.inf (no limit), got .nan"),
    ("range: {z: [0, 20000]}", "joints.base.range.z[1]: expected a number <= 10000, got 20000 (allowed: >= -10000 and <= 10000)"),
    ("range: {pitch: [-200, 0]}", "joints.base.range.pitch[0]: expected a number >= -100, got -200 (allowed: >= -100 and <= 100)"),
    ("range: {z: [0.3]}", "joints.base.range.z: expected 2 values [lower, upper], got 1"),
    ("range: {z: [0, 1" + "0" * 400 + "]}", "joints.base.range.z[1]: expected a number <= 10000, got an integer of 401 digits"),
    ("range: {z: low}", "joints.base.range.z: expected a list, got 'low'"),
    ("range: {}", "joints.base.range: expected at least 1 entry, got none"),
    ("range: 0.3", "joints.base.range: expected a list or a mapping, got 0.3"),
    ("range: [0.3, .inf]", "joints.base.range: a floating joint's range is a mapping from coordinate (x, z, pitch)"),
])
def test_bad_floating_base_ranges_name_file_line_and_field(range_text: str, expected: str) -> None:
    text = HOPPER.replace("child: body}", f"child: body, {range_text}}}")
    problems = _problems(text)
    assert [str(p) for p in problems if expected in str(p)], "\n".join(map(str, problems))
    assert len(problems) == 1 and problems[0].file == "test.yaml" and problems[0].line == 9


def test_floating_base_boundary_values_lie_in_its_range() -> None:
    text = HOPPER.replace("child: body}", f"child: body, {BASE_RANGE}}}")
    problems = _problems(text.replace("[0, 0.5, 0, 0.4, -0.8]", "[0, 0.2, 0.7, 0.4, -0.8]"))
    assert [(p.path, p.line) for p in problems] == [("task.initial.q[1]", 19), ("task.initial.q[2]", 19)]
    assert "0.2 is outside the range of coordinate 'base.z' (allowed: 0.3 to .inf)" in problems[0].message
    assert "0.7 is outside the range of coordinate 'base.pitch' (allowed: -0.5 to 0.5)" in problems[1].message
    assert parse_model(text.replace("[0, 0.5, 0, 0.4, -0.8]", "[-50, 0.3, free, 0.4, -0.8]"))


def test_a_range_mapping_on_a_revolute_joint_is_refused() -> None:
    problems = _problems(HOPPER.replace("range: [-1.6, 1.6]", "range: {pitch: [-1.6, 1.6]}"))
    assert [(p.path, p.line) for p in problems] == [("joints.hip.range", 10)]
    assert "a revolute joint's range is [lower, upper] on its angle" in problems[0].message


def test_schema_and_checks_agree_on_floating_base_ranges() -> None:
    """What an editor flags with the schema alone, the loader flags too (and more: the shape per
    joint type and the order of the bounds are semantic checks)."""
    good = HOPPER.replace("child: body}", f"child: body, {BASE_RANGE}}}")
    assert not _schema_errors(_yaml_text(good)) and parse_model(good)
    for bad in ("range: {y: [0, 1]}", "range: {z: [0, 20000]}", "range: {pitch: [0, 101]}",
                "range: {z: [1]}", "range: {z: [0, 1, 2]}", "range: {}", "range: 3", "range: {z: low}"):
        text = HOPPER.replace("child: body}", f"child: body, {bad}}}")
        assert _schema_errors(_yaml_text(text)), bad
        assert _problems(text), bad


def _yaml_text(text: str) -> Any:
    return YAML(typ="safe", pure=True).load(text)


def test_task_options() -> None:
    text = HOPPER.replace("  distance: 1.0\n", "  distance: 1.0\n  time_scaling: [0.5, 2]\n  ground_height: -0.1\n"
                          "  objective: {time: 0.5, penalty: 10}\n  contact_penalties: {slip: 2}\n").replace(
        "foot: {body: shank}", "foot: {body: thigh, point: [0.01, -0.2], friction: 0.6}")
    model = parse_model(text)
    task = model.task
    assert (task.time_scaling, task.ground_height, task.time_weight, task.penalty_weight) == ((0.5, 2.0), -0.1, 0.5, 10.0)
    assert task.effort_weight == 1.0 and task.contact_penalties == (1.0, 0.1, 2.0)
    assert model.contacts[0].point == (0.01, 0.0, -0.2) and model.contacts[0].friction == 0.6
    assert model.contacts[0].body == "thigh"


def test_max_speed() -> None:
    text = HOPPER.replace("knee: {", "knee: {max_speed: 25, ")  # limit from task.torque_limit
    assert parse_model(text).joint_of("shank").max_speed == 25.0
    unactuated = text.replace("knee: {", "knee: {actuated: false, ")
    knee = parse_model(unactuated).joint_of("shank")
    assert (knee.torque_limit, knee.max_speed) == (None, None)  # both ignored without a motor
    problems = _problems(text.replace("  torque_limit: 20\n", ""))
    assert [p.path for p in problems] == ["joints.knee.max_speed"]
    problems = _problems(text.replace("max_speed: 25", "max_speed: 0"))
    assert "joints.knee.max_speed: expected a number > 0, got 0" in str(problems[0])


def test_contacts_without_a_floating_base_are_allowed() -> None:
    model = parse_model(MINIMAL + "contacts:\n  toe: {body: shank, friction: 0}\n")
    assert model.contacts[0].point == (0.0, 0.0, -0.6) and model.contacts[0].friction == 0.0


@pytest.mark.parametrize("replace, expected", [
    (("final: {v: free}", "final: {v: 5}"),
     "task.final.v: expected rest, free, or a list with one number or free per coordinate, got 5"),
    (("[0, 0.5, 0, 0.4, -0.8]", "[0, 0.5, 0, true, -0.8]"),
     "task.initial.q[3]: expected a number or free, got true"),
    (("[0, 0.5, 0, 0.4, -0.8]", "[0, 0.5, 0, .nan, -0.8]"),
     "task.initial.q[3]: expected a finite number, got .nan"),
    (("time_step: 0.1", "time_step: 0.1\n  time_scaling: [0, 1]"),
     "task.time_scaling: expected [lower, upper] with 0 < lower <= 1 <= upper, got [0, 1]"),
    (("distance: 1.0", "distance: -1.0"), "task.distance: expected a number >= 0, got -1.0"),
    (("foot: {body: shank}", "foot: {bdy: shank}"), "contacts.foot.bdy: unknown field 'bdy' (allowed: body, point, friction)"),
    (("type: floating", "type: ball"), "joints.base.type: unknown value 'ball' (allowed: revolute, floating, prismatic)"),
])
def test_new_field_mistakes(replace: tuple[str, str], expected: str) -> None:
    assert any(expected in str(p) for p in _problems(HOPPER.replace(*replace)))


def _world_point(model: Model, q: tuple[float | None, ...], body: str, point: tuple) -> tuple[float, float]:
    """Planar forward kinematics in joint coordinates: the world (x, z) of a body-frame point."""
    def turn(angle: float, p: tuple) -> tuple[float, float]:  # rotation about +y of (x, _, z)
        return (p[0] * math.cos(angle) + p[2] * math.sin(angle), -p[0] * math.sin(angle) + p[2] * math.cos(angle))
    frames: dict[str, tuple[float, float, float]] = {WORLD: (0.0, 0.0, 0.0)}  # x, z, world angle
    for joint in model.joints:
        values = q[model.coordinate_slice(joint.name)]
        if joint.kind.is_floating:  # x, z, pitch of the child's frame in the world
            frames[joint.child] = (values[0], values[1], values[2])
            continue
        px, pz, pa = frames[joint.parent]
        angle = pa + values[0]
        ax, az = turn(pa, joint.parent_point)
        cx, cz = turn(angle, joint.child_point)
        frames[joint.child] = (px + ax - cx, pz + az - cz, angle)
    x, z, angle = frames[body]
    dx, dz = turn(angle, point)
    return x + dx, z + dz


@pytest.mark.parametrize("stem", ["monoped2d", "monoped2d_chapter", "hop2d"])
def test_hopper_examples_start_standing_on_the_ground(stem: str) -> None:
    model = load_model(ROOT / "examples" / f"{stem}.yaml")
    (foot,) = model.contacts
    assert model.coordinate_names == ("base.x", "base.z", "base.pitch", "hip", "knee")
    assert model.task.initial.v == (0.0,) * 5 and model.task.distance is not None
    x, z = _world_point(model, model.task.initial.q, foot.body, foot.point)
    assert (x, z) == pytest.approx((0.0, model.task.ground_height), abs=1e-12)
    final = model.task.final.q
    if all(v is not None for v in final[1:]):  # hop2d lands standing again, x free
        x, z = _world_point(model, (0.0, *final[1:]), foot.body, foot.point)
        assert z == pytest.approx(model.task.ground_height, abs=1e-12)


# --------------------------------------------------------------------------------------------
# Joint order


def test_joints_listed_child_first_are_sorted_parent_first() -> None:
    text = MINIMAL.replace(
        "  hip: {parent: world, child: thigh}\n  knee: {parent: thigh, child: shank}\n",
        "  knee: {parent: thigh, child: shank}\n  hip: {parent: world, child: thigh}\n")
    model = parse_model(text)
    assert [j.name for j in model.joints] == ["hip", "knee"]
    assert [b.name for b in model.bodies] == ["thigh", "shank"]


def _tree(joint_lines: list[str]) -> str:
    """Two 2-link limbs on the world: shoulder-elbow and hip-knee, joints in the given order."""
    bodies = "".join(f"  {b}: {{mass: 1.0, length: 0.3}}\n" for b in ("arm", "forearm", "leg", "shin"))
    joints = "".join(f"  {line}\n" for line in joint_lines)
    return (f"name: tree\ndimension: 2\nformulation: relative\nbodies:\n{bodies}joints:\n{joints}"
            "task: {nodes: 2, time_step: 0.1, initial: {q: [0, 0, 0, 0]}, final: {q: [0, 0, 0, 0]}}\n")


SHOULDER = "shoulder: {parent: world, child: arm}"
ELBOW = "elbow: {parent: arm, child: forearm}"
HIP = "hip: {parent: world, child: leg}"
KNEE = "knee: {parent: leg, child: shin}"


@pytest.mark.parametrize("listed, expected", [
    ([SHOULDER, HIP, ELBOW, KNEE], ["shoulder", "hip", "elbow", "knee"]),  # already parent-first
    ([KNEE, ELBOW, HIP, SHOULDER], ["hip", "knee", "shoulder", "elbow"]),  # earliest ready first
])
def test_order_is_stable_for_a_tree(listed: list[str], expected: list[str]) -> None:
    model = parse_model(_tree(listed))
    assert [j.name for j in model.joints] == expected
    assert [b.name for b in model.bodies] == [j.child for j in model.joints]


# --------------------------------------------------------------------------------------------
# Chains


@pytest.mark.parametrize("n", [1, 2, 4, 10])
def test_chain_model_sizes(n: int) -> None:
    model = chain_model(n, torque_limit=12.5)
    assert model.name == f"pendulum{n}" and model.source == f"<chain {n}>"
    assert model.n_joints == len(model.bodies) == len(model.actuated_joints) == n
    assert model.joints[0].parent == WORLD
    assert model.task.initial.q == model.task.final.v == (0.0,) * n
    assert model.task.final.q == (math.pi,) + (0.0,) * (n - 1)
    assert all(j.torque_limit == 12.5 for j in model.joints)


def test_chain_options() -> None:
    model = chain_model(3, mass=2.0, length=0.25, nodes=11, time_step=0.1, formulation="relative")
    assert (model.task.nodes, model.task.time_step, model.formulation) == (11, 0.1, "relative")
    assert all((b.mass, b.length) == (2.0, 0.25) for b in model.bodies)
    assert all(j.torque_limit is None for j in model.joints)
    with pytest.raises(ValueError):
        chain_yaml(0)


# --------------------------------------------------------------------------------------------
# Schema


def _yaml_data(path: Path) -> Any:
    return YAML(typ="safe", pure=True).load(path.read_text(encoding="utf-8"))


def test_schema_is_a_valid_json_schema() -> None:
    jsonschema.Draft202012Validator.check_schema(schema())


def _schema_errors(data: Any) -> list[jsonschema.ValidationError]:
    """The schema's errors on ``data``, but for bounds on .inf: JSON has no infinity, so a
    schema cannot accept .inf where the format means 'no limit' (the loader checks those)."""
    return [e for e in jsonschema.Draft202012Validator(schema()).iter_errors(data)
            if not (isinstance(e.instance, float) and math.isinf(e.instance)
                    and e.validator in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"))]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples_validate_against_the_schema(path: Path) -> None:
    assert not _schema_errors(_yaml_data(path))


def _fields(node: dict[str, Any]) -> list[dict[str, Any]]:
    """Every field schema: the values of each 'properties' and every entry of '$defs'."""
    found = [*node.get("properties", {}).values(), *node.get("$defs", {}).values()]
    return found + [f for child in found for f in _fields(child)]


def test_every_schema_field_is_documented() -> None:
    undocumented = [f for f in _fields(schema()) if not {"title", "description"} <= set(f)]
    assert not undocumented


def test_schema_defaults_match_the_loader() -> None:
    document = schema()
    assert document["properties"]["gravity"]["default"] == parse_model(MINIMAL).gravity
    task_schema = document["$defs"]["task"]["properties"]
    objective = task_schema["objective"]["properties"]
    task = parse_model(HOPPER).task
    assert objective["effort"]["default"] == task.effort_weight
    assert objective["time"]["default"] == task.time_weight
    assert objective["penalty"]["default"] == task.penalty_weight
    penalties = task_schema["contact_penalties"]["properties"]
    assert tuple(penalties[k]["default"] for k in ("contact", "friction", "slip")) == task.contact_penalties
    assert task_schema["ground_height"]["default"] == task.ground_height
    assert document["$defs"]["contact"]["properties"]["friction"]["default"] == parse_model(HOPPER).contacts[0].friction
    assert document["$defs"]["state"]["properties"]["v"]["default"] == "rest"


def test_schema_returns_a_copy() -> None:
    schema()["properties"].clear()
    assert "name" in schema()["properties"]


def test_model_equality_ignores_source() -> None:
    assert isinstance(parse_model(MINIMAL), Model)
    assert parse_model(MINIMAL, source="a") == parse_model(MINIMAL, source="b")


# --------------------------------------------------------------------------------------------
# Contact force scale


def _dynamics_jacobian_wrt(model: Model, block: str) -> np.ndarray:
    """d(dynamics residual)/d(block) of one node, at a fixed arbitrary node vector."""
    import casadi as ca

    from absgen.nlp.transcription import transcribe

    problem = transcribe(model, "relative")
    dynamics = next(c for c in problem.constraints if c.name == "dynamics")
    w = ca.SX.sym("w", problem.nz)
    residual = dynamics.kernel(w, problem.param_defaults())
    jacobian = ca.Function("jacobian", [w], [ca.jacobian(residual, w)])
    full = np.array(jacobian(np.linspace(0.1, 0.9, problem.nz)))
    columns = problem.node_block(block)
    return full[:, columns.offset:columns.offset + columns.size]


def test_contact_forces_keep_their_scale_without_gravity() -> None:
    """gravity: 0 once scaled the force variables by m*g = 0, so contacts pushed nothing."""
    weightless = parse_model(HOPPER.replace("dimension: 2", "dimension: 2\ngravity: 0"))
    earth = parse_model(HOPPER)
    assert weightless.force_scale == earth.force_scale == pytest.approx(6.0 * 9.81)
    d_weightless = _dynamics_jacobian_wrt(weightless, "f_n")
    assert np.abs(d_weightless).max() > 1.0  # the normal force enters the dynamics
    # the force's effect does not depend on gravity: same column as under 9.81 m/s^2
    np.testing.assert_allclose(d_weightless, _dynamics_jacobian_wrt(earth, "f_n"), rtol=1e-12)


def test_ranges_bound_the_default_inertia() -> None:
    """The default inertia m l^2 / 12 is derived, not read: the mass and length ranges must keep it
    finite and inside the inertia range (so a model without inertia can never overflow it)."""
    body = schema()["$defs"]["body"]["properties"]
    largest = body["mass"]["maximum"] * body["length"]["maximum"] ** 2 / 12
    assert math.isfinite(largest) and largest <= body["inertia"]["maximum"]
    model = parse_model(MINIMAL.replace("mass: 2.0, length: 0.4", "mass: 10000, length: 100"))
    assert model.bodies[0].inertia[1] == pytest.approx(largest)


# --------------------------------------------------------------------------------------------
# Sizes: a model that cannot be built on this machine is refused at load time


def test_a_billion_nodes_are_refused_with_their_line() -> None:
    problems = _problems(MINIMAL.replace("nodes: 10", "nodes: 1000000000"))
    assert [str(p) for p in problems] == [
        "test.yaml:11: task.nodes: expected an integer <= 10000, got 1000000000 (allowed: >= 2 and <= 10000)"]


def test_more_than_64_bodies_are_refused() -> None:
    with pytest.raises(ModelError) as info:
        parse_model(chain_yaml(200), source="chain.yaml")
    assert {(p.path, p.line) for p in info.value.problems} == {("bodies", 6), ("joints", 207)}
    assert "expected at most 64 entries, got 200" in str(info.value)


def test_a_deep_chain_is_refused_with_estimate_and_limit() -> None:
    """A 30-link chain's relative build would take over an hour (measured n^3 growth)."""
    with pytest.raises(ModelError) as info:
        chain_model(30, formulation="relative")
    (problem,) = info.value.problems
    assert (problem.line, problem.path) == (6, "bodies")
    assert "relative formulation of 30 bodies (chains up to 30 links deep) is too large" in problem.message
    assert "estimated 1.12 h to compile (limit 30 min)" in problem.message
    assert "limit 24 GiB" in problem.message


def test_a_wide_tree_of_64_links_is_accepted() -> None:
    from absgen.model.limits import estimate_build

    model = parse_model(_star_yaml(63))
    assert estimate_build(model, formulation="relative").compile_seconds < 600


def test_check_size_for_a_build_with_more_nodes() -> None:
    from absgen.model.limits import MAX_NODES, check_size

    star = parse_model(_star_yaml(63), source="star.yaml")
    check_size(star, nodes=1000)
    with pytest.raises(ModelError) as info:
        check_size(star, nodes=MAX_NODES)
    (problem,) = info.value.problems
    assert (problem.file, problem.path) == ("star.yaml", "--nodes")
    assert "10000 nodes of 257 variables each need about" in problem.message and "use at most" in problem.message
    with pytest.raises(ModelError, match="--nodes: expected an integer from 2 to 10000 nodes, got 20000"):
        check_size(star, nodes=20000)


def test_coupling_counts_ancestor_pairs() -> None:
    from absgen.model.limits import coupling

    assert [coupling(chain_model(n)) for n in (1, 2, 3, 10)] == [n * (n + 1) * (n + 2) // 6 for n in (1, 2, 3, 10)]
    assert coupling(parse_model(_star_yaml(5))) == 1 + 5 * 3


def _star_yaml(legs: int) -> str:
    """A body on the world with ``legs`` links hanging from its tip."""
    bodies = "\n".join(f"  l{i}: {{mass: 1.0, length: 0.5}}" for i in range(legs + 1))
    joints = "\n".join(["  j0: {parent: world, child: l0}"]
                       + [f"  j{i}: {{parent: l0, child: l{i}}}" for i in range(1, legs + 1)])
    zeros = ", ".join(["0"] * (legs + 1))
    return (f"name: star\ndimension: 2\nformulation: relative\nbodies:\n{bodies}\njoints:\n{joints}\n"
            f"task:\n  nodes: 40\n  time_step: 0.05\n  initial: {{q: [{zeros}]}}\n  final: {{q: [{zeros}]}}\n")


@pytest.mark.parametrize("make, formulation", [
    (lambda: chain_model(4), "absolute"), (lambda: chain_model(4), "relative"),
    (lambda: chain_model(8), "absolute"), (lambda: chain_model(8), "relative"),
    (lambda: parse_model(_star_yaml(15)), "relative"),
    (lambda: load_model(ROOT / "examples" / "hop2d.yaml"), "relative"),
], ids=["chain4-abs", "chain4-rel", "chain8-abs", "chain8-rel", "star16-rel", "hop2d-rel"])
def test_the_size_estimate_bounds_the_generated_c(make: Any, formulation: str) -> None:
    """The estimate errs high, but not absurdly: against the C codegen really writes."""
    from absgen.codegen import generate as codegen
    from absgen.model.limits import estimate_build
    from absgen.nlp.transcription import transcribe

    model = make()
    files = codegen.generated_files(transcribe(model, formulation))
    actual = sum(len(data) for name, data in files.items() if name.endswith(".c"))
    estimate = estimate_build(model, formulation=formulation).c_bytes
    assert actual <= estimate <= 3 * actual


def test_schema_limits_match_absgen_model_limits() -> None:
    from absgen.model import limits

    document = schema()
    assert document["$defs"]["task"]["properties"]["nodes"]["maximum"] == limits.MAX_NODES
    assert document["properties"]["bodies"]["maxProperties"] == limits.MAX_BODIES
    assert document["properties"]["joints"]["maxProperties"] == limits.MAX_BODIES
    assert document["properties"]["contacts"]["maxProperties"] == limits.MAX_CONTACTS


# --------------------------------------------------------------------------------------------
# task.ipopt: default Ipopt options of the task

IPOPT_LINE = "  final: {q: [1, 2], v: [3, 4]}\n"


def _with_ipopt(block: str) -> str:
    assert MINIMAL.count(IPOPT_LINE) == 1
    return MINIMAL.replace(IPOPT_LINE, IPOPT_LINE + "  ipopt:\n" + block)


def test_task_ipopt_options_keep_their_file_order_and_types() -> None:
    task = parse_model(_with_ipopt("    mu_strategy: monotone\n    max_iter: 5000\n    tol: 1.0e-9\n")).task
    assert task.ipopt_options == (("mu_strategy", "monotone"), ("max_iter", 5000), ("tol", 1e-9))
    assert [type(v) for _, v in task.ipopt_options] == [str, int, float]
    assert parse_model(MINIMAL).task.ipopt_options == ()


@pytest.mark.parametrize("block, expected", [
    ("    Mu_Strategy: monotone\n", "task.ipopt"),
    ("    mu_strategy: [monotone]\n", "task.ipopt.mu_strategy"),
    ("    warm_start_init_point: true\n", "task.ipopt.warm_start_init_point"),
    ("    tol: .inf\n", "task.ipopt.tol: expected a finite number"),
    ("    tol: .nan\n", "task.ipopt.tol: expected a finite number"),
    ("    output_file: \"a\\u00e9b\"\n", "task.ipopt.output_file"),
    ("    output_file: \"" + "x" * 101 + "\"\n", "task.ipopt.output_file"),
    ("".join(f"    o{i}: 1\n" for i in range(33)), "task.ipopt"),
])
def test_bad_task_ipopt_options_name_line_and_field(block: str, expected: str) -> None:
    problems = _problems(_with_ipopt(block))
    hits = [p for p in problems if expected in str(p)]
    assert hits, [str(p) for p in problems]
    assert all(p.line is not None and p.line >= 14 for p in hits), [str(p) for p in hits]


def test_task_ipopt_options_are_checked_against_ipopt_with_their_line() -> None:
    """The casadi wheel's Ipopt judges names and values (a misspelt name gets a suggestion), and a
    value leaves with its option's type: an integer for a real option becomes a float."""
    problems = _problems(_with_ipopt("    mu_stratgy: monotone\n    max_iter: 2.5\n    mu_strategy: sideways\n"))
    text = [str(p) for p in problems]
    assert any("test.yaml:16: task.ipopt.mu_stratgy: not an option of the linked Ipopt; did you mean mu_strategy" in t
               for t in text), text
    assert any(t.startswith("test.yaml:17: task.ipopt.max_iter: expected an integer") for t in text), text
    assert any(t.startswith("test.yaml:18: task.ipopt.mu_strategy: expected one of monotone, adaptive") for t in text), text
    task = parse_model(_with_ipopt("    tol: 1\n    max_iter: 100\n")).task
    assert task.ipopt_options == (("tol", 1.0), ("max_iter", 100))
    assert isinstance(task.ipopt_options[0][1], float)
