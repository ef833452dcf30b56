"""The shapes the coordinate stages build: a body's world rotation (``Orientation``), its pose
(``BodyFrame``) and a model's generalised coordinates in one formulation (``Coordinates``), with
how many entries of q each joint owns in each formulation.

``absgen.physics.coordinates`` builds them for the absolute and relative formulations,
``absgen.physics.maximal`` for maximal coordinates; both import this module and neither the
other's internals (``coordinates`` re-exports these names, so callers import them from there).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from absgen.model.types import MAXIMAL, Joint, Model, Vec3
from absgen.physics.rotations import EulerSequence
MAXIMAL_POSE: tuple[str, ...] = ("x", "y", "z", "qw", "qx", "qy", "qz")
"""The suffixes of a body's seven maximal coordinates: the world position of its centre of mass,
then its orientation as a unit quaternion (w, x, y, z); ``<body>.x`` … ``<body>.qz``."""


@dataclass(frozen=True)
class Orientation:
    """A body's world orientation as expressions in q.

    sequence: the Euler sequence of ``angles`` (``rotations.PLANAR`` for a planar model).
    angles: k × 1 world Euler angles of the body in that sequence (the planar pitch θ; in
    relative spatial coordinates atan2/asin expressions of ``matrix``, for reading only).
    matrix: 3 × 3 world-from-body rotation R(angles) (``rotation_y(θ)`` in the plane).
    omega_jacobian: 3 × nq, the world angular velocity ω = J_ω q̇ (ω = E(angles) ∂angles/∂q q̇;
    in the plane (0, θ̇, 0), so only its y row is non-zero).
    body_jacobian: 3 × nq, the same angular velocity in the body's own frame, ω_b = Rᵀ ω, built
    directly where that is cheaper than Rᵀ J_ω (spatial models: E_body of the world angles in
    absolute coordinates, the recursion ω_b = R_relᵀ (orientationᵀ ω_b,parent + E_rel θ̇) in
    relative ones, 2 G(quaternion) in maximal ones); None for Rᵀ J_ω (``body_omega_jacobian``).
    rate_free: True where J̇_b q̇ ≡ 0, so the dynamics need not differentiate J_b (maximal
    coordinates: ω_b = 2 G(p) ṗ is bilinear with G(ṗ) ṗ = 0, so ω̇_b = 2 G(p) p̈).
    """

    sequence: EulerSequence
    angles: ca.SX
    matrix: ca.SX
    omega_jacobian: ca.SX
    body_jacobian: ca.SX | None = None
    rate_free: bool = False

    @property
    def body_omega_jacobian(self) -> ca.SX:
        """J_b with ω_b = J_b q̇ in the body frame (3 × nq)."""
        return self.matrix.T @ self.omega_jacobian if self.body_jacobian is None else self.body_jacobian


@dataclass(frozen=True)
class BodyFrame:
    """A body's world pose as expressions in q.

    orientation: its world rotation and angular-velocity map (``Orientation``).
    origin: 3×1 world position of the body-frame origin (its parent joint).
    """

    name: str
    orientation: Orientation
    origin: ca.SX

    @property
    def rotation(self) -> ca.SX:
        """3×3 world-from-body rotation."""
        return self.orientation.matrix

    def point(self, local: Vec3) -> ca.SX:
        """World position (3×1) of a point given in this body's frame."""
        return self.origin + self.rotation @ ca.DM(local)


@dataclass(frozen=True)
class Coordinates:
    """Generalised coordinates q (nq × 1) of one model in one formulation.

    Joint i owns ``joints[i].dofs`` consecutive coordinates (one for a revolute or prismatic
    joint, three for a planar floating base) in joint space; in absolute coordinates it owns
    ``kind.absolute_coordinates`` (its translations and its child's world angles: one in the
    plane, three in space; so a planar prismatic joint owns two).
    joint_angle is the vector of joint-space coordinates (``model.n_coordinates`` × 1, in
    ``model.coordinate_names`` order) as a function of q: for a revolute joint its angle (child
    minus parent world angle), for a prismatic joint its translation, for a floating base its
    child's world x, z and pitch. In the plane it is linear in q: the identity for ``relative``,
    a difference and selection matrix for ``absolute``; in
    space it is the identity for ``relative`` and, for ``absolute``, atan2 expressions of the
    joints' relative rotations (``joint_kinematics.rotation_coordinates``; angles in (−π, π]).
    joint_rates: J_θ (model.n_coordinates × nq), the joint-space rates θ̇ = J_θ q̇: ∂joint_angle/∂q,
    except for absolute spatial revolute and Hooke's joints, whose rows are the relative angular
    velocity about their axes (``joint_kinematics.rotation_rates``; equal on the constraint
    manifold φ = 0, and much smaller than the derivative of atan2). The actuation map B is the
    actuated rows of J_θ transposed (virtual work).
    constraints: φ(q) (nc × 1), the absolute formulation's orientation constraints (the spatial
    joints' rules; in the plane one same-angle row per prismatic joint), one name per row in
    constraint_names (``<joint>.<k>``, k from 0 in the rule's order); empty otherwise (always
    in the relative formulation).
    """

    model: Model
    formulation: str
    q: ca.SX
    names: tuple[str, ...]
    frames: dict[str, BodyFrame]
    joint_angle: ca.SX
    joint_rates: ca.SX
    constraints: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    constraint_names: tuple[str, ...] = ()

    @property
    def nq(self) -> int:
        return self.q.numel()

    def coordinate_slice(self, joint_name: str) -> slice:
        """The entries of q that joint ``joint_name`` owns in this formulation (its joint-space
        slice, ``Model.coordinate_slice``, except in absolute coordinates, where it owns its
        translations and its child's world angles: these differ for a planar prismatic joint and
        every spatial joint but the floating base, and in maximal coordinates, where it owns its
        child's pose, ``MAXIMAL_POSE``); KeyError if there is no such joint."""
        return slice_in(self.model, self.formulation, joint_name)


def slice_in(model: Model, formulation: str, joint_name: str) -> slice:
    """``Coordinates.coordinate_slice`` before the Coordinates exist."""
    start = 0
    for joint in model.joints:
        if joint.name == joint_name:
            return slice(start, start + owned(formulation, joint))
        start += owned(formulation, joint)
    raise KeyError(joint_name)


def owned(formulation: str, joint: Joint) -> int:
    """How many entries of q ``joint`` owns: its joint-space dofs (relative), the joint table's
    ``absolute_coordinates`` (absolute: its translations plus its child's world angles, one in the
    plane (the dofs again, but for a prismatic joint's two) and three in space), or its child's
    pose (maximal: ``MAXIMAL_POSE``, seven)."""
    if formulation == MAXIMAL:
        return len(MAXIMAL_POSE)
    return joint.kind.absolute_coordinates if formulation == "absolute" else joint.dofs


def stacked(parts: list[ca.SX]) -> ca.SX:
    """The column of ``parts`` (0 × 1 if there are none or all are empty)."""
    parts = [p for p in parts if p.numel()]
    return ca.vertcat(*parts) if parts else ca.SX(0, 1)


