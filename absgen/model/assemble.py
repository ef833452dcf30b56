"""Building the immutable :class:`~absgen.model.types.Model` from checked plain data.

Only data that passed every schema and semantic check reaches here, so every field has the
right type and range; this module only fills in the documented defaults (children at the
parent's tip, mid-link centres of mass, thin-rod inertias, actuated joints, friction 1, ...) and
sorts the joints parents first.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from . import geometry
from .joints import (
    DEFAULT_EULER,
    DEFAULT_JOINT_TYPE,
    SPATIAL_ANGLE_NAMES,
    axis_suffixes,
    floating_axes,
    joint_type,
)
from .raw import FREE, REST, topological_order
from .types import (
    DEFAULT_ROLL_LIMIT,
    DEFAULT_SCHEME,
    IDENTITY,
    STANDARD_GRAVITY,
    WORLD,
    Body,
    Contact,
    Joint,
    Mat3,
    Model,
    State,
    Task,
    Vec3,
)

DEFAULT_GRAVITY = STANDARD_GRAVITY
DEFAULT_EFFORT_WEIGHT = 1.0
DEFAULT_TIME_WEIGHT = 0.0
DEFAULT_PENALTY_WEIGHT = 1000.0
DEFAULT_CONTACT_PENALTIES: dict[str, float] = {"contact": 1.0, "friction": 0.1, "slip": 0.1}
DEFAULT_FRICTION = 1.0
DEFAULT_GROUND_HEIGHT = 0.0
ORIGIN: Vec3 = (0.0, 0.0, 0.0)


def build_model(data: dict[str, Any], source: str) -> Model:
    """The Model, joints in topological order and body i being the child of joint i."""
    task = data["task"]
    dimension = int(data["dimension"])
    bodies = {name: _build_body(name, spec, dimension) for name, spec in data["bodies"].items()}
    joints = tuple(
        _build_joint(name, data["joints"][name], bodies, task.get("torque_limit"), dimension)
        for name in topological_order(data["joints"])
    )
    return Model(
        name=data["name"],
        dimension=dimension,
        formulation=data["formulation"],
        gravity=float(data.get("gravity", DEFAULT_GRAVITY)),
        bodies=tuple(bodies[joint.child] for joint in joints),
        joints=joints,
        task=_build_task(task, sum(j.dofs for j in joints)),
        contacts=tuple(_build_contact(name, spec, bodies, dimension)
                       for name, spec in data.get("contacts", {}).items()),
        source=source,
    )


def _build_body(name: str, spec: Mapping[str, Any], dimension: int) -> Body:
    """A Body with the documented defaults: length |tip| when only tip is given, COM mid-link
    (tip/2), inertia of a uniform thin rod (2D) or from ``inertia`` / ``radius`` (3D)."""
    mass = float(spec["mass"])
    tip_point = _point(spec["tip"], dimension) if "tip" in spec else None
    length = float(spec["length"]) if "length" in spec else _norm(tip_point)  # type: ignore[arg-type]
    tip = tip_point if tip_point is not None else (0.0, 0.0, -length)
    com = _point(spec["com"], dimension) if "com" in spec else (tip[0] / 2, tip[1] / 2, tip[2] / 2)
    if dimension == 2:
        inertia = float(spec.get("inertia", mass * length**2 / 12))
        return Body(name=name, mass=mass, length=length, com=com, inertia=(inertia, inertia, 0.0),
                    tip_point=tip_point)
    matrix, _ = geometry.inertia_tensor(spec, length, tip)
    moments, products = geometry.principal_and_products(matrix)  # type: ignore[arg-type]
    roll_limit = spec.get("roll_limit", DEFAULT_ROLL_LIMIT)
    return Body(name=name, mass=mass, length=length, com=com, inertia=moments, products=products,
                tip_point=tip_point, roll_limit=None if roll_limit is None else float(roll_limit),
                euler=str(spec.get("euler", DEFAULT_EULER)))


def _build_joint(name: str, spec: Mapping[str, Any], bodies: Mapping[str, Body],
                 default_limit: float | None, dimension: int) -> Joint:
    """A Joint with the documented defaults, from its type's row of the joint table: attached at
    the parent's tip (the origin on the world), actuated if the type can and usually is, a
    range per coordinate for a several-coordinate type (the floating base, Hooke's, ball), the
    row's axes unless the file gives its own (normalised), the parent's frame as joint frame; a
    spatial floating base's angles about its body's ``euler`` axes (``joints.floating_axes``;
    the row's own for the default ZXY)."""
    kind = joint_type(spec.get("type", DEFAULT_JOINT_TYPE), dimension)
    parent = spec["parent"]
    actuated = kind.actuatable and bool(spec.get("actuated", kind.actuated_by_default))
    if "parent_point" in spec:
        parent_point = _point(spec["parent_point"], dimension)
    else:
        parent_point = ORIGIN if parent == WORLD else bodies[parent].tip
    axes = _axes(spec, dimension)
    euler = bodies[spec["child"]].euler
    if kind.is_floating and dimension == 3 and euler != DEFAULT_EULER:
        axes = floating_axes(euler)
    suffixes = axis_suffixes(kind, axes)
    bounds = spec.get("range")
    limits = _per_coordinate(spec.get("torque_limit", default_limit), suffixes, default_limit) if actuated else ()
    speeds = _per_coordinate(spec.get("max_speed"), suffixes, None) if actuated else ()
    scalar_limit = spec.get("torque_limit", default_limit)
    scalar_speed = spec.get("max_speed")
    return Joint(
        name=name,
        type=kind.name,
        parent=parent,
        child=spec["child"],
        parent_point=parent_point,
        child_point=_point(spec["child_point"], dimension) if "child_point" in spec else ORIGIN,
        actuated=actuated,
        torque_limit=_finite(scalar_limit) if actuated and not isinstance(scalar_limit, dict) else None,
        range=None if bounds is None or kind.range_is_mapping else (float(bounds[0]), float(bounds[1])),
        max_speed=float(scalar_speed) if actuated and _is_number(scalar_speed) else None,
        base_range=_base_range(suffixes, spec.get("range", {})) if kind.range_is_mapping else (),
        dimension=dimension,
        orientation=_orientation(spec),
        axes=axes,
        torque_limits=limits if isinstance(spec.get("torque_limit"), dict) else (),
        max_speeds=speeds if isinstance(scalar_speed, dict) else (),
    )


def _axes(spec: Mapping[str, Any], dimension: int) -> tuple[Vec3, ...]:
    """The file's axis (one) or axes (a Hooke's two, made exactly perpendicular), normalised;
    () for the row's defaults."""
    if "axis" in spec:
        return (geometry.direction(spec["axis"], dimension),)  # type: ignore[return-value]
    if "axes" in spec:
        a1, a2 = (geometry.direction(a, dimension) for a in spec["axes"])
        return geometry.hooke_axes(a1, a2)  # type: ignore[arg-type, return-value]
    return ()


def _orientation(spec: Mapping[str, Any]) -> Mat3:
    """The joint frame in the parent's (checked), the identity by default."""
    if "orientation" not in spec:
        return IDENTITY
    matrix, _ = geometry.orientation(spec["orientation"])
    return matrix  # type: ignore[return-value]


def _per_coordinate(value: Any, suffixes: tuple[str, ...], default: float | None) -> tuple[float | None, ...]:
    """A number, or a mapping by coordinate suffix (missing ones take ``default``), as one
    finite value or None per coordinate."""
    if isinstance(value, dict):
        return tuple(_finite(value.get(s, default)) for s in suffixes)
    return tuple(_finite(value) for _ in suffixes)


def _finite(value: Any) -> float | None:
    """None for None or .inf (no limit), else the float."""
    return None if value is None or math.isinf(float(value)) else float(value)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _base_range(suffixes: tuple[str, ...], spec: Mapping[str, list[float]]) -> tuple[tuple[float, float] | None, ...]:
    """A several-coordinate joint's range mapping as (lower, upper) or None (unlimited) per
    coordinate, in coordinate order."""
    return tuple(None if axis not in spec else (float(spec[axis][0]), float(spec[axis][1]))
                 for axis in suffixes)


def _build_contact(name: str, spec: Mapping[str, Any], bodies: Mapping[str, Body], dimension: int) -> Contact:
    """A Contact; the point defaults to the body's tip and friction to 1."""
    point = _point(spec["point"], dimension) if "point" in spec else bodies[spec["body"]].tip
    return Contact(name=name, body=spec["body"], point=point,
                   friction=float(spec.get("friction", DEFAULT_FRICTION)))


def _build_task(spec: Mapping[str, Any], n_coordinates: int) -> Task:
    """The Task with the documented defaults (effort weight 1, time weight 0, penalty 1000)."""
    objective = spec.get("objective", {})
    penalties = {**DEFAULT_CONTACT_PENALTIES, **spec.get("contact_penalties", {})}
    scaling = spec.get("time_scaling")
    distance = spec.get("distance")
    return Task(
        nodes=int(spec["nodes"]),
        time_step=float(spec["time_step"]),
        initial=_build_state(spec["initial"], n_coordinates),
        final=_build_state(spec["final"], n_coordinates),
        effort_weight=float(objective.get("effort", DEFAULT_EFFORT_WEIGHT)),
        distance=None if distance is None else float(distance),
        time_scaling=None if scaling is None else (float(scaling[0]), float(scaling[1])),
        time_weight=float(objective.get("time", DEFAULT_TIME_WEIGHT)),
        penalty_weight=float(objective.get("penalty", DEFAULT_PENALTY_WEIGHT)),
        contact_penalties=tuple(float(penalties[k]) for k in DEFAULT_CONTACT_PENALTIES),
        ground_height=float(spec.get("ground_height", DEFAULT_GROUND_HEIGHT)),
        final_joint_bounds=tuple((name, float(lo), float(hi)) for name, (lo, hi)
                                 in spec.get("final_bounds", {}).get("joints", {}).items()),
        final_body_bounds=_body_bounds(spec.get("final_bounds", {}).get("bodies", {})),
        collocation=str(spec.get("collocation", DEFAULT_SCHEME)),
        ipopt_options=tuple((str(k), _option_value(v)) for k, v in spec.get("ipopt", {}).items()),
    )


def _option_value(value: Any) -> str | int | float:
    """An Ipopt option's value as the schema admits it: text, integer or (finite) number."""
    if isinstance(value, str):
        return value
    return int(value) if isinstance(value, int) else float(value)


def _body_bounds(spec: Mapping[str, Mapping[str, list[float]]]) -> tuple[tuple[str, str, float, float], ...]:
    """(body, angle, lower, upper) per bound, bodies in file order, angles yaw, roll, pitch."""
    return tuple((body, angle, float(angles[angle][0]), float(angles[angle][1]))
                 for body, angles in spec.items() for angle in SPATIAL_ANGLE_NAMES if angle in angles)


def _build_state(spec: Mapping[str, Any], n_coordinates: int) -> State:
    """A State; q defaults to all free (only reachable with task.distance), v to rest."""
    return State(q=_boundary(spec.get("q", FREE), n_coordinates),
                 v=_boundary(spec.get("v", REST), n_coordinates))


def _boundary(value: str | list[Any], n_coordinates: int) -> tuple[float | None, ...]:
    """A boundary vector: 'free' -> all None, 'rest' -> all 0, a list -> floats and None (free)."""
    if value == FREE:
        return (None,) * n_coordinates
    if value == REST:
        return (0.0,) * n_coordinates
    return tuple(None if x is None or x == FREE else float(x) for x in value)


def _point(values: list[float], dimension: int) -> Vec3:
    """A file point in the stored 3D form: [x, z] -> (x, 0, z) in 2D, [x, y, z] in 3D."""
    return geometry.vector(values, dimension)


def _norm(v: Vec3) -> float:
    return math.sqrt(sum(x * x for x in v))
