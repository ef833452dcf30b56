"""absgen models, planar and spatial, rebuilt joint by joint in Pinocchio: the independent oracle
of the dynamics tests (nothing here calls absgen's own dynamics).

Pinocchio's joint frame of an absgen joint sits at the joint: placed in its parent's Pinocchio
joint frame by the parent body's frame (origin at −child_point of the parent's joint), then the
attachment point and the joint's orientation (the identity in the plane). absgen's body frame is
that joint frame moved by −child_point (same axes), so the body's inertia and contact points are
appended there. Joint-space coordinates map one to one onto Pinocchio's q and v, one unaligned
Pinocchio joint per coordinate about (or along) its axis in the joint frame:

- revolute about a: JointModelRevoluteUnaligned(a) (planar: a = +y);
- prismatic along a: PrismaticUnaligned(a) (planar: an axis in the x–z plane, +x by default;
  it translates its joint frame, which keeps the parent's axes, as absgen's slider moves the
  child, ``coordinates._slider_frame``);
- hooke: a composite of two unaligned revolutes (a1, then a2 in the turned frame);
- ball: a composite of revolutes about its axes (RZ·RX·RY for the default ZXY);
- floating: planar PX·PZ·RY (x, z, pitch); spatial PX·PY·PZ·RZ·RX·RY (world x, y, z, then ZXY);
- fixed: no Pinocchio joint: the child's inertia is appended to its parent's joint at the
  child's body placement, and the child's children hang from that joint too.

Pinocchio's CRBA needs every subtree's velocities contiguous, so joints are added depth first;
``index`` maps absgen's coordinate i (topological order) to Pinocchio's index[i]. Tests that hand
absgen's q straight to Pinocchio (and read its joint i + 1 as absgen's joint i) build with
``pinocchio_in_absgen_order``, which asserts that the two orders agree.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from absgen.model import WORLD, Joint, Model


class PinocchioModel(NamedTuple):
    """The Pinocchio model, one frame id per contact point (in ``model.contacts`` order) and the
    index array from absgen's coordinates to Pinocchio's."""

    model: pin.Model
    frames: list[int]
    index: np.ndarray


def pinocchio_model(model: Model) -> PinocchioModel:
    """The same multibody system (planar or spatial) in Pinocchio, nq == nv == model.n_coordinates."""
    pm = pin.Model()
    pm.gravity = pin.Motion(np.array([0.0, 0.0, -model.gravity]), np.zeros(3))
    # body name -> (Pinocchio joint id carrying it, body frame in that joint's frame)
    carried: dict[str, tuple[int, pin.SE3]] = {WORLD: (0, pin.SE3.Identity())}
    index = np.zeros(model.n_coordinates, dtype=int)
    for joint in _depth_first(model):
        parent_id, parent_frame = carried[joint.parent]
        placement = parent_frame * pin.SE3(np.array(joint.orientation), np.asarray(joint.parent_point, float))
        body_in_joint = pin.SE3(np.eye(3), -np.asarray(joint.child_point, float))
        if joint.dofs == 0:  # fixed: the child rides on its parent's joint
            jid, body_frame = parent_id, placement * body_in_joint
        else:
            jid, body_frame = pm.addJoint(parent_id, _joint_model(joint), placement, joint.name), body_in_joint
            own = model.coordinate_slice(joint.name)
            index[own] = np.arange(pm.idx_vs[jid], pm.idx_vs[jid] + joint.dofs)
        body = model.body(joint.child)
        inertia = pin.Inertia(body.mass, np.asarray(body.com, float), np.array(body.inertia_matrix))
        pm.appendBodyToJoint(jid, inertia, body_frame)
        carried[joint.child] = (jid, body_frame)
    assert pm.nq == pm.nv == model.n_coordinates
    return PinocchioModel(pm, _contact_frames(model, pm, carried), index)


def pinocchio_in_absgen_order(model: Model) -> tuple[pin.Model, list[int]]:
    """``pinocchio_model`` for tests that pass absgen's q to Pinocchio unchanged: AssertionError
    unless absgen's coordinate i is Pinocchio's i (the joints are listed depth first, each joint's
    parent the previous joint's child or one of its ancestors, and none is fixed)."""
    built = pinocchio_model(model)
    assert np.array_equal(built.index, np.arange(model.n_coordinates)), "joints are not in depth-first order"
    assert built.model.njoints == len(model.joints) + 1, "a fixed joint shifts Pinocchio's joint ids"
    return built.model, built.frames


def _depth_first(model: Model) -> list[Joint]:
    """The joints in depth-first (pre-)order from the world."""
    ordered: list[Joint] = []

    def visit(body: str) -> None:
        for joint in model.joints:
            if joint.parent == body:
                ordered.append(joint)
                visit(joint.child)

    visit(WORLD)
    return ordered


def _joint_model(joint: Joint) -> object:
    """The Pinocchio joint whose q and v are the joint's own coordinates, in the joint's order."""
    subjoints = [pin.JointModelPrismaticUnaligned(np.asarray(c_axis, float)) if c.kind == "translation"
                 else pin.JointModelRevoluteUnaligned(np.asarray(c_axis, float))
                 for c, c_axis in zip(joint.kind.coordinates, joint.joint_axes)]
    if len(subjoints) == 1:
        return subjoints[0]
    composite = pin.JointModelComposite()
    for sub in subjoints:
        composite.addJoint(sub)
    return composite


def _contact_frames(model: Model, pm: pin.Model, carried: dict[str, tuple[int, pin.SE3]]) -> list[int]:
    """One operational frame per contact point, on the joint that carries the contact's body."""
    frames = []
    for contact in model.contacts:
        jid, body_frame = carried[contact.body]
        local = body_frame * pin.SE3(np.eye(3), np.asarray(contact.point, float))
        frames.append(pm.addFrame(pin.Frame(contact.name, jid, local, pin.FrameType.OP_FRAME)))
    return frames


def mass_and_bias(pm: pin.Model, index: np.ndarray, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's M(q) (CRBA, symmetrised) and bias C(q, v) v + G(q) (RNEA with zero
    acceleration), for absgen's q and v and in absgen's coordinate order."""
    qp, vp = np.zeros(pm.nq), np.zeros(pm.nv)
    qp[index], vp[index] = q, v
    data = pm.createData()
    M = pin.crba(pm, data, qp)
    M = np.triu(M) + np.triu(M, 1).T
    bias = np.asarray(pin.rnea(pm, data, qp, vp, np.zeros(pm.nv)))
    return M[np.ix_(index, index)], bias[index]
