"""Equations of motion in either formulation, seed eq. 3.1:

    M(q) q̈ + C(q, q̇) q̇ + G(q) = B u + J_Lᵀ λ + J_cᵀ T_c

derived with the Lagrangian method in CasADi SX, body by body. Point contacts give J_L (the
Jacobian of the contact points' world x and z in the plane, x, y, z in space). φ(q) comes from
the coordinates (``Coordinates.constraints``) and J_c = ∂φ/∂q: the absolute formulation's
orientation constraints. A planar revolute joint or floating base needs none in either
formulation (seed §3.2.2), so J_c of such a planar model is empty (0 rows) but present; a planar
prismatic joint adds one same-angle row in absolute coordinates; spatial models (dimension 3)
add the rows of their joints' rules (seed eqs. 3.2, 3.3). Spatial bodies carry their full
inertia tensor with its gyroscopic torque ω × Iω in the bias (``_spatial_rotation``); the planar
terms are the special case ω = (0, θ̇, 0).

Sizes: nq coordinates, nu actuator inputs (one per coordinate of each actuated joint: one per
planar joint), nc joint constraints (0 in the relative formulation; in the absolute one the
planar prismatic joints' rows, or the spatial joints'), 2·ncontact (3·ncontact in space) forces.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import casadi as ca

from absgen.model.types import Body, Model
from absgen.physics import rnea
from absgen.physics.coordinates import BodyFrame, Coordinates, build_coordinates

FORWARD_SOLVER = "qr"
"""CasADi's linear solver plugin behind ``Dynamics.functions()['forward']``: a numeric sparse
QR, backward stable on M (SPD) and on the indefinite KKT matrix alike."""


@dataclass(frozen=True)
class Dynamics:
    """Symbolic dynamics of one model in one formulation.

    q, v, a: nq × 1 positions, velocities, accelerations. u: nu × 1 actuator torques.
    M: nq × nq mass matrix. Cv: nq × 1 Coriolis and centrifugal term C(q, q̇) q̇. G: nq × 1
    gravity term. B: nq × nu actuator map (joint torque u acts +u on the child, −u on the parent).
    phi: nc × 1 joint constraints φ(q) = 0 and Jc = ∂φ/∂q (nc × nq); Tc: nc × 1 constraint torques.
    lam: 2·ncontact world contact forces (f_x, f_z per contact, N; f_x, f_y, f_z in space) and JL = ∂(contact x, z)/∂q;
    contact_position / contact_velocity: the contact points' world (x, z) and their rates.
    inverse: M q̈ + C q̇ + G as one expression, built without forming M: the recursive
    Newton–Euler pass (``absgen.physics.rnea``) for spatial models in relative coordinates, the
    closed form body by body (``_inverse_dynamics``) otherwise (``INVERSE_DYNAMICS``); equal to
    the explicit sum but several times smaller to differentiate and compile.
    Cv is built body by body (``_coriolis``) so that its structural sparsity is its true one.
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
    lam: ca.SX
    JL: ca.SX
    contact_position: ca.SX
    contact_velocity: ca.SX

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
        """M q̈ + C q̇ + G − B u − J_Lᵀ λ − J_cᵀ T_c, which the dynamics constraint drives to zero."""
        return self.inverse - self.B @ self.u - self.JL.T @ self.lam - self.Jc.T @ self.Tc

    def functions(self) -> dict[str, ca.Function]:
        """Named CasADi Functions for inspection and tests (inputs and outputs are named).

        forward: q̈ of the unconstrained equations, or with joint constraints (nc > 0) of the
        index-reduced system M q̈ − J_cᵀ T_c = B u − C q̇ − G, J_c q̈ = −J̇_c q̇ (φ̈ = 0), by a
        numeric solve (``_forward``): an MX Function, so call it with numbers or MX, not SX."""
        q, v = self.q, self.v
        return {
            "mass_matrix": ca.Function("mass_matrix", [q], [self.M], ["q"], ["M"]),
            "bias": ca.Function("bias", [q, v], [self.Cv + self.G], ["q", "v"], ["h"]),
            "coriolis": ca.Function("coriolis", [q, v], [self.Cv], ["q", "v"], ["Cv"]),
            "gravity": ca.Function("gravity", [q], [self.G], ["q"], ["G"]),
            "actuation": ca.Function("actuation", [q], [self.B], ["q"], ["B"]),
            "forward": self._forward(),
            "energy": ca.Function(
                "energy", [q, v], [self.kinetic, self.potential], ["q", "v"], ["T", "V"]
            ),
        }

    def _forward(self) -> ca.Function:
        """forward(q, v, u) → a: q̈ from M q̈ = B u − C q̇ − G, or from the KKT system
        [[M, J_cᵀ], [J_c, 0]] [q̈; −T_c] = [B u − C q̇ − G; −J̇_c q̇] when nc > 0.

        The matrix and right-hand side stay SX; the solve is CasADi's numeric sparse QR
        (``FORWARD_SOLVER``) at each call. A symbolic ``ca.solve`` on SX eliminates without
        pivoting, and its error grows with cond(M): 3e-9 against Pinocchio's ABA on a 16-link
        chain (cond(M) = 2e5), where the numeric QR gives 2e-12 (tests/test_dynamics.py)."""
        matrix, rhs = self._forward_system()
        system = ca.Function("forward_system", [self.q, self.v, self.u], [matrix, rhs])
        q, v, u = (ca.MX.sym(name, x.sparsity()) for name, x in (("q", self.q), ("v", self.v), ("u", self.u)))
        K, b = system(q, v, u)
        a = ca.solve(K, b, FORWARD_SOLVER)[:self.nq]
        return ca.Function("forward", [q, v, u], [a], ["q", "v", "u"], ["a"])

    def _forward_system(self) -> tuple[ca.SX, ca.SX]:
        """(M, B u − C q̇ − G), or with nc > 0 the KKT matrix and right-hand side of ``_forward``."""
        f = self.B @ self.u - self.Cv - self.G
        if not self.nc:
            return self.M, f
        nc, Jc = self.nc, self.Jc
        K = ca.vertcat(ca.horzcat(self.M, Jc.T), ca.horzcat(Jc, ca.SX(nc, nc)))
        return K, ca.vertcat(f, -ca.jtimes(Jc @ self.v, self.q, self.v))

    def body_points(self) -> ca.Function:
        """World (x, z) of every body's origin and tip, as a function of q: (2 × 2·nbodies);
        (x, y, z) (3 × 2·nbodies) for a spatial model."""
        rows = _world_rows(self.coords)
        pts = []
        for body in self.coords.model.bodies:
            frame = self.coords.frames[body.name]
            pts += [frame.origin[rows], frame.point(body.tip)[rows]]
        return ca.Function("body_points", [self.q], [ca.horzcat(*pts)], ["q"], ["points"])


INVERSE_DYNAMICS = ("newton-euler", "lagrange")
"""How ``Dynamics.inverse`` (the dynamics defect's M q̈ + C q̇ + G) is built: ``newton-euler``, the
recursive pass of ``absgen.physics.rnea`` (spatial models in relative coordinates only: linear in
the number of bodies, 5–6x fewer operations than the closed form on the quadrupeds), or
``lagrange``, the closed form body by body (``_inverse_dynamics``; always used for planar models
and the absolute formulation). Chosen by ``derive(..., inverse=...)`` or, for whole builds, the
environment variable ``ABSGEN_INVERSE_DYNAMICS``; the default is ``newton-euler`` where it applies.
M, C q̇ and G stay the closed form in both cases (the forward dynamics, the audit's terms)."""


def inverse_dynamics_method(model: Model, formulation: str, inverse: str | None = None) -> str:
    """The ``INVERSE_DYNAMICS`` entry ``derive`` uses: ``inverse``, else $ABSGEN_INVERSE_DYNAMICS,
    else ``newton-euler``; ``lagrange`` wherever the Newton–Euler pass does not apply (a planar
    model, the absolute formulation). ValueError for a name not in ``INVERSE_DYNAMICS``."""
    choice = inverse or os.environ.get("ABSGEN_INVERSE_DYNAMICS") or INVERSE_DYNAMICS[0]
    if choice not in INVERSE_DYNAMICS:
        raise ValueError(f"inverse dynamics must be one of {INVERSE_DYNAMICS} "
                         f"(argument inverse= or $ABSGEN_INVERSE_DYNAMICS), got {choice!r}")
    if model.dimension != 3 or formulation != "relative":
        return "lagrange"
    return choice


def derive(model: Model, formulation: str, inverse: str | None = None) -> Dynamics:
    """Derive M, C q̇, G and B for ``model`` in ``formulation`` (``absolute``, ``relative`` or, for
    a spatial model, ``maximal``: ``absgen.physics.maximal``, whose body terms are each body's
    Newton–Euler equations about its COM and whose φ holds the joints and the quaternions' norms);
    ``inverse`` picks how M q̈ + C q̇ + G is built (``INVERSE_DYNAMICS``, ``inverse_dynamics_method``)."""
    method = inverse_dynamics_method(model, formulation, inverse)
    coords = build_coordinates(model, formulation)
    q = coords.q
    nq = coords.nq
    v = ca.SX.sym("v", nq)
    a = ca.SX.sym("a", nq)
    u = ca.SX.sym("u", sum(j.dofs for j in model.actuated_joints))
    terms = _body_jacobians(coords, v)
    M = _mass_matrix(terms, nq)
    kinetic = 0.5 * v.T @ M @ v
    potential = _potential(coords)
    Cv = _coriolis(terms, nq)
    G = ca.gradient(potential, q)
    B = _actuation(coords)
    phi = coords.constraints
    Tc = ca.SX.sym("Tc", phi.numel())
    position, velocity, JL = _contact_kinematics(coords, v)
    return Dynamics(
        coords=coords, q=q, v=v, a=a, u=u, Tc=Tc, M=M, Cv=Cv, G=G, B=B,
        phi=phi, Jc=ca.jacobian(phi, q) if phi.numel() else ca.SX(0, nq), kinetic=kinetic, potential=potential,
        inverse=(rnea.inverse_dynamics(model, q, v, a) if method == "newton-euler"
                 else _inverse_dynamics(terms, a, nq) + G),
        lam=ca.SX.sym("lam", position.numel()), JL=JL,
        contact_position=position, contact_velocity=velocity,
    )


@dataclass(frozen=True)
class BodyTerm:
    """One inertia of one body: weight (mass with its COM, or a planar I_yy with the angle; a
    spatial body's 3 × 3 tensor ``inertia`` with weight 1), J (ω or COM velocity = J q̇), Jdv
    (J̇ q̇) and the gyroscopic torque ω × Iω of a spatial rotation (None otherwise).

    generalised(acc) = weight·Jᵀ(I (J acc + J̇ q̇) + ω × Iω): the body's share of M q̈ + C q̇
    (acc = q̈) or of C q̇ (acc = None), Newton–Euler projected by Jᵀ (Kane's form of Lagrange's
    equation); for a scalar weight exactly the planar w·Jᵀ(J q̈ + J̇ q̇).
    """

    weight: float
    J: ca.SX
    Jdv: ca.SX
    inertia: ca.DM | None = None
    gyroscopic: ca.SX | None = None

    def mass(self) -> ca.SX:
        """weight·Jᵀ I J, the body's share of M."""
        if self.inertia is None:
            return self.weight * (self.J.T @ self.J)
        return self.J.T @ self.inertia @ self.J

    def generalised(self, acc: ca.SX | None) -> ca.SX:
        """weight·Jᵀ(I(J acc + J̇q̇) + ω × Iω), with acc = None meaning q̈ = 0."""
        rate = self.Jdv if acc is None else self.J @ acc + self.Jdv
        if self.inertia is None:
            return self.weight * (self.J.T @ rate)
        return self.J.T @ (self.inertia @ rate + self.gyroscopic)


def _planar_angular_jacobian(frame: BodyFrame) -> ca.SX:
    """J_ω with θ̇ = J_ω q̇ for a planar body turning about +y: the y row of the world
    angular-velocity Jacobian (which is ∂θ/∂q); its inertia is I_yy."""
    return frame.orientation.omega_jacobian[1, :]


def _spatial_rotation(body: Body, frame: BodyFrame, v: ca.SX, q: ca.SX) -> BodyTerm:
    """The rotational term of a spatial body in its own frame: ω_b = Rᵀ J_ω q̇ = J_b q̇, with the
    constant body-frame tensor I, so T_rot = ½ ω_bᵀ I ω_b and Euler's equation I ω̇_b + ω_b × I ω_b
    gives the generalised force J_bᵀ(I (J_b q̈ + J̇_b q̇) + ω_b × I ω_b); J̇_b q̇ is structurally
    zero where the orientation says it vanishes (``Orientation.rate_free``: maximal coordinates)."""
    Jb = frame.orientation.body_omega_jacobian
    inertia = ca.DM(body.inertia_matrix)
    omega = Jb @ v
    rate = ca.SX(3, 1) if frame.orientation.rate_free else ca.jtimes(omega, q, v)
    return BodyTerm(1.0, Jb, rate, inertia, ca.cross(omega, inertia @ omega))


def _body_jacobians(coords: Coordinates, v: ca.SX) -> list[BodyTerm]:
    """Per body and per inertia (mass m at the COM, rotational inertia): a ``BodyTerm``.

    J is the Jacobian of the COM's (x, z) (planar; x, y, z in space), or the body's angular-velocity
    Jacobian (about +y in the plane, ``_spatial_rotation`` in space) with respect to q, and J̇ q̇
    its velocity-product term, the forward derivative of J q̇ along q̇.
    """
    q = coords.q
    terms = []
    for body in coords.model.bodies:
        frame = coords.frames[body.name]
        Jv = ca.jacobian(frame.point(body.com)[_world_rows(coords)], q)
        terms.append(BodyTerm(body.mass, Jv, ca.jtimes(Jv @ v, q, v)))
        if _is_spatial(coords):
            terms.append(_spatial_rotation(body, frame, v, q))
        else:
            Jw = _planar_angular_jacobian(frame)
            terms.append(BodyTerm(body.inertia[1], Jw, ca.jtimes(Jw @ v, q, v)))
    return terms


def _is_spatial(coords: Coordinates) -> bool:
    """True for a dimension-3 model (full rotations), False for a planar one."""
    return coords.model.dimension == 3


def _world_rows(coords: Coordinates) -> list[int]:
    """The rows of a world point (x, y, z) the model moves in: x, z in the plane, all three in space."""
    return [0, 1, 2] if _is_spatial(coords) else [0, 2]


def _coriolis(terms: list[BodyTerm], nq: int) -> ca.SX:
    """C q̇ = Σ_b m_b J_bᵀ J̇_b q̇ + I_b J_ωᵀ J̇_ω q̇ (the Newton–Euler form of Lagrange's equation).

    Summing body terms, instead of differentiating ½ q̇ᵀ M q̇, creates no cross products
    q̇_i q̇_j that cancel only numerically: in absolute coordinates each J̇ q̇ holds squares q̇_i²
    alone (seed Fig. 3.2). Two kinds of structural zero remain, which cancel only through
    trigonometric identities: each row's own q̇_i² term in absolute coordinates, and the base
    angle's dependence in relative ones (tests/test_dynamics.py counts both).
    """
    return sum((term.generalised(None) for term in terms), ca.SX.zeros(nq))


def _inverse_dynamics(terms: list[BodyTerm], a: ca.SX, nq: int) -> ca.SX:
    """M q̈ + C q̇ = Σ_b m_b J_bᵀ (J_b q̈ + J̇_b q̇) + I_b J_ωᵀ (J_ω q̈ + J̇_ω q̇), without forming M.

    Equal to the explicit sum, but its graph grows with the number of bodies times the chain
    depth rather than with the entries of M, which is what the per-node kernels differentiate.
    """
    return sum((term.generalised(a) for term in terms), ca.SX.zeros(nq))


def _mass_matrix(terms: list[BodyTerm], nq: int) -> ca.SX:
    """M = Σ_b m_b J_vbᵀ J_vb + I_b J_ωbᵀ J_ωb over bodies b, from the Jacobians ``_body_jacobians``
    already built (one translation then one rotation term per body), each body's two terms
    summed before adding them to M (the planar order of operations)."""
    M = ca.SX(nq, nq)
    for translation, rotation in zip(terms[::2], terms[1::2]):
        M += translation.mass() + rotation.mass()
    return M


def _potential(coords: Coordinates) -> ca.SX:
    """Gravitational potential Σ_b m_b g z_b of the body centres of mass (gravity along −z)."""
    g = coords.model.gravity
    V = ca.SX(0)
    for body in coords.model.bodies:
        V += body.mass * g * coords.frames[body.name].point(body.com)[2]
    return V


def _actuation(coords: Coordinates) -> ca.SX:
    """B = J_θᵀ (``Coordinates.joint_rates``, ∂ joint coordinate / ∂q) for every coordinate of the
    actuated joints, by virtual work u·δ(joint coordinate) (in the plane u·δ(θ_child − θ_parent),
    one input per joint)."""
    J = coords.joint_rates
    model = coords.model
    joint_space = range(model.n_coordinates)
    cols = [i for j in model.actuated_joints for i in joint_space[model.coordinate_slice(j.name)]]
    return J[cols, :].T if cols else ca.SX(coords.nq, 0)


def _contact_kinematics(coords: Coordinates, v: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """World (x, z) (planar; x, y, z in space) of every contact point stacked, their velocities,
    and J_L."""
    model = coords.model
    if not model.contacts:
        return ca.SX(0, 1), ca.SX(0, 1), ca.SX(0, coords.nq)
    rows = _world_rows(coords)
    position = ca.vertcat(*[coords.frames[c.body].point(c.point)[rows] for c in model.contacts])
    JL = ca.jacobian(position, coords.q)
    return position, JL @ v, JL
