"""schema.json knows robot files (``robot: {urdf: ...}``): an editor that validates a URDF model
file against the schema it names sees what the loader accepts, and the schema's fields for
robot files are the loader's own (absgen.model.robot_file)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from ruamel.yaml import YAML

from absgen.model import ModelError, load_model, schema
from absgen.model.robot_file import OVERRIDE_FIELDS, ROBOT_FIELDS, TOP_LEVEL

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "urdf"
VALIDATOR = jsonschema.Draft202012Validator(schema())


def schema_errors(document: Any) -> list[jsonschema.ValidationError]:
    """The schema's errors, less those on .inf / -.inf bounds (JSON has no infinity: the loader
    checks those itself, and so does every other model file's test)."""
    return [e for e in VALIDATOR.iter_errors(document)
            if not (isinstance(e.instance, float) and not math.isfinite(e.instance))]


def read(path: Path) -> dict[str, Any]:
    return YAML(typ="safe").load(path.read_text())


def test_the_schema_is_a_valid_2020_12_schema() -> None:
    jsonschema.Draft202012Validator.check_schema(schema())


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_urdf_example_is_valid_against_the_schema(path: Path) -> None:
    assert schema_errors(read(path)) == []


def test_the_schemas_robot_fields_are_the_loaders() -> None:
    defs = schema()["$defs"]
    assert tuple(defs["robot"]["properties"]) == ROBOT_FIELDS
    assert set(defs["urdf_joint"]["properties"]) == set(OVERRIDE_FIELDS)
    assert set(TOP_LEVEL) <= set(schema()["properties"])


@pytest.mark.parametrize("change, path", [
    (lambda d: d["robot"].update(floting_base=True), ["robot"]),
    (lambda d: d["contacts"]["fl"].update(lnk="FL_FOOT"), ["contacts", "fl"]),
    (lambda d: d["joints"]["FL_HAA"].update(axis=[1, 0, 0]), ["joints", "FL_HAA"]),
    (lambda d: d.update(bodies={"extra": {"mass": 1.0}}), ["bodies"]),
    (lambda d: d.update(dimension=2), ["dimension"]),
])
def test_a_mistake_the_loader_refuses_the_schema_flags_at_the_same_field(tmp_path, change, path) -> None:
    document = read(EXAMPLES / "solo12_drop.yaml")
    change(document)
    assert [list(e.absolute_path)[:len(path)] for e in schema_errors(document)] == [path]
    target = tmp_path / "robot.yaml"
    with target.open("w") as out:
        YAML().dump(document, out)
    with pytest.raises(ModelError):
        load_model(target)


def test_a_model_without_robot_still_needs_its_bodies_and_joints() -> None:
    document = read(EXAMPLES.parent / "pendulum2.yaml")
    del document["bodies"], document["joints"]
    assert sorted(e.message for e in schema_errors(document)) == [
        "'bodies' is a required property", "'joints' is a required property"]
