"""Spatial joint kinematics, one rule per row of the joint table (``absgen.model.joints``).

A joint's frame is its parent's frame turned by the joint's constant ``orientation`` (world
from joint frame: R_pj = R_parent · orientation) and placed at the parent's attachment point.
The joint's coordinates act in that frame, translations first, then rotations about axes
a1, a2, … each turned by the rotations before it (intrinsic, as in Pinocchio's composite joints):

    R_rel(θ) = Rot(a1, θ1) Rot(a2, θ2) ⋯,   t(d) = Σ_k d_k a_k,
    child: R = R_pj R_rel,  origin = anchor + R_pj t − R child_point.

So with every coordinate zero the child's body frame is the joint frame.

In the absolute formulation R is the child's own world rotation (three ZXY angles) and the
joint's rule (``ConstraintRule``) holds R_rel = R_pjᵀ R to the joint's freedoms with rows
φ(q) = 0 (seed §3.2.2). Each row is a dot product uᵖ·wᶜ of a vector fixed in the joint frame
(uᵖ = R_pj u) and one fixed in the child (wᶜ = R w) that are perpendicular at every allowed
pose; its rate is φ̇ = (ω_child − ω_parent)·(wᶜ × uᵖ), the relative angular velocity about the
unit vector wᶜ × uᵖ, so J_c = ∂φ/∂q maps q̇ to relative angular velocities about the
constrained directions and the matching constraint torques T_c are torques in N·m about them.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from absgen.physics import rotations
from absgen.model.types import Joint, Vec3

Triad = tuple[np.ndarray, np.ndarray, np.ndarray]


def triad(axis: Vec3) -> Triad:
    """A right-handed orthonormal (a, b, c) with a = ``axis``: for a basis axis its cyclic
    successors ((y, z, x) for +y, so a planar knee's rows read x̂-free), else b ⟂ a built from the
    basis vector least aligned with a, and c = a × b."""
    a = np.asarray(axis, dtype=float)
    for k in range(3):
        if np.array_equal(a, np.eye(3)[k]):
            return a, np.eye(3)[(k + 1) % 3], np.eye(3)[(k + 2) % 3]
    b = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
    b /= np.linalg.norm(b)
    return a, b, np.cross(a, b)


def translation(axes: tuple[Vec3, ...], values: ca.SX) -> ca.SX:
    """t = Σ_k values_k axes_k (3 × 1, joint frame); zero for a joint without translations."""
    t = ca.SX.zeros(3)
    for k, axis in enumerate(axes):
        t += values[k] * ca.DM(axis)
    return t


def relative_rotation(axes: tuple[Vec3, ...], angles: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(R_rel, E_rel): R_rel = Π_k Rot(a_k, θ_k) and the 3 × k map from θ̇ to the child's angular
    velocity relative to the joint frame, in the joint frame: column k is (Π_{l<k} Rot(a_l, θ_l)) a_k."""
    R = ca.SX.eye(3)
    columns = []
    for k, axis in enumerate(axes):
        columns.append(R @ ca.DM(axis))
        R = R @ rotations.rotation_about(axis, angles[k])
    return R, (ca.horzcat(*columns) if columns else ca.SX(3, 0))


def rotation_coordinates(joint: Joint, R_rel: ca.SX) -> ca.SX:
    """The joint's rotation coordinates θ with R_rel(θ) = R_rel, as expressions (absolute
    formulation; valid on the constraint manifold, angles in (−π, π]).

    revolute about a, (a, b, c) = triad(a): Rot(a, θ) b = cos θ b + sin θ c, so θ = atan2(c·R b, b·R b).
    hooke about a1 then a2, a3 = a1 × a2: R a2 = cos θ1 a2 + sin θ1 a3 and Rᵀ a1 = cos θ2 a1 +
    sin θ2 a3, so θ1 = atan2(a3·R a2, a2·R a2), θ2 = atan2(a1·R a3, a1·R a1).
    ball (ZXY about the joint frame's axes): ``rotations.euler_angles``. prismatic, fixed: none.
    """
    rule, n = joint.kind.constraint, len(joint.kind.rotations)
    if n == 0:
        return ca.SX(0, 1)
    if n == 1:
        _, b, c = (ca.DM(x) for x in triad(joint.joint_axes[-1]))
        Rb = R_rel @ b
        return ca.atan2(ca.dot(c, Rb), ca.dot(b, Rb))
    if n == 2 and rule == "perpendicular":
        a1, a2 = (np.asarray(x, dtype=float) for x in joint.joint_axes)
        a1, a2, a3 = ca.DM(a1), ca.DM(a2), ca.DM(np.cross(a1, a2))
        Ra2, Ra3, Ra1 = R_rel @ a2, R_rel @ a3, R_rel @ a1
        return ca.vertcat(ca.atan2(ca.dot(a3, Ra2), ca.dot(a2, Ra2)), ca.atan2(ca.dot(a1, Ra3), ca.dot(a1, Ra1)))
    if joint.joint_axes != rotations.SPATIAL.unit_axes:
        raise NotImplementedError(f"joint {joint.name}: three rotations only about the ZXY axes")
    return rotations.euler_angles(rotations.SPATIAL, R_rel)


def rotation_rates(joint: Joint, R_pj: ca.SX, R: ca.SX, relative_omega: ca.SX) -> ca.SX | None:
    """Rows J with θ̇ = J q̇ for the joint's rotation coordinates, in the absolute formulation and
    valid on the constraint manifold, from the relative angular velocity ω_child − ω_parent =
    ``relative_omega`` q̇ (world): revolute θ̇ = aᵖ·ω_rel; hooke ω_rel = a1ᵖ θ̇1 + a2ᶜ θ̇2 with
    a1ᵖ ⟂ a2ᶜ, so θ̇1 = a1ᵖ·ω_rel, θ̇2 = a2ᶜ·ω_rel. So a motor torque u on coordinate k is the torque
    u·axis_k on the child and its opposite on the parent, and T_c holds only what the motor does
    not. None for the other joints (the caller differentiates ``rotation_coordinates``)."""
    rule = joint.kind.constraint
    if rule == "axis":
        return ca.DM(triad(joint.joint_axes[-1])[0]).T @ R_pj.T @ relative_omega
    if rule == "perpendicular":
        a1, a2 = (ca.DM(x) for x in joint.joint_axes)
        return ca.vertcat((R_pj @ a1).T @ relative_omega, (R @ a2).T @ relative_omega)
    return None


def constraint_rows(joint: Joint, R_pj: ca.SX, R: ca.SX) -> ca.SX:
    """φ(q) of the joint's rule (``ConstraintRule``), each row uᵖ·wᶜ with uᵖ = R_pj u, wᶜ = R w:

    axis (revolute, seed eq. 3.2 with (a, b, c) as (x̂, ŷ, ẑ)): aᵖ·bᶜ, aᵖ·cᶜ;
    perpendicular (hooke, eq. 3.3): a1ᵖ·a2ᶜ; weld (prismatic, fixed; (a, b, c) = (x̂, ŷ, ẑ) of the
    joint frame): aᵖ·bᶜ, aᵖ·cᶜ, bᵖ·cᶜ; none: no rows.
    """
    pairs = constraint_pairs(joint)
    if not pairs:
        return ca.SX(0, 1)
    return ca.vertcat(*[ca.dot(R_pj @ ca.DM(u), R @ ca.DM(w)) for u, w in pairs])


def constraint_pairs(joint: Joint) -> list[tuple[np.ndarray, np.ndarray]]:
    """(u, w) per row: u fixed in the joint frame, w in the child's frame (joint-frame values)."""
    rule = joint.kind.constraint
    if rule == "axis":
        a, b, c = triad(joint.joint_axes[-1])
        return [(a, b), (a, c)]
    if rule == "perpendicular":
        a1, a2 = (np.asarray(x, dtype=float) for x in joint.joint_axes)
        return [(a1, a2)]
    if rule == "weld":
        x, y, z = np.eye(3)
        return [(x, y), (x, z), (y, z)]
    return []


def constraint_axes(joint: Joint) -> list[np.ndarray]:
    """Per constraint row of ``joint`` (absolute formulation) the joint-frame axis its constraint
    torque acts about: w × u of the row's pair (the direction whose relative rotation the row
    forbids, see the module docstring), taken at the joint's zero pose; +y for the plane's
    same-angle row."""
    if joint.kind.constraint == "same_angle":
        return [np.array([0.0, 1.0, 0.0])]
    return [np.cross(w, u) for u, w in constraint_pairs(joint)]


def axis_text(axis: np.ndarray) -> str:
    """``x``, ``y`` or ``z`` for a (signed) basis axis, else the unit vector, e.g.
    ``(0.71, 0.71, 0)``."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = int(np.argmax(np.abs(a)))
    if np.isclose(abs(a[k]), 1.0):
        return "xyz"[k]
    return "(" + ", ".join(f"{v:.2g}" if abs(v) > 5e-3 else "0" for v in a) + ")"


def constraint_meanings(joints: tuple[Joint, ...] | list[Joint], formulation: str) -> list[str]:
    """Per constraint torque (``Coordinates.constraint_names`` order) what it holds:
    ``<joint>: about <axis>``, the axis in the joint frame (``constraint_axes``); empty in the
    relative formulation, which has no constraint rows. Maximal coordinates (rows in
    ``absgen.physics.maximal.row_kinds``' order) add per joint ``<child>: quaternion norm`` and its
    point rows' forces, ``<joint>: force along world x`` (y, z) or, across a translation's axis,
    ``<joint>: force along <b>`` (the joint frame's b and c of ``triad``)."""
    if formulation == "maximal":
        return [text for j in joints for text in _maximal_meanings(j)]
    if formulation != "absolute":
        return []
    return [f"{j.name}: about {axis_text(a)}" for j in joints for a in constraint_axes(j)]


def _maximal_meanings(joint: Joint) -> list[str]:
    """One joint's maximal rows: its child's norm, its point rows, its rotational rows."""
    texts = [f"{joint.child}: quaternion norm"]
    if joint.kind.point_rows == 3:
        texts += [f"{joint.name}: force along world {axis}" for axis in "xyz"]
    elif joint.kind.point_rows == 2:
        texts += [f"{joint.name}: force along {axis_text(d)}" for d in triad(joint.joint_axes[0])[1:]]
    return texts + [f"{joint.name}: about {axis_text(a)}" for a in constraint_axes(joint)]
