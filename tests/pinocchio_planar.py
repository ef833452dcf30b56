"""absgen models rebuilt joint by joint in Pinocchio, the independent oracle of the dynamics tests.

Joint frames sit at the joints. absgen puts a body's frame origin at −child_point from its joint
(in the body's axes), so every point of that body is shifted by −child_point in the Pinocchio
joint frame. A planar floating base is the composite joint PX·PZ·RY, whose configuration
(x, z, pitch) and velocity are absgen's relative q and q̇ of that joint. A planar prismatic
joint is PX (its default axis +x), PZ, or PrismaticUnaligned(a) for another axis a in the x–z
plane: it translates its joint frame, which keeps the parent's axes, by d·a, as absgen's
slider moves the child (``coordinates._slider_frame``).

Pinocchio's CRBA needs every subtree's velocities contiguous, and the tests read Pinocchio's
joint i + 1 as absgen's joint i, so the model's joints must be in depth-first order (each
joint's parent is the previous joint's child or one of its ancestors); ``pinocchio_model``
refuses any other order.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from absgen.model import WORLD, Model


def pinocchio_model(model: Model) -> tuple[pin.Model, list[int]]:
    """The same multibody system in Pinocchio, and one frame id per contact point."""
    pm = pin.Model()
    pm.gravity = pin.Motion(np.array([0.0, 0.0, -model.gravity]), np.zeros(3))
    joint_id: dict[str, int] = {}
    _check_depth_first(model)
    for joint in model.joints:
        jid = pm.addJoint(*_joint(model, joint, joint_id), joint.name)
        body = model.body(joint.child)
        com = np.asarray(body.com) - np.asarray(joint.child_point)
        pm.appendBodyToJoint(jid, pin.Inertia(body.mass, com, np.diag(body.inertia)), pin.SE3.Identity())
        joint_id[joint.child] = jid
    frames = []
    for contact in model.contacts:
        local = np.asarray(contact.point) - np.asarray(model.joint_of(contact.body).child_point)
        frames.append(pm.addFrame(pin.Frame(contact.name, joint_id[contact.body],
                                            pin.SE3(np.eye(3), local), pin.FrameType.OP_FRAME)))
    assert pm.nq == pm.nv == model.n_coordinates
    return pm, frames


def _joint(model: Model, joint, joint_id: dict[str, int]) -> tuple[int, object, pin.SE3]:
    """(parent joint id, Pinocchio joint model, placement in the parent joint frame)."""
    if joint.kind.is_floating:  # planar floating base: x, z, pitch, as absgen orders them
        root = pin.JointModelComposite()
        for sub in (pin.JointModelPX(), pin.JointModelPZ(), pin.JointModelRY()):
            root.addJoint(sub)
        return 0, root, pin.SE3.Identity()
    moving = _slider(joint.joint_axes[0]) if joint.kind.translations else pin.JointModelRY()
    if joint.parent == WORLD:
        return 0, moving, pin.SE3(np.eye(3), np.asarray(joint.parent_point))
    offset = np.asarray(joint.parent_point) - np.asarray(model.joint_of(joint.parent).child_point)
    return joint_id[joint.parent], moving, pin.SE3(np.eye(3), offset)


def _slider(axis: tuple[float, float, float]) -> object:
    """Pinocchio's prismatic joint along ``axis`` (x–z plane): PX, PZ, or an unaligned one."""
    if tuple(axis) == (1.0, 0.0, 0.0):
        return pin.JointModelPX()
    if tuple(axis) == (0.0, 0.0, 1.0):
        return pin.JointModelPZ()
    return pin.JointModelPrismaticUnaligned(np.asarray(axis, dtype=float))


def _check_depth_first(model: Model) -> None:
    """AssertionError unless every joint's parent is the world or on the path from the world to
    the previous joint's child (depth-first pre-order, which Pinocchio's CRBA needs here)."""
    path: list[str] = []
    for joint in model.joints:
        while path and path[-1] != joint.parent:
            path.pop()
        assert joint.parent == WORLD or path, f"joint {joint.name}: joints are not in depth-first order"
        path.append(joint.child)
