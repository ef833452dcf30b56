"""Equations of motion in either formulation, seed eq. 3.1:

    M(q) q̈ + C(q, q̇) q̇ + G(q) = B u + J_Lᵀ λ + J_cᵀ T_c

derived with the Lagrangian method in CasADi SX. For planar models there are no contacts yet
and no joint constraints (a planar revolute joint in absolute angles needs none, seed §3.2.2),
so J_L and J_c are empty (0 rows) but present, ready for contacts and 3D joints.

Sizes: nq coordinates, nu actuated joints, nc joint constraints (0 in 2D).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from absgen.coordinates import Coordinates, build_coordinates
from absgen.model.types import Model


@dataclass(frozen=True)
class Dynamics:
    """Symbolic dynamics of one model in one formulation.

    q, v, a: nq × 1 positions, velocities, accelerations. u: nu × 1 actuator torques.
    M: nq × nq mass matrix. Cv: nq × 1 Coriolis and centrifugal term C(q, q̇) q̇. G: nq × 1
    gravity term. B: nq × nu actuator map (joint torque u acts +u on the child, −u on the parent).
    phi: nc × 1 joint constraints φ(q) = 0 and Jc = ∂φ/∂q (nc × nq); Tc: nc × 1 constraint torques.
    inverse: M q̈ + C q̇ + G as one expression, built without forming M (see ``_inverse_dynamics``);
    equal to the explicit sum but several times smaller to differentiate and compile.
    """

    coords: Coordinates
    q: ca.SX
    v: ca.SX
    a: ca.SX
    u: ca.SX
    Tc: ca.SX
    M: ca.SX
    Cv: ca.SX
    G: ca.SX
    B: ca.SX
    phi: ca.SX
    Jc: ca.SX
    kinetic: ca.SX
    potential: ca.SX
    inverse: ca.SX

    @property
    def nq(self) -> int:
        return self.q.numel()

    @property
    def nu(self) -> int:
        return self.u.numel()

    @property
    def nc(self) -> int:
        return self.Tc.numel()

    @property
    def formulation(self) -> str:
        return self.coords.formulation

    def residual(self) -> ca.SX:
        """M q̈ + C q̇ + G − B u − J_cᵀ T_c, which the dynamics constraint drives to zero."""
        return self.inverse - self.B @ self.u - self.Jc.T @ self.Tc

    def functions(self) -> dict[str, ca.Function]:
        """Named CasADi Functions for inspection and tests (inputs and outputs are named)."""
        q, v, u = self.q, self.v, self.u
        forward = ca.solve(self.M, self.B @ u - self.Cv - self.G)
        return {
            "mass_matrix": ca.Function("mass_matrix", [q], [self.M], ["q"], ["M"]),
            "bias": ca.Function("bias", [q, v], [self.Cv + self.G], ["q", "v"], ["h"]),
            "coriolis": ca.Function("coriolis", [q, v], [self.Cv], ["q", "v"], ["Cv"]),
            "gravity": ca.Function("gravity", [q], [self.G], ["q"], ["G"]),
            "actuation": ca.Function("actuation", [q], [self.B], ["q"], ["B"]),
            "forward": ca.Function("forward", [q, v, u], [forward], ["q", "v", "u"], ["a"]),
            "energy": ca.Function(
                "energy", [q, v], [self.kinetic, self.potential], ["q", "v"], ["T", "V"]
            ),
        }

    def body_points(self) -> ca.Function:
        """World (x, z) of every body's origin and tip, as a function of q: (2 × 2·nbodies)."""
        pts = []
        for body in self.coords.model.bodies:
            frame = self.coords.frames[body.name]
            pts += [frame.origin[[0, 2]], frame.point(body.tip)[[0, 2]]]
        return ca.Function("body_points", [self.q], [ca.horzcat(*pts)], ["q"], ["points"])


def derive(model: Model, formulation: str) -> Dynamics:
    """Derive M, C q̇, G and B for ``model`` in ``formulation`` (``absolute`` or ``relative``)."""
    coords = build_coordinates(model, formulation)
    q = coords.q
    nq = coords.nq
    v = ca.SX.sym("v", nq)
    a = ca.SX.sym("a", nq)
    u = ca.SX.sym("u", len(model.actuated_joints))
    M = _mass_matrix(coords)
    kinetic = 0.5 * v.T @ M @ v
    potential = _potential(coords)
    # Lagrange: d/dt(∂T/∂q̇) − ∂T/∂q = M q̈ + (∂(M q̇)/∂q) q̇ − ∂T/∂q, so C q̇ is the last two terms.
    Cv = ca.jtimes(M @ v, q, v) - ca.gradient(kinetic, q)
    G = ca.gradient(potential, q)
    B = _actuation(coords)
    Tc = ca.SX.sym("Tc", 0)
    phi = ca.SX(0, 1)
    return Dynamics(
        coords=coords, q=q, v=v, a=a, u=u, Tc=Tc, M=M, Cv=Cv, G=G, B=B,
        phi=phi, Jc=ca.SX(0, nq), kinetic=kinetic, potential=potential,
        inverse=_inverse_dynamics(coords, v, a) + G,
    )


def _inverse_dynamics(coords: Coordinates, v: ca.SX, a: ca.SX) -> ca.SX:
    """M q̈ + C q̇ by Lagrange's equation applied to T written with body velocities.

    With p = ∂T/∂q̇: d/dt p − ∂T/∂q = (∂p/∂q) q̇ + (∂p/∂q̇) q̈ − ∂T/∂q. Writing T from the
    body velocities (forward-mode products J v) instead of ½ q̇ᵀ M q̇ keeps the expression
    graph linear in the number of bodies, which is what the per-node kernels differentiate.
    """
    q = coords.q
    T = ca.SX(0)
    for body in coords.model.bodies:
        frame = coords.frames[body.name]
        v_com = ca.jtimes(frame.point(body.com), q, v)
        omega = ca.jtimes(frame.angle, q, v)
        T += 0.5 * body.mass * ca.sumsqr(v_com) + 0.5 * body.inertia[1] * omega**2
    p = ca.gradient(T, v)
    return ca.jtimes(p, q, v) + ca.jtimes(p, v, a) - ca.gradient(T, q)


def _mass_matrix(coords: Coordinates) -> ca.SX:
    """M = Σ_b m_b J_vbᵀ J_vb + I_b J_ωbᵀ J_ωb over bodies b (COM linear and angular Jacobians)."""
    q = coords.q
    M = ca.SX(coords.nq, coords.nq)
    for body in coords.model.bodies:
        frame = coords.frames[body.name]
        Jv = ca.jacobian(frame.point(body.com), q)
        Jw = ca.jacobian(frame.angle, q)
        M += body.mass * (Jv.T @ Jv) + body.inertia[1] * (Jw.T @ Jw)
    return M


def _potential(coords: Coordinates) -> ca.SX:
    """Gravitational potential Σ_b m_b g z_b of the body centres of mass (gravity along −z)."""
    g = coords.model.gravity
    V = ca.SX(0)
    for body in coords.model.bodies:
        V += body.mass * g * coords.frames[body.name].point(body.com)[2]
    return V


def _actuation(coords: Coordinates) -> ca.SX:
    """B = (∂ joint angle / ∂q)ᵀ for the actuated joints, by virtual work u·δ(θ_child − θ_parent)."""
    J = ca.jacobian(coords.joint_angle, coords.q)
    cols = [i for i, j in enumerate(coords.model.joints) if j.actuated]
    return J[cols, :].T if cols else ca.SX(coords.nq, 0)
