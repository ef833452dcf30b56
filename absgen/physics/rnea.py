"""Inverse dynamics M(q) q̈ + C(q, q̇) q̇ + G(q) of a spatial model in relative (joint-space)
coordinates by the recursive Newton–Euler algorithm (Featherstone, *Rigid Body Dynamics
Algorithms*, 2008, §5.3), written in CasADi SX: one pass out from the base for every body's
velocity and acceleration, one pass back for the forces, so the expression grows linearly with
the number of bodies (the closed form of ``absgen.physics.dynamics`` grows with bodies times
chain depth: every body's Jacobian has a column per ancestor coordinate).

Everything is in each body's own frame, spatial vectors angular part first, (ω, v) with v the
velocity of the frame's origin. Joint i joins parent p to child c with the joint table's
kinematics (``absgen.physics.joint_kinematics``): the child's frame is the parent's turned by the
joint's orientation O and its relative rotation R_rel(θ), at

    r = parent_point + O t(d) − O R_rel child_point      (in the parent's frame),

so the child-from-parent rotation is E = (O R_rel)ᵀ, a motion vector moves as
X (ω, v) = (E ω, E (v − r × ω)) and a force back as Xᵀ (n, f) = (Eᵀ n + r × Eᵀ f, Eᵀ f).
The joint's own velocity v_J = S(q_i) q̇_i = (R_relᵀ E_rel θ̇, E ṙ) is the child's motion
relative to its parent in the child's frame; S and c_J = (∂(S q̇_i)/∂q_i) q̇_i (the apparent
derivative of S in the child's frame, Featherstone's c_J) depend on the joint's own coordinates
only, which covers every row of the joint table: revolute and prismatic (constant S), Hooke's
and ball joints and the floating base (S turning with their Euler angles; the base's q̇ are the
rates of x, y, z and the ZXY angles, not Pinocchio's body velocity), and fixed joints (no
columns). Then, with gravity as the base's upward acceleration a₀ = (0, 0, 0, 0, 0, g),

    v_c = X v_p + v_J,   a_c = X a_p + S q̈_i + c_J + v_c ×ₘ v_J,
    f_c = I_c a_c + v_c ×_f I_c v_c,   τ_i = Sᵀ f_c,   f_p += Xᵀ f_c  (children first),

with I_c the body's spatial inertia about its frame's origin (mass m, COM c, tensor I about the
COM): I (ω, v) = (I ω + c × p, p), p = m (v + ω × c).

Checked against Pinocchio's ``rnea`` (random trees of every joint type, the URDF robots of
example-robot-data) and against the closed form (tests/test_rnea.py).
"""

from __future__ import annotations

import casadi as ca

from absgen.model.types import WORLD, Body, Joint, Model
from absgen.physics import joint_kinematics


def inverse_dynamics(model: Model, q: ca.SX, v: ca.SX, a: ca.SX) -> ca.SX:
    """τ = M(q) a + C(q, v) v + G(q) of the spatial ``model`` in relative coordinates (q, v, a:
    its joint-space coordinates, rates and accelerations in ``model.coordinate_names`` order)."""
    if model.dimension != 3:
        raise ValueError(f"the Newton-Euler pass is written for spatial models, got dimension {model.dimension}")
    zero = ca.SX.zeros(3)
    gravity = ca.vertcat(0, 0, model.gravity)
    velocity: dict[str, tuple[ca.SX, ca.SX]] = {WORLD: (zero, zero)}
    acceleration: dict[str, tuple[ca.SX, ca.SX]] = {WORLD: (zero, gravity)}
    links, force = [], {}
    v = _without_world_translation_rates(model, v)
    for joint in model.joints:  # parents before children (the model's order)
        own = model.coordinate_slice(joint.name)
        link = _Link(joint, q[own], v[own])
        X = link.transform
        vel = _add(X.motion(velocity[joint.parent]), link.vJ)
        acc = _add(_add(X.motion(acceleration[joint.parent]), _add(link.S_times(a[own]), link.cJ)),
                   _cross_motion(vel, link.vJ))
        velocity[joint.child], acceleration[joint.child] = vel, acc
        body = model.body(joint.child)
        force[joint.child] = _add(_inertia(body, acc), _cross_force(vel, _inertia(body, vel)))
        links.append(link)
    tau = ca.SX.zeros(q.numel())
    for joint, link in zip(reversed(model.joints), reversed(links)):
        f = force[joint.child]
        own = model.coordinate_slice(joint.name)
        if joint.dofs:
            tau[own] = link.S.T @ ca.vertcat(*f)
        if joint.parent != WORLD:
            force[joint.parent] = _add(force[joint.parent], link.transform.force_back(f))
    return tau


def _without_world_translation_rates(model: Model, v: ca.SX) -> ca.SX:
    """v with the rates of translations fixed in the world (those of a joint on the world: its
    joint frame does not move) set to 0. τ does not depend on them (Galilean invariance: a
    uniform velocity of the whole system changes no force), but the body-frame pass would carry
    them into every cross product, where they cancel only numerically: zeroing them keeps τ's
    structural sparsity the closed form's (no row depends on the base's ẋ, ẏ, ż)."""
    zeroed = [i for joint in model.joints if joint.parent == WORLD
              for i in range(model.coordinate_slice(joint.name).start,
                             model.coordinate_slice(joint.name).start + len(joint.kind.translations))]
    if not zeroed:
        return v
    v = ca.SX(v)
    for i in zeroed:
        v[i] = 0
    return v


class _Transform:
    """The child-from-parent Plücker transform of rotation E (child from parent) and offset r
    (the child's origin in the parent's frame)."""

    def __init__(self, E: ca.SX, r: ca.SX) -> None:
        self.E, self.r = E, r

    def motion(self, m: tuple[ca.SX, ca.SX]) -> tuple[ca.SX, ca.SX]:
        w, v = m
        return self.E @ w, self.E @ (v - ca.cross(self.r, w))

    def force_back(self, f: tuple[ca.SX, ca.SX]) -> tuple[ca.SX, ca.SX]:
        n, lin = f
        lin_p = self.E.T @ lin
        return self.E.T @ n + ca.cross(self.r, lin_p), lin_p


class _Link:
    """One joint's transform, motion subspace S (6 × dofs, child frame), joint velocity
    v_J = S q̇_i and c_J, all functions of the joint's own coordinates ``own`` and rates ``rate``."""

    def __init__(self, joint: Joint, own: ca.SX, rate: ca.SX) -> None:
        nt = len(joint.kind.translations)
        axes = joint.joint_axes
        R_rel, E_rel = joint_kinematics.relative_rotation(axes[nt:], own[nt:])
        orient = ca.sparsify(ca.DM(joint.orientation))  # the docstring's O
        t = joint_kinematics.translation(axes[:nt], own[:nt])
        rotation = orient @ R_rel  # parent from child
        r = ca.DM(joint.parent_point) + orient @ t - rotation @ ca.DM(joint.child_point)
        self.transform = _Transform(rotation.T, r)
        if not joint.dofs:
            self.S = ca.SX(6, 0)
            self.vJ = self.cJ = (ca.SX.zeros(3), ca.SX.zeros(3))
            return
        rates = ca.SX.sym("rates", joint.dofs)  # S from the linear map rates → v_J
        w = R_rel.T @ (E_rel @ rates[nt:]) if nt < joint.dofs else ca.SX.zeros(3)
        self.S = ca.jacobian(ca.vertcat(w, rotation.T @ ca.jtimes(r, own, rates)), rates)
        vJ = self.S @ rate
        cJ = ca.jtimes(vJ, own, rate)
        self.vJ = (vJ[:3], vJ[3:])
        self.cJ = (cJ[:3], cJ[3:])

    def S_times(self, x: ca.SX) -> tuple[ca.SX, ca.SX]:
        """S x as a motion vector (zero for a joint without coordinates)."""
        if not self.S.size2():
            return ca.SX.zeros(3), ca.SX.zeros(3)
        m = self.S @ x
        return m[:3], m[3:]


def _add(x: tuple[ca.SX, ca.SX], y: tuple[ca.SX, ca.SX]) -> tuple[ca.SX, ca.SX]:
    return x[0] + y[0], x[1] + y[1]


def _cross_motion(m: tuple[ca.SX, ca.SX], n: tuple[ca.SX, ca.SX]) -> tuple[ca.SX, ca.SX]:
    """m ×ₘ n = (ω × ω', ω × v' + v × ω')."""
    (w, v), (w2, v2) = m, n
    return ca.cross(w, w2), ca.cross(w, v2) + ca.cross(v, w2)


def _cross_force(m: tuple[ca.SX, ca.SX], f: tuple[ca.SX, ca.SX]) -> tuple[ca.SX, ca.SX]:
    """m ×_f f = (ω × n + v × f, ω × f)."""
    (w, v), (n, lin) = m, f
    return ca.cross(w, n) + ca.cross(v, lin), ca.cross(w, lin)


def _inertia(body: Body, m: tuple[ca.SX, ca.SX]) -> tuple[ca.SX, ca.SX]:
    """The body's spatial inertia about its frame's origin applied to the motion m = (ω, v):
    (I ω + c × p, p) with p = m (v + ω × c), I the tensor about the COM in the body frame."""
    w, v = m
    c = ca.DM(body.com)
    p = body.mass * (v + ca.cross(w, c))
    return ca.sparsify(ca.DM(body.inertia_matrix)) @ w + ca.cross(c, p), p
