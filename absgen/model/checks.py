"""Pass 3 of loading a model: the semantic checks the JSON Schema cannot express.

Joint parents, children and contact bodies exist, every name keeps the name rule, the bodies form
a tree rooted at the world (or at the one floating base), floating joints follow their rules,
ranges and time scaling are ordered, the task states have one entry per generalised coordinate,
and no number is .nan (or .inf where that means nothing). Every check works on plain data that
may also have schema errors, so each skips values of the wrong type; problems are
``(field path, message)`` pairs that the loader later gives file lines.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from .errors import FieldPath, Issue
from .joints import (
    COMMON_FIELDS,
    DEFAULT_JOINT_TYPE,
    JointType,
    axis_suffixes,
    joint_types,
)
from .limits import MAX_BODIES, MAX_CONTACTS
from .names import name_problem
from .types import WORLD

FREE = "free"
"""Boundary word: the coordinate (or every coordinate) is not constrained. YAML null means the same."""
REST = "rest"
"""Boundary word for rates: all zero."""

BASE_RANGE_EXAMPLE = "{z: [0.3, .inf], pitch: [-0.5, 0.5]}"
"""How a floating joint's range reads, for messages."""

INFINITY_ALLOWED: dict[str, tuple[float, ...]] = {"range": (math.inf, -math.inf), "torque_limit": (math.inf,),
                                                  "final_bounds": (math.inf, -math.inf)}
"""Fields where .inf (or -.inf) is meaningful (no limit); everywhere else numbers must be finite."""


def semantic_issues(data: Any) -> Iterator[Issue]:
    """Mistakes the schema cannot see; each check skips values of the wrong type."""
    if not isinstance(data, dict) or _too_many_entries(data):
        return  # the schema reports a non-mapping and too many entries
    for check in (_name_issues, _link_issues, _parent_count_issues, _cycle_issues,
                  _field_issues, _floating_issues, _max_speed_issues, _contact_issues, _range_issues,
                  _task_issues, _state_length_issues, _state_range_issues):
        yield from check(data)
    yield from _non_finite_issues(data, ())


def _too_many_entries(data: dict[str, Any]) -> bool:
    """More bodies, joints or contacts than allowed: the checks below would cost O(n^2)."""
    limits = {"bodies": MAX_BODIES, "joints": MAX_BODIES, "contacts": MAX_CONTACTS}
    return any(isinstance(data.get(key), dict) and len(data[key]) > limit for key, limit in limits.items())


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


def _max_speed_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """A torque-speed limit needs a finite torque limit to scale (unactuated joints ignore both)."""
    task = data.get("task")
    default = task.get("torque_limit") if isinstance(task, dict) else None
    for name, spec in _joint_specs(data).items():
        kind = _kind(spec, data)
        if isinstance(spec.get("max_speed"), dict) or isinstance(spec.get("torque_limit"), dict):
            continue  # per-coordinate limits: checked by spatial_checks
        if ("max_speed" not in spec or kind is None or not kind.allows("max_speed")
                or not kind.actuatable or spec.get("actuated") is False):
            continue  # reported by _field_issues, or ignored without a motor
        limit = spec.get("torque_limit", default)
        if limit is None or (isinstance(limit, float) and math.isinf(limit)):
            yield ("joints", name, "max_speed"), (
                "max_speed needs a finite torque_limit "
                "(set torque_limit on the joint, or task.torque_limit)"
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


def _task_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """time_scaling is ordered around 1, distance needs a floating base (and fits fixed ends),
    and final.q may only be left out when a distance is given."""
    task = data.get("task")
    if not isinstance(task, dict):
        return
    scaling = task.get("time_scaling")
    if _numbers(scaling, 2) and not 0 < scaling[0] <= 1 <= scaling[1]:
        yield ("task", "time_scaling"), (
            f"expected [lower, upper] with 0 < lower <= 1 <= upper, got {scaling}"
        )
    distance = task.get("distance")
    floating = _floating_joints(data)
    if "distance" in task and not floating:
        kinds = " or ".join(f"type: {t.name}" for t in _types(data).values() if t.is_floating)
        yield ("task", "distance"), (
            f"needs a floating base (a joint with {kinds}); this model has none"
        )
    elif _is_number(distance) and (order := _joint_order(data)) and order[0] == floating[0]:
        base = floating[0]
        kind = _kind(_joint_specs(data)[base], data)
        i = kind.coordinate_index("x")  # the base comes first, so its coordinates are q[0:dofs]
        x0, x1 = (_state_entry(task, which, "q", i) for which in ("initial", "final"))
        if _is_number(x0) and _is_number(x1) and x1 - x0 < distance:
            yield ("task", "distance"), (
                f"the fixed final {kind.coordinate_names(base)[i]} ({x1}) is less than {distance} "
                f"beyond the initial one ({x0}); expected final x >= initial x + distance"
            )
    final = task.get("final")
    if isinstance(final, dict) and "q" not in final and "distance" not in task:
        yield ("task", "final", "q"), (
            "missing required field 'q' (required unless task.distance is given)"
        )


def _range_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """A one-coordinate joint's range is [lower, upper], a several-coordinate joint's (the
    floating base's) a mapping from coordinate to [lower, upper] (the schema accepts either shape
    for either type); lower < upper."""
    for name, spec in _joint_specs(data).items():
        bounds, path = spec.get("range"), ("joints", name, "range")
        kind = _kind(spec, data)
        if kind is not None and kind.range_is_mapping and isinstance(bounds, list):
            example = f", e.g. {BASE_RANGE_EXAMPLE}" if kind.is_floating and _dimension(data) == 2 else ""
            yield path, (
                f"a {kind.name} joint's range is a mapping from coordinate "
                f"({', '.join(suffixes_of(spec, kind, data))}) to [lower, upper]{example}; got a list"
            )
        elif kind is not None and kind.dofs and not kind.range_is_mapping and isinstance(bounds, dict):
            mapped = " or ".join(t.name for t in _types(data).values() if t.range_is_mapping)
            what = "angle" if kind.coordinates[0].kind == "rotation" else "position"
            yield path, (
                f"a {kind.name} joint's range is [lower, upper] on its {what} (a mapping per "
                f"coordinate is only for a {mapped} joint); got a mapping"
            )
        pairs = bounds.items() if isinstance(bounds, dict) else [((), bounds)]
        for axis, pair in pairs:
            if _numbers(pair, 2) and not any(_is_nan(v) for v in pair) and not pair[0] < pair[1]:
                yield path + ((axis,) if axis else ()), (
                    f"expected [lower, upper] with lower < upper, got {pair}"
                )


def _state_length_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """task.initial/final q and v lists have one entry per generalised coordinate."""
    order = _joint_order(data) or list(_joint_specs(data))
    coordinates = [c for _, c in _coordinates(data, order)]
    if not coordinates:
        return
    per = "joint" if coordinates == order else "coordinate"
    for which, key, values in _state_vectors(data):
        if isinstance(values, list) and len(values) != len(coordinates):
            yield ("task", which, key), (
                f"expected {_count(len(coordinates), 'value')} "
                f"(one per {per}: {', '.join(coordinates)}), got {len(values)}"
            )


def _state_range_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """Given boundary coordinates lie inside their range (else the problem is infeasible): a
    revolute joint's angle inside its range, a floating base's x, z or pitch inside the
    range given for that coordinate; free entries are not checked."""
    order = _joint_order(data)
    if not order:
        return
    coordinates = _coordinates(data, order)
    for which, key, values in _state_vectors(data):
        if key != "q" or not isinstance(values, list) or len(values) != len(coordinates):
            continue
        for i, ((name, coordinate), value) in enumerate(zip(coordinates, values)):
            bounds = _coordinate_range(data, name, coordinate)
            if bounds is not None and _is_number(value) and not bounds[0] <= value <= bounds[1]:
                owner = f"coordinate {coordinate!r}" if coordinate != name else f"joint {name!r}"
                yield ("task", which, "q", i), (
                    f"{value} is outside the range of {owner} "
                    f"(allowed: {_show(bounds[0])} to {_show(bounds[1])})"
                )


def _coordinate_range(data: dict[str, Any], joint: str, coordinate: str) -> list[float] | None:
    """The well-formed, ordered [lower, upper] that applies to ``coordinate`` (of ``joint``):
    the joint's range for a one-coordinate joint, the entry for that coordinate's suffix (x, z
    or pitch) for a several-coordinate one."""
    spec = _joint_specs(data).get(joint, {})
    kind = _kind(spec, data)
    bounds = spec.get("range")
    if kind is not None and kind.range_is_mapping:
        suffix = coordinate_suffix(joint, coordinate)
        bounds = bounds.get(suffix) if isinstance(bounds, dict) else None
    elif isinstance(bounds, dict):
        bounds = None
    return bounds if _numbers(bounds, 2) and bounds[0] < bounds[1] else None


def _non_finite_issues(node: Any, path: FieldPath) -> Iterator[Issue]:
    """No .nan anywhere (it passes every schema bound) and .inf only where it means 'no limit'."""
    if isinstance(node, float) and not math.isfinite(node):
        allowed = [value for key in path if isinstance(key, str) for value in INFINITY_ALLOWED.get(key, ())]
        if node not in allowed:
            infinities = " or ".join(_show(value) for value in allowed)
            extra = f" or {infinities} (no limit)" if infinities else ""
            yield path, f"expected a finite number{extra}, got {_show(node)}"
    elif isinstance(node, dict):
        for key, value in node.items():
            yield from _non_finite_issues(value, path + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _non_finite_issues(value, path + (i,))


# Small accessors that tolerate malformed data -----------------------------------------------


def _body_names(data: dict[str, Any]) -> list[str]:
    """Body names in file order ([] if bodies is not a mapping)."""
    bodies = data.get("bodies")
    return [b for b in bodies if isinstance(b, str)] if isinstance(bodies, dict) else []


def _joint_specs(data: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Joint name -> spec for the joints that are mappings, in file order."""
    joints = data.get("joints")
    if not isinstance(joints, dict):
        return {}
    return {name: spec for name, spec in joints.items() if isinstance(spec, dict)}


def _state_vectors(data: dict[str, Any]) -> Iterator[tuple[str, str, Any]]:
    """(initial|final, q|v, value) for each state vector present in the task."""
    task = data.get("task")
    for which in ("initial", "final"):
        state = task.get(which) if isinstance(task, dict) else None
        if isinstance(state, dict):
            for key in ("q", "v"):
                if key in state:
                    yield which, key, state[key]


def _joint_order(data: dict[str, Any]) -> list[str] | None:
    """Joint names in topological order, or None if some joint is malformed or not reachable
    from the world (then no order of q values is meaningful)."""
    joints = _joint_specs(data)
    if not isinstance(data.get("joints"), dict) or len(joints) != len(data["joints"]):
        return None
    order = topological_order(joints)
    return order if len(order) == len(joints) else None


def _dimension(data: Mapping[str, Any]) -> int:
    """3 for a file with ``dimension: 3``, else 2 (the schema reports any other value)."""
    return 3 if data.get("dimension") == 3 and not isinstance(data.get("dimension"), bool) else 2


def _types(data: Mapping[str, Any]) -> Mapping[str, JointType]:
    """The joint table's rows for the file's dimension."""
    return joint_types(_dimension(data))


def _kind(spec: Mapping[str, Any], data: Mapping[str, Any]) -> JointType | None:
    """The joint table's row (in the file's dimension) for ``spec``'s type (the default type if
    it gives none), or None for a type the table does not know or that is not a string (the
    schema reports those)."""
    name = spec.get("type", DEFAULT_JOINT_TYPE)
    return _types(data).get(name) if isinstance(name, str) else None


def suffixes_of(spec: Mapping[str, Any], kind: JointType, data: Mapping[str, Any]) -> tuple[str, ...]:
    """The joint's coordinate suffixes: the row's, or a Hooke's joint's named after its axes
    (``joints.axis_suffixes``) when ``axes`` is well formed."""
    axes = spec.get("axes")
    if _dimension(data) != 3 or not isinstance(axes, list) or not all(
            _numbers(a, 3) and all(abs(x) <= 1e9 and not _is_nan(x) for x in a) for a in axes):
        return kind.suffixes
    return axis_suffixes(kind, tuple(tuple(float(x) for x in a) for a in axes))  # type: ignore[misc]


def coordinate_suffix(joint: str, coordinate: str) -> str:
    """'' for a coordinate named after its joint, else the part after ``joint.``."""
    return "" if coordinate == joint else coordinate[len(joint) + 1:]


def _type_name(spec: Mapping[str, Any]) -> str:
    """The joint's type as written (for messages)."""
    return str(spec.get("type", DEFAULT_JOINT_TYPE))


def _floating_joints(data: dict[str, Any]) -> list[str]:
    """Names of the joints whose type is a floating base (``type: floating``), in file order."""
    return [name for name, spec in _joint_specs(data).items()
            if (kind := _kind(spec, data)) is not None and kind.is_floating]


def _coordinates(data: dict[str, Any], order: Iterable[str]) -> list[tuple[str, str]]:
    """(joint, coordinate name) for each generalised coordinate of the joints in ``order``, as the
    joint table names them: one per revolute joint, three (name.x, name.z, name.pitch) for a
    floating one; one (the joint's name) for a joint of unknown type."""
    specs = _joint_specs(data)
    coordinates: list[tuple[str, str]] = []
    for name in order:
        spec = specs.get(name, {})
        kind = _kind(spec, data)
        names = (name,) if kind is None else tuple(
            f"{name}.{s}" if s else name for s in suffixes_of(spec, kind, data))
        coordinates += [(name, coordinate) for coordinate in names]
    return coordinates


def _state_entry(task: dict[str, Any], which: str, key: str, index: int) -> Any:
    """Entry ``index`` of task[which][key] if that is a list long enough, else None."""
    state = task.get(which)
    values = state.get(key) if isinstance(state, dict) else None
    return values[index] if isinstance(values, list) and len(values) > index else None


def _is_number(value: Any) -> bool:
    """A real number (booleans excluded)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_nan(value: Any) -> bool:
    """A float .nan (reported by ``_non_finite_issues``; other checks skip it). Integers are never
    converted to float here: a 400-digit one would overflow."""
    return isinstance(value, float) and math.isnan(value)


def _numbers(value: Any, count: int) -> bool:
    """True if ``value`` is a list of exactly ``count`` real numbers (booleans excluded)."""
    return isinstance(value, list) and len(value) == count and all(_is_number(v) for v in value)


def _count(n: int, noun: str) -> str:
    """'1 value', '4 values'."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _allowed(names: Iterable[str]) -> str:
    """'allowed: a, b' for an unknown-body message."""
    names = list(names)
    return f"allowed: {', '.join(names)}" if names else "no bodies are defined"


def _show(value: Any) -> str:
    """A value as the user would recognise it from their YAML file."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, float) and not math.isfinite(value):
        return ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
    if isinstance(value, int) and abs(value) >= 10**15:
        return f"an integer of {len(str(abs(value)))} digits ({str(value)[:6]}...)"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# --------------------------------------------------------------------------------------------


def topological_order(joints: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Joint names with each parent body's joint before its children's, otherwise in file order.

    A stable Kahn sort: of the joints whose parent is already placed, always take the one
    listed first in the file, so a file that is already parent-first keeps its order. Joints
    not reachable from the world are left out.
    """
    names = list(joints)
    hanging: dict[str, list[int]] = {}
    for i, spec in enumerate(joints.values()):
        if isinstance(spec.get("parent"), str):
            hanging.setdefault(spec["parent"], []).append(i)
    ready = hanging.pop(WORLD, [])
    heapq.heapify(ready)
    order: list[str] = []
    while ready:
        name = names[heapq.heappop(ready)]
        order.append(name)
        child = joints[name].get("child")
        for i in hanging.pop(child, []) if isinstance(child, str) else []:
            heapq.heappush(ready, i)
    return order
