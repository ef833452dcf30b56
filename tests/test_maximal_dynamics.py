"""Maximal coordinates (``absgen.physics.maximal``, issue 22) against oracles nobody here wrote:

- hand counts: 7 coordinates per body; per joint its child's norm row, 3 point rows (a
  prismatic joint 2, the floating base none) and the absolute formulation's rotational rows, so
  6 − rows is the joint's freedoms;
- the quaternion algebra against Pinocchio's (``pin.Quaternion``: its matrix and product);
- on the seeded random trees of every spatial joint type (tests/test_spatial_dynamics.py) and on
  the chapter's spatial monoped and quadruped, at 20 random joint states each, with
  q = q_of_joints(θ) and Z = ∂q/∂θ: φ(q) = 0, J_c Z = 0, and the maximal dynamics projected onto
  joint space equal Pinocchio's CRBA and RNEA and the relative formulation's terms —
  Zᵀ M Z = M, Zᵀ (M Ż θ̇ + C q̇ + G) = C θ̇ + G, Zᵀ B = B_rel, J_L Z = J_L,rel (to 1e-10);
  joints_of_q ∘ q_of_joints is the identity on angles and rates;
- the forward dynamics (the KKT solve with the norm rows) give the mapped joint accelerations.
"""

from __future__ import annotations

import functools
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from pinocchio_models import mass_and_bias, pinocchio_model
from test_spatial_dynamics import TREES, random_tree

from absgen.model import chain_model, load_model
from absgen.physics import maximal
from absgen.physics.coordinates import build_coordinates, q_of_joints
from absgen.physics.dynamics import derive

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
STATES = 20
TOLERANCE = 1e-10

# Rows φ per joint type: (point rows, rotational rows); every joint adds its child's norm row.
HAND_ROWS = {"revolute": (3, 2), "hooke": (3, 1), "ball": (3, 0), "prismatic": (2, 3), "fixed": (3, 3),
             "floating": (0, 0)}


def _close(actual, expected, what: str) -> None:
    expected = np.asarray(expected, float)
    actual = np.asarray(actual, float).reshape(expected.shape)
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    error = float(np.abs(actual - expected).max(initial=0.0))
    assert error <= TOLERANCE * scale, f"{what}: max error {error:.3e} (scale {scale:.3g})"


@functools.cache
def _model(case: str):
    if case.endswith(".yaml"):
        return load_model(EXAMPLES / case)
    seed, n_bodies, floating = TREES[int(case)]
    return random_tree(seed, n_bodies, floating)


CASES = [str(i) for i in range(len(TREES))] + ["monoped3d.yaml", "quadruped3d.yaml"]


class Projection:
    """The maximal terms at q = q_of_joints(θ), q̇ = Z θ̇ as functions of (θ, θ̇), projected by Z."""

    def __init__(self, model) -> None:
        dyn = derive(model, "maximal")
        self.dyn = dyn
        theta = ca.SX.sym("theta", model.n_coordinates)
        rates = ca.SX.sym("rates", model.n_coordinates)
        q, v = q_of_joints(model, "maximal")(theta, rates)
        Z = ca.jacobian(q, theta)
        Zdot_rates = ca.jtimes(v, theta, rates)

        def at(expr: ca.SX) -> ca.SX:
            return ca.substitute([expr], [dyn.q, dyn.v], [q, v])[0]

        coords = dyn.coords
        self.terms = ca.Function("projected", [theta, rates], [
            at(dyn.phi), at(dyn.Jc) @ Z, Z.T @ at(dyn.M) @ Z, Z.T @ (at(dyn.M) @ Zdot_rates + at(dyn.Cv + dyn.G)),
            Z.T @ at(dyn.B), at(dyn.JL) @ Z, at(coords.joint_angle), at(coords.joint_rates) @ v, v - Z @ rates])
        rel = derive(model, "relative")
        self.relative = ca.Function("relative", [rel.q, rel.v], [rel.M, rel.Cv + rel.G, rel.B, rel.JL])


def _states(model, seed: int, count: int = STATES):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        theta = rng.uniform(-1.2, 1.2, model.n_coordinates)
        if model.floating_base is not None:
            theta[4] = rng.uniform(-0.9, 0.9)  # the base's roll away from its own ZXY singularity
        yield theta, rng.uniform(-2.0, 2.0, model.n_coordinates)


def test_hand_counts_per_joint_type() -> None:
    assert set(HAND_ROWS) == {j.type for case in CASES[:len(TREES)] for j in _model(case).joints}
    for case in CASES:
        model = _model(case)
        coords = build_coordinates(model, "maximal")
        assert coords.nq == 7 * len(model.bodies) and len(coords.names) == coords.nq
        assert coords.constraints.numel() == len(coords.constraint_names) == sum(
            1 + sum(HAND_ROWS[j.type]) for j in model.joints)
        # each body: 7 coordinates − 1 norm row − its joint's rows = its joint's freedoms
        assert coords.nq - coords.constraints.numel() == model.n_coordinates
        for joint in model.joints:
            own = coords.coordinate_slice(joint.name)
            assert coords.names[own] == tuple(f"{joint.child}.{s}" for s in ("x", "y", "z", "qw", "qx", "qy", "qz"))
            point, turning = HAND_ROWS[joint.type]
            names = [n for n in coords.constraint_names if n.startswith(f"{joint.name}.")]
            assert len(names) == point + turning, joint.name
            assert f"{joint.child}.norm" in coords.constraint_names


def test_the_monoped_by_hand() -> None:
    """examples/monoped3d.yaml: a floating body, a Hooke's hip, a revolute knee: 3 bodies × 7 = 21
    coordinates and 3 norm rows + (3 + 1) + (3 + 2) = 12 rows; its inputs are the hip's 2 and the knee's 1."""
    dyn = derive(_model("monoped3d.yaml"), "maximal")
    assert (dyn.nq, dyn.nc, dyn.nu) == (21, 12, 3)
    assert dyn.coords.constraint_names == (
        "body.norm", "thigh.norm", "hip.force.x", "hip.force.y", "hip.force.z", "hip.0",
        "shank.norm", "knee.force.x", "knee.force.y", "knee.force.z", "knee.0", "knee.1")


def test_quaternions_are_pinocchios() -> None:
    """R(p), the Hamilton product and the matrix-to-quaternion map against ``pin.Quaternion``,
    including rotations near π, where every branch of Shepperd's method is taken."""
    rng = np.random.default_rng(7)
    near_pi = [np.array([np.cos(1.5705), *(np.sin(1.5705) * e)]) for e in np.eye(3)]
    for p in [*near_pi, *(rng.normal(size=4) for _ in range(10))]:
        p = p / np.linalg.norm(p)
        r = rng.normal(size=4)
        r /= np.linalg.norm(r)
        P, Q = pin.Quaternion(*p), pin.Quaternion(*r)  # (w, x, y, z)
        np.testing.assert_allclose(maximal.quaternion_matrix(p), P.toRotationMatrix(), atol=1e-14)
        np.testing.assert_allclose(np.array(maximal.quaternion_matrix(ca.DM(p))), P.toRotationMatrix(), atol=1e-14)
        pq = P * Q
        np.testing.assert_allclose(maximal.product(p, r), [pq.w, pq.x, pq.y, pq.z], atol=1e-14)
        back = maximal.matrix_quaternion(P.toRotationMatrix())
        np.testing.assert_allclose(back, p * np.sign(p[0]), atol=1e-12)
        np.testing.assert_allclose(maximal.quaternion_matrix(back), P.toRotationMatrix(), atol=1e-14)


def test_angular_velocity_maps() -> None:
    """ω_b = 2 G(p) ṗ and ω = 2 E(p) ṗ for ṗ = ½ p ⊗ (0, ω_b) (Pinocchio's product), E = R G."""
    rng = np.random.default_rng(8)
    for _ in range(5):
        p = rng.normal(size=4)
        p /= np.linalg.norm(p)
        omega = rng.normal(size=3)
        rate = 0.5 * maximal.product(p, np.array([0.0, *omega]))
        R = maximal.quaternion_matrix(p)
        np.testing.assert_allclose(2 * maximal.body_map(p) @ rate, omega, atol=1e-14)
        np.testing.assert_allclose(2 * maximal.world_map(p) @ rate, R @ omega, atol=1e-14)
        np.testing.assert_allclose(maximal.world_map(p), R @ maximal.body_map(p), atol=1e-14)
        np.testing.assert_allclose(maximal.body_map(p) @ p, 0.0, atol=1e-15)


@pytest.mark.parametrize("case", CASES)
def test_projected_maximal_dynamics_equal_pinocchio_and_the_relative_formulation(case: str) -> None:
    model = _model(case)
    projection = Projection(model)
    pm, _, index = pinocchio_model(model)
    for theta, rates in _states(model, 500 + CASES.index(case)):
        phi, Jc_Z, M, bias, B, JL, joints, joint_rates, v_err = projection.terms(theta, rates)
        M_rel, bias_rel, B_rel, JL_rel = projection.relative(theta, rates)
        M_pin, bias_pin = mass_and_bias(pm, index, theta, rates)
        _close(phi, np.zeros(phi.shape), f"{case}: φ(q_of_joints(θ))")
        _close(Jc_Z, np.zeros(Jc_Z.shape), f"{case}: J_c Z")
        _close(M, M_pin, f"{case}: Zᵀ M Z against Pinocchio's CRBA")
        _close(bias, bias_pin, f"{case}: Zᵀ (M Ż θ̇ + C q̇ + G) against Pinocchio's RNEA")
        _close(M, M_rel, f"{case}: Zᵀ M Z")
        _close(bias, bias_rel, f"{case}: projected bias")
        _close(B, B_rel, f"{case}: Zᵀ B")
        _close(JL, JL_rel, f"{case}: J_L Z")
        _close(joints, theta, f"{case}: joints_of_q(q_of_joints(θ))")
        _close(joint_rates, rates, f"{case}: J_θ q̇")
        _close(v_err, np.zeros(v_err.shape), f"{case}: v = Z θ̇")


@pytest.mark.parametrize("case", ["1", "3", "6", "monoped3d.yaml"])
def test_forward_dynamics_give_the_mapped_joint_accelerations(case: str) -> None:
    """The maximal forward dynamics (KKT with the joint and norm rows, ``Dynamics.functions``)
    at a mapped state: q̈ = Z θ̈ + Ż θ̇ with θ̈ from Pinocchio's ABA under the same joint torques."""
    model = _model(case)
    dyn = derive(model, "maximal")
    forward = dyn.functions()["forward"]
    theta_sym = ca.SX.sym("theta", model.n_coordinates)
    rates_sym = ca.SX.sym("rates", model.n_coordinates)
    acc_sym = ca.SX.sym("acc", model.n_coordinates)
    q, v = q_of_joints(model, "maximal")(theta_sym, rates_sym)
    mapped = ca.Function("mapped", [theta_sym, rates_sym, acc_sym],
                         [q, v, ca.jacobian(q, theta_sym) @ acc_sym + ca.jtimes(v, theta_sym, rates_sym)])
    pm, _, index = pinocchio_model(model)
    actuated = [i for j in model.actuated_joints
                for i in range(model.coordinate_slice(j.name).start, model.coordinate_slice(j.name).stop)]
    for theta, rates in _states(model, 600 + CASES.index(case), count=3):
        u = np.random.default_rng(len(theta)).uniform(-1.0, 1.0, dyn.nu)
        tau = np.zeros(model.n_coordinates)
        tau[actuated] = u
        qp, vp, tp = (np.zeros(pm.nv) for _ in range(3))
        qp[index], vp[index], tp[index] = theta, rates, tau
        acc = np.asarray(pin.aba(pm, pm.createData(), qp, vp, tp))[index]
        q_max, v_max, a_max = mapped(theta, rates, acc)
        _close(forward(q_max, v_max, u), a_max, f"{case}: forward")


def test_kinetic_energy_is_the_relative_one() -> None:
    model = _model("quadruped3d.yaml")
    dyn, rel = derive(model, "maximal"), derive(model, "relative")
    energy = ca.Function("T", [dyn.q, dyn.v], [dyn.kinetic, dyn.potential])
    energy_rel = ca.Function("T", [rel.q, rel.v], [rel.kinetic, rel.potential])
    to_q = q_of_joints(model, "maximal")
    for theta, rates in _states(model, 9, count=3):
        q, v = to_q(theta, rates)
        _close(np.array(ca.vertcat(*energy(q, v))), np.array(ca.vertcat(*energy_rel(theta, rates))), "energy")


def test_the_dynamics_are_per_body() -> None:
    """Each body's rows of M q̈ + C q̇ + G depend on that body's own coordinates only (the
    bodies couple through J_cᵀ T_c alone), and M is block diagonal with m I per COM."""
    model = _model("quadruped3d.yaml")
    dyn = derive(model, "maximal")
    pattern = np.array(ca.DM(ca.jacobian(dyn.inverse, ca.vertcat(dyn.q, dyn.v, dyn.a)).sparsity(), 1))
    for k in range(len(model.joints)):
        rows = slice(7 * k, 7 * k + 7)
        outside = np.ones(dyn.nq, dtype=bool)
        outside[rows] = False
        assert not pattern[rows][:, np.tile(outside, 3)].any()
        body = model.body(model.joints[k].child)
        M = np.array(ca.Function("M", [dyn.q], [dyn.M])(np.r_[np.zeros(3 + 7 * k), 1.0, np.zeros(dyn.nq - 4 - 7 * k)]))
        np.testing.assert_allclose(M[7 * k:7 * k + 3, 7 * k:7 * k + 3], body.mass * np.eye(3), atol=1e-15)


def test_planar_models_are_refused() -> None:
    with pytest.raises(ValueError, match="spatial models.*revolute joints about \\+y"):
        build_coordinates(chain_model(2), "maximal")
    with pytest.raises(ValueError, match="formulation must be one of"):
        build_coordinates(chain_model(2), "minimal")
