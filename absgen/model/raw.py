"""The plain data of a model file as the checks read it, before it is known to be well formed.

Accessors that tolerate malformed data (a section that is not a mapping, a joint of unknown
type), the joints' order (``topological_order``, also the order of q), the tests of values and
the wording of values in messages, and the words a task state may use instead of numbers.
Used by ``checks``, ``task_checks``, ``spatial_checks``, the loader and ``assemble``.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from .joints import EULER_SEQUENCES, DEFAULT_JOINT_TYPE, JointType, axis_suffixes, floating_axes, joint_types
from .types import WORLD

FREE = "free"
"""Boundary word: the coordinate (or every coordinate) is not constrained. YAML null means the same."""
REST = "rest"
"""Boundary word for rates: all zero."""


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
    (``joints.axis_suffixes``) when ``axes`` is well formed, a 3D floating base's angles in its
    child body's ``euler`` order."""
    if kind.is_floating and _dimension(data) == 3:
        bodies = data.get("bodies")
        body = bodies.get(spec.get("child")) if isinstance(bodies, dict) and isinstance(spec.get("child"), str) else None
        euler = body.get("euler") if isinstance(body, dict) else None
        return axis_suffixes(kind, floating_axes(euler)) if euler in EULER_SEQUENCES else kind.suffixes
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
    """A float .nan (reported by ``task_checks._non_finite_issues``; other checks skip it).
    Integers are never converted to float here: a 400-digit one would overflow."""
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
