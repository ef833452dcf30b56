"""URDF robots of example-robot-data: absgen's model of each file against Pinocchio's model of
the same file (``pin.buildModelFromUrdf``, a free-flyer root for the legged robots), the oracle.

Pinocchio's free-flyer has q = (position, unit quaternion) and v = (R_bᵀ ṗ, ω_b) (body-frame
linear and angular velocity); absgen's floating base has q = (x, y, z, yaw, roll, pitch) with
v = q̇. At a state the map is v_pin = T(q) v with T = diag(R_bᵀ, E_body(angles), I) (joints by
name), so with power τ·v the same in both: M = Tᵀ M_pin T, h = Tᵀ (M_pin Ṫ v + h_pin(q, T v)),
inverse dynamics Tᵀ rnea(q, T v, T a + Ṫ v), contact Jacobians J_pin T. Ṫ v is CasADi's exact
derivative of T(q) v along v. Tolerance: 1e-10 relative to the largest entry of the quantity
(HyQ's mass matrix reaches 10² kg·m²).

The absolute formulation maps to the same motion: at q_abs = q_of_joints(q) the joint
constraints hold, and with Z = ∂q_abs/∂q, Zᵀ M_abs Z = M, Zᵀ(M_abs Ż v + h_abs) = h and the
contact Jacobian J_abs Z = J.
"""

from __future__ import annotations

import functools
import time

import casadi as ca
import numpy as np
import pytest
from urdf_robots import FEET, FLOATING, ROBOTS, model_text, robot_path

from absgen.model import parse_model
from absgen.physics import rotations
from absgen.physics.coordinates import q_of_joints
from absgen.physics.dynamics import derive

pin = pytest.importorskip("pinocchio")

STATES = 20
TOLERANCE = 1e-10
SLOW: set[str] = set()
"""Robots whose tests take 2.5 s or more (the slow tier's rule). None does: the 36 tests take 14.5 s
in all on this machine, one core, each robot derived once per formulation (ANYmal C, 13 bodies
and 65 fixed frames, in under 0.5 s); a larger robot added to ROBOTS may need its name here."""


def _cases(names):
    return [pytest.param(n, id=n, marks=[pytest.mark.slow] if n in SLOW else []) for n in names]


def _close(actual: np.ndarray, expected: np.ndarray, what: str) -> None:
    scale = max(1.0, float(np.abs(expected).max()) if expected.size else 1.0)
    error = float(np.abs(actual - expected).max()) if expected.size else 0.0
    assert error <= TOLERANCE * scale, f"{what}: max error {error:.3e} (scale {scale:.3g})"


@functools.cache
def _robot(name: str, formulation: str):
    path = robot_path(name)
    if path is None:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    model = parse_model(model_text(name, formulation), source=f"{name}.yaml")
    started = time.perf_counter()
    dyn = derive(model, formulation)
    return model, dyn, time.perf_counter() - started


@functools.cache
def _pinocchio(name: str):
    path = str(robot_path(name))
    if FLOATING[name]:
        pm = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    else:
        pm = pin.buildModelFromUrdf(path)
    return pm, pm.createData()


class _Map:
    """absgen joint-space state ↔ Pinocchio state for one robot (see the module docstring)."""

    def __init__(self, model, pm) -> None:
        self.model, self.pm = model, pm
        self.floating = model.floating_base is not None
        n = model.n_coordinates
        self.q_index, self.v_index = np.zeros(n, dtype=int), np.zeros(n, dtype=int)
        start = 6 if self.floating else 0
        for joint in model.joints[1 if self.floating else 0:]:
            jid = pm.getJointId(joint.name)
            assert jid < pm.njoints, f"Pinocchio has no joint {joint.name}"
            i = model.coordinate_slice(joint.name).start
            self.q_index[i], self.v_index[i] = pm.joints[jid].idx_q, pm.joints[jid].idx_v
        self.joint_entries = np.arange(start, n)
        q, v = ca.SX.sym("q", n), ca.SX.sym("v", n)
        T = ca.SX.eye(n) if not self.floating else self._T(q, n)
        self.T = ca.Function("T", [q], [T])
        self.Tdot_v = ca.Function("Tdot_v", [q, v], [ca.jtimes(T @ v, q, v)])

    @staticmethod
    def _T(q, n):
        R = rotations.rotation_matrix(rotations.SPATIAL, q[3:6])
        E = rotations.angular_velocity_map(rotations.SPATIAL, q[3:6], "body")
        T = ca.SX.eye(n)
        T[0:3, 0:3] = R.T
        T[3:6, 3:6] = E
        return T

    def permutation(self) -> np.ndarray:
        """P with v_pin = P (T v): absgen coordinate i is Pinocchio's v_index[i]."""
        P = np.zeros((self.pm.nv, self.model.n_coordinates))
        for i in range(self.model.n_coordinates):
            P[i if self.floating and i < 6 else self.v_index[i], i] = 1.0
        return P

    def q_pin(self, q: np.ndarray) -> np.ndarray:
        out = pin.neutral(self.pm)
        if self.floating:
            R = rotations.rotation_matrix(rotations.SPATIAL, q[3:6])
            out[0:3] = q[0:3]
            out[3:7] = pin.Quaternion(R).coeffs()
        for i in self.joint_entries:
            joint = next(j for j in self.pm.joints if j.idx_q == self.q_index[i])
            if joint.nq == 2:  # continuous: (cos, sin)
                out[self.q_index[i]:self.q_index[i] + 2] = np.cos(q[i]), np.sin(q[i])
            else:
                out[self.q_index[i]] = q[i]
        return out


def _random_states(model, rng: np.random.Generator, count: int):
    n = model.n_coordinates
    for _ in range(count):
        q = rng.uniform(-1.0, 1.0, n)
        if model.floating_base is not None:
            q[0:3] = rng.uniform(-1.0, 1.0, 3)
            q[4] = rng.uniform(-0.9, 0.9)  # roll away from the ZXY singularity ±π/2
        yield q, rng.uniform(-2.0, 2.0, n), rng.uniform(-3.0, 3.0, n)


@pytest.mark.parametrize("name", _cases(ROBOTS))
def test_relative_dynamics_equal_pinocchio(name: str) -> None:
    model, dyn, _ = _robot(name, "relative")
    pm, data = _pinocchio(name)
    assert pm.nv == model.n_coordinates
    assert pm.nq in (model.n_coordinates + (1 if FLOATING[name] else 0),
                     model.n_coordinates + sum(1 for j in pm.joints[1:] if j.nq == 2))
    maps = _Map(model, pm)
    P = maps.permutation()
    f = dyn.functions()
    inverse = ca.Function("inverse", [dyn.q, dyn.v, dyn.a], [dyn.inverse])
    frames = ca.Function("frames", [dyn.q], [dyn.contact_position, dyn.JL])
    for q, v, a in _random_states(model, np.random.default_rng(20), STATES):
        qp = maps.q_pin(q)
        T = P @ np.array(maps.T(q))
        Tdv = P @ np.array(maps.Tdot_v(q, v)).ravel()
        M_pin = pin.crba(pm, data, qp)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        _close(np.array(f["mass_matrix"](q)), T.T @ M_pin @ T, f"{name} M")
        h = T.T @ (M_pin @ Tdv + pin.nonLinearEffects(pm, data, qp, T @ v))
        _close(np.array(f["bias"](q, v)).ravel(), h, f"{name} bias")
        tau = T.T @ pin.rnea(pm, data, qp, T @ v, T @ a + Tdv)
        _close(np.array(inverse(q, v, a)).ravel(), tau, f"{name} inverse dynamics")
        position, JL = (np.array(x) for x in frames(q))
        pin.computeJointJacobians(pm, data, qp)
        pin.updateFramePlacements(pm, data)
        for k, link in enumerate(FEET[name]):
            fid = pm.getFrameId(link, pin.FrameType.BODY)
            _close(position[3 * k:3 * k + 3].ravel(), data.oMf[fid].translation, f"{name} {link} position")
            J = pin.getFrameJacobian(pm, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            _close(JL[3 * k:3 * k + 3], J @ T, f"{name} {link} contact Jacobian")


@pytest.mark.parametrize("name", _cases(ROBOTS))
def test_every_link_frame_is_where_pinocchio_puts_it(name: str) -> None:
    model, dyn, _ = _robot(name, "relative")
    pm, data = _pinocchio(name)
    maps = _Map(model, pm)
    from absgen.model.urdf import read_urdf

    urdf = read_urdf(robot_path(name), FLOATING[name])
    points = []
    for frame in urdf.frames.values():
        origin = ca.DM.zeros(3) if frame.body is None else dyn.coords.frames[frame.body].point(frame.point)
        points.append(origin if frame.body is not None else ca.DM(frame.point))
    where = ca.Function("where", [dyn.q], [ca.horzcat(*points)])
    for q, _, _ in _random_states(model, np.random.default_rng(7), 5):
        pin.framesForwardKinematics(pm, data, maps.q_pin(q))
        actual = np.array(where(q))
        for k, link in enumerate(urdf.frames):
            fid = pm.getFrameId(link, pin.FrameType.BODY)
            _close(actual[:, k], data.oMf[fid].translation, f"{name} frame {link}")


@pytest.mark.parametrize("name", _cases(ROBOTS))
def test_absolute_formulation_is_the_same_motion(name: str) -> None:
    model, rel, _ = _robot(name, "relative")
    _, ab, _ = _robot(name, "absolute")
    to_absolute = q_of_joints(model, "absolute")
    joints = ca.SX.sym("j", model.n_coordinates)
    rates = ca.SX.sym("r", model.n_coordinates)
    q_abs = to_absolute(joints, rates)[0]
    Z = ca.Function("Z", [joints], [ca.jacobian(q_abs, joints)])
    Zdot_v = ca.Function("Zdv", [joints, rates], [ca.jtimes(ca.jacobian(q_abs, joints) @ rates, joints, rates)])
    fr, fa = rel.functions(), ab.functions()
    phi = ca.Function("phi", [ab.q], [ab.phi])
    contact_abs = ca.Function("c", [ab.q], [ab.contact_position, ab.JL])
    contact_rel = ca.Function("c", [rel.q], [rel.contact_position, rel.JL])
    for q, v, _ in _random_states(model, np.random.default_rng(3), STATES):
        qa, va = (np.array(x).ravel() for x in to_absolute(q, v))
        _close(np.array(phi(qa)).ravel(), np.zeros(ab.nc), f"{name} φ(q_abs)")
        Zq = np.array(Z(q))
        M_abs = np.array(fa["mass_matrix"](qa))
        _close(Zq.T @ M_abs @ Zq, np.array(fr["mass_matrix"](q)), f"{name} ZᵀM_abs Z")
        h = Zq.T @ (M_abs @ np.array(Zdot_v(q, v)).ravel() + np.array(fa["bias"](qa, va)).ravel())
        _close(h, np.array(fr["bias"](q, v)).ravel(), f"{name} Zᵀ h_abs")
        (pa, Ja), (pr, Jr) = (tuple(np.array(x) for x in f(x)) for f, x in ((contact_abs, qa), (contact_rel, q)))
        _close(pa, pr, f"{name} contact positions")
        _close(Ja @ Zq, Jr, f"{name} contact Jacobians")
