"""Pass 3b of loading a model: geometry and per-coordinate checks, mostly for ``dimension: 3``.

What ``checks`` does not cover and the schema cannot express:

- bodies: ``length`` or ``tip`` (2D and 3D); in 3D an inertia (``inertia`` or ``radius``, not
  both) that is symmetric, positive definite and physical (the triangle inequalities), and no
  ``roll_limit`` on a floating base whose joint's ``range`` bounds the angle it would (roll,
  or the middle angle of the body's ``euler``) already;
- joints: non-zero axes, perpendicular Hooke's axes, an orientation that is one form and a
  proper rotation; per-coordinate ``torque_limit`` / ``max_speed`` / ``range`` mappings keyed
  by the joint's coordinates, each speed with a finite torque limit; 3D joint angles' bounds
  within [−π, π] (the absolute formulation reads them back with atan2);
- ``task.final_bounds``: known coordinate names, bodies and world angles, ordered bounds.

Like ``checks``, every function works on plain data that may have schema errors, skipping values
of the wrong shape, and yields ``(field path, message)`` pairs.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from typing import Any

from . import geometry
from .checks import _too_many_entries
from .errors import Issue
from .joints import DEFAULT_EULER, EULER_SEQUENCES, SPATIAL_ANGLE_NAMES, JointType, singular_angle
from .raw import (
    _allowed,
    _body_names,
    _coordinates,
    _dimension,
    _joint_order,
    _joint_specs,
    _kind,
    _show,
    suffixes_of,
)
from .raw import _is_number as _any_number
from .raw import _numbers as _any_numbers

PI_TEXT = "-pi to pi (-3.141592653589793 to 3.141592653589793)"
INERTIA_FIX = ("give inertia: [Ixx, Iyy, Izz] (kg m^2, about the centre of mass), or radius: (m) for a "
               "uniform solid cylinder along the link")


def geometry_issues(data: Any) -> Iterator[Issue]:
    """Every geometry and per-coordinate problem in ``data`` (see the module docstring)."""
    if not isinstance(data, dict) or _too_many_entries(data):
        return
    yield from _body_issues(data)
    for name, spec in _joint_specs(data).items():
        kind = _kind(spec, data)
        if kind is None:
            continue
        yield from _axis_issues(data, name, spec)
        if _dimension(data) == 3:
            yield from _orientation_issues(name, spec)
            yield from _limit_map_issues(data, name, spec, kind)
            yield from _angle_range_issues(data, name, spec, kind)
    yield from _final_bounds_issues(data)


# Bodies ---------------------------------------------------------------------------------------


def _body_issues(data: dict[str, Any]) -> Iterator[Issue]:
    bodies = data.get("bodies")
    dimension = _dimension(data)
    for name, spec in bodies.items() if isinstance(bodies, dict) else ():
        if not isinstance(spec, dict):
            continue
        path = ("bodies", name)
        if dimension == 2:
            continue  # the schema requires length; tip is 3D only
        if "length" not in spec and "tip" not in spec:
            yield path + ("length",), "missing required field 'length' (required unless tip is given)"
        tip = spec.get("tip")
        if _numbers(tip, dimension) and "length" not in spec and _zero(tip):
            yield path + ("tip",), f"tip {tip} is at the body's origin; give length, or a tip away from [0, ...]"
        if dimension == 3:
            yield from _inertia_issues(path, spec)
            yield from _roll_limit_issues(data, name, spec)


def _roll_limit_issues(data: dict[str, Any], name: str, spec: Mapping[str, Any]) -> Iterator[Issue]:
    """A floating base's middle Euler angle (roll for ZXY, ``joints.singular_angle``) has one
    bound: its joint's range on that angle or its body's roll_limit."""
    if "roll_limit" not in spec:
        return
    euler = spec.get("euler", DEFAULT_EULER)
    angle = singular_angle(euler) if euler in EULER_SEQUENCES else "roll"
    for joint, joint_spec in _joint_specs(data).items():
        kind = _kind(joint_spec, data)
        bounds = joint_spec.get("range")
        if (kind is not None and kind.is_floating and joint_spec.get("child") == name
                and isinstance(bounds, dict) and angle in bounds):
            yield ("bodies", name, "roll_limit"), (
                f"body {name!r} is the floating base, whose joint {joint!r} already bounds its {angle} "
                f"(range: {{{angle}: ...}}), the angle roll_limit bounds in its {euler} sequence; give one of the two")


def _inertia_issues(path: tuple[Any, ...], spec: Mapping[str, Any]) -> Iterator[Issue]:
    """A 3D body has one way of giving its inertia, and that inertia is a physical one."""
    if "inertia" in spec and "radius" in spec:
        yield path + ("radius",), "give inertia or radius, not both (radius makes a uniform cylinder)"
        return
    if "inertia" not in spec and "radius" not in spec:
        yield path, f"a 3D body needs its inertia: {INERTIA_FIX}"
        return
    if "products" in spec and "radius" in spec:
        yield path + ("products",), "products go with inertia [Ixx, Iyy, Izz]; a radius cylinder has none"
        return
    length, tip = _length_and_tip(spec)
    if not _well_formed_inertia(spec) or ("radius" in spec and (length is None or tip is None)):
        return  # the schema (or the length check) reports it; a given inertia needs neither
    matrix, problem = geometry.inertia_tensor(spec, length or 1.0, tip or (0.0, 0.0, -1.0))
    field = "radius" if "radius" in spec else "inertia"
    if problem is None and matrix is not None:
        problem = geometry.physical_problem(matrix)
    if problem is not None:
        yield path + (field,), problem


def _length_and_tip(spec: Mapping[str, Any]) -> tuple[float | None, geometry.Vec3 | None]:
    """(length, tip) of a 3D body spec as the assembler will build them, or None where malformed."""
    tip_value, length_value = spec.get("tip"), spec.get("length")
    tip = geometry.vector(tip_value, 3) if _numbers(tip_value, 3) else None
    if "length" in spec:
        length = float(length_value) if _is_number(length_value) and length_value > 0 else None
    else:
        length = math.sqrt(sum(x * x for x in tip)) if tip is not None else None
    if tip is None and "tip" not in spec and length is not None:
        tip = (0.0, 0.0, -length)
    return (length if length and length > 0 else None), tip


def _well_formed_inertia(spec: Mapping[str, Any]) -> bool:
    """The mass and the inertia (or radius) fields have the shapes the schema asks for."""
    if not (_is_number(spec.get("mass")) and spec["mass"] > 0):
        return False
    if "radius" in spec:
        return _is_number(spec["radius"]) and spec["radius"] > 0
    values = spec.get("inertia")
    if _numbers(values, 3):
        return "products" not in spec or _numbers(spec["products"], 3)
    return isinstance(values, list) and len(values) == 3 and all(
        _numbers(row, 3) or _is_number(row) for row in values)


# Joints -----------------------------------------------------------------------------------------


def _axis_issues(data: dict[str, Any], name: str, spec: Mapping[str, Any]) -> Iterator[Issue]:
    """Axes are non-zero (they are normalised), and a Hooke's joint's two are perpendicular."""
    dimension = _dimension(data)
    shape = "[x, z]" if dimension == 2 else "[x, y, z]"
    path = ("joints", name)
    axis = spec.get("axis")
    if _numbers(axis, dimension) and geometry.direction(axis, dimension) is None:
        yield path + ("axis",), f"axis {axis} is zero; expected a non-zero direction {shape} (any length)"
    axes = spec.get("axes")
    if dimension != 3 or not isinstance(axes, list) or len(axes) != 2 or not all(_numbers(a, 3) for a in axes):
        return
    units = [geometry.direction(a, 3) for a in axes]
    for i, unit in enumerate(units):
        if unit is None:
            yield path + ("axes", i), f"axis {axes[i]} is zero; expected a non-zero direction [x, y, z] (any length)"
    if all(units) and geometry.hooke_axes(units[0], units[1]) is None:  # type: ignore[arg-type]
        cosine = sum(a * b for a, b in zip(units[0], units[1]))  # type: ignore[arg-type]
        yield path + ("axes",), (
            f"a hooke joint's two axes must be perpendicular, got {axes} (cosine {cosine:.6g} between them, "
            f"allowed at most {geometry.PERPENDICULAR_TOLERANCE:g}); e.g. [[1, 0, 0], [0, 1, 0]] for roll then pitch")


def _orientation_issues(name: str, spec: Mapping[str, Any]) -> Iterator[Issue]:
    """One form of orientation, each part well formed, and a proper rotation."""
    value = spec.get("orientation")
    if not isinstance(value, dict) or not _well_formed_orientation(value):
        return
    _, problem = geometry.orientation(value)
    if problem is not None:
        field = ("matrix",) if "matrix" in value and len(value) == 1 else ()
        yield ("joints", name, "orientation", *field), problem


def _well_formed_orientation(value: Mapping[str, Any]) -> bool:
    angles_ok = all(_is_number(value[k]) for k in ("yaw", "roll", "pitch", "angle") if k in value)
    matrix = value.get("matrix")
    matrix_ok = "matrix" not in value or (isinstance(matrix, list) and len(matrix) == 3
                                          and all(_numbers(row, 3) for row in matrix))
    axis_ok = "axis" not in value or _numbers(value["axis"], 3)
    finite = all(math.isfinite(float(x)) for k in ("yaw", "roll", "pitch", "angle") if k in value
                 for x in [value[k]] if _is_number(x))
    return angles_ok and matrix_ok and axis_ok and finite


def _limit_map_issues(data: dict[str, Any], name: str, spec: Mapping[str, Any],
                      kind: JointType) -> Iterator[Issue]:
    """Per-coordinate torque_limit / max_speed / range mappings name the joint's coordinates; a
    one-coordinate joint takes a number; every coordinate with a max_speed has a finite limit."""
    suffixes = suffixes_of(spec, kind, data)
    for field in ("torque_limit", "max_speed", "range"):
        value = spec.get(field)
        if not isinstance(value, dict) or not kind.allows(field):
            continue
        if not kind.range_is_mapping:
            if field != "range":  # a range mapping on a one-coordinate joint: checks reports it
                yield ("joints", name, field), (
                    f"a {kind.name} joint has one coordinate: {field} is one number, not a mapping")
            continue
        for key in value:
            if key not in suffixes:
                yield ("joints", name, field, key), (
                    f"unknown field {_show(key)} (allowed: {', '.join(suffixes)}: the coordinates of "
                    f"{kind.name} joint {name!r})")
    yield from _speed_issues(data, name, spec, kind, suffixes)


def _speed_issues(data: dict[str, Any], name: str, spec: Mapping[str, Any], kind: JointType,
                  suffixes: tuple[str, ...]) -> Iterator[Issue]:
    """Each coordinate with a max_speed has a finite torque limit (its own, the joint's or the task's)."""
    speeds, limits = spec.get("max_speed"), spec.get("torque_limit")
    if not (isinstance(speeds, dict) or isinstance(limits, dict)) or "max_speed" not in spec:
        return  # plain numbers: checks._max_speed_issues
    if not kind.actuatable or spec.get("actuated", kind.actuated_by_default) is False:
        return
    task = data.get("task")
    default = task.get("torque_limit") if isinstance(task, dict) else None
    for suffix in suffixes:
        if isinstance(speeds, dict) and suffix not in speeds:
            continue
        limit = limits.get(suffix, default) if isinstance(limits, dict) else limits if "torque_limit" in spec else default
        if not _any_number(limit) or (isinstance(limit, float) and math.isinf(limit)):
            where = ("max_speed", suffix) if isinstance(speeds, dict) else ("max_speed",)
            yield ("joints", name, *where), (
                f"max_speed of coordinate {suffix!r} needs a finite torque limit "
                f"(set torque_limit: {{{suffix}: ..}} on the joint, or task.torque_limit)")


def _angle_range_issues(data: dict[str, Any], name: str, spec: Mapping[str, Any],
                        kind: JointType) -> Iterator[Issue]:
    """A 3D joint's angle bounds lie within [-pi, pi]: its coordinates are read back from the
    bodies' rotations with atan2 in the absolute formulation, so a wider bound means nothing.
    The floating base's angles are plain variables (within ±100 rad, like 2D angles)."""
    bounds = spec.get("range")
    suffixes = suffixes_of(spec, kind, data)
    pairs = (bounds.items() if isinstance(bounds, dict) and kind.range_is_mapping
             else [("", bounds)] if isinstance(bounds, list) and not kind.range_is_mapping else [])
    for key, pair in pairs:
        if key not in suffixes or not _bounds(pair):
            continue
        coordinate = kind.coordinates[suffixes.index(key)]
        path = ("joints", name, "range", *((key,) if key else ()))
        finite = [v for v in pair if math.isfinite(v)]
        if coordinate.kind == "rotation" and kind.is_floating:
            if any(abs(v) > 100 for v in finite):
                yield path, f"expected angle bounds from -100 to 100 rad, got {pair}"
        elif coordinate.kind == "rotation" and any(abs(v) > math.pi for v in finite):
            yield path, (f"expected bounds within {PI_TEXT} for a 3D joint angle, got {pair} (joint angles are "
                         "read back with atan2 in the absolute formulation); use .inf or -.inf for no limit")


# Task -------------------------------------------------------------------------------------------


def _final_bounds_issues(data: dict[str, Any]) -> Iterator[Issue]:
    """task.final_bounds names known coordinates, bodies and world angles, each lower < upper."""
    task = data.get("task")
    bounds = task.get("final_bounds") if isinstance(task, dict) else None
    if not isinstance(bounds, dict):
        return
    path = ("task", "final_bounds")
    joints = bounds.get("joints")
    if isinstance(joints, dict):
        order = _joint_order(data) or list(_joint_specs(data))
        names = [c for _, c in _coordinates(data, order)]
        for key, pair in joints.items():
            if key not in names:
                yield path + ("joints", key), f"unknown coordinate {_show(key)} (allowed: {', '.join(names)})"
            yield from _ordered(path + ("joints", key), pair)
    bodies = bounds.get("bodies")
    angles = SPATIAL_ANGLE_NAMES if _dimension(data) == 3 else ("pitch",)
    known = _body_names(data)
    for body, entry in bodies.items() if isinstance(bodies, dict) else ():
        if body not in known:
            yield path + ("bodies", body), f"unknown body {_show(body)} ({_allowed(known)})"
        for angle, pair in entry.items() if isinstance(entry, dict) else ():
            if angle not in angles and angle in SPATIAL_ANGLE_NAMES:
                yield path + ("bodies", body, angle), (
                    f"{angle!r} is a 3D world angle; a 2D body has only pitch (allowed: pitch)")
            yield from _ordered(path + ("bodies", body, angle), pair)


def _ordered(path: tuple[Any, ...], pair: Any) -> Iterator[Issue]:
    if _bounds(pair) and not pair[0] < pair[1]:
        yield path, f"expected [lower, upper] with lower < upper, got {pair}"


LARGEST = 1e9
"""Only numbers of at most this size (and finite) enter geometry: the schema refuses larger ones
(and .nan, .inf), and a 400-digit integer or 1e308 would overflow the arithmetic."""


def _is_number(value: Any) -> bool:
    """A real number small enough for geometry (see LARGEST); booleans excluded."""
    if not _any_number(value):
        return False
    if isinstance(value, int):
        return abs(value) <= LARGEST
    return math.isfinite(value) and abs(value) <= LARGEST


def _numbers(value: Any, count: int) -> bool:
    """A list of exactly ``count`` numbers fit for geometry."""
    return _any_numbers(value, count) and all(_is_number(v) for v in value)


def _bounds(value: Any) -> bool:
    """[lower, upper] of numbers, each fit for geometry or an infinity."""
    return _any_numbers(value, 2) and all(_is_number(v) or (isinstance(v, float) and math.isinf(v)) for v in value)


def _zero(values: list[Any]) -> bool:
    return all(v == 0 for v in values)
