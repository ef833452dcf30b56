"""The one table of joint types: every fact a stage needs about a kind of joint, in one place.

Each stage asks this table instead of testing a joint's type by name: how many generalised
coordinates a joint owns and what they are called, which are translations and which rotations
(and about or along which axis), how many orientation-constraint rows and constraint torques the
joint adds in the absolute formulation, which model-file fields and limits apply to it, whether
it can carry a motor, and whether it is the floating base.

Two dimensions are registered, both usable in model files. Planar (``dimension: 2``):
``revolute`` (about +y), ``floating`` (x, z, pitch) and ``prismatic`` (along an axis in the
plane). Spatial (``dimension: 3``): ``revolute`` about one axis, ``hooke`` about two
perpendicular axes, ``ball`` (three angles, the ZXY sequence), ``prismatic`` along one axis,
``fixed`` and a 6-DoF ``floating`` base (x, y, z, then ZXY angles). Axes are given in the
joint frame (the parent's frame turned by the joint's ``orientation``); a ``Joint`` may replace
a revolute, hooke or prismatic row's default axes by its own.

In the absolute formulation every spatial body has three world angles (``rotations.SPATIAL``),
so a joint owns its translations plus its child's three angles, and holds them with
``absolute_constraints`` = absolute coordinates − dofs rows φ(q) = 0 (``constraint`` names
the rule, see ``ConstraintRule``), each with one constraint torque (seed §3.2.2): a revolute
joint 2 (eq. 3.2), a Hooke's joint 1 (eq. 3.3), a ball none. A prismatic or fixed joint keeps
its child's orientation equal to its parent's: 3 rows (the seed's logic carried on: without
constraints every absolute joint is a ball joint, so each rotational freedom the joint removes
is one row and one torque). ``joint_type`` refuses a type it does not know, naming the allowed
ones, and ``schema.json``'s ``type`` enums are tested against ``JOINT_TYPES`` (the planar rows,
``$defs/joint``) and ``joint_types(3)`` (``$defs/joint3``). Each row's ``fields`` (attachment
and limits) and ``geometry`` (axis, axes, orientation) are the model-file fields it accepts.

This module imports nothing from the rest of the package (``types.py`` imports it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

Axis = tuple[float, float, float]
"""A unit direction in the parent's (for a floating joint the world's) frame."""

X_AXIS: Axis = (1.0, 0.0, 0.0)
Y_AXIS: Axis = (0.0, 1.0, 0.0)
Z_AXIS: Axis = (0.0, 0.0, 1.0)

CoordinateKind = Literal["translation", "rotation"]

ConstraintRule = Literal["none", "axis", "perpendicular", "weld", "same_angle"]
"""How a joint holds its child's world angles in the absolute formulation, with a the joint
axis and (a, b, c) a right-handed orthonormal triad in the joint frame, each vector in the world
as carried by the parent's joint frame (ᵖ) or by the child's body frame (ᶜ):

- ``none``: no rows (planar joints, ball, floating base);
- ``axis``: aᵖ·bᶜ = 0, aᵖ·cᶜ = 0 (2 rows, seed eq. 3.2 with the axis as x̂, b as ŷ, c as ẑ);
- ``perpendicular``: a1ᵖ·a2ᶜ = 0, the parent's first axis ⟂ the child's second (1 row, eq. 3.3);
- ``weld``: aᵖ·bᶜ = 0, aᵖ·cᶜ = 0, bᵖ·cᶜ = 0 with (a, b, c) = (x̂, ŷ, ẑ) (3 rows: ``axis`` plus
  no turning about the axis);
- ``same_angle``: θ_child − θ_parent = 0 (1 row; the plane's weld, of a planar prismatic joint)."""

CONSTRAINT_ROWS: Mapping[str, int] = MappingProxyType({"none": 0, "axis": 2, "perpendicular": 1, "weld": 3,
                                                        "same_angle": 1})
"""Rows φ(q) = 0 of each ConstraintRule."""

COMMON_FIELDS: tuple[str, ...] = ("type", "parent", "child")
"""Model-file fields every joint has."""
OPTIONAL_FIELDS: tuple[str, ...] = ("parent_point", "child_point", "actuated", "torque_limit", "range",
                                    "max_speed")
"""Every other model-file field a joint may have (each type allows a subset)."""
GEOMETRY_FIELDS: tuple[str, ...] = ("axis", "axes", "orientation")
"""Model-file fields that place a joint's axes: ``axis`` (one coordinate's direction), ``axes``
(a Hooke's joint's two) and ``orientation`` (the joint frame in the parent's). Kept apart from
``OPTIONAL_FIELDS`` (attachment and limits): each row lists the ones it takes in ``geometry``."""
FORMULATION_NAMES: tuple[str, ...] = ("absolute", "relative")


@dataclass(frozen=True)
class JointCoordinate:
    """One generalised coordinate a joint owns.

    suffix: the coordinate's name after ``<joint>.`` (e.g. ``x``), or "" when the coordinate is
    called by the joint's own name (a one-coordinate joint). kind: translation (m) along
    ``axis`` or rotation (rad) about ``axis``.
    """

    suffix: str
    kind: CoordinateKind
    axis: Axis

    @property
    def unit(self) -> str:
        """'m' for a translation, 'rad' for a rotation."""
        return "m" if self.kind == "translation" else "rad"


@dataclass(frozen=True)
class JointType:
    """The facts of one joint type in one dimension.

    name: the model file's ``type`` value. dimension: 2 (planar, x–z plane) or 3.
    coordinates: the joint-space coordinates it owns, in order (translations before rotations).
    absolute_coordinates: coordinates it owns in the absolute formulation: its translations plus
    every world angle of its child (1 in the plane, 3 in space). absolute_constraints: the
    orientation-constraint rows φ(q) = 0 it adds in the absolute formulation (0 for a planar
    revolute joint, 2 for a spatial one, seed eq. 3.2; 1 for a Hooke's joint, eq. 3.3; 0 for a
    ball); each has one constraint torque, so constraint_torques == absolute_constraints.
    fields: the optional model-file fields it accepts besides type, parent and child.
    actuatable: it may carry a motor (one control input per rotation). actuated_by_default:
    the value of ``actuated`` when the file leaves it out. is_floating: the free base, the root
    of the tree: parent ``world``, at most one per model, the only joint on the world.
    range_as_bounds: the formulations in which its ``range`` is a plain bound on q (where its q
    are joint-space coordinates); elsewhere range-of-motion rows bound the joint angle.
    constraint: the rule of its absolute rows (``ConstraintRule``), ``absolute_constraints`` of them.
    """

    name: str
    dimension: int
    coordinates: tuple[JointCoordinate, ...]
    absolute_coordinates: int
    absolute_constraints: int
    fields: tuple[str, ...]
    actuatable: bool
    actuated_by_default: bool
    is_floating: bool
    range_as_bounds: tuple[str, ...]
    constraint: ConstraintRule = "none"
    geometry: tuple[str, ...] = ()
    """The ``GEOMETRY_FIELDS`` it accepts (a planar prismatic joint ``axis``; spatial joints
    ``axis`` or ``axes``, and ``orientation``)."""

    def __post_init__(self) -> None:
        if CONSTRAINT_ROWS[self.constraint] != self.absolute_constraints:
            raise ValueError(f"{self.name}: rule {self.constraint!r} has {CONSTRAINT_ROWS[self.constraint]} rows, "
                             f"not {self.absolute_constraints}")

    @property
    def axes(self) -> tuple[Axis, ...]:
        """The default axis of every coordinate, in order (joint frame; world for a floating base)."""
        return tuple(c.axis for c in self.coordinates)

    @property
    def dofs(self) -> int:
        """Generalised coordinates the joint owns in joint space (its degrees of freedom)."""
        return len(self.coordinates)

    @property
    def constraint_torques(self) -> int:
        """Constraint torques T_c the joint adds per node in the absolute formulation."""
        return self.absolute_constraints

    @property
    def point_rows(self) -> int:
        """Point-coincidence rows of a spatial joint in maximal coordinates: 3 less one per
        translation (a revolute joint 3, a prismatic one 2, the floating base 0)."""
        return 3 - len(self.translations)

    @property
    def suffixes(self) -> tuple[str, ...]:
        """The coordinates' suffixes in order ('' for a coordinate named after the joint)."""
        return tuple(c.suffix for c in self.coordinates)

    @property
    def translations(self) -> tuple[JointCoordinate, ...]:
        """The translational coordinates, in order."""
        return tuple(c for c in self.coordinates if c.kind == "translation")

    @property
    def rotations(self) -> tuple[JointCoordinate, ...]:
        """The rotational coordinates, in order."""
        return tuple(c for c in self.coordinates if c.kind == "rotation")

    @property
    def range_is_mapping(self) -> bool:
        """A joint with several coordinates takes ``range`` as a mapping from suffix to
        [lower, upper]; a one-coordinate joint takes one [lower, upper]."""
        return self.dofs > 1

    def allows(self, field: str) -> bool:
        """True if the model-file field ``field`` may appear on a joint of this type."""
        return field in COMMON_FIELDS or field in self.fields or field in self.geometry

    def forbidden_fields(self) -> tuple[str, ...]:
        """The optional joint fields (attachment and limits) this type refuses, in the format's order."""
        return tuple(f for f in OPTIONAL_FIELDS if f not in self.fields)

    def forbidden_geometry(self) -> tuple[str, ...]:
        """The ``GEOMETRY_FIELDS`` this type refuses, in the format's order."""
        return tuple(f for f in GEOMETRY_FIELDS if f not in self.geometry)

    def coordinate_names(self, joint_name: str) -> tuple[str, ...]:
        """Joint-space coordinate names: ``(hip,)`` or ``(base.x, base.z, base.pitch)``."""
        return tuple(f"{joint_name}.{s}" if s else joint_name for s in self.suffixes)

    def absolute_coordinate_names(self, joint_name: str, child: str,
                                  angle_names: tuple[str, ...] | None = None) -> tuple[str, ...]:
        """Names of the coordinates the joint owns in the absolute formulation: translations keep
        their joint-space names; the child's world angle is named after the child body in the
        plane (``shank``), its three world angles ``shank.yaw``, ``shank.roll``, ``shank.pitch``
        in space, in the order of the child's Euler sequence (``angle_names``, by default
        ``SPATIAL_ANGLE_NAMES``, ZXY; ``euler_angle_names``)."""
        angles = self.absolute_coordinates - len(self.translations)
        translations = tuple(f"{joint_name}.{c.suffix}" if c.suffix else joint_name for c in self.translations)
        if angles == 1:
            return (*translations, child)
        if angles == len(SPATIAL_ANGLE_NAMES):
            return (*translations, *(f"{child}.{a}" for a in (angle_names or SPATIAL_ANGLE_NAMES)))
        raise NotImplementedError(f"{self.name} (dimension {self.dimension}): {angles} world angles per body")

    def coordinate_index(self, suffix: str) -> int:
        """Position of the coordinate with ``suffix`` among the joint's own; ValueError if none."""
        return self.suffixes.index(suffix)


PLANAR_REVOLUTE = JointType(
    name="revolute", dimension=2,
    coordinates=(JointCoordinate("", "rotation", Y_AXIS),),
    absolute_coordinates=1, absolute_constraints=0,
    fields=OPTIONAL_FIELDS, actuatable=True, actuated_by_default=True, is_floating=False,
    range_as_bounds=("relative",),
)
"""Rotation about +y; absolute: the child's world angle, no constraint (seed §3.2.2)."""

PLANAR_FLOATING = JointType(
    name="floating", dimension=2,
    coordinates=(JointCoordinate("x", "translation", X_AXIS), JointCoordinate("z", "translation", Z_AXIS),
                 JointCoordinate("pitch", "rotation", Y_AXIS)),
    absolute_coordinates=3, absolute_constraints=0,
    fields=("actuated", "range"), actuatable=False, actuated_by_default=False, is_floating=True,
    range_as_bounds=FORMULATION_NAMES,
)
"""The planar free base: world x, z of the child's frame origin and its world pitch, which are
the same variables in both formulations (the parent is the world)."""

PLANAR_PRISMATIC = JointType(
    name="prismatic", dimension=2,
    coordinates=(JointCoordinate("", "translation", X_AXIS),),
    absolute_coordinates=2, absolute_constraints=1, constraint="same_angle",
    fields=OPTIONAL_FIELDS, actuatable=True, actuated_by_default=True, is_floating=False,
    range_as_bounds=FORMULATION_NAMES, geometry=("axis",),
)
"""Slider along an axis in the x–z plane (default +x: a cart-pole's cart); the child keeps its
parent's angle. Absolute: the translation, then the child's world angle held to the parent's by
one row (a constraint torque, as a spatial weld). Its range bounds the translation, the same
variable in both formulations."""

SPATIAL_ANGLE_NAMES: tuple[str, ...] = ("yaw", "roll", "pitch")
"""A spatial body's world angles in the default ZXY sequence ``absgen.physics.rotations.SPATIAL``
(about z, x, y)."""

DEFAULT_EULER = "ZXY"
"""The Euler sequence of a spatial body's world angles when its ``euler`` field says none."""
EULER_SEQUENCES: tuple[str, ...] = ("ZXY", "ZYX", "YXZ", "YZX", "XYZ", "XZY")
"""The Tait–Bryan sequences a body's ``euler`` may name: three distinct axes, intrinsic (each
rotation about the axis turned by the ones before), R = R_a1(θ1) R_a2(θ2) R_a3(θ3). Each angle
is named after its axis (x roll, y pitch, z yaw; ``AXIS_SUFFIXES``), so every sequence has the
angles yaw, roll and pitch, in its own order, and is singular where its middle angle is ±π/2
(det E = ±cos θ2): ZXY at roll ±π/2, ZYX at pitch ±π/2, XZY and YZX at yaw ±π/2."""


def euler_axes(sequence: str) -> tuple[int, ...]:
    """The axes (0 = x, 1 = y, 2 = z) of a sequence in ``EULER_SEQUENCES``: (2, 0, 1) for ZXY;
    ValueError naming the allowed ones for any other."""
    if sequence not in EULER_SEQUENCES:
        raise ValueError(f"unknown Euler sequence {sequence!r} (allowed: {', '.join(EULER_SEQUENCES)})")
    return tuple("XYZ".index(letter) for letter in sequence)


def euler_angle_names(sequence: str) -> tuple[str, ...]:
    """The angles' names of a sequence in order: ("yaw", "roll", "pitch") for ZXY, ("yaw",
    "pitch", "roll") for ZYX."""
    return tuple(AXIS_SUFFIXES[a] for a in euler_axes(sequence))


def singular_angle(sequence: str) -> str:
    """The middle angle of a sequence, whose ±π/2 is its singularity: "roll" for ZXY."""
    return euler_angle_names(sequence)[1]


def floating_axes(sequence: str) -> tuple[Axis, ...]:
    """A spatial floating base's six axes when its angles follow ``sequence``: world x, y, z for
    the translations, then the sequence's rotation axes ((z, x, y) for ZXY, the row's own)."""
    units = (X_AXIS, Y_AXIS, Z_AXIS)
    return (X_AXIS, Y_AXIS, Z_AXIS, *(units[a] for a in euler_axes(sequence)))


def euler_triples(names: tuple[str, ...] | list[str]) -> dict[str, tuple[int, int, int]]:
    """Owner → positions of its three Euler angles in ``names`` (coordinate names, in q order)
    for every owner ``X`` with all of ``X.yaw``, ``X.roll``, ``X.pitch``: a body's world angles
    in absolute spatial coordinates, a floating base's or ball joint's own angles in relative
    ones. Coordinates follow their sequence's order (``absolute_coordinate_names``, the floating
    base's axes), so the middle position is the singular angle. A Hooke's joint's two angles are
    no triple."""
    index = {name: i for i, name in enumerate(names)}
    triples = {}
    for name in names:
        owner, _, angle = name.rpartition(".")
        if owner and angle == "yaw" and all(f"{owner}.{a}" in index for a in SPATIAL_ANGLE_NAMES):
            triples[owner] = tuple(sorted(index[f"{owner}.{a}"] for a in SPATIAL_ANGLE_NAMES))
    return triples  # type: ignore[return-value]
SPATIAL_FIELDS: tuple[str, ...] = OPTIONAL_FIELDS
"""Attachment and limit fields of a spatial joint between bodies (its ``geometry`` adds axes and
orientation)."""
ONE_AXIS: tuple[str, ...] = ("axis", "orientation")
"""Geometry of a spatial revolute or prismatic joint."""


def _rotations(*pairs: tuple[str, Axis]) -> tuple[JointCoordinate, ...]:
    """Rotational coordinates from (suffix, axis) pairs."""
    return tuple(JointCoordinate(suffix, "rotation", axis) for suffix, axis in pairs)


def _translations(*pairs: tuple[str, Axis]) -> tuple[JointCoordinate, ...]:
    """Translational coordinates from (suffix, axis) pairs."""
    return tuple(JointCoordinate(suffix, "translation", axis) for suffix, axis in pairs)


_EULER = (("yaw", Z_AXIS), ("roll", X_AXIS), ("pitch", Y_AXIS))

SPATIAL_REVOLUTE = JointType(
    name="revolute", dimension=3, coordinates=_rotations(("", Y_AXIS)),
    absolute_coordinates=3, absolute_constraints=2, constraint="axis",
    fields=SPATIAL_FIELDS, actuatable=True, actuated_by_default=True, is_floating=False,
    range_as_bounds=("relative",), geometry=ONE_AXIS,
)
"""The seed's rotary joint: one angle about its axis (default +y, the planar pitch, so a planar
model written in 3D keeps its axes); absolute: 3 world angles held by 2 rows (eq. 3.2)."""

SPATIAL_HOOKE = JointType(
    name="hooke", dimension=3, coordinates=_rotations(("roll", X_AXIS), ("pitch", Y_AXIS)),
    absolute_coordinates=3, absolute_constraints=1, constraint="perpendicular",
    fields=SPATIAL_FIELDS, actuatable=True, actuated_by_default=True, is_floating=False,
    range_as_bounds=("relative",), geometry=("axes", "orientation"),
)
"""Universal joint: first about the joint frame's x (fixed in the parent: a hip's abduction),
then about the turned y (fixed in the child: the hip's pitch); absolute: 1 row (eq. 3.3)."""

SPATIAL_BALL = JointType(
    name="ball", dimension=3, coordinates=_rotations(*_EULER),
    absolute_coordinates=3, absolute_constraints=0, constraint="none",
    fields=SPATIAL_FIELDS, actuatable=True, actuated_by_default=False, is_floating=False,
    range_as_bounds=("relative",), geometry=("orientation",),
)
"""Spherical joint: the child's orientation in the joint frame as ZXY angles; absolute: the
child's three world angles, no row (seed §3.2.2). Unactuated unless asked."""

SPATIAL_PRISMATIC = JointType(
    name="prismatic", dimension=3, coordinates=_translations(("", X_AXIS)),
    absolute_coordinates=4, absolute_constraints=3, constraint="weld",
    fields=SPATIAL_FIELDS, actuatable=True, actuated_by_default=True, is_floating=False,
    range_as_bounds=FORMULATION_NAMES, geometry=ONE_AXIS,
)
"""Slider along its axis (default +x: a cart); the child turns with the parent. Absolute: the
translation plus the child's three world angles, welded to the parent's by 3 rows. Its range is
a bound on the translation, which is the same variable in both formulations."""

SPATIAL_FIXED = JointType(
    name="fixed", dimension=3, coordinates=(),
    absolute_coordinates=3, absolute_constraints=3, constraint="weld",
    fields=("parent_point", "child_point"), actuatable=False, actuated_by_default=False,
    is_floating=False, range_as_bounds=(), geometry=("orientation",),
)
"""Welds the child to the parent: no coordinate in joint space; absolute: 3 angles, 3 rows."""

SPATIAL_FLOATING = JointType(
    name="floating", dimension=3,
    coordinates=(*_translations(("x", X_AXIS), ("y", Y_AXIS), ("z", Z_AXIS)), *_rotations(*_EULER)),
    absolute_coordinates=6, absolute_constraints=0, constraint="none",
    fields=("actuated", "range"), actuatable=False, actuated_by_default=False, is_floating=True,
    range_as_bounds=FORMULATION_NAMES,
)
"""The 6-DoF free base: world x, y, z of the child's frame origin and its world ZXY angles, the
same variables in both formulations (the parent is the world)."""

_TYPES_BY_DIMENSION: Mapping[int, Mapping[str, JointType]] = MappingProxyType({
    2: MappingProxyType({t.name: t for t in (PLANAR_REVOLUTE, PLANAR_FLOATING, PLANAR_PRISMATIC)}),
    3: MappingProxyType({t.name: t for t in (SPATIAL_REVOLUTE, SPATIAL_HOOKE, SPATIAL_BALL, SPATIAL_PRISMATIC,
                                             SPATIAL_FIXED, SPATIAL_FLOATING)}),
})

JOINT_TYPES: Mapping[str, JointType] = _TYPES_BY_DIMENSION[2]
"""The planar joint types (``dimension: 2``) by name, in the format's order; ``joint_types(3)``
has the spatial ones."""

DEFAULT_JOINT_TYPE = PLANAR_REVOLUTE.name
"""The type of a joint whose ``type`` the file leaves out."""


def joint_type(name: str, dimension: int = 2) -> JointType:
    """The row for joint type ``name`` in ``dimension``; ValueError naming the allowed types."""
    types = _TYPES_BY_DIMENSION.get(dimension)
    if types is None:
        known = ", ".join(map(str, _TYPES_BY_DIMENSION))
        raise ValueError(f"no joint types for dimension {dimension!r} (allowed dimensions: {known})")
    if name not in types:
        raise ValueError(f"unknown joint type {name!r} (allowed: {', '.join(types)})")
    return types[name]


AXIS_SUFFIXES: Mapping[int, str] = MappingProxyType({0: "roll", 1: "pitch", 2: "yaw"})
"""The name of a rotation about the joint frame's x, y or z (the world angles' names)."""


def axis_suffixes(kind: JointType, axes: tuple[Axis, ...] = ()) -> tuple[str, ...]:
    """The coordinates' suffixes of a joint of ``kind`` with ``axes`` (() for the row's own).

    A Hooke's joint about two basis axes of its joint frame names its coordinates after them
    (``roll`` about ±x, ``pitch`` about ±y, ``yaw`` about ±z): a spine turning in pitch, then
    yaw has coordinates ``spine.pitch`` and ``spine.yaw``. A floating base whose angles follow
    another Euler sequence (its body's ``euler``; axes x, y, z, then that sequence's) keeps x, y,
    z and names its angles after their axes: ``base.yaw``, ``base.pitch``, ``base.roll`` for
    ZYX. Any other case keeps the row's."""
    if kind.is_floating and len(axes) == kind.dofs:
        turned = axis_suffixes(SPATIAL_BALL, axes[len(kind.translations):])
        return (*(c.suffix for c in kind.translations), *turned)
    if kind.dofs < 2 or len(axes) != kind.dofs or kind.translations:
        return kind.suffixes
    names = []
    for axis in axes:
        basis = [k for k in range(3) if abs(abs(axis[k]) - 1.0) < 1e-12 and all(
            abs(axis[j]) < 1e-12 for j in range(3) if j != k)]
        if not basis:
            return kind.suffixes
        names.append(AXIS_SUFFIXES[basis[0]])
    return tuple(names) if len(set(names)) == len(names) else kind.suffixes


def joint_types(dimension: int = 2) -> Mapping[str, JointType]:
    """Every registered joint type of ``dimension`` by name ({} for an unsupported dimension)."""
    return _TYPES_BY_DIMENSION.get(dimension, MappingProxyType({}))
