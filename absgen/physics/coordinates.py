"""Generalised coordinates: every body's world orientation and position as functions of q.

Two orientation formulations of the same model (seed §3.2):

- ``relative``: q_i is the angle of joint i (child relative to parent), so a link's world angle
  is the sum of the joint angles from the base to it (minimal, joint-space coordinates).
- ``absolute``: q_i is the world angle of the child body of joint i, so each body's orientation
  depends on one coordinate only.

In both, positions are built recursively from the base: a child's origin is its parent's
attachment point minus the child's own attachment point, both rotated into the world frame.
So links stay joined without positional constraints; only orientation changes representation.
A third formulation, ``maximal`` (spatial models only), gives every body its own pose and ties
the bodies by joint constraints: ``absgen.physics.maximal`` builds it, ``build_coordinates`` and
``q_of_joints`` dispatch to it.

Planar prismatic joints (``type: prismatic``, ``_slider_frame``): the joint owns one
translation d (m) along a unit axis a in the x–z plane (default +x, or ``Joint.axes[0]``),
fixed in the parent's frame, and the child keeps the parent's angle. Its child's origin is

    parent attachment + R_parent a d − R_child child_point

(R_parent = I on the world). Relative: q holds d, and the child's world angle is the parent's
(0 on the world). Absolute: q holds d, then the child's own world angle θ_child like any other
body's, and the joint's ``same_angle`` rule adds one row φ = θ_child − θ_parent = 0 (θ_parent = 0
on the world; named ``<joint>.0`` like the spatial rows) with one constraint torque T_c, a torque
about +y between parent and child: so the absolute formulation has one more coordinate and one
constraint row per planar prismatic joint, and its dynamics are an index-reduced DAE
(``Dynamics.functions()['forward']``). In both, the joint's joint-space coordinate (its entry of
``joint_angle``) is d, which is also the same variable of q in both (``q_of_joints``), so its
``range`` is a bound on q and a motor on it pushes with a force u along a (B = J_θᵀ, virtual
work u·δd). A cart-pole is a cart on a prismatic joint on the world carrying a pendulum
(examples/cartpole.yaml).

Spatial models (dimension 3; ``_spatial_child``, the per-joint maths in
``absgen.physics.joint_kinematics``): relative q are the joints' own coordinates (translations, then
angles about the joints' axes); absolute q give each joint its translations and its child's
three world angles in the sequence its body's ``euler`` names (default ZXY, ``rotations.SPATIAL``:
yaw, roll, pitch; ``rotations.sequence_named``), and the joints' rules add orientation
constraints φ(q) = 0 (``Coordinates.constraints``, seed eqs. 3.2, 3.3). A floating base's own
angles follow its body's sequence in both formulations (its joint's axes, ``joints.floating_axes``).

Each body's orientation is carried as a rotation (``Orientation``: world Euler angles, the
world-from-body matrix and the angular-velocity Jacobian, from ``absgen.physics.rotations``); which
coordinates a joint owns, and which are translations or rotations about which axis, come from
the joint table (``absgen.model.joints``). Planar models use the x–z plane with angles about +y
(see ``absgen.model.types``): the one-angle sequence ``rotations.PLANAR``, whose rotations
compose by adding angles.
"""

from __future__ import annotations

import casadi as ca

from absgen.physics import joint_kinematics, maximal
from absgen.physics import rotations
from absgen.model.joints import JointCoordinate
from absgen.model.types import FORMULATIONS, MAXIMAL, WORLD, Joint, Model
from absgen.physics.frames import BodyFrame, Coordinates, Orientation
from absgen.physics.frames import owned as _owned
from absgen.physics.frames import slice_in as _slice_in
from absgen.physics.frames import stacked as _stacked
from absgen.physics.rotations import EulerSequence

__all__ = ["BodyFrame", "Coordinates", "Orientation", "build_coordinates",
           "coordinate_names", "q_of_joints"]

def coordinate_names(model: Model, formulation: str) -> tuple[str, ...]:
    """Names of q: joint coordinates (relative), or the world angle's body name (absolute).

    The joint table names them (``JointType.absolute_coordinate_names``): a floating base's x
    and z, and a prismatic joint's translation, keep their joint-coordinate names in both
    formulations; the base's pitch is a world angle in both, named after the body in the
    absolute formulation, where a prismatic joint's child's angle is named after the child. A
    spatial body's three angles come in the order of its ``euler`` sequence.
    """
    if formulation == "relative":
        return model.coordinate_names
    if formulation == MAXIMAL:
        return maximal.coordinate_names(model)
    return tuple(name for joint in model.joints for name in joint.kind.absolute_coordinate_names(
        joint.name, joint.child, model.body_angle_names(joint.child) if model.dimension == 3 else None))


def build_coordinates(model: Model, formulation: str) -> Coordinates:
    """The world pose of every body of ``model`` as functions of q in ``formulation``."""
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
    if formulation == MAXIMAL:
        return maximal.build(model)
    if model.dimension == 3:
        return _build_spatial(model, formulation)
    if model.dimension != 2:
        raise NotImplementedError(f"dimension {model.dimension}: only planar (2) and spatial (3) models")
    return _build_planar(model, formulation)


def _build_planar(model: Model, formulation: str) -> Coordinates:
    """World poses of a planar model's bodies, its joint-space coordinates and (absolute
    formulation, prismatic joints only) its same-angle constraints."""
    q = ca.SX.sym("q", sum(_owned(formulation, j) for j in model.joints))
    frames: dict[str, BodyFrame] = {}
    parts, rows, row_names = [], [], []
    for joint in model.joints:
        own = q[_slice_in(model, formulation, joint.name)]
        frames[joint.child] = _child_frame(joint, own, frames, formulation, q)
        parts.append(_joint_coordinates(joint, own, frames))
        phi = _planar_constraint(joint, frames, formulation)
        rows.append(phi)
        row_names += [f"{joint.name}.{k}" for k in range(phi.numel())]
    joint_angle = ca.vertcat(*parts)
    return Coordinates(
        model=model,
        formulation=formulation,
        q=q,
        names=coordinate_names(model, formulation),
        frames=frames,
        joint_angle=joint_angle,
        joint_rates=ca.jacobian(joint_angle, q),
        constraints=_stacked(rows),
        constraint_names=tuple(row_names),
    )


def _child_frame(joint: Joint, own: ca.SX, frames: dict[str, BodyFrame], formulation: str,
                 q: ca.SX) -> BodyFrame:
    """The child's pose, from the joint table's coordinates of ``joint``: its translations
    (along world axes for the floating base, whose parent is the world; a prismatic joint's in
    ``_slider_frame``) and its rotations, the child's world angles (absolute) or the parent's
    plus the joint's (relative).

    In the plane every rotation is about +y, so composing rotations adds angles. The origin is
    the parent's attachment point moved by the translations, minus the child's attachment
    point rotated into the world.
    """
    kind = joint.kind
    if kind.constraint == "same_angle":
        return _slider_frame(joint, own, frames.get(joint.parent), formulation, q)
    if kind.translations and not kind.is_floating:
        raise NotImplementedError(f"{joint.name}: planar {kind.name} joints are not derived yet")
    n_translations = len(kind.translations)
    sequence = rotations.sequence_about(tuple(c.axis for c in kind.rotations))
    if sequence is not rotations.PLANAR:
        raise NotImplementedError(f"{joint.name}: only rotations about +y (planar models) are supported")
    parent = frames.get(joint.parent)
    own_angles = own[n_translations:]
    if formulation == "relative" and not kind.is_floating:
        parent_angles = ca.SX.zeros(sequence.size) if parent is None else parent.orientation.angles
        angles = parent_angles + own_angles
    else:  # absolute, and the floating base (its parent is the world) in both
        angles = own_angles
    orientation = _orientation(sequence, angles, q)
    anchor = ca.DM(joint.parent_point) if parent is None else parent.point(joint.parent_point)
    if n_translations:  # the floating base: both attachment points are the origin (the loader's rule)
        origin = _translated(kind.translations, own[:n_translations])
    else:
        origin = anchor - orientation.matrix @ ca.DM(joint.child_point)
    return BodyFrame(joint.child, orientation, origin)


def _slider_frame(joint: Joint, own: ca.SX, parent: BodyFrame | None, formulation: str,
                  q: ca.SX) -> BodyFrame:
    """The child of a planar prismatic joint: own = (d,) (relative) or (d, θ_child) (absolute).

    The child does not turn relative to its parent: its world angle is the parent's (0 on the
    world) in relative coordinates, its own coordinate θ_child in absolute ones (held to the
    parent's by ``_planar_constraint``). Its origin is the parent's attachment point moved by d
    along the joint's axis a (x–z plane) turned with the parent, minus the child's attachment
    point turned with the child: anchor + R_parent a d − R_child child_point.
    """
    axis = joint.joint_axes[0]
    if axis[1] != 0.0:
        raise ValueError(f"joint {joint.name}: a planar prismatic axis lies in the x-z plane, got {axis}")
    if formulation == "absolute":
        angles = own[1:]
    else:
        angles = ca.SX.zeros(rotations.PLANAR.size) if parent is None else parent.orientation.angles
    orientation = _orientation(rotations.PLANAR, angles, q)
    slide = joint_kinematics.translation((axis,), own[:1])
    if parent is None:
        moved = ca.DM(joint.parent_point) + slide
    else:
        moved = parent.point(joint.parent_point) + parent.rotation @ slide
    return BodyFrame(joint.child, orientation, moved - orientation.matrix @ ca.DM(joint.child_point))


def _planar_constraint(joint: Joint, frames: dict[str, BodyFrame], formulation: str) -> ca.SX:
    """φ of a planar joint in ``formulation``: for a prismatic joint in absolute coordinates its
    ``same_angle`` row θ_child − θ_parent (θ of the world is 0); no rows otherwise (a planar
    revolute joint or floating base needs none, seed §3.2.2)."""
    if formulation != "absolute" or joint.kind.constraint != "same_angle":
        return ca.SX(0, 1)
    child = frames[joint.child].orientation.angles
    return child if joint.parent == WORLD else child - frames[joint.parent].orientation.angles


def _orientation(sequence: EulerSequence, angles: ca.SX, q: ca.SX) -> Orientation:
    """Rotation matrix and world angular-velocity Jacobian of world Euler angles ``angles``(q)."""
    E = rotations.angular_velocity_map(sequence, angles, "world")
    return Orientation(sequence, angles, rotations.rotation_matrix(sequence, angles),
                       E @ ca.jacobian(angles, q))


def _translated(translations: tuple[JointCoordinate, ...], values: ca.SX) -> ca.SX:
    """The world point whose coordinate along each translation's (unit, world) axis is its value
    and 0 along the others: (x, 0, z) for the planar floating base."""
    entries: list[ca.SX | int] = [0, 0, 0]
    for i, coordinate in enumerate(translations):
        if sorted(coordinate.axis) != [0.0, 0.0, 1.0]:
            raise NotImplementedError(f"translation along {coordinate.axis}: only along x, y or z")
        entries[coordinate.axis.index(1.0)] = values[i]
    return ca.vertcat(*entries)


def _joint_coordinates(joint: Joint, own: ca.SX, frames: dict[str, BodyFrame]) -> ca.SX:
    """The joint-space coordinates of ``joint`` as functions of q: a floating base's own (its
    parent is the world, so its pitch is its world angle in both formulations), a prismatic
    joint's translation (its first own coordinate in both), a revolute joint's child world angle
    minus its parent's (the world has angle zero)."""
    if joint.kind.is_floating:
        return own
    if joint.kind.translations:
        return own[:len(joint.kind.translations)]
    child = frames[joint.child].orientation.angles
    return child - (0 if joint.parent == WORLD else frames[joint.parent].orientation.angles)


def _build_spatial(model: Model, formulation: str) -> Coordinates:
    """World poses of a spatial model's bodies, its joint-space coordinates and its constraints."""
    absolute = formulation == "absolute"
    q = ca.SX.sym("q", sum(_owned(formulation, j) for j in model.joints))
    frames: dict[str, BodyFrame] = {}
    parts, rates, rows, row_names = [], [], [], []
    for joint in model.joints:
        own = q[_slice_in(model, formulation, joint.name)]
        sequence = rotations.sequence_named(model.body(joint.child).euler)
        frame, joint_coordinates, joint_rates, phi = _spatial_child(joint, own, frames, absolute, q, sequence)
        frames[joint.child] = frame
        parts.append(joint_coordinates)
        rates.append(joint_rates)
        rows.append(phi)
        row_names += [f"{joint.name}.{k}" for k in range(phi.numel())]
    return Coordinates(
        model=model, formulation=formulation, q=q, names=coordinate_names(model, formulation),
        frames=frames, joint_angle=_stacked(parts),
        joint_rates=ca.vertcat(*rates) if rates else ca.SX(0, q.numel()), constraints=_stacked(rows),
        constraint_names=tuple(row_names),
    )


def _spatial_child(joint: Joint, own: ca.SX, frames: dict[str, BodyFrame], absolute: bool,
                   q: ca.SX, sequence: EulerSequence = rotations.SPATIAL) -> tuple[BodyFrame, ca.SX, ca.SX, ca.SX]:
    """(child frame, joint-space coordinates, their rate Jacobian, constraint rows) of one
    spatial joint whose child's world angles follow ``sequence`` (its body's ``euler``; a
    floating base's axes are that sequence's, so its own angles are its world angles).

    R_pj = R_parent · orientation is the joint frame; relative: R = R_pj R_rel(θ) and
    ω = ω_parent + R_pj E_rel θ̇; absolute: R = R_sequence(child's world angles), ω = E(angles) angleṡ
    and the joint's rows φ(R_pj, R) (see ``absgen.physics.joint_kinematics``).
    """
    kind = joint.kind
    nt = len(kind.translations)
    parent = frames.get(joint.parent)
    R_parent = ca.SX.eye(3) if parent is None else parent.rotation
    R_pj = R_parent @ ca.DM(joint.orientation)
    anchor = ca.DM(joint.parent_point) if parent is None else parent.point(joint.parent_point)
    t = joint_kinematics.translation(joint.joint_axes[:nt], own[:nt])
    J_parent = ca.SX(3, q.numel()) if parent is None else parent.orientation.omega_jacobian
    if absolute:
        angles = own[nt:]
        world = _orientation(sequence, angles, q)
        body = rotations.angular_velocity_map(sequence, angles, "body") @ ca.jacobian(angles, q)
        orientation = Orientation(world.sequence, angles, world.matrix, world.omega_jacobian, body)
        R = orientation.matrix
        phi = joint_kinematics.constraint_rows(joint, R_pj, R)
        joint_coordinates = own if kind.is_floating else ca.vertcat(
            own[:nt], joint_kinematics.rotation_coordinates(joint, R_pj.T @ R))
        rates = None if kind.is_floating else joint_kinematics.rotation_rates(
            joint, R_pj, R, orientation.omega_jacobian - J_parent)
        joint_rates = (ca.jacobian(joint_coordinates, q) if rates is None
                       else ca.vertcat(ca.jacobian(own[:nt], q), rates))
    else:
        R_rel, E_rel = joint_kinematics.relative_rotation(joint.joint_axes[nt:], own[nt:])
        R = R_pj @ R_rel
        rates = E_rel @ ca.jacobian(own[nt:], q)
        omega_jacobian = J_parent + R_pj @ rates
        body_parent = ca.SX(3, q.numel()) if parent is None else parent.orientation.body_omega_jacobian
        body = R_rel.T @ (ca.DM(joint.orientation).T @ body_parent + rates)
        angles = own[nt:] if kind.is_floating else rotations.euler_angles(sequence, R)
        orientation = Orientation(sequence, angles, R, omega_jacobian, body)
        phi, joint_coordinates, joint_rates = ca.SX(0, 1), own, ca.jacobian(own, q)
    origin = anchor + R_pj @ t - R @ ca.DM(joint.child_point)
    return BodyFrame(joint.child, orientation, origin), joint_coordinates, joint_rates, phi


def q_of_joints(model: Model, formulation: str) -> ca.Function:
    """The map from joint space to ``formulation``'s q and q̇: inputs ``joints`` and
    ``joint_rates`` (model.n_coordinates each, ``model.coordinate_names`` order), outputs ``q``
    and ``v`` (nq each), so that ``Coordinates.joint_angle`` of q gives the joints back.

    Relative: the identity. Absolute: each joint's translations, then its child's world angles
    read off the relative formulation's world rotation (the planar angle, a prismatic child's
    being its parent's; ``rotations.euler_angles`` in the child's sequence in space, valid away
    from its middle angle ±π/2). Maximal: every body's centre of mass where the relative
    formulation puts it and its quaternion composed along the chain (``maximal.pose_of_joints``);
    v = ∂q/∂joints · joint_rates.
    """
    relative = build_coordinates(model, "relative")
    joints, rates = relative.q, ca.SX.sym("joint_rates", relative.nq)
    if formulation == "relative":
        q = joints
    elif formulation == MAXIMAL:
        q = maximal.pose_of_joints(model, relative)
    else:
        parts = []
        for joint in model.joints:
            own = joints[model.coordinate_slice(joint.name)]
            nt = len(joint.kind.translations)
            orientation = relative.frames[joint.child].orientation
            angles = (orientation.angles if model.dimension == 2
                      else rotations.euler_angles(orientation.sequence, orientation.matrix))
            parts += [own[:nt], angles]
        q = _stacked(parts)
    v = ca.jtimes(q, joints, rates)
    return ca.Function("q_of_joints", [joints, rates], [q, v], ["joints", "joint_rates"], ["q", "v"])
