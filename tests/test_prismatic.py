"""Planar prismatic joints in both formulations (issue 9: "a cart-pole must be writable").

Oracles nobody here wrote, and counts derived from the model:

- the joint table's planar prismatic row and whole models against hand counts: the absolute
  formulation has one more coordinate (the child's world angle) and one constraint row and
  torque per planar prismatic joint, so 3 + 1 = 4 more variables per node;
- the relative formulation's M(q) and C(q, q̇)q̇ + G(q) against Pinocchio (CRBA, RNEA, with
  PX / PZ / PrismaticUnaligned joints) for seeded random planar trees of revolute and
  prismatic joints on fixed and floating bases, to 1e-9;
- the absolute formulation at relative states mapped by this file's own rule (translations as
  they are, world angles summed along the tree): φ(q) = 0, the same bodies, the joints back;
- forward simulation of both formulations (the absolute one through the index-reduced DAE of
  ``Dynamics.functions()['forward']``) and of Pinocchio's ABA from equivalent states under the
  same inputs: the same body points, with φ staying at zero;
- examples/cartpole.yaml: the file is the model built here in Python; its swing-up solved by
  CasADi's nlpsol on ``Problem.flat_nlp()`` in both formulations reaches the same optimum, whose
  steps Pinocchio replays, and the pole ends upright.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from conftest import EXAMPLES
from pinocchio_models import pinocchio_in_absgen_order

from absgen.physics.coordinates import build_coordinates, q_of_joints
from absgen.physics.dynamics import Dynamics, derive
from absgen.model import WORLD, Body, Joint, Model, State, Task, load_model
from absgen.model.joints import PLANAR_PRISMATIC, X_AXIS, Z_AXIS, joint_type
from absgen.nlp.problem import Problem

# --------------------------------------------------------------------------------------------
from absgen.nlp.transcription import transcribe

# --------------------------------------------------------------------------------------------
# Counts by hand


def test_planar_prismatic_row_counts_by_hand() -> None:
    """One translation (+x by default); absolute: the translation and the child's world angle,
    held to the parent's by one row with one constraint torque."""
    kind = joint_type("prismatic", 2)
    assert kind is PLANAR_PRISMATIC
    assert (kind.dofs, kind.absolute_coordinates, kind.absolute_constraints, kind.constraint_torques) == (1, 2, 1, 1)
    assert kind.axes == (X_AXIS,) and kind.constraint == "same_angle"
    assert kind.coordinate_names("rail") == ("rail",)
    assert kind.absolute_coordinate_names("rail", "cart") == ("rail", "cart")


def slider(name: str, parent: str, child: str, parent_point=(0.0, 0.0, 0.0), child_point=(0.0, 0.0, 0.0),
           axis=X_AXIS, actuated: bool = True) -> Joint:
    """A planar prismatic joint along ``axis`` (x–z plane). The Joint invariant refuses axes on
    planar joints until h/model relaxes it; until then the axis is set past the invariant."""
    joint = Joint(name, "prismatic", parent, child, parent_point, child_point, actuated, None, None)
    if tuple(axis) == X_AXIS:
        return joint
    try:
        return dataclasses.replace(joint, axes=(tuple(axis),))
    except ValueError:  # the invariant of today: no axes on a planar joint
        object.__setattr__(joint, "axes", (tuple(axis),))
        return joint


def hinge(name: str, parent: str, child: str, parent_point=(0.0, 0.0, 0.0), child_point=(0.0, 0.0, 0.0),
          actuated: bool = True) -> Joint:
    return Joint(name, "revolute", parent, child, parent_point, child_point, actuated, None, None)


def model_of(name: str, bodies: list[Body], joints: list[Joint], formulation: str = "relative",
             gravity: float = 9.81) -> Model:
    nq = sum(j.dofs for j in joints)
    rest = State((0.0,) * nq, (0.0,) * nq)
    return Model(name, 2, formulation, gravity, tuple(bodies), tuple(joints), Task(2, 0.1, rest, rest))


# --------------------------------------------------------------------------------------------
# Random planar trees with prismatic joints


def random_axis(rng: np.random.Generator) -> tuple[float, float, float]:
    """+x, +z, or a random unit vector in the x–z plane."""
    pick = int(rng.integers(3))
    if pick < 2:
        return (X_AXIS, Z_AXIS)[pick]
    angle = float(rng.uniform(-np.pi, np.pi))
    return (float(np.cos(angle)), 0.0, float(np.sin(angle)))


def random_body(name: str, rng: np.random.Generator) -> Body:
    length = float(rng.uniform(0.2, 0.7))
    com = (float(rng.uniform(-0.05, 0.05)), 0.0, float(rng.uniform(-length, 0.0)))
    return Body(name, float(rng.uniform(0.3, 3.0)), length, com,
                (float(rng.uniform(0.01, 0.1)), float(rng.uniform(0.01, 0.1)), float(rng.uniform(0.01, 0.1))))


def random_tree(seed: int, n_bodies: int, root: str, formulation: str = "relative") -> Model:
    """A seeded random planar tree: the first body on the world by a ``root`` joint (floating,
    revolute or prismatic), each other one hung from a random earlier body by a revolute or
    prismatic joint (random axis, attachment points, inertias), at least one prismatic joint
    off the world; joints listed depth first (Pinocchio's CRBA needs it, ``pinocchio_models``)."""
    rng = np.random.default_rng(seed)
    bodies = [random_body(f"b{i}", rng) for i in range(n_bodies)]
    parents = [WORLD] + [f"b{int(rng.integers(i))}" for i in range(1, n_bodies)]
    kinds = [root] + ["prismatic" if k == 1 or rng.uniform() < 0.5 else "revolute" for k in range(1, n_bodies)]
    joints = {}
    for i, (kind, parent) in enumerate(zip(kinds, parents)):
        name, child = f"j{i}", f"b{i}"
        if kind == "floating":
            joints[child] = Joint(name, "floating", WORLD, child, (0, 0, 0), (0, 0, 0), False, None, None)
            continue
        where = (tuple(float(x) for x in (rng.uniform(-0.2, 0.2), 0.0, rng.uniform(-0.3, 0.1))),
                 tuple(float(x) for x in (rng.uniform(-0.05, 0.05), 0.0, rng.uniform(-0.05, 0.05))))
        actuated = bool(rng.uniform() < 0.7)
        if kind == "prismatic":
            joints[child] = slider(name, parent, child, *where, axis=random_axis(rng), actuated=actuated)
        else:
            joints[child] = hinge(name, parent, child, *where, actuated=actuated)
    ordered: list[Joint] = []

    def visit(body: str) -> None:
        for child, joint in joints.items():
            if joint.parent == body:
                ordered.append(joint)
                visit(child)

    visit(WORLD)
    return model_of(f"tree{seed}", bodies, ordered, formulation)


TREES = [(seed, 3 + seed % 3, ("floating", "revolute", "prismatic")[seed % 3]) for seed in range(9)]


def test_the_random_trees_cover_every_case() -> None:
    """Prismatic joints on the world, on a floating base, on a slider's and on a hinge's child, along
    +x, +z and other axes; every root kind."""
    joints = [(model, j) for seed, n, root in TREES for model in [random_tree(seed, n, root)] for j in model.joints]
    sliders = [(m, j) for m, j in joints if j.type == "prismatic"]
    parent_types = {"world" if j.parent == WORLD else m.joint_of(j.parent).type for m, j in sliders}
    assert parent_types == {"world", "floating", "prismatic", "revolute"}
    axes = {j.joint_axes[0] for _, j in sliders}
    assert {X_AXIS, Z_AXIS} < axes and len(axes) > 3
    assert {j.type for _, j in joints} == {"floating", "revolute", "prismatic"}


@pytest.mark.parametrize("seed,n_bodies,root", TREES)
def test_absolute_counts_by_hand(seed: int, n_bodies: int, root: str) -> None:
    """One more coordinate, one constraint row named ``<joint>.0`` and one constraint torque per
    planar prismatic joint; the same coordinates otherwise; the same inputs in both."""
    model = random_tree(seed, n_bodies, root)
    sliders = [j for j in model.joints if j.type == "prismatic"]
    relative, absolute = derive(model, "relative"), derive(model, "absolute")
    assert (relative.nq, relative.nc) == (model.n_coordinates, 0)
    assert (absolute.nq, absolute.nc) == (model.n_coordinates + len(sliders), len(sliders))
    assert absolute.coords.constraint_names == tuple(f"{j.name}.0" for j in sliders)
    assert relative.nu == absolute.nu == len(model.actuated_joints)
    per_node = {d.formulation: 3 * d.nq + d.nc for d in (relative, absolute)}  # q, v, a and T_c
    assert per_node["absolute"] - per_node["relative"] == 4 * len(sliders)
    for joint in model.joints:
        names = absolute.coords.names[absolute.coords.coordinate_slice(joint.name)]
        expected = {"prismatic": (joint.name, joint.child), "revolute": (joint.child,),
                    "floating": (f"{joint.name}.x", f"{joint.name}.z", joint.child)}[joint.type]
        assert names == expected


@pytest.mark.parametrize("seed,n_bodies,root", TREES)
def test_relative_mass_matrix_and_bias_equal_pinocchio(seed: int, n_bodies: int, root: str) -> None:
    """M (CRBA) and C q̇ + G (RNEA at q̈ = 0) at random states, to 1e-9."""
    model = random_tree(seed, n_bodies, root)
    functions = derive(model, "relative").functions()
    pm, _ = pinocchio_in_absgen_order(model)
    data = pm.createData()
    rng = np.random.default_rng(100 + seed)
    for _ in range(3):
        q, v = rng.uniform(-1.5, 1.5, pm.nq), rng.uniform(-2, 2, pm.nv)
        M = pin.crba(pm, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(np.array(functions["mass_matrix"](q)), M, rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.array(functions["bias"](q, v)).ravel(),
                                   pin.rnea(pm, data, q, v, np.zeros(pm.nv)), rtol=0, atol=1e-9)


# --------------------------------------------------------------------------------------------
# The absolute formulation at mapped states


def absolute_state(model: Model, q_rel: np.ndarray, v_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The absolute (q, q̇) of a relative state, by this test's own rule: each joint's
    translations as they are, then its child's world angle: the parent's (0 for the world) plus
    the joint's angle for a revolute joint, the parent's for a prismatic one, its own for the
    floating base; rates alike."""
    angle, rate = {WORLD: 0.0}, {WORLD: 0.0}
    q_abs, v_abs = [], []
    for joint in model.joints:
        own = model.coordinate_slice(joint.name)
        q, v = list(q_rel[own]), list(v_rel[own])
        if joint.type == "floating":
            angle[joint.child], rate[joint.child] = q[2], v[2]
            q_abs += q[:2]
            v_abs += v[:2]
        elif joint.type == "prismatic":
            angle[joint.child], rate[joint.child] = angle[joint.parent], rate[joint.parent]
            q_abs.append(q[0])
            v_abs.append(v[0])
        else:
            angle[joint.child], rate[joint.child] = angle[joint.parent] + q[0], rate[joint.parent] + v[0]
        q_abs.append(angle[joint.child])
        v_abs.append(rate[joint.child])
    return np.array(q_abs), np.array(v_abs)


def body_points(dyn: Dynamics) -> ca.Function:
    """World origin and COM of every body, stacked (x, z per point), as a function of q."""
    frames = dyn.coords.frames
    points = [p[[0, 2]] for b in dyn.coords.model.bodies
              for p in (frames[b.name].origin, frames[b.name].point(b.com))]
    return ca.Function("points", [dyn.q], [ca.vertcat(*points)])


def pinocchio_points(model: Model, pm: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """The same points, in body order, from Pinocchio's kinematics (absgen's joint i is
    Pinocchio's i + 1; the body frame is the joint frame moved by −child_point)."""
    pin.forwardKinematics(pm, data, q)
    out = []
    for body in model.bodies:
        joint = model.joint_of(body.name)
        placement = data.oMi[model.joints.index(joint) + 1]
        for local in (np.zeros(3), np.asarray(body.com)):
            out += list(placement.act(local - np.asarray(joint.child_point))[[0, 2]])
    return np.array(out)


@pytest.mark.parametrize("seed,n_bodies,root", TREES)
def test_absolute_coordinates_at_mapped_relative_states(seed: int, n_bodies: int, root: str) -> None:
    """φ(q) = 0, J_c q̇ = 0, the bodies where the relative formulation and Pinocchio put them,
    and joint_angle / joint_rates give the relative q and q̇ back (1e-12)."""
    model = random_tree(seed, n_bodies, root)
    dyn_abs, dyn_rel = derive(model, "absolute"), derive(model, "relative")
    coords = dyn_abs.coords
    f = ca.Function("f", [coords.q, dyn_abs.v], [coords.constraints, dyn_abs.Jc @ dyn_abs.v, coords.joint_angle,
                                                  coords.joint_rates @ dyn_abs.v])
    pm, _ = pinocchio_in_absgen_order(model)
    data = pm.createData()
    rng = np.random.default_rng(200 + seed)
    for _ in range(3):
        q_rel, v_rel = rng.uniform(-1, 1, model.n_coordinates), rng.uniform(-1, 1, model.n_coordinates)
        q_abs, v_abs = absolute_state(model, q_rel, v_rel)
        phi, phi_rate, joints, rates = (np.array(x).ravel() for x in f(q_abs, v_abs))
        np.testing.assert_allclose(phi, 0.0, atol=1e-12)
        np.testing.assert_allclose(phi_rate, 0.0, atol=1e-12)
        np.testing.assert_allclose(joints, q_rel, atol=1e-12)
        np.testing.assert_allclose(rates, v_rel, atol=1e-12)
        expected = pinocchio_points(model, pm, data, q_rel)
        np.testing.assert_allclose(np.array(body_points(dyn_rel)(q_rel)).ravel(), expected, atol=1e-12)
        np.testing.assert_allclose(np.array(body_points(dyn_abs)(q_abs)).ravel(), expected, atol=1e-12)


def test_the_same_angle_row_breaks_when_the_child_turns() -> None:
    """Turning a slider's child alone (its world angle, in absolute coordinates) violates that
    slider's row by the turn, and no other row; turning its parent violates it by minus the turn."""
    model = random_tree(4, 5, "revolute")
    coords = build_coordinates(model, "absolute")
    phi = ca.Function("phi", [coords.q], [coords.constraints])
    q_abs, _ = absolute_state(model, np.full(model.n_coordinates, 0.3), np.zeros(model.n_coordinates))
    rows = {name.split(".")[0]: i for i, name in enumerate(coords.constraint_names)}
    for joint in (j for j in model.joints if j.type == "prismatic"):
        bumped = q_abs.copy()
        bumped[coords.coordinate_slice(joint.name).stop - 1] += 1e-3
        expected = np.zeros(len(rows))
        expected[rows[joint.name]] = 1e-3
        for other in model.joints:  # the rows of the sliders on this child turn the other way
            if other.type == "prismatic" and other.parent == joint.child:
                expected[rows[other.name]] = -1e-3
        np.testing.assert_allclose(np.array(phi(bumped)).ravel(), expected, atol=1e-15)


def test_an_axis_off_the_plane_is_refused() -> None:
    """A planar slider along y would leave the x–z plane: the coordinates refuse it (an internal
    invariant; the loader refuses such a file first)."""
    cart = Body("cart", 1.0, 0.1, (0.0, 0.0, 0.0), (0.01, 0.01, 0.01))
    joint = slider("rail", WORLD, "cart", axis=(0.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="x-z plane"):
        build_coordinates(model_of("off", [cart], [joint]), "relative")


@pytest.mark.parametrize("seed,n_bodies,root", TREES[:6])
def test_q_of_joints_is_this_tests_map(seed: int, n_bodies: int, root: str) -> None:
    """q_of_joints gives this test's ``absolute_state``; the relative map is the identity."""
    model = random_tree(seed, n_bodies, root)
    rng = np.random.default_rng(300 + seed)
    joints, rates = rng.uniform(-1, 1, model.n_coordinates), rng.uniform(-1, 1, model.n_coordinates)
    q, v = (np.array(x).ravel() for x in q_of_joints(model, "absolute")(joints, rates))
    q_expected, v_expected = absolute_state(model, joints, rates)
    np.testing.assert_allclose(q, q_expected, atol=1e-12)
    np.testing.assert_allclose(v, v_expected, atol=1e-12)
    q, v = (np.array(x).ravel() for x in q_of_joints(model, "relative")(joints, rates))
    np.testing.assert_array_equal(q, joints)
    np.testing.assert_array_equal(v, rates)


# --------------------------------------------------------------------------------------------
# Motion: absolute (DAE) vs relative vs Pinocchio


def rk4(rate, x: np.ndarray, h: float, steps: int):
    """Classical RK4 of ẋ = rate(x), written here; yields x after every step."""
    for _ in range(steps):
        k1 = rate(x)
        k2 = rate(x + h / 2 * k1)
        k3 = rate(x + h / 2 * k2)
        k4 = rate(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        yield x


def absgen_rate(dyn: Dynamics, u: np.ndarray):
    forward = dyn.functions()["forward"]
    n = dyn.nq
    return lambda x: np.concatenate([x[n:], np.array(forward(x[:n], x[n:], u)).ravel()])


def joint_forces(model: Model, u: np.ndarray) -> np.ndarray:
    """Pinocchio's τ: each actuated joint's input on its own coordinate (a force along a slider's
    axis, a torque about a hinge), zero elsewhere."""
    tau = np.zeros(model.n_coordinates)
    rows = [model.coordinate_slice(j.name).start for j in model.actuated_joints]
    tau[rows] = u
    return tau


def constraint_torques(dyn: Dynamics) -> ca.Function:
    """T_c of the KKT system [[M, J_cᵀ], [J_c, 0]] [q̈; −T_c] = [B u − C q̇ − G; −J̇_c q̇], solved
    here apart from absgen's ``forward``."""
    nc = dyn.nc
    K = ca.vertcat(ca.horzcat(dyn.M, dyn.Jc.T), ca.horzcat(dyn.Jc, ca.SX(nc, nc)))
    rhs = ca.vertcat(dyn.B @ dyn.u - dyn.Cv - dyn.G, -ca.jtimes(dyn.Jc @ dyn.v, dyn.q, dyn.v))
    return ca.Function("Tc", [dyn.q, dyn.v, dyn.u], [-ca.solve(K, rhs)[dyn.nq:]])


@pytest.mark.slow
@pytest.mark.parametrize("seed,n_bodies,root", [(20, 5, "prismatic"), (21, 5, "floating"), (22, 4, "revolute")])
def test_absolute_relative_and_pinocchio_trace_the_same_bodies(seed: int, n_bodies: int, root: str) -> None:
    """From equivalent states under the same inputs, absgen's relative and absolute forward
    dynamics and Pinocchio's ABA, each integrated by RK4 here for 0.3 s, put every body origin and
    COM at the same place to 1e-6; the absolute φ(q) stays below 1e-9, although its constraint
    torques are not zero (the rows carry real load)."""
    model = random_tree(seed, n_bodies, root)
    dyn_abs, dyn_rel = derive(model, "absolute"), derive(model, "relative")
    assert dyn_abs.nc > 0
    rng = np.random.default_rng(seed)
    q_rel, v_rel = rng.uniform(-0.5, 0.5, dyn_rel.nq), rng.uniform(-1, 1, dyn_rel.nq)
    u = rng.uniform(-2, 2, dyn_rel.nu)
    q_abs, v_abs = absolute_state(model, q_rel, v_rel)
    pm, _ = pinocchio_in_absgen_order(model)
    data = pm.createData()
    tau, n = joint_forces(model, u), dyn_rel.nq

    def pinocchio_rate(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[n:], pin.aba(pm, data, x[:n], x[n:], tau)])

    points_abs, points_rel = body_points(dyn_abs), body_points(dyn_rel)
    phi, torques = ca.Function("phi", [dyn_abs.q], [dyn_abs.phi]), constraint_torques(dyn_abs)
    start = pinocchio_points(model, pm, data, q_rel)
    steps = zip(rk4(absgen_rate(dyn_rel, u), np.concatenate([q_rel, v_rel]), 1e-3, 300),
                rk4(absgen_rate(dyn_abs, u), np.concatenate([q_abs, v_abs]), 1e-3, 300),
                rk4(pinocchio_rate, np.concatenate([q_rel, v_rel]), 1e-3, 300))
    moved = largest_torque = 0.0
    for xr, xa, xp in steps:
        expected = pinocchio_points(model, pm, data, xp[:n])
        np.testing.assert_allclose(np.array(points_rel(xr[:n])).ravel(), expected, atol=1e-6)
        np.testing.assert_allclose(np.array(points_abs(xa[:dyn_abs.nq])).ravel(), expected, atol=1e-6)
        assert np.abs(np.array(phi(xa[:dyn_abs.nq]))).max() < 1e-9
        largest_torque = max(largest_torque, np.abs(np.array(torques(xa[:dyn_abs.nq], xa[dyn_abs.nq:], u))).max())
        moved = max(moved, np.abs(expected - start).max())
    assert moved > 1e-2 and largest_torque > 1e-2


def test_the_unforced_absolute_dae_conserves_energy() -> None:
    """T + V of a free absolute tree with sliders stays constant to 1e-9 relative over 0.3 s:
    the constraint torques do no work."""
    model = random_tree(21, 5, "floating")
    dyn = derive(model, "absolute")
    energy = dyn.functions()["energy"]
    rng = np.random.default_rng(8)
    q, v = absolute_state(model, rng.uniform(-0.5, 0.5, model.n_coordinates), rng.uniform(-2, 2, model.n_coordinates))
    n = dyn.nq

    def total(x: np.ndarray) -> float:
        return float(sum(np.array(e).item() for e in energy(x[:n], x[n:])))

    x0 = np.concatenate([q, v])
    drift = max(abs(total(x) - total(x0)) for x in rk4(absgen_rate(dyn, np.zeros(dyn.nu)), x0, 1e-3, 300))
    assert drift < 1e-9 * max(1.0, abs(total(x0)))


# --------------------------------------------------------------------------------------------
# The cart-pole example


def cartpole() -> Model:
    """examples/cartpole.yaml written in Python: a 1 kg cart on a +x rail (20 N, ±1 m), a 0.3 kg,
    0.5 m uniform pole on a free hinge at the cart's origin; 50 nodes of 0.04 s from hanging at
    rest to upright at rest, minimum effort."""
    rod = 0.3 * 0.5**2 / 12  # the format's default inertia m l²/12 (about x and y in the plane)
    cart = Body("cart", 1.0, 0.1, (0.0, 0.0, 0.0), (0.001, 0.001, 0.0))
    pole = Body("pole", 0.3, 0.5, (0.0, 0.0, -0.25), (rod, rod, 0.0))
    rail = Joint("rail", "prismatic", WORLD, "cart", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), True, 20.0, (-1.0, 1.0),
                 axes=((1.0, 0.0, 0.0),))  # the file writes its axis, [1, 0]
    pin_joint = Joint("hinge", "revolute", "cart", "pole", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False, None, None)
    task = Task(50, 0.04, State((0.0, 0.0), (0.0, 0.0)), State((0.0, np.pi), (0.0, 0.0)), effort_weight=1.0)
    return Model("cartpole", 2, "relative", 9.81, (cart, pole), (rail, pin_joint), task)


def test_the_cartpole_file_is_the_model_built_here() -> None:
    loaded = load_model(EXAMPLES / "cartpole.yaml")
    built = cartpole()
    assert loaded.joints == built.joints and loaded.task == built.task
    for a, b in zip(loaded.bodies, built.bodies, strict=True):
        assert (a.name, a.mass, a.length, a.com) == (b.name, b.mass, b.length, b.com)
        np.testing.assert_allclose(a.inertia, b.inertia, rtol=1e-15)
    assert (loaded.name, loaded.dimension, loaded.gravity) == (built.name, built.dimension, built.gravity)


def test_cartpole_counts_by_hand() -> None:
    """Relative q = (cart position, hinge angle); absolute q = (cart position, cart's world
    angle, pole's world angle) with one row, the cart's angle (its parent is the world), whose
    gradient picks the cart's angle: J_c = (0, 1, 0); one input, the force on the cart along x."""
    relative, absolute = derive(cartpole(), "relative"), derive(cartpole(), "absolute")
    assert (relative.nq, relative.nc, relative.nu, relative.coords.names) == (2, 0, 1, ("rail", "hinge"))
    assert (absolute.nq, absolute.nc, absolute.nu, absolute.coords.names) == (3, 1, 1, ("rail", "cart", "pole"))
    assert absolute.coords.constraint_names == ("rail.0",)
    np.testing.assert_array_equal(np.array(ca.DM(absolute.Jc)), [[0.0, 1.0, 0.0]])
    np.testing.assert_array_equal(np.array(ca.DM(relative.B)), [[1.0], [0.0]])
    np.testing.assert_array_equal(np.array(ca.DM(absolute.B)), [[1.0], [0.0], [0.0]])
    # per node: q, v, a (nq each), u (1) and T_c (nc): 4 more variables in absolute coordinates
    assert (transcribe(cartpole(), "relative").nz, transcribe(cartpole(), "absolute").nz) == (3 * 2 + 1, 3 * 3 + 1 + 1)


def test_absolute_range_bounds_sit_on_the_sliders_translation() -> None:
    """Two sliders in series, each with a range: in absolute coordinates (r1, c1, r2, c2) the
    ranges bound r1 and r2, and leave the carts' world angles c1, c2 free."""
    carts = [Body(f"c{i}", 1.0, 0.1, (0.0, 0.0, 0.0), (0.01, 0.01, 0.0)) for i in (1, 2)]
    joints = [dataclasses.replace(slider("r1", WORLD, "c1"), range=(-1.0, 1.0)),
              dataclasses.replace(slider("r2", "c1", "c2"), range=(-0.5, 0.5))]
    problem = transcribe(model_of("twocarts", carts, joints), "absolute")
    q = problem.node_block("q")
    assert q.names == ("r1", "c1", "r2", "c2")
    inf = float("inf")
    assert problem.lower[q.slice] == (-1.0, -inf, -0.5, -inf)
    assert problem.upper[q.slice] == (1.0, inf, 0.5, inf)


def constrained_nlp(problem: Problem) -> tuple[dict, np.ndarray, np.ndarray]:
    """({x, p, f, g}, lbg, ubg) of ``Problem.flat_nlp()``. If the problem has constraint torques
    but no ``joint_constraint`` block (h/problem adds it), this test adds what such a block must
    hold: φ(q_k) = 0 at every node, and J_c q̇_0 = 0 at the first node — backward Euler ties
    q̇_k to q_k only for k ≥ 1, so without that row the first node's velocity may leave the
    constraint manifold and the absolute problem gets a free initial pole velocity."""
    x, p, f, g = problem.flat_nlp()
    _, _, lbg, ubg = problem.bounds()
    dyn = problem.dynamics
    if dyn.nc and "joint_constraint" not in {c.name for c in problem.constraints}:
        nz, q, v = problem.nz, problem.node_block("q").slice, problem.node_block("v").slice
        phi = ca.Function("phi", [dyn.q], [dyn.phi])
        rate = ca.Function("rate", [dyn.q, dyn.v], [dyn.Jc @ dyn.v])
        node = [x[k * nz:(k + 1) * nz] for k in range(problem.N)]
        rows = [phi(z[q]) for z in node] + [rate(node[0][q], node[0][v])]
        g = ca.vertcat(g, *rows)
        added = np.zeros(sum(r.numel() for r in rows))
        lbg, ubg = np.concatenate([lbg, added]), np.concatenate([ubg, added])
    return {"x": x, "p": p, "f": f, "g": g}, lbg, ubg


def straight_line_guess(problem: Problem, model: Model) -> np.ndarray:
    """Joint coordinates from the initial to the final state at constant rates, mapped to the
    problem's q and q̇ by this test's ``absolute_state`` (the identity for relative)."""
    task, N, nz = model.task, problem.N, problem.nz
    start, end = np.array(task.initial.q, float), np.array(task.final.q, float)
    rates = (end - start) / ((N - 1) * task.time_step)
    x = np.zeros((N, nz))
    for k in range(N):
        joints = start + (end - start) * k / (N - 1)
        q, v = (absolute_state(model, joints, rates) if problem.formulation == "absolute" else (joints, rates))
        x[k, problem.node_block("q").slice], x[k, problem.node_block("v").slice] = q, v
    return x.ravel()


def solve_with_nlpsol(model: Model, formulation: str) -> tuple[Problem, np.ndarray, float]:
    """(problem, N × nz solution, objective) from CasADi's Ipopt on the flat NLP, to 1e-10."""
    problem = transcribe(model, formulation)
    nlp, lbg, ubg = constrained_nlp(problem)
    lbx, ubx, _, _ = problem.bounds()
    solver = ca.nlpsol("cartpole", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-10,
                                                   "ipopt.sb": "yes"})
    solution = solver(x0=straight_line_guess(problem, model), p=problem.param_defaults(),
                      lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    assert solver.stats()["success"], (formulation, solver.stats()["return_status"])
    return problem, np.array(solution["x"]).reshape(problem.N, problem.nz), float(solution["f"])


def joints_of(problem: Problem, solution: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint coordinates and rates at every node, by this test's rule (absolute: the cart's
    position, and the pole's world angle minus the cart's)."""
    q, v = solution[:, problem.node_block("q").slice], solution[:, problem.node_block("v").slice]
    if problem.formulation == "relative":
        return q, v
    return np.stack([q[:, 0], q[:, 2] - q[:, 1]], axis=1), np.stack([v[:, 0], v[:, 2] - v[:, 1]], axis=1)


def backward_euler_step(pm: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                        h: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of the transcription's scheme, with Pinocchio's ABA for q̈: the a with
    a = ABA(q + h(v + h a), v + h a, τ), by Newton's method on finite differences."""
    def residual(a: np.ndarray) -> np.ndarray:
        return a - pin.aba(pm, data, q + h * (v + h * a), v + h * a, tau)

    a = pin.aba(pm, data, q, v, tau)
    for _ in range(20):
        r = residual(a)
        if np.abs(r).max() < 1e-13:
            break
        J = np.column_stack([(residual(a + 1e-7 * e) - r) / 1e-7 for e in np.eye(a.size)])
        a = a - np.linalg.solve(J, r)
    return q + h * (v + h * a), v + h * a


@pytest.fixture(scope="module")
def swing_ups() -> dict[str, tuple[Problem, np.ndarray, float]]:
    model = cartpole()
    return {f: solve_with_nlpsol(model, f) for f in ("relative", "absolute")}


def test_cartpole_swing_up_has_the_same_optimum_in_both_formulations(swing_ups) -> None:
    """The same objective to 1e-6 relative, the same joint trajectory and forces (1e-5), the
    cart's angle at zero in the absolute one, the force and track limits respected and used."""
    (rel, x_rel, f_rel), (ab, x_abs, f_abs) = swing_ups["relative"], swing_ups["absolute"]
    hint = "absolute below relative: does the problem hold J_c q̇ = 0 at the first node?"
    assert abs(f_abs - f_rel) <= 1e-6 * abs(f_rel), (f_rel, f_abs, hint)
    q_rel, v_rel = joints_of(rel, x_rel)
    q_abs, v_abs = joints_of(ab, x_abs)
    np.testing.assert_allclose(q_abs, q_rel, atol=1e-5)
    np.testing.assert_allclose(v_abs, v_rel, atol=1e-5)
    u_rel, u_abs = x_rel[:, rel.node_block("u").slice], x_abs[:, ab.node_block("u").slice]
    np.testing.assert_allclose(u_abs, u_rel, atol=1e-5)
    assert np.abs(x_abs[:, ab.node_block("q").slice][:, 1]).max() < 1e-9
    assert np.abs(u_rel).max() <= 20.0 + 1e-6 and np.abs(u_rel).max() > 19.9  # the force limit is reached
    assert np.abs(q_rel[:, 0]).max() <= 1.0 + 1e-6


@pytest.mark.parametrize("formulation", ["relative", "absolute"])
def test_pinocchio_replays_the_swing_up(swing_ups, formulation: str) -> None:
    """Each step of the solution is Pinocchio's own backward-Euler step under the solved force
    (to 1e-8), and replaying all steps from the initial state (errors grow near the upright
    equilibrium, so 1e-5) ends with the pole's tip straight above the hinge, at rest."""
    problem, solution, _ = swing_ups[formulation]
    model = cartpole()
    pm, _ = pinocchio_in_absgen_order(model)
    data = pm.createData()
    q, v = joints_of(problem, solution)
    u = solution[:, problem.node_block("u").slice]
    h = model.task.time_step
    for k in range(1, problem.N):
        q_next, v_next = backward_euler_step(pm, data, q[k - 1], v[k - 1], joint_forces(model, u[k]), h)
        np.testing.assert_allclose(np.concatenate([q_next, v_next]), np.concatenate([q[k], v[k]]), atol=1e-8)
    qk, vk = np.array(model.task.initial.q), np.array(model.task.initial.v)
    for k in range(1, problem.N):
        qk, vk = backward_euler_step(pm, data, qk, vk, joint_forces(model, u[k]), h)
    np.testing.assert_allclose(np.concatenate([qk, vk]), np.concatenate([q[-1], v[-1]]), atol=1e-5)
    pin.forwardKinematics(pm, data, qk)
    hinge_at, tip = data.oMi[2].translation, data.oMi[2].act(np.array(model.body("pole").tip))
    np.testing.assert_allclose(tip - hinge_at, [0.0, 0.0, 0.5], atol=1e-4)
    pin.forwardKinematics(pm, data, np.zeros(2))
    assert data.oMi[2].act(np.array(model.body("pole").tip))[2] == pytest.approx(-0.5)  # it started hanging
