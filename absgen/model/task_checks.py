"""Pass 3 of loading a model, the checks of numbers: the task, its boundary states and the
joints' limits, as the JSON Schema cannot express them.

time_scaling is ordered around 1, a distance needs a floating base (and fits fixed ends), final.q
may only be left out when a distance is given; a torque-speed limit needs a finite torque limit;
ranges are [lower, upper] (a mapping per coordinate for a floating base) with lower < upper; the
task states have one entry per generalised coordinate, inside its range; and no number is .nan
(or .inf where that means nothing). ``checks.semantic_issues`` runs these after the structural
checks; like those, each skips values of the wrong type.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

from .errors import FieldPath, Issue
from .raw import (
    _coordinates,
    _count,
    _dimension,
    _floating_joints,
    _is_nan,
    _is_number,
    _joint_order,
    _joint_specs,
    _kind,
    _numbers,
    _show,
    _state_entry,
    _state_vectors,
    _types,
    coordinate_suffix,
    suffixes_of,
)

BASE_RANGE_EXAMPLE = "{z: [0.3, .inf], pitch: [-0.5, 0.5]}"
"""How a floating joint's range reads, for messages."""

INFINITY_ALLOWED: dict[str, tuple[float, ...]] = {"range": (math.inf, -math.inf), "torque_limit": (math.inf,),
                                                  "final_bounds": (math.inf, -math.inf)}
"""Fields where .inf (or -.inf) is meaningful (no limit); everywhere else numbers must be finite."""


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
