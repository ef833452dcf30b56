"""Maximal coordinates: every body its own pose, the bodies tied only by joint constraints.

The third formulation (issue 22; Shield & Patel's follow-up question to the seed chapter). A
spatial model's q holds, per body in joint order (each joint owns its child's seven), the world
position of the body's **centre of mass** and its orientation as a **unit quaternion**
p = (w, x, y, z) (``MAXIMAL_POSE``: ``thigh.x``, ``thigh.y``, ``thigh.z``, ``thigh.qw``, …,
``thigh.qz``), with the Hamilton product and R(p) the world-from-body rotation

    R(p) = ((w² − |v|²) I + 2 v vᵀ + 2 w [v]×) / |p|²,   v = (x, y, z),

normalised by |p|² (``quaternion_matrix``: a rotation for any p ≠ 0, independent of |p|),
and v = q̇ as in the other formulations, so the transcription (defects q_k = q_{k−1} + h q̇_k,
the node layout, the kernels) needs no change. The angular velocity is linear in ṗ:

    ω_b = 2 G(p) ṗ (body frame),  ω = 2 E(p) ṗ (world),
    G(p) = [−v, w I − [v]×],  E(p) = [−v, w I + [v]×]   (3 × 4, ``body_map`` / ``world_map``),

exact on |p| = 1 with ṗ ⟂ p. Each body's dynamics are then the Newton–Euler equations of one
rigid body about its COM, in generalised form (``absgen.physics.dynamics``' body terms, unchanged):
translation m I (constant, decoupled), rotation 4 Gᵀ I G p̈ + 2 Gᵀ (ω_b × I ω_b). G(ṗ) ṗ = 0, so
ω̇_b = 2 G p̈ and the rate term J̇ q̇ vanishes (``Orientation.rate_free``). The rotational mass
block has rank 3 (G p = 0); the body's norm row |p|² − 1 = 0 in φ makes the KKT matrix
[[M, J_cᵀ], [J_c, 0]] regular. Lagrange's equations of T = ½ ω_bᵀ I ω_b would give
4 G(ṗ)ᵀ I ω_b in place of 2 Gᵀ (ω_b × I ω_b); the two differ by a multiple of p (on the
manifold), which the norm row's multiplier takes, so every projection onto joint space agrees.

φ(q) stacks per joint (``joint_rows``): its child's norm row ``<child>.norm``; the point
coincidence of the joint's attachment points, 3 rows ``<joint>.force.x|y|z`` in world axes
(their T_c: the joint's reaction force on the child, N), for a prismatic joint the 2 rows across
its axis ``<joint>.force.0|1`` (along b, c of ``joint_kinematics.triad``), none for the floating
base; then the joint's rotational rows ``<joint>.<k>``, the absolute formulation's rules
(``joint_kinematics.constraint_rows``: revolute 2, Hooke 1, ball 0, prismatic and fixed 3) on the
two bodies' rotation matrices. So a body has 7 coordinates, 1 norm row and its joint's rows:
6 − rows = the joint's freedoms.

Joint space (``Coordinates.joint_angle``, the ``joints_of_q`` map): a joint's translations are
its child's attachment point seen from the parent's in the joint frame; its angles come from the
relative rotation R_pjᵀ R by ``joint_kinematics.rotation_coordinates`` (a floating base's from
its world rotation by its Euler sequence). Its rates (J_θ, and B = J_θᵀ by power: u · axis ·
(ω_child − ω_parent) for a revolute or Hooke's joint, u · slide rate for a prismatic one) are
``joint_kinematics.rotation_rates`` where it has them, else the Jacobian of the coordinates.
``pose_of_joints`` is the inverse map (``coordinates.q_of_joints``): COM positions from the
relative formulation's frames, quaternions composed along the chain from each joint's constant
orientation and the axis-angle quaternions of its rotations — smooth in the joint angles, so a
motion's quaternions never change sign between nodes (only a joint angle passing ±2π flips one).

Planar models are refused (``build``): write them as spatial models (revolute joints about +y).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from absgen.model.types import MAXIMAL, Model, Vec3
from absgen.physics import joint_kinematics, rotations
from absgen.physics.frames import MAXIMAL_POSE, BodyFrame, Coordinates, Orientation, slice_in, stacked


def coordinate_names(model: Model) -> tuple[str, ...]:
    """``<body>.x`` … ``<body>.qz`` (``MAXIMAL_POSE``) for every joint's child, in joint order."""
    return tuple(f"{joint.child}.{suffix}" for joint in model.joints for suffix in MAXIMAL_POSE)


def _rows(rows: list[list[Any]], casadi: bool) -> Any:
    return ca.vertcat(*[ca.horzcat(*row) for row in rows]) if casadi else np.array(rows, dtype=float)


def _parts(p: Any) -> tuple[Any, Any, Any, Any, bool]:
    casadi = isinstance(p, (ca.SX, ca.MX, ca.DM))
    if not casadi:
        p = np.asarray(p, dtype=float).reshape(-1)
    return p[0], p[1], p[2], p[3], casadi


def quaternion_matrix(p: Any) -> Any:
    """R(p) = ((w² − |v|²) I + 2 v vᵀ + 2 w [v]×) / |p|², world from body (CasADi or numpy): the
    rotation of the unit quaternion p / |p| for any p ≠ 0, so the kinematics never leave SO(3)
    (no asin of an entry beyond ±1 between an iterate's nodes) and do not depend on |p| at all:
    the scale is only the norm row's concern."""
    w, x, y, z, casadi = _parts(p)
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    n = ww + xx + yy + zz
    rows = [[ww + xx - yy - zz, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), ww - xx + yy - zz, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), ww - xx - yy + zz]]
    return _rows([[entry / n for entry in row] for row in rows], casadi)


def body_map(p: Any) -> Any:
    """G(p) (3 × 4): ω_b = 2 G(p) ṗ in the body frame; G(p) p = 0 and G(p) r = −G(r) p."""
    w, x, y, z, casadi = _parts(p)
    return _rows([[-x, w, z, -y], [-y, -z, w, x], [-z, y, -x, w]], casadi)


def world_map(p: Any) -> Any:
    """E(p) (3 × 4): ω = 2 E(p) ṗ in the world frame (E = R G on |p| = 1)."""
    w, x, y, z, casadi = _parts(p)
    return _rows([[-x, w, -z, y], [-y, z, w, -x], [-z, -y, x, w]], casadi)


def product(p: Any, r: Any) -> Any:
    """The Hamilton product p ⊗ r (R(p ⊗ r) = R(p) R(r)), CasADi or numpy."""
    pw, px, py, pz, casadi = _parts(p)
    rw, rx, ry, rz, _ = _parts(r)
    entries = [pw * rw - px * rx - py * ry - pz * rz,
               pw * rx + px * rw + py * rz - pz * ry,
               pw * ry - px * rz + py * rw + pz * rx,
               pw * rz + px * ry - py * rx + pz * rw]
    return ca.vertcat(*entries) if casadi else np.array(entries, dtype=float)


def axis_quaternion(axis: Vec3, angle: ca.SX) -> ca.SX:
    """(cos θ/2, sin θ/2 a), the rotation by θ about the unit vector a (zero entries stay zero)."""
    c, s = ca.cos(angle / 2), ca.sin(angle / 2)
    return ca.vertcat(c, *[s * float(a) if a else ca.SX(0) for a in axis])


def matrix_quaternion(R: Any) -> np.ndarray:
    """The unit quaternion (w ≥ 0) of a numeric rotation matrix (Shepperd's method: from the
    largest of w², x², y², z², so every branch divides by at least ½)."""
    R = np.asarray(R, dtype=float)
    t = np.trace(R)
    options = [t, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(options))
    if k == 0:
        w = 0.5 * np.sqrt(1.0 + t)
        p = [w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)]
    else:
        i, j, m = k - 1, k % 3, (k + 1) % 3
        v = np.zeros(3)
        v[i] = 0.5 * np.sqrt(1.0 + 2 * R[i, i] - t)
        v[j] = (R[j, i] + R[i, j]) / (4 * v[i])
        v[m] = (R[m, i] + R[i, m]) / (4 * v[i])
        p = [(R[m, j] - R[j, m]) / (4 * v[i]), *v]
    p = np.array(p)
    return -p if p[0] < 0 else p


@dataclass(frozen=True)
class CentredFrame(BodyFrame):
    """A body frame whose pose is given by its COM ``centre`` (world, 3 × 1) and rotation: a
    point of the body is centre + R (local − com), so the COM itself is ``centre`` exactly (no
    rotation terms that cancel only numerically)."""

    centre: ca.SX | None = None
    com: Vec3 = (0.0, 0.0, 0.0)

    def point(self, local: Vec3) -> ca.SX:
        offset = ca.sparsify(ca.DM(np.subtract(local, self.com)))
        return self.centre + self.rotation @ offset


def build(model: Model) -> Coordinates:
    """The maximal coordinates of the spatial ``model``: q, every body's frame, the joint-space
    coordinates and rates as functions of q, and the rows φ with their names (module docstring).
    ValueError for a planar model."""
    if model.dimension != 3:
        raise ValueError(f"model {model.name}: maximal coordinates are written for spatial models "
                         f"(dimension 3), not dimension {model.dimension}; write the planar model as a "
                         "3D one (revolute joints about +y) or use the absolute or relative formulation")
    q = ca.SX.sym("q", len(MAXIMAL_POSE) * len(model.joints))
    frames: dict[str, BodyFrame] = {}
    parts, rates, rows, row_names = [], [], [], []
    for joint in model.joints:
        own = q[slice_in(model, MAXIMAL, joint.name)]
        frame = _frame(model, joint.child, own, q)
        frames[joint.child] = frame
        geometry = _Geometry(joint, frames.get(joint.parent), frame)
        coordinates, coordinate_rates = geometry.joint_coordinates(q)
        parts.append(coordinates)
        rates.append(coordinate_rates)
        phi, names = geometry.rows(own[3:])
        rows.append(phi)
        row_names += names
    return Coordinates(
        model=model, formulation=MAXIMAL, q=q, names=coordinate_names(model), frames=frames,
        joint_angle=stacked(parts), joint_rates=ca.vertcat(*rates) if rates else ca.SX(0, q.numel()),
        constraints=stacked(rows), constraint_names=tuple(row_names))


def _frame(model: Model, name: str, own: ca.SX, q: ca.SX) -> CentredFrame:
    """The frame of body ``name`` whose pose is ``own`` = (COM x, y, z, quaternion w, x, y, z)."""
    body = model.body(name)
    centre, p = own[:3], own[3:]
    R = quaternion_matrix(p)
    dp = ca.jacobian(p, q)
    sequence = rotations.sequence_named(body.euler)
    orientation = Orientation(sequence, rotations.euler_angles(sequence, R), R, 2 * world_map(p) @ dp,
                              2 * body_map(p) @ dp, rate_free=True)
    origin = centre - R @ ca.sparsify(ca.DM(body.com))
    return CentredFrame(name, orientation, origin, centre=centre, com=body.com)


class _Geometry:
    """One joint between its parent's frame (None: the world) and its child's: the joint frame
    R_pj = R_parent · orientation, the parent's attachment point (``anchor``) and the child's (``at``)."""

    def __init__(self, joint: Any, parent: BodyFrame | None, child: BodyFrame) -> None:
        self.joint, self.parent, self.child = joint, parent, child
        turn = ca.sparsify(ca.DM(joint.orientation))
        self.R_pj = turn if parent is None else parent.rotation @ turn
        self.anchor = ca.DM(joint.parent_point) if parent is None else parent.point(joint.parent_point)
        self.at = child.point(joint.child_point)
        self.nt = len(joint.kind.translations)

    def joint_coordinates(self, q: ca.SX) -> tuple[ca.SX, ca.SX]:
        """(joint-space coordinates, J_θ) of the joint as functions of q (module docstring)."""
        joint, kind, nt = self.joint, self.joint.kind, self.nt
        R = self.child.rotation
        offset = self.at - self.anchor
        translations = [ca.dot(self.R_pj @ ca.DM(axis), offset) for axis in joint.joint_axes[:nt]]
        R_rel = self.R_pj.T @ R
        if kind.is_floating:
            angles = rotations.euler_angles(rotations.sequence_about(tuple(joint.joint_axes[nt:])), R_rel)
        else:
            angles = joint_kinematics.rotation_coordinates(joint, R_rel)
        coordinates = stacked([*translations, angles])
        omega_parent = ca.SX(3, q.numel()) if self.parent is None else self.parent.orientation.omega_jacobian
        rotation_rates = None if kind.is_floating else joint_kinematics.rotation_rates(
            joint, self.R_pj, R, self.child.orientation.omega_jacobian - omega_parent)
        if rotation_rates is None or nt:
            return coordinates, ca.jacobian(coordinates, q)
        return coordinates, rotation_rates

    def rows(self, p: ca.SX) -> tuple[ca.SX, list[str]]:
        """φ of the joint and its names: the child's norm row, the point rows, the rotational rows."""
        joint, kind = self.joint, self.joint.kind
        rows, names = [ca.dot(p, p) - 1], [f"{joint.child}.norm"]
        offset = self.at - self.anchor
        if kind.point_rows == 3:
            rows.append(offset)
            names += [f"{joint.name}.force.{axis}" for axis in "xyz"]
        elif kind.point_rows == 2:  # across the translation's axis a
            _, b, c = joint_kinematics.triad(joint.joint_axes[0])
            rows += [ca.dot(self.R_pj @ ca.DM(b), offset), ca.dot(self.R_pj @ ca.DM(c), offset)]
            names += [f"{joint.name}.force.0", f"{joint.name}.force.1"]
        turning = joint_kinematics.constraint_rows(joint, self.R_pj, self.child.rotation)
        rows.append(turning)
        names += [f"{joint.name}.{k}" for k in range(turning.numel())]
        return stacked(rows), names


RowKind = str
"""What a row of φ holds (``row_kinds``): ``norm`` (a quaternion's |p|² − 1; its multiplier is no
force), ``force`` (a point-coincidence row: its T_c is a force in N) or ``torque`` (a rotational
rule: a torque in N·m, as in the absolute formulation)."""


def row_kinds(model: Model) -> tuple[tuple[str, RowKind], ...]:
    """(joint name, kind) of every row of the maximal φ of ``model``, in ``build``'s order: per
    joint its child's norm row, its point rows (none for the floating base, 2 for a joint with a
    translation, else 3) and the joint table's ``absolute_constraints`` rotational rows."""
    kinds: list[tuple[str, RowKind]] = []
    for joint in model.joints:
        kind = joint.kind
        kinds += [(joint.name, "norm")] + [(joint.name, "force")] * kind.point_rows + \
            [(joint.name, "torque")] * kind.absolute_constraints
    return tuple(kinds)


def pose_of_joints(model: Model, relative: Coordinates) -> ca.SX:
    """q of the maximal coordinates as a function of the joint coordinates ``relative.q`` (the
    relative formulation's ``Coordinates`` of ``model``): per body its COM where the relative
    frames put it and its quaternion p_child = p_parent ⊗ p(orientation) ⊗ Π_k (cos θ_k/2,
    sin θ_k/2 a_k) over the joint's rotations (p(orientation) by ``matrix_quaternion``)."""
    quaternions: dict[str, ca.SX] = {}
    parts = []
    for joint in model.joints:
        own = relative.q[model.coordinate_slice(joint.name)]
        nt = len(joint.kind.translations)
        p = quaternions.get(joint.parent)
        if not np.allclose(joint.orientation, np.eye(3), rtol=0, atol=0):
            turn = ca.DM(matrix_quaternion(joint.orientation))
            p = turn if p is None else product(p, turn)
        for k, axis in enumerate(joint.joint_axes[nt:]):
            step = axis_quaternion(axis, own[nt + k])
            p = step if p is None else product(p, step)
        if p is None:
            p = ca.DM([1.0, 0.0, 0.0, 0.0])
        quaternions[joint.child] = p
        parts += [relative.frames[joint.child].point(model.body(joint.child).com), p]
    return stacked(parts)
