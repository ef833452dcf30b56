"""Equations of motion against oracles nobody on this project wrote.

- Pinocchio (CRBA, RNEA, ABA, kinematics, energies) for the relative formulation;
- finite differences for the actuation map and the Coriolis Hessian sparsity;
- a change of coordinates (relative joint angles -> absolute link angles by cumulative sums):
  both formulations, integrated with the same small RK4 written here, must trace the same
  body points, and agree with an RK4 integration of Pinocchio's ABA;
- energy conservation of the unforced motion.
"""

from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from absgen.physics.dynamics import Dynamics, derive
from absgen.model import WORLD, Model, chain_model, parse_model

from helpers import ancestry, dm
from pinocchio_models import pinocchio_in_absgen_order

# Three links that differ in everything: masses, lengths, COM offsets (also off the link axis),
# inertias, attachment points on the parent (not at its tip) and on the child (not at its
# origin), non-default gravity. Joints are listed child-first to go through the loader's sort.
NON_UNIFORM = """\
name: lumpy
dimension: 2
formulation: relative
gravity: 9.7
bodies:
  shank: {mass: 0.9, length: 0.45, com: [-0.02, -0.18], inertia: 0.027}
  thigh: {mass: 2.3, length: 0.7, com: [0.04, -0.31], inertia: 0.11}
  foot: {mass: 1.6, length: 0.6, com: [0.03, -0.41], inertia: 0.06}
joints:
  ankle: {parent: shank, child: foot, child_point: [-0.02, 0.04]}
  knee: {parent: thigh, child: shank, parent_point: [0.05, -0.62], child_point: [0.01, 0.03]}
  hip: {parent: world, child: thigh, parent_point: [0.1, 0.2]}
task:
  nodes: 10
  time_step: 0.05
  initial: {q: [0, 0, 0]}
  final: {q: [1, 0.5, -0.5]}
"""

# A branched model (one body carries two children) with an unactuated joint, for B.
TREE = """\
name: tree
dimension: 2
formulation: relative
bodies:
  trunk: {mass: 3.0, length: 0.6}
  left: {mass: 1.0, length: 0.4, com: [0.01, -0.15]}
  right: {mass: 1.2, length: 0.5}
  hand: {mass: 0.4, length: 0.2}
joints:
  base: {parent: world, child: trunk, actuated: false}
  l: {parent: trunk, child: left, parent_point: [0.1, -0.1]}
  r: {parent: trunk, child: right, parent_point: [-0.1, -0.1]}
  w: {parent: right, child: hand}
task:
  nodes: 5
  time_step: 0.1
  initial: {q: [0, 0, 0, 0]}
  final: {q: [0, 0, 0, 0]}
"""

MODELS: dict[str, Callable[[], Model]] = {
    "chain1": lambda: chain_model(1),
    "chain2": lambda: chain_model(2),
    "chain4": lambda: chain_model(4),
    "non_uniform": lambda: parse_model(NON_UNIFORM),
    "tree": lambda: parse_model(TREE),
}


# --------------------------------------------------------------------------------------------
# Oracles


def pinocchio_points(model: Model, pm: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """(2, 2·nbodies): world (x, z) of each body's frame origin and tip, from Pinocchio."""
    pin.forwardKinematics(pm, data, q)
    cols = []
    for i, joint in enumerate(model.joints):
        body = model.body(joint.child)
        placement = data.oMi[i + 1]
        shift = np.asarray(joint.child_point)
        for local in (np.zeros(3), np.asarray(body.tip)):
            cols.append(placement.act(local - shift)[[0, 2]])
    return np.array(cols).T


def rk4(accel: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray], q0: np.ndarray,
        v0: np.ndarray, torque: Callable[[float], np.ndarray], step: float = 1e-3,
        duration: float = 1.0) -> np.ndarray:
    """Classical fixed-step RK4 of q̇ = v, v̇ = accel(q, v, u(t)); returns (steps + 1, 2 nq)."""
    n = q0.size
    steps = int(round(duration / step))

    def f(t: float, y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[n:], accel(y[:n], y[n:], torque(t))])

    y = np.concatenate([q0, v0]).astype(float)
    out = [y]
    for k in range(steps):
        t = k * step
        k1 = f(t, y)
        k2 = f(t + step / 2, y + step / 2 * k1)
        k3 = f(t + step / 2, y + step / 2 * k2)
        k4 = f(t + step, y + step * k3)
        y = y + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(y)
    return np.array(out)


def absgen_accel(dyn: Dynamics) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    forward = dyn.functions()["forward"]
    return lambda q, v, u: dm(forward(q, v, u)).ravel()


def torques(nu: int) -> Callable[[float], np.ndarray]:
    """A few sinusoids, one per actuated joint, of decreasing amplitude."""
    amp = 2.0 / (1.0 + np.arange(nu))
    omega = 3.0 + 1.7 * np.arange(nu)
    phase = 0.4 * np.arange(nu)
    return lambda t: amp * np.sin(omega * t + phase)


# --------------------------------------------------------------------------------------------
# Mass matrix, bias forces and energies against Pinocchio


@pytest.mark.parametrize("name", sorted(MODELS))
def test_relative_mass_matrix_and_bias_match_pinocchio(name: str) -> None:
    model = MODELS[name]()
    fs = derive(model, "relative").functions()
    pm, _ = pinocchio_in_absgen_order(model)
    data = pm.createData()
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, model.n_joints)
        v = rng.uniform(-3.0, 3.0, model.n_joints)
        upper = pin.crba(pm, data, q).copy()
        M_pin = np.triu(upper) + np.triu(upper, 1).T
        h_pin = pin.rnea(pm, data, q, v, np.zeros(model.n_joints))
        G_pin = pin.computeGeneralizedGravity(pm, data, q)
        np.testing.assert_allclose(dm(fs["mass_matrix"](q)), M_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dm(fs["bias"](q, v)).ravel(), h_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dm(fs["gravity"](q)).ravel(), G_pin, rtol=0, atol=1e-9)
        T, V = fs["energy"](q, v)
        assert float(T) == pytest.approx(pin.computeKineticEnergy(pm, data, q, v), abs=1e-9)
        assert float(V) == pytest.approx(pin.computePotentialEnergy(pm, data, q), abs=1e-9)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_body_points_match_pinocchio_kinematics(name: str) -> None:
    model = MODELS[name]()
    pm, _ = pinocchio_in_absgen_order(model)
    data = pm.createData()
    L = ancestry(model)
    rel = derive(model, "relative").body_points()
    ab = derive(model, "absolute").body_points()
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, model.n_joints)
        expected = pinocchio_points(model, pm, data, q)
        np.testing.assert_allclose(dm(rel(q)), expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dm(ab(L @ q)), expected, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# Actuation


def joint_angle_jacobian_fd(dyn: Dynamics, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    theta = ca.Function("theta", [dyn.q], [dyn.coords.joint_angle])
    cols = [(dm(theta(q + h * e)) - dm(theta(q - h * e))).ravel() / (2 * h) for e in np.eye(q.size)]
    return np.array(cols).T


@pytest.mark.parametrize("name", sorted(MODELS))
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_actuation_is_transposed_joint_angle_jacobian(name: str, formulation: str) -> None:
    model = MODELS[name]()
    dyn = derive(model, formulation)
    actuated = [i for i, j in enumerate(model.joints) if j.actuated]
    index = {j.child: i for i, j in enumerate(model.joints)}
    # Hand-derived: relative B is the identity's actuated columns; absolute B has +1 on the
    # child's coordinate and -1 on the parent's (none for the world).
    expected = np.zeros((model.n_joints, len(actuated)))
    for col, i in enumerate(actuated):
        joint = model.joints[i]
        expected[i, col] = 1.0
        if formulation == "absolute" and joint.parent != WORLD:
            expected[index[joint.parent], col] = -1.0
    rng = np.random.default_rng(3)
    B_fn = dyn.functions()["actuation"]
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, model.n_joints)
        B = dm(B_fn(q))
        np.testing.assert_array_equal(B, expected)
        np.testing.assert_allclose(B, joint_angle_jacobian_fd(dyn, q)[actuated].T, rtol=0, atol=1e-8)


# --------------------------------------------------------------------------------------------
# Forward simulation


@pytest.mark.parametrize("name", ["chain3", "non_uniform"])
def test_both_formulations_and_pinocchio_trace_the_same_motion(name: str) -> None:
    model = chain_model(3) if name == "chain3" else parse_model(NON_UNIFORM)
    L = ancestry(model)
    q0_rel = np.array([0.6, -0.9, 0.4])
    v0_rel = np.array([-1.0, 0.8, 1.5])
    u = torques(len(model.actuated_joints))

    rel, ab = derive(model, "relative"), derive(model, "absolute")
    traj_rel = rk4(absgen_accel(rel), q0_rel, v0_rel, u)
    traj_abs = rk4(absgen_accel(ab), L @ q0_rel, L @ v0_rel, u)

    pm, _ = pinocchio_in_absgen_order(model)
    data = pm.createData()
    traj_pin = rk4(lambda q, v, tau: pin.aba(pm, data, q, v, tau).copy(), q0_rel, v0_rel, u)

    n = model.n_joints
    # the motion is not trivial: the chain moves by more than a radian somewhere
    assert np.abs(traj_rel[:, :n] - q0_rel).max() > 1.0
    np.testing.assert_allclose(traj_rel, traj_pin, rtol=0, atol=1e-8)
    pts_rel, pts_abs = rel.body_points(), ab.body_points()
    for k in range(0, len(traj_rel), 10):
        expected = pinocchio_points(model, pm, data, traj_pin[k, :n])
        np.testing.assert_allclose(dm(pts_rel(traj_rel[k, :n])), expected, rtol=0, atol=1e-8)
        np.testing.assert_allclose(dm(pts_abs(traj_abs[k, :n])), expected, rtol=0, atol=1e-8)
    # and the absolute state is the cumulative sum of the relative one all along
    np.testing.assert_allclose(traj_abs[:, :n], traj_rel[:, :n] @ L.T, rtol=0, atol=1e-8)
    np.testing.assert_allclose(traj_abs[:, n:], traj_rel[:, n:] @ L.T, rtol=0, atol=1e-8)


FORWARD_ERROR = 1e-10
"""Largest |q̈ − ABA's q̈| / max(1, |ABA's q̈|) allowed on the 16-link chain below (cond(M) up to
2e5): the numeric QR behind 'forward' gives 2e-12, the symbolic SX solve it replaced 3e-9."""


def test_forward_of_an_ill_conditioned_chain_matches_pinocchio_aba() -> None:
    """'forward' of a 16-link chain (relative coordinates, cond(M) ~ 1e5) against Pinocchio's ABA
    at random states: an unpivoted symbolic solve loses accuracy with cond(M), a stable one does
    not."""
    model = chain_model(16)
    dyn = derive(model, "relative")
    fs = dyn.functions()
    pm, _ = pinocchio_in_absgen_order(model)
    data = pm.createData()
    rng = np.random.default_rng(16)
    conditions = []
    for _ in range(20):
        q, v, u = rng.uniform(-1.2, 1.2, dyn.nq), rng.uniform(-2, 2, dyn.nq), rng.uniform(-5, 5, dyn.nu)
        expected = pin.aba(pm, data, q, v, dm(fs["actuation"](q)) @ u)
        conditions.append(np.linalg.cond(dm(fs["mass_matrix"](q))))
        scale = max(1.0, np.abs(expected).max())
        np.testing.assert_allclose(dm(fs["forward"](q, v, u)).ravel(), expected, rtol=0, atol=FORWARD_ERROR * scale)
    assert max(conditions) > 1e5  # the chain really is ill-conditioned


ENERGY_DRIFT = 1e-6
"""Largest |E(t) − E(0)| / |E(0)| allowed over 1 s of unforced RK4 at step 1e-3."""


@pytest.mark.parametrize("formulation", ["absolute", "relative"])
@pytest.mark.parametrize("name", ["chain3", "non_uniform"])
def test_unforced_motion_conserves_energy(name: str, formulation: str) -> None:
    model = chain_model(3) if name == "chain3" else parse_model(NON_UNIFORM)
    dyn = derive(model, formulation)
    L = ancestry(model) if formulation == "absolute" else np.eye(model.n_joints)
    q0, v0 = L @ np.array([1.2, -0.7, 0.9]), L @ np.array([2.0, -1.5, 1.0])
    n = model.n_joints
    traj = rk4(absgen_accel(dyn), q0, v0, lambda t: np.zeros(dyn.nu))
    energy = dyn.functions()["energy"].map(len(traj))
    T, V = (dm(x).ravel() for x in energy(traj[:, :n].T, traj[:, n:].T))
    E = T + V
    assert abs(E[0]) > 1.0 and T.max() - T.min() > 1.0  # energy really moves between T and V
    assert np.abs(E - E[0]).max() / abs(E[0]) < ENERGY_DRIFT


# --------------------------------------------------------------------------------------------
# Sparsity of the Coriolis term (seed chapter's claim)


def structural_hessian_patterns(dyn: Dynamics) -> np.ndarray:
    """(nq, 2nq, 2nq) bool: CasADi's structural non-zeros of ∇²_(q,v) (C q̇)_i for each i."""
    z = ca.vertcat(dyn.q, dyn.v)
    out = []
    for i in range(dyn.nq):
        H = ca.hessian(dyn.Cv[i], z)[0]
        out.append(np.array(ca.DM(H.sparsity(), 1).full()) != 0)
    return np.array(out)


def numerical_hessian_patterns(dyn: Dynamics, points: int = 3, h: float = 1e-2,
                               threshold: float = 1e-7) -> np.ndarray:
    """(nq, 2nq, 2nq) bool: entries of ∇²(C q̇)_i with |value| > threshold at any of ``points``
    random states, from central second differences of the evaluated Coriolis function.

    An identically-zero Hessian entry gives an exactly zero difference quotient (up to
    rounding, ~1e-12 here) for any h, so h can be large enough to keep rounding far below the
    threshold.
    """
    coriolis = dyn.functions()["coriolis"]
    nq = dyn.nq
    n = 2 * nq
    pairs = [(j, k) for j in range(n) for k in range(j, n)]
    signs = [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    batch = coriolis.map(len(pairs) * len(signs))
    rng = np.random.default_rng(4)
    found = np.zeros((nq, n, n), dtype=bool)
    for _ in range(points):
        z0 = rng.uniform(-2.0, 2.0, n)
        Z = np.empty((n, len(pairs) * len(signs)))
        for p, (j, k) in enumerate(pairs):
            for s, (sj, sk) in enumerate(signs):
                z = z0.copy()
                z[j] += sj * h
                z[k] += sk * h
                Z[:, p * len(signs) + s] = z
        values = dm(batch(Z[:nq], Z[nq:])).reshape(nq, len(pairs), len(signs))
        H = (values[..., 0] - values[..., 1] - values[..., 2] + values[..., 3]) / (4 * h * h)
        for p, (j, k) in enumerate(pairs):
            hit = np.abs(H[:, p]) > threshold
            found[:, j, k] |= hit
            found[:, k, j] |= hit
    return found


@pytest.fixture(scope="module")
def coriolis_patterns() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """formulation -> (structural, numerical) Hessian patterns of (C q̇)_i for the 4-link chain."""
    out = {}
    for formulation in ("absolute", "relative"):
        dyn = derive(chain_model(4), formulation)
        out[formulation] = structural_hessian_patterns(dyn), numerical_hessian_patterns(dyn)
    return out


def test_numerical_coriolis_nonzeros_are_structural(coriolis_patterns) -> None:
    """Soundness: every entry that is non-zero at a random state is a CasADi structural non-zero."""
    for formulation, (structural, numerical) in coriolis_patterns.items():
        assert not (numerical & ~structural).any(), formulation


def test_absolute_coriolis_hessians_are_sparser(coriolis_patterns) -> None:
    """The seed chapter's claim, for a 4-link chain: strictly fewer Hessian non-zeros of C q̇ in
    absolute than in relative coordinates, both as CasADi counts them and as they really are."""
    structural = {f: int(s.sum()) for f, (s, _) in coriolis_patterns.items()}
    numerical = {f: int(nm.sum()) for f, (_, nm) in coriolis_patterns.items()}
    assert structural["absolute"] < structural["relative"], structural
    assert numerical["absolute"] < numerical["relative"], numerical


@pytest.mark.xfail(strict=True, reason=(
    "Known limit of the CasADi derivation: some structural Hessian entries of C q̇ are "
    "identically zero. Absolute (C q̇ = Σ m Jᵀ J̇ q̇): each row keeps its own q̇_i² term, which "
    "cancels only through sin·cos − cos·sin (4-link chain: 28 structural vs 25 true non-zeros "
    "per entry). Relative: every entry depends structurally on the base angle q_1, which "
    "cancels only through cos² + sin² = 1 (64 structural vs 48/40/34/30). Ipopt sees the "
    "structural pattern; absgen compare reports both."))
def test_structural_coriolis_counts_equal_numerical_counts(coriolis_patterns) -> None:
    for formulation, (structural, numerical) in coriolis_patterns.items():
        assert structural.sum(axis=(1, 2)).tolist() == numerical.sum(axis=(1, 2)).tolist(), formulation
