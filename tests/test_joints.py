"""The table of joint types (absgen.model.joints): hand-checked counts per type, the schema's
enum against the registry, refusal of unknown types, and no stage testing a type by its name."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from absgen.model import JOINT_TYPES, Joint, ModelError, parse_model, schema
from absgen.model.joints import DEFAULT_JOINT_TYPE, OPTIONAL_FIELDS, joint_type, joint_types

ROOT = Path(__file__).resolve().parents[1]

HOPPER = """\
name: hop
dimension: 2
formulation: absolute
bodies:
  body: {mass: 5, length: 0.4, com: [0, 0.2]}
  thigh: {mass: 1, length: 0.3}
joints:
  base: {type: floating, parent: world, child: body}
  hip: {parent: body, child: thigh, parent_point: [0, 0]}
task:
  nodes: 5
  time_step: 0.1
  initial: {q: [0, 0.5, 0, 0.4]}
  final: {q: [1, 0.5, 0, 0.4]}
"""


def test_planar_revolute_row_counts_by_hand() -> None:
    """One angle about +y named after the joint; no constraint in absolute angles (seed §3.2.2)."""
    revolute = JOINT_TYPES["revolute"]
    assert (revolute.dimension, revolute.dofs, revolute.absolute_coordinates) == (2, 1, 1)
    assert (revolute.absolute_constraints, revolute.constraint_torques) == (0, 0)
    assert revolute.coordinate_names("knee") == ("knee",)
    assert revolute.absolute_coordinate_names("knee", "shank") == ("shank",)
    assert [(c.kind, c.axis, c.unit) for c in revolute.coordinates] == [("rotation", (0.0, 1.0, 0.0), "rad")]
    assert {"torque_limit", "range", "max_speed", "parent_point", "child_point"} <= set(revolute.fields)
    assert revolute.forbidden_fields() == ()
    assert revolute.actuatable and revolute.actuated_by_default and not revolute.is_floating
    assert not revolute.range_is_mapping and revolute.range_as_bounds == ("relative",)


def test_planar_floating_row_counts_by_hand() -> None:
    """x, z (m) and pitch (rad) of the child's frame in the world; unactuated, only a range."""
    floating = JOINT_TYPES["floating"]
    assert (floating.dimension, floating.dofs, floating.absolute_coordinates) == (2, 3, 3)
    assert (floating.absolute_constraints, floating.constraint_torques) == (0, 0)
    assert floating.coordinate_names("base") == ("base.x", "base.z", "base.pitch")
    assert floating.absolute_coordinate_names("base", "body") == ("base.x", "base.z", "body")
    assert [c.kind for c in floating.coordinates] == ["translation", "translation", "rotation"]
    assert [c.axis for c in floating.coordinates] == [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)]
    assert [c.unit for c in floating.coordinates] == ["m", "m", "rad"]
    assert set(floating.fields) == {"actuated", "range"}
    assert floating.forbidden_fields() == ("parent_point", "child_point", "torque_limit", "max_speed")
    assert floating.is_floating and not floating.actuatable and not floating.actuated_by_default
    assert floating.range_is_mapping and set(floating.range_as_bounds) == {"absolute", "relative"}
    assert floating.coordinate_index("x") == 0 and floating.coordinate_index("pitch") == 2


@pytest.mark.parametrize("name", list(JOINT_TYPES))
def test_every_row_is_consistent(name: str) -> None:
    """Absolute coordinates minus the constraints holding them equal the joint's freedoms, one
    constraint torque per constraint row, and every field a row allows is a joint field."""
    kind = JOINT_TYPES[name]
    assert kind.name == name and joint_type(name) is kind
    assert kind.absolute_coordinates - kind.absolute_constraints == kind.dofs
    assert kind.constraint_torques == kind.absolute_constraints
    assert set(kind.fields) <= set(OPTIONAL_FIELDS)
    assert [c.kind for c in kind.coordinates] == sorted(c.kind for c in kind.coordinates)[::-1]  # translations first
    assert len(set(kind.suffixes)) == kind.dofs


def test_schema_enum_is_the_registry() -> None:
    joint = schema()["$defs"]["joint"]["properties"]["type"]
    assert joint["enum"] == list(JOINT_TYPES) == ["revolute", "floating", "prismatic"]
    assert joint["default"] == DEFAULT_JOINT_TYPE


def test_schema_joint_fields_are_the_table_fields() -> None:
    """The schema's joint properties are exactly the common fields plus every optional one."""
    properties = schema()["$defs"]["joint"]["properties"]
    assert list(properties) == ["type", "parent", "child", *OPTIONAL_FIELDS]


def test_schema_range_mapping_keys_are_the_floating_rows_coordinates() -> None:
    """The range mapping's keys, and their units (metres for translations: the position-range
    definition; radians for rotations: bounds within ±100), follow the table's coordinates."""
    properties = schema()["$defs"]["joint"]["properties"]["range"]["properties"]
    floating = JOINT_TYPES["floating"]
    assert tuple(properties) == floating.suffixes
    for coordinate in floating.coordinates:
        entry = properties[coordinate.suffix]
        if coordinate.unit == "m":
            assert entry["$ref"] == "#/$defs/base_position_range"
        else:
            assert entry["items"]["maximum"] == 100 and "$ref" not in entry


def test_unknown_types_are_refused_with_the_allowed_list() -> None:
    with pytest.raises(ValueError, match=r"unknown joint type 'ball' \(allowed: revolute, floating, prismatic\)"):
        joint_type("ball")
    with pytest.raises(ValueError, match=r"no joint types for dimension 4 \(allowed dimensions: 2, 3\)"):
        joint_type("revolute", 4)
    assert dict(joint_types(4)) == {}
    with pytest.raises(ValueError, match="unknown joint type 'hooke'"):
        Joint("hip", "hooke", "world", "thigh", (0, 0, 0), (0, 0, 0), True, None, None)
    with pytest.raises(ModelError, match=r"joints.hip.type: unknown value 'ball' \(allowed: revolute, floating, prismatic\)"):
        parse_model(HOPPER.replace("hip: {parent", "hip: {type: ball, parent"))


def test_the_registry_is_read_only() -> None:
    with pytest.raises(TypeError):
        JOINT_TYPES["ball"] = JOINT_TYPES["revolute"]  # type: ignore[index]


def test_loaded_joints_carry_their_row() -> None:
    model = parse_model(HOPPER)
    base, hip = model.joints
    assert base.kind is JOINT_TYPES["floating"] and hip.kind is JOINT_TYPES["revolute"]
    assert model.coordinate_names == ("base.x", "base.z", "base.pitch", "hip")
    assert model.floating_base is base and (base.dofs, hip.dofs) == (3, 1)


def test_messages_name_the_type_from_the_table() -> None:
    """A field the floating row forbids is refused with the row's allowed list."""
    with pytest.raises(ModelError) as error:
        parse_model(HOPPER.replace("child: body}", "child: body, max_speed: 3}"))
    assert ("joints.base.max_speed: 'max_speed' is not allowed on a floating joint "
            "(allowed: type, parent, child, actuated: false, range)") in str(error.value)


# Files of the model and coordinate stages: none may test a joint's type by its name.
STAGE_FILES = [*(ROOT / "absgen" / "model").glob("*.py"),
               *(ROOT / "absgen" / "physics" / name for name in
                 ("coordinates.py", "dynamics.py", "rotations.py", "joint_kinematics.py"))]
TYPE_NAMES = "|".join(JOINT_TYPES)


@pytest.mark.parametrize("path", [p for p in STAGE_FILES if p.exists() and p.name != "joints.py"],
                         ids=lambda p: p.name)
def test_no_stage_compares_a_joint_type_name(path: Path) -> None:
    """A supplement to the tests above: no string literal naming a joint type outside the table
    (messages build the name from the row), and no FLOATING constants. urdf.py names the URDF
    format's own joint types (revolute, continuous, prismatic, fixed, floating, planar), some
    spelled like absgen's, once, in its MOVING and REFUSED tables; those two are left out of its
    check, and every absgen type it writes comes from the table."""
    text = path.read_text(encoding="utf-8")
    if path.name == "urdf.py":
        text = re.sub(r"^MOVING = .*$", "", text, flags=re.MULTILINE)
        text = re.sub(r"^REFUSED = \{.*?^\}", "", text, flags=re.MULTILINE | re.DOTALL)
    assert not re.findall(rf"""["']({TYPE_NAMES})["']""", text)
    assert "FLOATING" not in text
