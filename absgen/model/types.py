"""The immutable model: what a YAML file describes, after validation.

Every later stage (coordinates, dynamics, problem, codegen) reads these frozen dataclasses and
never changes them. Geometry is stored in 3D even for planar models: a 2D model lives in the
x–z plane (z up, gravity along −z, planar angles about +y), so a point written ``[x, z]`` in a
2D file is stored as ``(x, 0, z)``. That keeps every 2D model a valid 3D model.

Body-frame convention: a link's body frame has its origin at the joint to its parent and the
link extends along the body's −z axis, so a chain with all angles zero hangs straight down.

Spatial models (``dimension: 3``) store the same dataclasses with their 3D fields set: a body's
full inertia (``products``) and ``tip_point``, a joint's ``axes`` and ``orientation`` and, for a
several-coordinate joint, per-coordinate ``torque_limits`` / ``max_speeds``.

Generalised coordinates: joints are in topological order and each joint owns ``dofs``
consecutive coordinates, in joint order (``Model.coordinate_names``). A revolute joint owns one
(its angle); the floating joint of a floating-base model owns three (x, z, pitch of its child's
body-frame origin in the world; six in space: x, y, z, yaw, roll, pitch) and, being the root,
always comes first, so they are q[0:3] (q[0:6]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from .joints import (DEFAULT_EULER, EULER_SEQUENCES, SPATIAL_ANGLE_NAMES, JointType, axis_suffixes,
                     euler_angle_names, floating_axes, joint_type)

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
"""A 3 × 3 matrix as three rows."""

IDENTITY: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_TOLERANCE = 1e-9

WORLD = "world"
"""Name of the fixed world frame, usable as a joint parent."""

Formulation = Literal["absolute", "relative", "maximal"]
FORMULATIONS: tuple[str, ...] = ("absolute", "relative", "maximal")
"""Every formulation a model file's ``formulation`` may name; ``maximal`` (a position and a unit
quaternion per body, docs/architecture.md, "Maximal coordinates") only in a spatial model."""
MAXIMAL = "maximal"
"""The maximal-coordinate formulation's name (``absgen.physics.maximal``; spatial models only)."""
PAIR: tuple[str, ...] = ("absolute", "relative")
"""The seed chapter's two formulations: what ``--formulation both`` builds and ``absgen compare``
compares unless asked for all three."""
SPATIAL_ONLY: tuple[str, ...] = ("maximal",)
"""Formulations written for spatial models only (a planar model is refused)."""


def formulations_for(dimension: int) -> tuple[str, ...]:
    """The formulations a model of ``dimension`` can be built in (``--formulation all``)."""
    return FORMULATIONS if dimension == 3 else tuple(f for f in FORMULATIONS if f not in SPATIAL_ONLY)


STANDARD_GRAVITY = 9.81
"""m/s², the format's default gravity and the acceleration in ``Model.force_scale``."""

DEFAULT_ROLL_LIMIT = 1.3
"""rad: |world roll| ≤ this for every body of a spatial model whose world roll is a coordinate
(every body in absolute coordinates, the floating base in both), unless its ``roll_limit`` says
otherwise; for a body whose ``euler`` sequence is not ZXY the bound is on that sequence's middle
angle (``joints.singular_angle``: pitch for ZYX), the one whose ±π/2 is its singularity. The ZXY
world angles are singular at roll ±π/2 (det E = cos roll, M(q) and the joint-constraint Jacobian
lose rank there); 1.3 rad keeps |cos roll| ≥ 0.27 and leaves a leg or trunk more roll than legged
motions use. The margin was measured on the monoped drop test
from ten seeded starts (docs/benchmarks.md, "Drop tests from ten seeds, issue 19")."""

@dataclass(frozen=True)
class Body:
    """A rigid link.

    mass: kg, > 0. length: m, > 0 (distance from the parent joint to the tip along −z; with a
    ``tip_point`` the link's length, |tip| by default).
    com: centre of mass in the body frame, m (default: the middle of the link, tip/2).
    inertia: the diagonal (Ixx, Iyy, Izz) of the inertia tensor about the centre of mass in the
    body frame, kg·m² (default in 2D: a uniform thin rod, (m l²/12, m l²/12, 0); a 3D file gives
    it, or a cylinder ``radius``). Planar models use Iyy only. products: its off-diagonal entries (Ixy, Ixz, Iyz) (the tensor's, not their
    negatives), (0, 0, 0) for principal axes along the body's; ``inertia_matrix`` is the full
    symmetric 3 × 3, which must be positive semi-definite (a spatial model needs it definite,
    ``Model`` checks). com may be anywhere in the body frame.
    """

    name: str
    mass: float
    length: float
    com: Vec3
    inertia: Vec3
    products: Vec3 = (0.0, 0.0, 0.0)
    tip_point: Vec3 | None = None
    """Where the link ends in the body frame, if not at (0, 0, −length) (e.g. a trunk along +x)."""
    roll_limit: float | None = DEFAULT_ROLL_LIMIT
    """|θ2| ≤ roll_limit (rad) on the middle angle θ2 of the body's ``euler`` sequence (its world
    roll for the default ZXY) wherever that angle is a variable of a spatial NLP (every body in
    absolute coordinates; the floating base's in both, unless its joint's range gives one; in
    relative ones also at the last node where the task's final bounds read the body's world
    angles, ``nlp.transcription.final_roll_bodies``); None:
    unbounded, the body may reach its Euler singularity at θ2 = ±π/2. Unused in the plane."""
    euler: str = DEFAULT_EULER
    """The Tait–Bryan sequence of the body's world angles in a spatial model (``joints.EULER_SEQUENCES``):
    its coordinates in the absolute formulation, and a floating base's own angles in both. The
    angles are named after their axes (yaw z, roll x, pitch y) in the sequence's order. Unused
    in the plane."""

    def __post_init__(self) -> None:
        """Internal invariant (the loader checks user input first): a physical, PSD tensor, a
        registered Euler sequence."""
        if self.euler not in EULER_SEQUENCES:
            raise ValueError(f"body {self.name}: unknown Euler sequence {self.euler!r} "
                             f"(allowed: {', '.join(EULER_SEQUENCES)})")
        eigenvalues = _symmetric_eigenvalues(self.inertia_matrix)
        if min(eigenvalues) < -_TOLERANCE * max(1.0, max(eigenvalues)):
            raise ValueError(f"body {self.name}: inertia {self.inertia_matrix} is not positive semi-definite")

    @property
    def inertia_matrix(self) -> Mat3:
        """The symmetric inertia tensor about the COM in the body frame (rows)."""
        (ixx, iyy, izz), (ixy, ixz, iyz) = self.inertia, self.products
        return ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))

    @property
    def tip(self) -> Vec3:
        """The far end of the link in the body frame, where children attach by default and to
        which plots draw the link: ``tip_point``, else (0, 0, −length)."""
        return self.tip_point if self.tip_point is not None else (0.0, 0.0, -self.length)


@dataclass(frozen=True)
class Joint:
    """A joint between a parent (a body or the world) and a child body.

    type: a name in the joint table for ``dimension`` (``kind`` is its row, ``absgen.model.joints``;
    the spatial rows are described there): ``revolute`` (one angle about +y) or ``floating`` (a planar floating base: the child
    moves freely in the x–z plane; its coordinates are the world x, z of the child's body-frame
    origin and the child's world pitch). A floating joint always has parent ``world``, both
    attachment points at the origin, ``actuated`` False, no torque limit, and its limits in
    ``base_range`` (``range`` stays None).
    parent_point: attachment on the parent, in the parent's frame (world frame if the parent is
    the world). child_point: attachment on the child, in the child's frame.
    torque_limit: |u| ≤ torque_limit (N·m) for an actuated joint; None means unbounded.
    range: (lower, upper) bounds on a revolute joint's angle (rad), or None.
    dimension: 2 (planar) or 3 (spatial): the row of the joint table is ``type`` in it.
    orientation: rotation from the parent's frame to the joint frame, as rows of the matrix R
    whose columns are the joint frame's axes in the parent's frame (identity by default; a
    planar joint's is always the identity). A floating base's joint frame is the world's.
    axes: the coordinates' axes in the joint frame (unit vectors), or () for the row's default
    axes (``kind.axes``); a Hooke's joint's two must be perpendicular. A spatial floating base's
    are x, y, z and then its body's Euler sequence (``joints.floating_axes``; the loader sets
    them from the body's ``euler``), so its angles are that body's world angles in both
    formulations. ``joint_axes`` answers
    either way. With every coordinate at zero the child's body frame is the joint frame.
    base_range: a floating joint's (lower, upper) per coordinate x, z, pitch (m, m, rad), None
    for an unlimited coordinate; () for a revolute joint. The base coordinates are the same in
    both formulations, so these are plain bounds on q.
    max_speed: ω_max (rad/s), the no-load speed of a DC motor's torque–speed line:
    u ≤ torque_limit·(1 − ω/ω_max) and u ≥ −torque_limit·(1 + ω/ω_max) (braking is limited by
    torque_limit alone), or None (no speed dependence). Only set on actuated joints with a
    torque_limit.
    torque_limits / max_speeds: per-coordinate values (one entry per joint-space coordinate, in
    ``coordinate_names`` order, None for none) when the file gives a mapping by coordinate for a
    several-coordinate joint; () otherwise, when ``torque_limit`` / ``max_speed`` apply to every
    coordinate. Read them through ``coordinate_torque_limits`` / ``coordinate_max_speeds``.
    A planar prismatic joint may carry one axis in the x–z plane (y = 0); other planar joints
    use the row's axes.
    """

    name: str
    type: str
    parent: str
    child: str
    parent_point: Vec3
    child_point: Vec3
    actuated: bool
    torque_limit: float | None
    range: tuple[float, float] | None
    max_speed: float | None = None
    base_range: tuple[tuple[float, float] | None, ...] = ()
    dimension: int = 2
    orientation: Mat3 = IDENTITY
    axes: tuple[Vec3, ...] = ()
    torque_limits: tuple[float | None, ...] = ()
    max_speeds: tuple[float | None, ...] = ()

    def __post_init__(self) -> None:
        """Internal invariants (the loader builds only valid joints): a registered type, a proper
        rotation as orientation, one unit axis per coordinate, perpendicular Hooke's axes, a
        planar joint's axes in the x–z plane (a prismatic joint's only), per-coordinate limits
        of the right length."""
        kind = joint_type(self.type, self.dimension)
        if self.dimension == 2 and self.orientation != IDENTITY:
            raise ValueError(f"joint {self.name}: a planar joint has the identity orientation")
        if self.dimension == 2 and self.axes and (kind.rotations or any(abs(a[1]) > _TOLERANCE for a in self.axes)):
            raise ValueError(f"joint {self.name}: only a planar prismatic joint has its own axis, in the x–z plane")
        for what, values in (("torque_limits", self.torque_limits), ("max_speeds", self.max_speeds)):
            if values and len(values) != kind.dofs:
                raise ValueError(f"joint {self.name}: {len(values)} {what} for {kind.dofs} coordinates")
        _check_rotation(self.name, self.orientation)
        if self.axes and len(self.axes) != kind.dofs:
            raise ValueError(f"joint {self.name}: {len(self.axes)} axes for {kind.dofs} coordinates")
        if any(abs(_norm(a) - 1.0) > _TOLERANCE for a in self.axes):
            raise ValueError(f"joint {self.name}: axes {self.axes} must be unit vectors")
        if kind.is_floating and (self.orientation != IDENTITY or (
                self.axes and self.axes not in {floating_axes(e) for e in EULER_SEQUENCES})):
            raise ValueError(f"joint {self.name}: a floating base's joint frame is the world's and its "
                             "axes x, y, z then an Euler sequence's (joints.floating_axes)")
        if kind.constraint == "perpendicular" and abs(_dot(*self.joint_axes)) > _TOLERANCE:
            raise ValueError(f"joint {self.name}: a {kind.name} joint's axes {self.joint_axes} must be perpendicular")

    @property
    def kind(self) -> JointType:
        """This joint's row of the joint table (dofs, coordinate names, constraints, fields)."""
        return joint_type(self.type, self.dimension)

    @property
    def joint_axes(self) -> tuple[Vec3, ...]:
        """The axis of every coordinate in the joint frame: ``axes``, or the row's defaults."""
        return self.axes or self.kind.axes

    @property
    def dofs(self) -> int:
        """Number of generalised coordinates the joint owns: 1 (revolute) or 3 (floating)."""
        return self.kind.dofs

    @property
    def suffixes(self) -> tuple[str, ...]:
        """The coordinates' suffixes: the row's, or for a Hooke's joint about two basis axes the
        axes' names (``joints.axis_suffixes``: a spine about y then z has pitch and yaw)."""
        return axis_suffixes(self.kind, self.axes)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """``(name,)`` for a revolute joint; ``(name.x, name.z, name.pitch)`` for a floating one;
        ``(name.roll, name.pitch)`` for a Hooke's joint (see ``suffixes``)."""
        return tuple(f"{self.name}.{s}" if s else self.name for s in self.suffixes)

    @property
    def coordinate_ranges(self) -> tuple[tuple[float, float] | None, ...]:
        """(lower, upper) or None (unlimited) for each of the joint's own joint-space coordinates,
        in ``coordinate_names`` order: ``range`` for a one-coordinate joint, ``base_range`` (one
        entry per coordinate) for a joint with several."""
        if self.kind.range_is_mapping:
            return self.base_range or (None,) * self.dofs
        return (self.range,) if self.dofs else ()

    @property
    def coordinate_torque_limits(self) -> tuple[float | None, ...]:
        """|u| limit (N·m, N for a translation) or None per joint-space coordinate, for an
        actuated joint (one control input per coordinate); () for an unactuated one."""
        if not self.actuated:
            return ()
        return self.torque_limits or (self.torque_limit,) * self.dofs

    @property
    def coordinate_max_speeds(self) -> tuple[float | None, ...]:
        """No-load speed ω_max of each coordinate's torque–speed line, or None, for an actuated
        joint (``max_speeds``, else ``max_speed`` for each); () for an unactuated one."""
        if not self.actuated:
            return ()
        return self.max_speeds or (self.max_speed,) * self.dofs


@dataclass(frozen=True)
class Contact:
    """A point contact against flat ground (the line z = task.ground_height).

    body: the body carrying the contact point. point: the contact point in that body's frame
    (default the body's tip (0, 0, −length)). friction: Coulomb coefficient μ ≥ 0 (default 1).
    """

    name: str
    body: str
    point: Vec3
    friction: float = 1.0


@dataclass(frozen=True)
class State:
    """A joint-space boundary state: joint coordinates q and rates v, one entry per generalised
    coordinate (``Model.coordinate_names``): rad and rad/s for angles, m and m/s for a floating
    base's x and z. An entry of None is free: that coordinate is not constrained at this node."""

    q: tuple[float | None, ...]
    v: tuple[float | None, ...]


DEFAULT_SCHEME = "implicit_euler"
"""The collocation scheme of a task that names none (``absgen.nlp.schemes.SCHEMES`` has them all)."""


@dataclass(frozen=True)
class Task:
    """The trajectory-optimisation task.

    nodes: number of collocation nodes N (≥ 2). time_step: h in seconds, so the motion lasts
    (N − 1)·h (without time scaling). initial / final: joint-space boundary states.
    effort_weight: weight of Σ h_k‖u_k‖² in the objective.
    distance: the floating base's x must end at least this far (m) beyond where it starts;
    None means no such constraint (only set for models with a floating base).
    time_scaling: (lo, hi) with 0 < lo ≤ 1 ≤ hi: each interval's step is h_k = h·s_k with
    s_k ∈ [lo, hi], so the duration is free within bounds; None means fixed steps h.
    time_weight: weight of the total time Σ h_k in the objective.
    penalty_weight: P0, the weight of the sum of contact penalties in the objective.
    contact_penalties: relative weights (contact, friction, slip) of the three kinds of contact
    penalty inside that sum.
    ground_height: z of the flat ground the contacts touch, m.
    final_joint_bounds: (coordinate name, lower, upper) inequalities on joint-space coordinates
    at the last node (``Model.coordinate_names``; ±inf for an open side), e.g. the base at least
    0.2 m up: ("base.z", 0.2, inf).
    final_body_bounds: (body, angle, lower, upper) inequalities on a body's world Euler angle at
    the last node, angle one of ``Model.world_angle_names`` (pitch in the plane; yaw, roll,
    pitch in space), e.g. a thigh pitched forward: ("thigh", "pitch", 0.01, inf).
    collocation: the collocation scheme (``absgen.nlp.schemes.SCHEMES``): implicit_euler (the
    default), trapezoidal, hermite_simpson or radau3. ``nodes`` counts mesh nodes (interval
    ends) whatever the scheme; a scheme with interior points has (N − 1)·stride + 1 points.
    ipopt_options: (name, value) Ipopt options every solve of the task starts from (file
    order; value str, int or float), e.g. (("mu_strategy", "monotone"),): a task whose barrier
    needs another strategy says so once, in its file, for Python and C alike.
    """

    nodes: int
    time_step: float
    initial: State
    final: State
    effort_weight: float = 1.0
    distance: float | None = None
    time_scaling: tuple[float, float] | None = None
    time_weight: float = 0.0
    penalty_weight: float = 1000.0
    contact_penalties: tuple[float, float, float] = (1.0, 0.1, 0.1)
    ground_height: float = 0.0
    final_joint_bounds: tuple[tuple[str, float, float], ...] = ()
    final_body_bounds: tuple[tuple[str, str, float, float], ...] = ()
    collocation: str = DEFAULT_SCHEME
    ipopt_options: tuple[tuple[str, str | int | float], ...] = ()


@dataclass(frozen=True)
class Model:
    """A validated multibody model with its task.

    joints are in topological order (every parent before its children); joint i owns the next
    ``joints[i].dofs`` generalised coordinates in both formulations (planar; a spatial model's
    absolute coordinates are laid out by ``absgen.physics.coordinates``), so for a model of revolute
    joints only, joint i owns coordinate i. A floating base is always joints[0] (coordinates
    0..2, 0..5 in space). contacts are in file order. dimension 3 (spatial) models come from
    ``dimension: 3`` files (docs/model-format.md, "3D models"), from a URDF (docs/urdf.md) or are
    built in Python.
    """

    name: str
    dimension: int
    formulation: Formulation
    gravity: float
    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    task: Task
    contacts: tuple[Contact, ...] = ()
    source: str | None = field(default=None, compare=False)
    inputs: tuple[tuple[str, str], ...] = field(default=(), compare=False)
    """(file name, SHA-256 of its bytes) of every file the model was read from besides the model
    file itself (a URDF, ``absgen.model.robot_file``); they enter the build's layout.json, so a
    changed URDF is a different build."""

    def __post_init__(self) -> None:
        """Internal invariants: every joint is of the model's dimension, a spatial body's inertia
        is positive definite (a planar thin rod may have Izz = 0), and a spatial floating base's
        angles are its body's ``euler`` sequence."""
        if any(j.dimension != self.dimension for j in self.joints):
            raise ValueError(f"model {self.name}: every joint must have dimension {self.dimension}")
        if self.formulation not in formulations_for(self.dimension):
            raise ValueError(f"model {self.name}: formulation {self.formulation!r} is not one of "
                             f"{formulations_for(self.dimension)} (dimension {self.dimension})")
        if self.dimension == 3:
            for body in self.bodies:
                if min(_symmetric_eigenvalues(body.inertia_matrix)) <= 0.0:
                    raise ValueError(f"body {body.name}: a spatial body's inertia must be positive definite")
            base = self.floating_base
            if base is not None and base.joint_axes != floating_axes(self.body(base.child).euler):
                raise ValueError(f"joint {base.name}: a floating base's angles follow its body's Euler "
                                 f"sequence {self.body(base.child).euler} (axes joints.floating_axes)")

    @property
    def world_angle_names(self) -> tuple[str, ...]:
        """Names of a body's world Euler angles: ("pitch",) in the plane, ("yaw", "roll",
        "pitch") in space (the ZXY sequence, ``absgen.model.joints.SPATIAL_ANGLE_NAMES``; a body
        of another ``euler`` has the same three in its own order, ``body_angle_names``)."""
        return SPATIAL_ANGLE_NAMES if self.dimension == 3 else ("pitch",)

    def body_angle_names(self, body_name: str) -> tuple[str, ...]:
        """Body ``body_name``'s world angles in the order of its sequence (its orientation's
        angles): ("pitch",) in the plane, ``joints.euler_angle_names(body.euler)`` in space."""
        return euler_angle_names(self.body(body_name).euler) if self.dimension == 3 else ("pitch",)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def n_coordinates(self) -> int:
        """Number of generalised coordinates nq (Σ of the joints' dofs)."""
        return sum(j.dofs for j in self.joints)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """One name per generalised coordinate, in joint order (e.g. base.x, base.z, base.pitch,
        hip, knee); the order of State.q and State.v."""
        return tuple(name for j in self.joints for name in j.coordinate_names)

    def coordinate_slice(self, joint_name: str) -> slice:
        """The coordinates owned by joint ``joint_name``, as a slice of q; KeyError if none."""
        start = 0
        for j in self.joints:
            if j.name == joint_name:
                return slice(start, start + j.dofs)
            start += j.dofs
        raise KeyError(joint_name)

    @property
    def floating_base(self) -> Joint | None:
        """The floating joint (always joints[0]), or None for a fixed-base model."""
        return next((j for j in self.joints if j.kind.is_floating), None)

    @property
    def total_mass(self) -> float:
        """Σ body masses, kg."""
        return sum(b.mass for b in self.bodies)

    @property
    def force_scale(self) -> float:
        """N, the unit of the contact-force variables: the model's weight under standard gravity,
        m·9.81. Not m·gravity: with ``gravity: 0`` that would be 0 and make every contact force
        vanish from the dynamics. Positive, since every body has a positive mass."""
        return self.total_mass * STANDARD_GRAVITY

    @property
    def actuated_joints(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.joints if j.actuated)

    def body(self, name: str) -> Body:
        """The body called ``name``; KeyError if there is none."""
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)

    def joint_of(self, body_name: str) -> Joint:
        """The joint whose child is ``body_name``."""
        for j in self.joints:
            if j.child == body_name:
                return j
        raise KeyError(body_name)


def _dot(a: Vec3, b: Vec3) -> float:
    return sum(x * y for x, y in zip(a, b))


def _norm(a: Vec3) -> float:
    return math.sqrt(_dot(a, a))


def _check_rotation(name: str, rows: Mat3) -> None:
    """ValueError unless ``rows`` is a proper rotation (RᵀR = I, det R = 1) to 1e-9."""
    columns = tuple(zip(*rows))
    if len(rows) != 3 or any(len(r) != 3 for r in rows) or any(
            abs(_dot(columns[i], columns[j]) - (i == j)) > _TOLERANCE for i in range(3) for j in range(3)):
        raise ValueError(f"joint {name}: orientation {rows} is not a rotation matrix")
    cross = (rows[0][1] * rows[1][2] - rows[0][2] * rows[1][1], rows[0][2] * rows[1][0] - rows[0][0] * rows[1][2],
             rows[0][0] * rows[1][1] - rows[0][1] * rows[1][0])
    if _dot(cross, rows[2]) < 0:
        raise ValueError(f"joint {name}: orientation {rows} is a reflection (det −1), not a rotation")


def _symmetric_eigenvalues(matrix: Mat3) -> tuple[float, ...]:
    """Eigenvalues of a symmetric 3 × 3 (numpy imported here only: types.py stays light)."""
    import numpy as np

    return tuple(float(x) for x in np.linalg.eigvalsh(np.array(matrix, dtype=float)))
