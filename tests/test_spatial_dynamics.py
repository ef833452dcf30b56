"""Spatial (dimension 3) bodies, joints, coordinates and dynamics: the internal core the 3D model
format will sit on (model files still refuse dimension 3).

- the joint table's 3D rows against the issue's and the seed's hand counts (§3.2.2: a rotary
  joint adds eight variables per node in absolute angles, a Hooke's joint four, a ball none);
- the relative formulation's M(q) and C(q, q̇)q̇ + G(q) against Pinocchio (CRBA, RNEA) for
  seeded random trees of every spatial joint type;
- the absolute formulation: φ(q) = 0 at relative states mapped to world angles, and forward
  simulations of both formulations tracing the same body points.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from pinocchio_models import mass_and_bias, pinocchio_model

from absgen.physics import rotations
from absgen.physics.coordinates import build_coordinates, q_of_joints
from absgen.physics.dynamics import derive
from absgen.model import WORLD, Body, Joint, Model, State, Task, chain_model
from absgen.model.joints import JointType, floating_axes, joint_type, joint_types

SPATIAL = joint_types(3)

# Hand counts per joint type in 3D: (joint-space dofs, absolute coordinates, constraint rows).
# Absolute coordinates: the joint's translations plus its child's three world angles.
HAND_COUNTS = {
    "revolute": (1, 3, 2),   # seed eq. 3.2: x̂i·ŷj = 0, x̂i·ẑj = 0
    "hooke": (2, 3, 1),      # seed eq. 3.3: one perpendicularity
    "ball": (3, 3, 0),       # "all connections behave as spherical joints" without constraints
    "prismatic": (1, 4, 3),  # one translation; the child keeps the parent's orientation
    "fixed": (0, 3, 3),      # welded
    "floating": (6, 6, 0),   # x, y, z and the base's own world angles
}


def test_the_spatial_rows_are_the_issues_joint_types() -> None:
    assert list(SPATIAL) == list(HAND_COUNTS)
    assert all(kind.dimension == 3 for kind in SPATIAL.values())


@pytest.mark.parametrize("name", list(HAND_COUNTS))
def test_spatial_row_counts_by_hand(name: str) -> None:
    kind = joint_type(name, 3)
    dofs, absolute, rows = HAND_COUNTS[name]
    assert (kind.dofs, kind.absolute_coordinates, kind.absolute_constraints) == (dofs, absolute, rows)
    assert kind.absolute_coordinates - kind.dofs == kind.absolute_constraints == kind.constraint_torques


def absolute_variables_added_per_node(kind: JointType) -> int:
    """Variables per node a joint adds in absolute angles over relative ones: each extra
    coordinate has a position, velocity and acceleration, and each row one constraint torque."""
    return 3 * (kind.absolute_coordinates - kind.dofs) + kind.constraint_torques


def test_the_seeds_variable_counts_per_node() -> None:
    """Seed §3.2.2: a rotary joint adds eight (two angles, two velocities, two accelerations, two
    constraint torques); the issue: a Hooke's joint four, a ball joint none."""
    assert absolute_variables_added_per_node(SPATIAL["revolute"]) == 8
    assert absolute_variables_added_per_node(SPATIAL["hooke"]) == 4
    assert absolute_variables_added_per_node(SPATIAL["ball"]) == 0


def test_spatial_coordinate_names() -> None:
    assert SPATIAL["floating"].coordinate_names("base") == (
        "base.x", "base.y", "base.z", "base.yaw", "base.roll", "base.pitch")
    assert SPATIAL["floating"].absolute_coordinate_names("base", "trunk") == (
        "base.x", "base.y", "base.z", "trunk.yaw", "trunk.roll", "trunk.pitch")
    assert SPATIAL["hooke"].coordinate_names("hip") == ("hip.roll", "hip.pitch")
    assert SPATIAL["revolute"].absolute_coordinate_names("knee", "shank") == (
        "shank.yaw", "shank.roll", "shank.pitch")
    assert SPATIAL["prismatic"].absolute_coordinate_names("rail", "cart") == (
        "rail", "cart.yaw", "cart.roll", "cart.pitch")
    assert SPATIAL["fixed"].coordinate_names("weld") == ()
    assert [c.axis for c in SPATIAL["ball"].coordinates] == [(0, 0, 1), (1, 0, 0), (0, 1, 0)]  # ZXY


def test_planar_rows_are_unchanged() -> None:
    assert joint_type("revolute") is not SPATIAL["revolute"]
    assert joint_type("revolute").absolute_constraints == 0 and joint_type("floating").dofs == 3


def _joint(kind: str, **kwargs) -> Joint:
    return Joint(kwargs.pop("name", "j"), kind, "world", "b", (0, 0, 0), (0, 0, 0), False, None, None,
                 dimension=3, **kwargs)


def test_joint_invariants() -> None:
    turn = ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))  # 90° about z
    assert _joint("revolute", orientation=turn, axes=((0.6, 0.8, 0.0),)).joint_axes == ((0.6, 0.8, 0.0),)
    assert _joint("hooke").joint_axes == ((1, 0, 0), (0, 1, 0))
    with pytest.raises(ValueError, match="perpendicular"):
        _joint("hooke", axes=((1, 0, 0), (0.6, 0.8, 0)))
    with pytest.raises(ValueError, match="unit vectors"):
        _joint("revolute", axes=((1, 1, 0),))
    with pytest.raises(ValueError, match="1 coordinates"):
        _joint("revolute", axes=((1, 0, 0), (0, 1, 0)))
    with pytest.raises(ValueError, match="not a rotation"):
        _joint("ball", orientation=((1, 0, 0), (0, 2, 0), (0, 0, 1)))
    with pytest.raises(ValueError, match="reflection"):
        _joint("ball", orientation=((1, 0, 0), (0, 1, 0), (0, 0, -1)))
    with pytest.raises(ValueError, match="planar joint"):
        Joint("j", "revolute", "world", "b", (0, 0, 0), (0, 0, 0), False, None, None, orientation=turn)


def test_body_inertia_matrix() -> None:
    body = Body("b", 1.0, 0.3, (0.01, 0.02, -0.1), (0.3, 0.2, 0.1), (0.01, -0.02, 0.03))
    assert np.allclose(body.inertia_matrix, [[0.3, 0.01, -0.02], [0.01, 0.2, 0.03], [-0.02, 0.03, 0.1]])
    with pytest.raises(ValueError, match="positive semi-definite"):
        Body("b", 1.0, 0.3, (0, 0, 0), (0.1, 0.1, 0.1), (0.5, 0.0, 0.0))


# --------------------------------------------------------------------------------------------
# Random spatial trees and the relative formulation against Pinocchio


BETWEEN_BODIES = ("revolute", "hooke", "ball", "prismatic", "fixed")


def random_rotation(rng: np.random.Generator) -> tuple[tuple[float, ...], ...]:
    """A uniformly random proper rotation (QR of a Gaussian matrix, signs fixed)."""
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return tuple(tuple(float(x) for x in row) for row in Q)


def random_unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_axes(kind: str, rng: np.random.Generator) -> tuple[tuple[float, ...], ...]:
    """Random joint-frame axes for the joints that take them (() keeps the row's defaults)."""
    if kind in ("revolute", "prismatic"):
        return (tuple(random_unit(rng)),)
    if kind == "hooke":
        a1 = random_unit(rng)
        a2 = np.cross(a1, random_unit(rng))
        return tuple(a1), tuple(a2 / np.linalg.norm(a2))
    return ()


def random_body(name: str, rng: np.random.Generator) -> Body:
    """A body with a random SPD inertia tensor (products included) and a COM anywhere."""
    A = rng.normal(size=(3, 3)) * 0.2
    inertia = A @ A.T + 0.01 * np.eye(3)
    return Body(name, float(rng.uniform(0.3, 3.0)), float(rng.uniform(0.2, 0.6)),
                tuple(rng.uniform(-0.3, 0.3, 3)), tuple(np.diag(inertia)),
                (inertia[0, 1], inertia[0, 2], inertia[1, 2]))


def random_tree(seed: int, n_bodies: int, floating: bool, kinds: tuple[str, ...] = BETWEEN_BODIES,
                formulation: str = "relative", eulers: tuple[str, ...] = ()) -> Model:
    """A seeded random spatial tree: a floating base or a revolute root on the world, then bodies
    hung from random earlier bodies by joints of random ``kinds``, random axes, orientations,
    attachment points and inertias; body i's Euler sequence ``eulers[i % len(eulers)]`` (ZXY
    without), the floating base's axes following its body's (the same random draws either way)."""
    rng = np.random.default_rng(seed)
    bodies = [random_body(f"b{i}", rng) for i in range(n_bodies)]
    joints = []
    for i, body in enumerate(bodies):
        if i == 0:
            kind = "floating" if floating else "revolute"
        else:
            kind = kinds[int(rng.integers(len(kinds)))]
        parent = WORLD if i == 0 else f"b{int(rng.integers(i))}"
        is_base = kind == "floating"
        joints.append(Joint(
            f"j{i}", kind, parent, body.name,
            (0.0, 0.0, 0.0) if is_base else tuple(rng.uniform(-0.3, 0.3, 3)),
            (0.0, 0.0, 0.0) if is_base else tuple(rng.uniform(-0.1, 0.1, 3)),
            kind != "fixed" and not is_base, None, None, dimension=3,
            orientation=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)) if is_base else random_rotation(rng),
            axes=random_axes(kind, rng)))
    if eulers:
        bodies = [dataclasses.replace(b, euler=eulers[i % len(eulers)]) for i, b in enumerate(bodies)]
        joints = [dataclasses.replace(j, axes=floating_axes(bodies[0].euler)) if j.type == "floating" else j
                  for j in joints]
    nq = sum(j.dofs for j in joints)
    rest = State((0.0,) * nq, (0.0,) * nq)
    return Model(f"tree{seed}", 3, formulation, 9.81, tuple(bodies), tuple(joints), Task(2, 0.1, rest, rest))


TREES = [(seed, 3 + seed % 4, seed % 2 == 0) for seed in range(8)]


def _numeric(dyn, name: str):
    return dyn.functions()[name]


@pytest.mark.parametrize("seed,n_bodies,floating", TREES)
def test_relative_mass_matrix_and_bias_equal_pinocchio(seed: int, n_bodies: int, floating: bool) -> None:
    """M (CRBA) and C q̇ + G (RNEA at q̈ = 0) of random spatial trees at random states, to 1e-9."""
    model = random_tree(seed, n_bodies, floating)
    dyn = derive(model, "relative")
    pm, _, index = pinocchio_model(model)
    mass, bias = _numeric(dyn, "mass_matrix"), _numeric(dyn, "bias")
    rng = np.random.default_rng(100 + seed)
    for _ in range(3):
        q, v = rng.uniform(-1.2, 1.2, dyn.nq), rng.uniform(-2, 2, dyn.nq)
        M_pin, h_pin = mass_and_bias(pm, index, q, v)
        np.testing.assert_allclose(np.array(mass(q)), M_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.array(bias(q, v)).ravel(), h_pin, rtol=0, atol=1e-9)


def test_the_random_trees_cover_every_joint_type() -> None:
    kinds = {j.type for seed, n, floating in TREES for j in random_tree(seed, n, floating).joints}
    assert kinds == set(HAND_COUNTS)


def as_spatial(model: Model) -> Model:
    """A fixed-base planar model written as a spatial one: the same bodies (a thin rod's Izz = 0
    made Ixx, which a rotation about y never sees: a spatial inertia must be definite), revolute
    joints about +y."""
    joints = tuple(dataclasses.replace(j, dimension=3) for j in model.joints)
    bodies = tuple(dataclasses.replace(b, inertia=(b.inertia[0], b.inertia[1], b.inertia[0])) for b in model.bodies)
    return dataclasses.replace(model, dimension=3, joints=joints, bodies=bodies)


def test_a_planar_model_written_in_3d_has_the_planar_dynamics() -> None:
    """Relative coordinates of a planar chain and of the same chain as a spatial model (axes along
    y): equal M, C q̇ + G and B at random states — the planar result as the special case."""
    planar = chain_model(3)
    flat, spatial = derive(planar, "relative"), derive(as_spatial(planar), "relative")
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, v = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        for name, args in (("mass_matrix", (q,)), ("bias", (q, v)), ("actuation", (q,))):
            np.testing.assert_allclose(np.array(_numeric(spatial, name)(*args)),
                                       np.array(_numeric(flat, name)(*args)), rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# The absolute formulation: three world angles per body, joint constraints, equivalent motion


def absolute_state(model: Model, q_rel: np.ndarray, v_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The absolute (q, q̇) of a relative state, computed from the relative formulation's frames:
    each joint's translations and rates as they are, then its child's world angles in its sequence
    (``rotations.euler_angles`` of the child's world rotation) and their rates E(angles)⁻¹ ω."""
    rel = build_coordinates(model, "relative")
    v = ca.SX.sym("v", rel.nq)
    outputs = []
    for body in model.bodies:
        orientation = rel.frames[body.name].orientation
        outputs += [orientation.matrix, orientation.omega_jacobian @ v]
    values = [np.array(x) for x in ca.Function("f", [rel.q, v], outputs)(q_rel, v_rel)]
    q_abs, v_abs = [], []
    for joint in model.joints:
        own = model.coordinate_slice(joint.name)
        nt = len(joint.kind.translations)
        i = [b.name for b in model.bodies].index(joint.child)
        sequence = rel.frames[joint.child].orientation.sequence  # the body's euler, ZXY by default
        angles = rotations.euler_angles(sequence, values[2 * i])
        E = rotations.angular_velocity_map(sequence, angles)
        q_abs += [*q_rel[own][:nt], *angles]
        v_abs += [*v_rel[own][:nt], *np.linalg.solve(E, values[2 * i + 1].ravel())]
    return np.array(q_abs), np.array(v_abs)


def body_points(dyn) -> ca.Function:
    """World origin and COM of every body, stacked (6·nbodies), as a function of q."""
    frames = dyn.coords.frames
    points = [p for b in dyn.coords.model.bodies for p in (frames[b.name].origin, frames[b.name].point(b.com))]
    return ca.Function("points", [dyn.q], [ca.vertcat(*points)])


@pytest.mark.parametrize("seed,n_bodies,floating", TREES)
def test_absolute_constraints_vanish_at_mapped_relative_states(seed: int, n_bodies: int, floating: bool) -> None:
    """φ(q) = 0 to 1e-12 where q are the world angles of a random relative state; the bodies are
    where the relative formulation puts them; the joint-space map gives back the relative q, its
    rate Jacobian the relative q̇, and J_c q̇ = 0 (the mapped velocity keeps φ = 0)."""
    model = random_tree(seed, n_bodies, floating)
    dyn_abs, dyn_rel = derive(model, "absolute"), derive(model, "relative")
    absolute, relative = dyn_abs.coords, dyn_rel.coords
    kinds = [j.kind for j in model.joints]
    assert absolute.nq == sum(k.absolute_coordinates for k in kinds)
    for joint in model.joints:  # each joint's slice of q holds the names the table gives it
        assert absolute.names[absolute.coordinate_slice(joint.name)] == joint.kind.absolute_coordinate_names(
            joint.name, joint.child)
        assert relative.coordinate_slice(joint.name) == model.coordinate_slice(joint.name)
    assert absolute.constraints.numel() == len(absolute.constraint_names) == sum(k.absolute_constraints for k in kinds)
    assert_same_motion(model, dyn_abs, dyn_rel, np.random.default_rng(200 + seed))


def assert_same_motion(model: Model, dyn_abs, dyn_rel, rng: np.random.Generator, states: int = 3) -> None:
    """At ``states`` random relative states mapped to absolute ones (``absolute_state``): φ = 0
    and J_c q̇ = 0, the joint-space map gives back the relative q and its rate Jacobian the
    relative q̇, and the bodies are where the relative formulation puts them (all to 1e-12)."""
    absolute = dyn_abs.coords
    phi = ca.Function("phi", [absolute.q, dyn_abs.v], [absolute.constraints, absolute.joint_angle,
                                                         dyn_abs.Jc @ dyn_abs.v, absolute.joint_rates @ dyn_abs.v])
    for _ in range(states):
        q_rel, v_rel = rng.uniform(-0.6, 0.6, dyn_rel.nq), rng.uniform(-1, 1, dyn_rel.nq)
        q_abs, v_abs = absolute_state(model, q_rel, v_rel)
        residual, joints, residual_rate, joint_rates = (np.array(x).ravel() for x in phi(q_abs, v_abs))
        np.testing.assert_allclose(residual, 0.0, atol=1e-12)
        np.testing.assert_allclose(residual_rate, 0.0, atol=1e-12)
        np.testing.assert_allclose(joints, q_rel, atol=1e-12)
        np.testing.assert_allclose(joint_rates, v_rel, atol=1e-12)
        np.testing.assert_allclose(np.array(body_points(dyn_abs)(q_abs)), np.array(body_points(dyn_rel)(q_rel)),
                                   atol=1e-12)


def test_constraint_rows_break_when_the_joint_does() -> None:
    """A rotation about a constrained direction leaves φ ≠ 0 (the rows are not vacuous): turning
    each child alone by a small yaw, roll or pitch violates some joint's rows."""
    model = random_tree(5, 6, False, kinds=("revolute", "hooke", "prismatic"))
    coords = build_coordinates(model, "absolute")
    phi = ca.Function("phi", [coords.q], [coords.constraints])
    q_abs, _ = absolute_state(model, np.full(model.n_coordinates, 0.3), np.zeros(model.n_coordinates))
    for i in range(coords.nq):
        if coords.names[i].split(".")[-1] in ("yaw", "roll", "pitch"):
            bumped = q_abs.copy()
            bumped[i] += 1e-3
            assert np.abs(np.array(phi(bumped))).max() > 1e-6, coords.names[i]


def accelerations(dyn) -> ca.Function:
    """q̈(q, q̇, u) of M q̈ + C q̇ + G = B u + J_cᵀ T_c with φ̈ = J_c q̈ + J̇_c q̇ = 0 (index
    reduction), the KKT system [[M, J_cᵀ], [J_c, 0]] [q̈; −T_c] = [B u − C q̇ − G; −J̇_c q̇], solved
    here apart from absgen (no contacts); the relative formulation has no rows: M q̈ = B u − C q̇ − G."""
    q, v, u = dyn.q, dyn.v, dyn.u
    rhs = dyn.B @ u - dyn.Cv - dyn.G
    nc = dyn.phi.numel()
    if nc:
        Jc = dyn.Jc
        K = ca.vertcat(ca.horzcat(dyn.M, Jc.T), ca.horzcat(Jc, ca.SX(nc, nc)))
        rhs = ca.vertcat(rhs, -ca.jtimes(Jc @ v, q, v))
        solution = ca.solve(K, rhs)[:dyn.nq]
    else:
        solution = ca.solve(dyn.M, rhs)
    return ca.Function("acc", [q, v, u], [solution])


def rk4(f: ca.Function, q: np.ndarray, v: np.ndarray, u: np.ndarray, h: float, steps: int):
    """Classical RK4 on (q, q̇), written here; yields (q, q̇) after every step."""
    def rate(x):
        n = x.size // 2
        return np.concatenate([x[n:], np.array(f(x[:n], x[n:], u)).ravel()])

    x = np.concatenate([q, v])
    for _ in range(steps):
        k1 = rate(x)
        k2 = rate(x + h / 2 * k1)
        k3 = rate(x + h / 2 * k2)
        k4 = rate(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        yield x[:x.size // 2], x[x.size // 2:]


@pytest.mark.parametrize("seed,floating", [(11, True), (12, False), (26, False)])
def test_absolute_and_relative_simulations_trace_the_same_bodies(seed: int, floating: bool) -> None:
    """From equivalent states under the same joint torques, both formulations (the absolute one as
    an index-reduced DAE with constraint torques) trace the same body origins and COMs for 0.2 s
    to 1e-6, and the absolute φ(q) stays at zero."""
    model = random_tree(seed, 5, floating, kinds=("revolute", "hooke", "ball", "prismatic", "fixed"))
    assert {"revolute", "hooke"} <= {j.type for j in model.joints}
    dyn_abs, dyn_rel = derive(model, "absolute"), derive(model, "relative")
    rng = np.random.default_rng(seed)
    q_rel, v_rel = rng.uniform(-0.4, 0.4, dyn_rel.nq), rng.uniform(-1, 1, dyn_rel.nq)
    u = rng.uniform(-0.5, 0.5, dyn_rel.nu)
    q_abs, v_abs = absolute_state(model, q_rel, v_rel)
    points_abs, points_rel = body_points(dyn_abs), body_points(dyn_rel)
    phi = ca.Function("phi", [dyn_abs.q], [dyn_abs.phi])
    relative = rk4(accelerations(dyn_rel), q_rel, v_rel, u, 1e-3, 200)
    absolute = rk4(accelerations(dyn_abs), q_abs, v_abs, u, 1e-3, 200)
    moved = 0.0
    for (qr, _), (qa, _) in zip(relative, absolute):
        pr, pa = np.array(points_rel(qr)).ravel(), np.array(points_abs(qa)).ravel()
        np.testing.assert_allclose(pa, pr, atol=1e-6)
        assert np.abs(np.array(phi(qa))).max() < 1e-6
        moved = max(moved, np.abs(pr - np.array(points_rel(q_rel)).ravel()).max())
    assert moved > 1e-2  # the bodies really moved


def test_forward_of_the_constrained_dynamics_is_the_index_reduced_dae() -> None:
    """``Dynamics.functions()['forward']`` of an absolute spatial model equals the KKT solve above."""
    model = random_tree(26, 5, False)
    dyn = derive(model, "absolute")
    assert dyn.nc > 0
    rng = np.random.default_rng(1)
    q_abs, v_abs = absolute_state(model, rng.uniform(-0.4, 0.4, model.n_coordinates),
                                  rng.uniform(-1, 1, model.n_coordinates))
    u = rng.uniform(-1, 1, dyn.nu)
    np.testing.assert_allclose(np.array(dyn.functions()["forward"](q_abs, v_abs, u)),
                               np.array(accelerations(dyn)(q_abs, v_abs, u)), atol=1e-9)


def test_rotation_about_an_axis_is_pinocchios_exponential() -> None:
    """Rodrigues' rotation (numpy and CasADi) against Pinocchio's exp3 of θ a."""
    rng = np.random.default_rng(4)
    for _ in range(5):
        a, theta = random_unit(rng), float(rng.uniform(-3, 3))
        expected = pin.exp3(theta * a)
        np.testing.assert_allclose(rotations.rotation_about(tuple(a), theta), expected, atol=1e-14)
        np.testing.assert_allclose(np.array(rotations.rotation_about(tuple(a), ca.DM(theta))), expected, atol=1e-14)
    np.testing.assert_allclose(rotations.rotation_about((0.0, 1.0, 0.0), 0.7), rotations.rotation_y(0.7))


@pytest.mark.parametrize("casadi", [False, True])
def test_euler_angles_invert_the_zxy_rotation(casadi: bool) -> None:
    """euler_angles(R(θ)) = θ away from the singularity (|roll| < π/2), in numpy and CasADi."""
    rng = np.random.default_rng(5)
    for _ in range(10):
        angles = np.array([rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)])
        R = rotations.rotation_matrix(rotations.SPATIAL, ca.DM(angles) if casadi else angles)
        back = rotations.euler_angles(rotations.SPATIAL, R)
        np.testing.assert_allclose(np.array(back).ravel(), angles, atol=1e-12)


def test_a_planar_chain_written_in_3d_moves_as_the_planar_one_in_absolute_angles() -> None:
    """The planar chain (relative, planar code) and the same chain as a spatial model in absolute
    angles (three world angles per link, two revolute rows each, the DAE) trace the same points."""
    planar = chain_model(3)
    spatial = as_spatial(planar)
    flat, dyn = derive(planar, "relative"), derive(spatial, "absolute")
    assert (dyn.nq, dyn.nc) == (9, 6)
    q, v, u = np.array([0.3, -0.5, 0.8]), np.array([0.5, 1.0, -1.0]), np.array([0.2, -0.1, 0.3])
    q_abs, v_abs = absolute_state(spatial, q, v)
    points_flat, points = body_points(flat), body_points(dyn)
    for (qf, _), (qa, _) in zip(rk4(accelerations(flat), q, v, u, 1e-3, 200),
                                rk4(accelerations(dyn), q_abs, v_abs, u, 1e-3, 200)):
        np.testing.assert_allclose(np.array(points(qa)), np.array(points_flat(qf)), atol=1e-6)


@pytest.mark.parametrize("formulation", ["relative", "absolute"])
def test_body_frame_angular_velocity_is_the_world_one_turned(formulation: str) -> None:
    """The directly built body-frame Jacobian J_b equals Rᵀ J_ω (world) at random q."""
    model = random_tree(26, 6, True)
    coords = build_coordinates(model, formulation)
    pairs = [(o.body_omega_jacobian, o.matrix.T @ o.omega_jacobian)
             for o in (coords.frames[b.name].orientation for b in model.bodies)]
    assert all(o.body_jacobian is not None for o in (coords.frames[b.name].orientation for b in model.bodies))
    f = ca.Function("f", [coords.q], [ca.vertcat(*[a - b for a, b in pairs])])
    rng = np.random.default_rng(9)
    for _ in range(3):
        np.testing.assert_allclose(np.array(f(rng.uniform(-1, 1, coords.nq))), 0.0, atol=1e-12)


def monoped() -> Model:
    """The issue's spatial monoped: a 5 kg body 0.4 m along +x on a floating base, a Hooke's hip
    (abduction about x, then pitch about y), a rotary knee about y; 0.6 kg and 0.4 kg legs of 0.25 m."""
    def cylinder(name: str, mass: float, length: float, radius: float, along_x: bool = False) -> Body:
        across = mass * (3 * radius**2 + length**2) / 12
        axial = mass * radius**2 / 2
        inertia = (axial, across, across) if along_x else (across, across, axial)
        return Body(name, mass, length, (length / 2, 0.0, 0.0) if along_x else (0.0, 0.0, -length / 2), inertia)

    bodies = (cylinder("body", 5.0, 0.4, 0.4 / 2, along_x=True), cylinder("thigh", 0.6, 0.25, 0.01),
              cylinder("shank", 0.4, 0.25, 0.01))
    joints = (Joint("base", "floating", WORLD, "body", (0, 0, 0), (0, 0, 0), False, None, None, dimension=3),
              Joint("hip", "hooke", "body", "thigh", (0.2, 0, 0), (0, 0, 0), True, None, None, dimension=3),
              Joint("knee", "revolute", "thigh", "shank", (0, 0, -0.25), (0, 0, 0), True, None, None, dimension=3))
    rest = State((0.0,) * 9, (0.0,) * 9)
    return Model("monoped3d", 3, "absolute", 9.81, bodies, joints, Task(2, 0.1, rest, rest))


def test_monoped_counts_by_hand() -> None:
    """Relative: 6 base + 2 hip + 1 knee = 9 coordinates; absolute: 6 base + 3 + 3 world angles =
    12, with 1 (Hooke's) + 2 (rotary) rows and torques: 3·3 + 3 = 12 = 4 + 8 more variables per node."""
    model = monoped()
    relative, absolute = derive(model, "relative"), derive(model, "absolute")
    assert (relative.nq, relative.nc, relative.nu) == (9, 0, 3)
    assert (absolute.nq, absolute.nc, absolute.nu) == (12, 3, 3)
    def per_node(d) -> int:  # q, v, a and T_c
        return 3 * d.nq + d.nc

    assert per_node(absolute) - per_node(relative) == 4 + 8
    assert absolute.coords.constraint_names == ("hip.0", "knee.0", "knee.1")
    assert absolute.coords.names[6:] == ("thigh.yaw", "thigh.roll", "thigh.pitch",
                                         "shank.yaw", "shank.roll", "shank.pitch")


def test_the_unforced_absolute_dae_conserves_energy() -> None:
    """T + V of the absolute monoped, moving freely under gravity from a random state, stays
    constant (to 1e-8 relative) over 0.2 s: the constraint torques do no work."""
    model = monoped()
    dyn = derive(model, "absolute")
    rng = np.random.default_rng(8)
    q, v = absolute_state(model, rng.uniform(-0.5, 0.5, 9), rng.uniform(-2, 2, 9))
    energy = dyn.functions()["energy"]

    def total(x: np.ndarray, xd: np.ndarray) -> float:
        return float(sum(np.array(e).item() for e in energy(x, xd)))

    start = total(q, v)
    drift = max(abs(total(qk, vk) - start) for qk, vk in rk4(accelerations(dyn), q, v, np.zeros(dyn.nu), 1e-3, 200))
    assert drift < 1e-8 * max(1.0, abs(start))


@pytest.mark.parametrize("seed,n_bodies,floating", TREES[:4])
def test_q_of_joints_is_the_inverse_of_the_joint_space_map(seed: int, n_bodies: int, floating: bool) -> None:
    """q_of_joints gives the world angles and rates of this test's own ``absolute_state`` (numpy),
    and joint_angle / joint_rates of its output give the joints and their rates back."""
    model = random_tree(seed, n_bodies, floating)
    dyn = derive(model, "absolute")
    forward = q_of_joints(model, "absolute")
    back = ca.Function("back", [dyn.q, dyn.v], [dyn.coords.joint_angle, dyn.coords.joint_rates @ dyn.v])
    rng = np.random.default_rng(300 + seed)
    joints, rates = rng.uniform(-0.6, 0.6, model.n_coordinates), rng.uniform(-1, 1, model.n_coordinates)
    q, v = (np.array(x).ravel() for x in forward(joints, rates))
    q_expected, v_expected = absolute_state(model, joints, rates)
    np.testing.assert_allclose(q, q_expected, atol=1e-12)
    np.testing.assert_allclose(v, v_expected, atol=1e-12)
    joints_back, rates_back = (np.array(x).ravel() for x in back(q, v))
    np.testing.assert_allclose(joints_back, joints, atol=1e-12)
    np.testing.assert_allclose(rates_back, rates, atol=1e-12)
    identity = q_of_joints(model, "relative")
    np.testing.assert_allclose(np.array(identity(joints, rates)[0]).ravel(), joints)


def test_q_of_joints_in_the_plane_is_the_cumulative_sum() -> None:
    """Planar absolute angles are the sums of the joint angles along the chain."""
    f = q_of_joints(chain_model(3), "absolute")
    q, v = f([0.1, 0.2, -0.4], [1.0, 0.0, 2.0])
    np.testing.assert_allclose(np.array(q).ravel(), [0.1, 0.3, -0.1], atol=1e-15)
    np.testing.assert_allclose(np.array(v).ravel(), [1.0, 1.0, 3.0], atol=1e-15)
