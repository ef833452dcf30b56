"""Read a model file into a validated :class:`~absgen.model.types.Model`.

Four passes; the middle two report *every* problem they find rather than stopping at the first:

1. reading and YAML syntax (``reading``: regular files only, bounded size, nodes, aliases and
   nesting; ruamel.yaml round-trip mode so each key keeps its line number);
2. structure and value ranges, against ``schema.json`` with jsonschema (the same schema an
   editor uses for completion, so the two can never disagree) — this module. The schema
   branches on ``dimension`` (``if``/``then``/``else``): 2D entries follow ``$defs/body``,
   ``joint`` (``planar_prismatic_joint`` for a prismatic one) and ``contact``, 3D entries
   ``body3``, ``joint3`` and ``contact3``, so 2D files and their messages are as before 3D;
3. semantic checks the schema cannot express (``checks``): names, joint parents, children and
   contact bodies exist, the bodies form a tree, floating-base rules, ordered ranges, one state
   entry per generalised coordinate, no .nan; and geometry (``spatial_checks``): axes,
   orientations, physical inertias, per-coordinate limits, final-node bounds;
4. the size of the build (``limits``), on the built Model (``assemble``).

Problems are found as ``(field path, message)`` pairs on plain Python data; only at the end are
they given file lines (by walking the ruamel tree along the path) and raised together as one
:class:`~absgen.model.errors.ModelError`. Only a model that passed every check is built.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import math
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import jsonschema
from ruamel.yaml.comments import CommentedMap, CommentedSeq

from .assemble import build_model
from .checks import semantic_issues
from .errors import FieldPath, Issue, ModelError, ModelProblem
from .ipopt_options import checked_task_options
from .limits import size_issues
from .raw import _count, _is_number, _show
from .reading import plain, read_model_file, read_yaml
from .robot_file import expand_robot
from .spatial_checks import geometry_issues
from .types import Model

SCHEMA_PATH = Path(__file__).with_name("schema.json")

UNSUPPORTED_VALUES: dict[tuple[str, Any], str] = {}
"""Values the format plans to accept, with a friendlier message than 'unknown value'."""


# --------------------------------------------------------------------------------------------
# Public API


def schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of the model file format, as a fresh dict."""
    return copy.deepcopy(_schema())


def load_model(path: str | Path) -> Model:
    """Read, validate and build the model in ``path``; raises ModelError listing every mistake.

    Only a regular file of at most 1 MiB of UTF-8 is read (see ``absgen.model.reading``)."""
    return parse_model(read_model_file(path), source=str(path), base=Path(path).parent)


def parse_model(text: str, source: str = "<string>", base: str | Path | None = None) -> Model:
    """Validate and build a model from YAML ``text``; ``source`` names it in error messages.

    A file with ``robot: {urdf: ...}`` takes its bodies and joints from the URDF
    (``absgen.model.robot_file``; paths relative to ``base``, default the current folder).
    Besides the format's own rules, the model must be small enough to build on this machine
    (``absgen.model.limits``: node, body and joint counts and the estimated build cost)."""
    tree = read_yaml(text, source)
    data = plain(tree)
    inputs: tuple[tuple[str, str], ...] = ()
    if isinstance(data, dict) and "robot" in data:
        data, urdf, robot_issues = expand_robot(data, source, Path(base) if base is not None else Path.cwd())
        if robot_issues or urdf is None:
            raise ModelError(_locate(robot_issues, tree, source))
        inputs = ((Path(urdf.path).name, urdf.sha256),)
        tree = _robot_tree(tree)
    issues = [*_schema_issues(data), *semantic_issues(data), *geometry_issues(data)]
    if issues:
        raise ModelError(_locate(issues, tree, source))
    model = dataclasses.replace(build_model(data, source), inputs=inputs)
    too_large = list(size_issues(model))
    if too_large:
        raise ModelError(_locate(too_large, tree, source))
    options, refused = checked_task_options(model.task.ipopt_options)
    if refused:
        raise ModelError(_locate(refused, tree, source))
    return dataclasses.replace(model, task=dataclasses.replace(model.task, ipopt_options=options))


def _robot_tree(tree: Any) -> Any:
    """The tree problems are located in for a robot file: its own (changed in place: it is this
    load's), where a URDF body or joint field absent from the YAML falls back to the line of
    ``robot``."""
    if isinstance(tree, CommentedMap) and "robot" in tree:
        for key in ("bodies", "joints"):
            if key not in tree:
                tree[key] = CommentedMap()
                tree.lc.add_kv_line_col(key, tree.lc.key("robot"))
    return tree


# --------------------------------------------------------------------------------------------
# Pass 2: schema


@functools.cache
def _schema() -> dict[str, Any]:
    """The parsed schema.json, read once (callers get copies through ``schema()``)."""
    return json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


@functools.cache
def _validator() -> jsonschema.Draft202012Validator:
    """One validator for the schema, built once."""
    return jsonschema.Draft202012Validator(_schema())


def _schema_issues(data: Any) -> Iterator[Issue]:
    """Every schema violation in ``data``, each explained in terms of the model format.

    A value of the wrong type also fails its enum/pattern checks; only the type error is kept.
    """
    errors = [e for e in _validator().iter_errors(data)
              if not _is_name_rule_error(e) and not _is_non_finite_bound_error(e) and not _is_coordinate_key_error(e)]
    mistyped = {tuple(e.absolute_path) for e in errors if e.validator == "type"}
    for error in errors:
        if error.validator == "type" or tuple(error.absolute_path) not in mistyped:
            yield from _explain(error)


def _is_name_rule_error(error: jsonschema.ValidationError) -> bool:
    """A name that breaks the name rule: reported by ``_name_issues`` (through ``name_problem``,
    which also catches what the schema's pattern cannot, like a trailing newline) instead."""
    return error.schema.get("title") == "Name" and error.validator in ("pattern", "maxLength", "not")


def _is_coordinate_key_error(error: jsonschema.ValidationError) -> bool:
    """A 3D per-coordinate mapping's key that is no coordinate suffix at all: reported, with the
    joint's own coordinates as the allowed ones, by ``spatial_checks`` instead."""
    return error.schema.get("title") == "Coordinate" and error.validator == "enum"


def _is_non_finite_bound_error(error: jsonschema.ValidationError) -> bool:
    """A bound error on .nan or .inf: reported by ``_non_finite_issues`` instead, once, with the
    right message (.nan passes every schema bound, and .inf is allowed where it means 'no limit')."""
    value = error.instance
    return (error.validator in _BOUND_OPERATORS and isinstance(value, float)
            and not math.isfinite(value))


def _explain(error: jsonschema.ValidationError) -> Iterator[Issue]:
    """One or more issues for a jsonschema error, located at the field (or key) at fault."""
    path = tuple(error.absolute_path)
    if "propertyNames" in error.absolute_schema_path:
        # The instance is the offending key itself; point at that key.
        yield path + (error.instance,), _value_message(error, path)
    elif error.validator == "additionalProperties":
        allowed = ", ".join(error.schema.get("properties", {}))
        for key in error.instance:
            if key not in error.schema.get("properties", {}):
                yield path + (key,), f"unknown field {key!r} (allowed: {allowed}){_other_dimension(error.schema, key)}"
    elif error.validator == "anyOf":
        yield from _any_of_issues(error, path)
    elif error.validator == "required":
        required = ", ".join(error.validator_value)
        for key in error.validator_value:
            if key not in error.instance:
                yield path + (key,), f"missing required field {key!r} (required: {required})"
    else:
        yield path, _value_message(error, path)


def _any_of_issues(error: jsonschema.ValidationError, path: FieldPath) -> Iterator[Issue]:
    """A boundary value that is neither a list nor an allowed word.

    For a list, the list branch's own errors (its bad entries) are explained instead, so a typo
    in one entry points at that entry. Otherwise the message comes from the schema's
    ``allowedDescription``: 'unknown word 'stop' (allowed: rest, free, or a list ...)'.
    """
    branches = error.schema.get("anyOf", [])
    if _is_number(error.instance):
        inner = [e for e in error.context
                 if e.relative_schema_path and isinstance(e.relative_schema_path[0], int)
                 and branches[e.relative_schema_path[0]].get("type") == "number"]
        if inner:
            yield path, _value_message(inner[0], path)
            return
    if isinstance(error.instance, list):
        inner = [e for e in error.context
                 if e.relative_schema_path and isinstance(e.relative_schema_path[0], int)
                 and branches[e.relative_schema_path[0]].get("type") == "array"]
        if inner:
            for sub in inner:
                yield from _explain(sub)
            return
    allowed = error.schema.get("allowedDescription")
    if allowed is None:
        yield path, error.message
    elif isinstance(error.instance, str):
        yield path, f"unknown word {_show(error.instance)} (allowed: {allowed})"
    else:
        yield path, f"expected {allowed}, got {_show(error.instance)}"


def _value_message(error: jsonschema.ValidationError, path: FieldPath) -> str:
    """'expected ..., got ...' for a value-level schema error; jsonschema's text as a fallback."""
    explain = _VALUE_MESSAGES.get(str(error.validator))
    return explain(error, path) if explain else error.message


def _type_message(error: jsonschema.ValidationError, path: FieldPath) -> str:
    """'expected a number, got 'abc'' (with the schema's ``hint`` if it has one)."""
    return f"expected {_type_word(error.schema)}, got {_show(error.instance)}{_hint(error)}"


def _hint(error: jsonschema.ValidationError) -> str:
    """' (a 3D body's inertia is ...)' from the schema's ``hint``, else ''."""
    return f" ({error.schema['hint']})" if "hint" in error.schema else ""


def _bound_message(error: jsonschema.ValidationError, path: FieldPath) -> str:
    """'expected a number > 0, got -1.0', with the whole allowed range when there are two bounds:
    'expected a number <= 10000, got 1e+308 (allowed: > 0 and <= 10000)'."""
    violated = f"{_BOUND_OPERATORS[str(error.validator)]} {_number_text(error.validator_value)}"
    declared = error.schema.get("type")
    numeric = {**error.schema, "type": [t for t in declared if t != "null"]} if isinstance(declared, list) else error.schema
    message = f"expected {_type_word(numeric)} {violated}, got {_show(error.instance)}"
    bounds = _bounds(error.schema)
    return f"{message} (allowed: {' and '.join(bounds)})" if len(bounds) > 1 else message


_BOUND_OPERATORS = {"exclusiveMinimum": ">", "minimum": ">=", "maximum": "<=", "exclusiveMaximum": "<"}


def _bounds(schema_part: Mapping[str, Any]) -> list[str]:
    """The schema's numeric bounds as text, lower first: ['> 0', '<= 10000']."""
    return [f"{op} {_number_text(schema_part[key])}"
            for key, op in _BOUND_OPERATORS.items() if key in schema_part]


def _number_text(value: float) -> str:
    """10000 for 10000, 1e-06 for 0.000001: how a bound reads best."""
    return repr(value) if isinstance(value, float) else f"{value:g}" if abs(value) >= 1e6 else str(value)


def _enum_message(error: jsonschema.ValidationError, path: FieldPath) -> str:
    """'unknown value 'polar' (allowed: ...)', or the message for a planned, unsupported value."""
    field = _dotted(path)
    planned = next((text for (name, value), text in UNSUPPORTED_VALUES.items()
                    if name == field and value == error.instance), None)
    allowed = ", ".join(str(v) for v in error.validator_value)
    other = _other_dimension(error.schema, error.instance)
    return planned or f"unknown value {_show(error.instance)} (allowed: {allowed}){other}"


def _other_dimension(schema_part: Mapping[str, Any], key: Any) -> str:
    """'; 'orientation' is only in a 3D model (dimension: 3)' for a field or value the other
    dimension has (the schema's ``otherDimension``), else ''."""
    hints = schema_part.get("otherDimension", {})
    return f"; {key!r} is {hints[key]}" if isinstance(key, str) and key in hints else ""


def _length_message(error: jsonschema.ValidationError, path: FieldPath) -> str:
    """'expected 2 values [x, z], got 3'; the bracketed shape comes from the schema's title."""
    low, high = error.schema.get("minItems"), error.schema.get("maxItems")
    if low == high:
        wanted = _count(low, "value")
    elif error.validator == "minItems":
        wanted = f"at least {_count(low, 'value')}"
    else:
        wanted = f"at most {_count(high, 'value')}"
    shape = re.search(r"\[.*\]", error.schema.get("title", ""))  # e.g. "Point [x, z]"
    note = f" ({error.schema['dimensionNote']})" if "dimensionNote" in error.schema else ""
    return f"expected {wanted}{' ' + shape.group() if shape else ''}, got {len(error.instance)}{note}{_hint(error)}"


def _pattern_message(error: jsonschema.ValidationError, path: FieldPath) -> str:
    """The schema's ``patternErrorMessage`` (also shown by VS Code), plus the offending text."""
    default = f"expected text matching {error.validator_value}"
    expected = error.schema.get("patternErrorMessage", default)
    return f"{expected}, got {_show(error.instance)}"


def _entries_message(error: jsonschema.ValidationError, path: FieldPath) -> str:
    """An empty bodies: or joints: mapping, or one with too many entries."""
    if error.validator == "maxProperties":
        return (f"expected at most {error.validator_value} entries, got {len(error.instance)} "
                "(see docs/model-format.md, Limits)")
    return f"expected at least {error.validator_value} entry, got none"


_VALUE_MESSAGES: dict[str, Callable[[jsonschema.ValidationError, FieldPath], str]] = {
    "type": _type_message,
    "minimum": _bound_message,
    "exclusiveMinimum": _bound_message,
    "maximum": _bound_message,
    "exclusiveMaximum": _bound_message,
    "enum": _enum_message,
    "minItems": _length_message,
    "maxItems": _length_message,
    "pattern": _pattern_message,
    "minProperties": _entries_message,
    "maxProperties": _entries_message,
}

_TYPE_WORDS = {
    "number": "a number",
    "integer": "an integer",
    "string": "a string",
    "boolean": "true or false",
    "array": "a list",
    "object": "a mapping",
    "null": "null",
}


def _type_word(schema_part: Mapping[str, Any]) -> str:
    """'a number', 'an integer', ... for the schema's declared type; 'a list or a mapping' for a
    field that takes either (a joint's range)."""
    declared = schema_part.get("type")
    if isinstance(declared, list):
        return " or ".join(_TYPE_WORDS.get(str(t), "a value") for t in declared)
    return _TYPE_WORDS.get(str(declared), "a value")


# --------------------------------------------------------------------------------------------
# Locating issues in the file


def locate(issues: Iterable[Issue], source: str) -> list[ModelProblem]:
    """``issues`` found on a loaded model (e.g. ``absgen.physics.pose_warnings``) as
    ModelProblems with the lines of the file ``source`` (``Model.source``), read again; lines
    None when it cannot be read (a model built from a string or in Python)."""
    try:
        tree = read_yaml(read_model_file(source), source)
    except (ModelError, OSError):
        tree = None
    return _locate(issues, tree, source)


def _locate(issues: Iterable[Issue], tree: Any, source: str) -> list[ModelProblem]:
    """ModelProblems with file lines, duplicates dropped, in file order (document-wide first)."""
    problems = [ModelProblem(source, _line_of(tree, path), _dotted(path), message)
                for path, message in dict.fromkeys(issues)]
    return sorted(problems, key=lambda p: -1 if p.line is None else p.line)


def _line_of(tree: Any, path: FieldPath) -> int | None:
    """1-based line of the deepest key or item along ``path`` that exists in the ruamel tree."""
    line, node = None, tree
    for key in path:
        position = _position(node, key)
        if position is None:
            break
        line, node = position + 1, node[key]
    return line


def _position(node: Any, key: Any) -> int | None:
    """0-based line of ``key`` in a mapping or of item ``key`` in a sequence; None if unknown."""
    try:
        if isinstance(node, CommentedMap) and key in node:
            return int(node.lc.key(key)[0])
        if isinstance(node, CommentedSeq) and isinstance(key, int) and 0 <= key < len(node):
            return int(node.lc.item(key)[0])
    except (KeyError, AttributeError, TypeError):  # e.g. keys merged in with '<<:' have no position
        pass
    return None


def _dotted(path: FieldPath) -> str:
    """``("task", "initial", "q", 2)`` -> ``"task.initial.q[2]"``; a key with a newline or other
    unprintable character is quoted (``bodies.'a\\n'``) so a problem stays on one line."""
    text = ""
    for key in path:
        if isinstance(key, int) and not isinstance(key, bool):
            text += f"[{key}]"
        else:
            text += f".{key!r}" if isinstance(key, str) and not key.isprintable() else f".{key}"
    return text.lstrip(".")
