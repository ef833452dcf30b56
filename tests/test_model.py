"""Tests for the model file format: loading, defaults, ordering, errors and the JSON Schema."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import jsonschema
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
EXAMPLES = sorted((ROOT / "examples").glob("*.yaml"))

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
    "bad_name": (2, "name: expected a C identifier", 1),
    "keyword_name": (2, "name: 'double' is a C or Python keyword", 1),
    "bad_formulation": (4, "formulation: unknown value 'polar' (allowed: absolute, relative)", 1),
    "missing_task": (None, "task: missing required field 'task'", 1),
    "dimension3": (3, "dimension: dimension 3 is not supported yet (allowed: 2)", 1),
    "zero_time_step": (21, "task.time_step: expected a number > 0, got 0", 1),
    "negative_torque_limit": (16, "joints.hip.torque_limit: expected a number > 0, got -5", 1),
    "unattached_body": (9, "bodies.shank: body 'shank' is not attached", 1),
    "yes_for_boolean": (19, "joints.knee.actuated: expected true or false, got 'yes'", 1),
    "point_3d": (9, "bodies.thigh.com: expected 2 values [x, z], got 3", 1),
    "duplicate_key": (12, "invalid YAML: found duplicate key \"mass\"", 1),
    "world_as_child": (21, "joints.knee.child: the world cannot be a child (allowed: thigh, shank)", 1),
    "final_q_outside_range": (24, "task.final.q[0]: 3.14159 is outside the range of joint 'hip'", 1),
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
    assert len(model.task.initial.q) == model.n_joints


def test_pendulum4_example_is_chain_model_4() -> None:
    example = load_model(ROOT / "examples" / "pendulum4.yaml")
    assert example == chain_model(4, torque_limit=25)
    assert example.formulation == "absolute" and example.task.nodes == 40
    assert all(j.torque_limit == 25.0 for j in example.joints)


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


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples_validate_against_the_schema(path: Path) -> None:
    jsonschema.Draft202012Validator(schema()).validate(_yaml_data(path))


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
    effort = document["$defs"]["task"]["properties"]["objective"]["properties"]["effort"]
    assert effort["default"] == parse_model(MINIMAL).task.effort_weight


def test_schema_returns_a_copy() -> None:
    schema()["properties"].clear()
    assert "name" in schema()["properties"]


def test_model_equality_ignores_source() -> None:
    assert isinstance(parse_model(MINIMAL), Model)
    assert parse_model(MINIMAL, source="a") == parse_model(MINIMAL, source="b")
