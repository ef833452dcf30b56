"""Pass 3 of loading a model: the semantic checks the JSON Schema cannot express.

``semantic_issues`` runs them all. This module holds the checks of the model's structure: every
name keeps the name rule, joint parents, children and contact bodies exist, the bodies form a
tree rooted at the world (or at the one floating base), floating joints follow their rules and
each joint carries only the fields its type allows. The checks of numbers (the task, its states,
ranges, torque-speed limits, .nan and .inf) are in ``task_checks``; both read the plain data
through ``raw``. Every check works on plain data that may also have schema errors, so each
skips values of the wrong type; problems are ``(field path, message)`` pairs that the loader
later gives file lines.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from .errors import Issue
from .joints import COMMON_FIELDS, JointType
from .limits import MAX_BODIES, MAX_CONTACTS
from .names import name_problem
from .raw import (
    _allowed,
    _body_names,
    _dimension,
    _floating_joints,
    _joint_specs,
    _kind,
    _type_name,
)
from .task_checks import (
    _max_speed_issues,
    _non_finite_issues,
    _range_issues,
    _state_length_issues,
    _state_range_issues,
    _task_issues,
)
from .types import SPATIAL_ONLY, WORLD, formulations_for


def semantic_issues(data: Any) -> Iterator[Issue]:
    """Mistakes the schema cannot see; each check skips values of the wrong type."""
    if not isinstance(data, dict) or _too_many_entries(data):
        return  # the schema reports a non-mapping and too many entries
    for check in (_formulation_issues, _name_issues, _link_issues, _parent_count_issues, _cycle_issues,
                  _field_issues, _floating_issues, _max_speed_issues, _contact_issues, _range_issues,
                  _task_issues, _state_length_issues, _state_range_issues):
        yield from check(data)
    yield from _non_finite_issues(data, ())


def _too_many_entries(data: dict[str, Any]) -> bool:
    """More bodies, joints or contacts than allowed: the checks below would cost O(n^2)."""
    limits = {"bodies": MAX_BODIES, "joints": MAX_BODIES, "contacts": MAX_CONTACTS}
    return any(isinstance(data.get(key), dict) and len(data[key]) > limit for key, limit in limits.items())


def _formulation_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """A formulation written for spatial models only (``maximal``) in a planar file."""
    form = data.get("formulation")
    if isinstance(form, str) and form in SPATIAL_ONLY and _dimension(data) != 3:
        yield ("formulation",), (
            f"{form!r} coordinates are written for 3D models (a position and a unit quaternion "
            f"per body); this model is planar: use {' or '.join(formulations_for(2))}, or write "
            "the model with dimension: 3")


def _name_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """The model name and every body, joint and contact name keep the name rule (they become C
    and Python identifiers), and no body may be called 'world'."""
    name = data.get("name")
    if isinstance(name, str) and (problem := name_problem(name)):
        yield ("name",), problem
    for section in ("bodies", "joints", "contacts"):
        entries = data.get(section)
        for key in entries if isinstance(entries, dict) else ():
            if isinstance(key, str) and key != WORLD and (problem := name_problem(key)):
                yield (section, key), problem
    if WORLD in _body_names(data):
        yield ("bodies", WORLD), (
            f"the name {WORLD!r} is reserved for the fixed frame (expected another body name)"
        )


def _link_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """Every joint's parent is a body or the world, and its child is a body."""
    bodies = [b for b in _body_names(data) if b != WORLD]
    for name, spec in _joint_specs(data).items():
        parent, child = spec.get("parent"), spec.get("child")
        if isinstance(parent, str) and parent != WORLD and parent not in bodies:
            allowed = _allowed([WORLD, *bodies])
            yield ("joints", name, "parent"), f"unknown body {parent!r} ({allowed})"
        if child == WORLD:
            yield ("joints", name, "child"), f"the world cannot be a child ({_allowed(bodies)})"
        elif isinstance(child, str) and child not in bodies:
            yield ("joints", name, "child"), f"unknown body {child!r} ({_allowed(bodies)})"


def _parent_count_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """Each body is the child of exactly one joint."""
    owners: dict[str, list[str]] = {}
    for name, spec in _joint_specs(data).items():
        if isinstance(spec.get("child"), str):
            owners.setdefault(spec["child"], []).append(name)
    for body in _body_names(data):
        joints = owners.get(body, [])
        if body != WORLD and not joints:
            yield ("bodies", body), (
                f"body {body!r} is not attached: no joint has it as child (expected exactly one)"
            )
        for extra in joints[1:]:
            yield ("joints", extra, "child"), (
                f"body {body!r} is already the child of joint {joints[0]!r} "
                "(each body must be the child of exactly one joint)"
            )


def _cycle_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """The bodies form a tree rooted at the world: no chain of parents may loop."""
    parent_of = _parent_map(data)
    seen: set[frozenset[str]] = set()
    for body in parent_of:
        cycle = _cycle_through(body, parent_of)
        if cycle and frozenset(cycle) not in seen:
            seen.add(frozenset(cycle))
            joints = [parent_of[b][0] for b in cycle]
            loop = " -> ".join([*cycle, cycle[0]])
            yield ("joints", joints[0]), (
                f"joints {', '.join(joints)} form a cycle: {loop} (parent -> child); "
                f"expected the bodies to form a tree rooted at {WORLD}"
            )


def _parent_map(data: dict[str, Any]) -> dict[str, tuple[str, str]]:
    """child body -> (its first joint, that joint's parent), in file order; malformed joints and
    joints whose child is the world (reported elsewhere) are left out."""
    parent_of: dict[str, tuple[str, str]] = {}
    for name, spec in _joint_specs(data).items():
        parent, child = spec.get("parent"), spec.get("child")
        if isinstance(parent, str) and isinstance(child, str) and child not in (WORLD, *parent_of):
            parent_of[child] = (name, parent)
    return parent_of


def _cycle_through(body: str, parent_of: Mapping[str, tuple[str, str]]) -> list[str] | None:
    """The loop reached by following parents up from ``body``, parent before child; None if none."""
    chain: list[str] = []
    current = body
    while current in parent_of and current not in chain:
        chain.append(current)
        current = parent_of[current][1]
    if current not in chain:
        return None
    loop = chain[chain.index(current):][::-1]
    rank = list(parent_of)  # start the loop at the body whose joint comes first in the file
    first = min(range(len(loop)), key=lambda i: rank.index(loop[i]))
    return loop[first:] + loop[:first]


def _field_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """A joint carries only the fields its type allows (a floating joint has no attachment
    points or motor limits: its child's frame origin is the floating frame), and a type that
    cannot carry a motor is not actuated."""
    for name, spec in _joint_specs(data).items():
        kind = _kind(spec, data)
        if kind is None:
            continue  # an unknown type: the schema reports it
        if not kind.actuatable and spec.get("actuated") is True:
            yield ("joints", name, "actuated"), (
                f"a {kind.name} joint is never actuated (expected false, or leave it out)"
            )
        for key in (*kind.forbidden_fields(), *kind.forbidden_geometry()):
            if key in spec:
                yield ("joints", name, key), (
                    f"{key!r} is not allowed on a {kind.name} joint (allowed: {_allowed_fields(kind)})"
                )


def _allowed_fields(kind: JointType) -> str:
    """'type, parent, child, actuated: false, range': the fields a joint of ``kind`` may have."""
    fields = [*COMMON_FIELDS, *kind.fields, *kind.geometry]
    return ", ".join("actuated: false" if f == "actuated" and not kind.actuatable else f for f in fields)


def _floating_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """A floating joint hangs from the world, is the only one of its kind and is the only root
    of the tree."""
    specs = _joint_specs(data)
    floating = _floating_joints(data)
    for name in floating:
        parent = specs[name].get("parent")
        if isinstance(parent, str) and parent != WORLD:
            yield ("joints", name, "parent"), (
                f"a {_type_name(specs[name])} joint must have parent {WORLD!r} (it is the root of "
                f"the tree), got {parent!r}"
            )
    for extra in floating[1:]:
        yield ("joints", extra, "type"), (
            f"a second {_type_name(specs[extra])} joint (the first is {floating[0]!r}); "
            "a model has at most one floating base"
        )
    if floating and specs[floating[0]].get("parent") == WORLD:
        base = floating[0]
        bodies = [b for b in _body_names(data) if b != WORLD]
        for name, spec in specs.items():
            if name not in floating and spec.get("parent") == WORLD:
                yield ("joints", name, "parent"), (
                    f"the {_type_name(specs[base])} joint {base!r} must be the only joint on the world "
                    f"(expected a body; {_allowed(bodies)})"
                )

def _contact_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """Every contact sits on a body that exists."""
    contacts = data.get("contacts")
    if not isinstance(contacts, dict):
        return
    bodies = [b for b in _body_names(data) if b != WORLD]
    for name, spec in contacts.items():
        body = spec.get("body") if isinstance(spec, dict) else None
        if isinstance(body, str) and body not in bodies:
            yield ("contacts", name, "body"), f"unknown body {body!r} ({_allowed(bodies)})"
