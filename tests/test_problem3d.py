"""The NLP of spatial models, checked against things derived here by hand.

- Counts from the model, not the code: in the absolute formulation each rotary (revolute) joint
  adds 8 variables per node (2 more world angles, their 2 velocities and 2 accelerations, and 2
  constraint torques), each Hooke's joint 4 and a ball joint none; the joint_constraint block has
  Σ rows-per-joint rows (2, 1, 0); a contact has K + 4 contact rows with K = 8 directions.
- Constraint-torque bounds from the documented rule computed by hand; per-coordinate actuation,
  torque limits, torque–speed rows and ranges of motion by name; final-node bounds evaluated at a
  posture whose world angles are known in closed form (a yaw then a pitch).
- The 3D monoped drop test of the issue, solved by CasADi's own nlpsol('ipopt') on
  Problem.flat_nlp() in both formulations: converged, the joint constraints hold at every node
  (checked with axis dot products written here from the ZXY definition, not with φ), feet never
  below the ground and no normal force on a foot in the air.
- The generated C of a small spatial swing against nlpsol (same start, same optimum) and its C
  and Python initial guesses (the straight line in joint space, on φ = 0 at every node).
- The consistency report's singularity warning, read by coordinate name.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np
import pytest
from helpers import dense, zxy

from absgen.analysis import consistency
from absgen.physics.coordinates import q_of_joints
from absgen.model import WORLD, Body, Contact, Joint, Model, State, Task, chain_model
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe

INF = math.inf
G0 = 9.81


def rod(name: str, mass: float, length: float, radius: float = 0.01, along_x: bool = False) -> Body:
    """A uniform cylinder along −z (a leg) or along +x from its joint (a trunk)."""
    axial, transverse = 0.5 * mass * radius ** 2, mass * (3 * radius ** 2 + length ** 2) / 12
    if along_x:
        return Body(name, mass, length, (length / 2, 0.0, 0.0), (axial, transverse, transverse),
                    tip_point=(length, 0.0, 0.0))
    return Body(name, mass, length, (0.0, 0.0, -length / 2), (transverse, transverse, axial))


def free_state(n: int) -> State:
    return State((None,) * n, (None,) * n)


def monoped(formulation: str, hip_range: tuple[Any, ...] = (), knee_range: Any = None,
            max_speed: float | None = None) -> Model:
    """The issue's 3D monoped drop test: trunk 5 kg × 0.4 m along +x (radius 0.4 m, the seed
    library's), thigh 0.6 kg and shank 0.4 kg × 0.25 m (radius 0.01 m), Hooke's hip at the
    trunk's middle, revolute knee about y, foot at the shank's tip with μ = 1; 30 nodes over
    0.7 s with steps free in 0.8–1.2 h; at rest 1 m up with base yaw 0.2; final base z ≥ 0.2,
    thigh world pitch ≥ 0.01, shank world pitch ≤ −0.01; effort weight 0, penalty weight 1000.
    Torque limits ±2 body weights × 0.25 m."""
    limit = 2 * 5.0 * G0 * 0.25
    bodies = (rod("body", 5.0, 0.4, 0.4, along_x=True), rod("thigh", 0.6, 0.25), rod("shank", 0.4, 0.25))
    joints = (
        Joint("base", "floating", WORLD, "body", (0, 0, 0), (0, 0, 0), False, None, None, dimension=3),
        Joint("hip", "hooke", "body", "thigh", (0.2, 0, 0), (0, 0, 0), True, limit, None, max_speed,
              base_range=hip_range, dimension=3),
        Joint("knee", "revolute", "thigh", "shank", (0, 0, -0.25), (0, 0, 0), True, limit, knee_range,
              max_speed, dimension=3),
    )
    start = State((0.0, 0.0, 1.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0), (0.0,) * 9)
    task = Task(30, 0.7 / 29, start, free_state(9), effort_weight=0.0, time_scaling=(0.8, 1.2),
                penalty_weight=1000.0, final_joint_bounds=(("base.z", 0.2, INF),),
                final_body_bounds=(("thigh", "pitch", 0.01, INF), ("shank", "pitch", -INF, -0.01)))
    return Model("monoped3d", 3, formulation, G0, bodies, joints, task,
                 (Contact("foot", "shank", (0.0, 0.0, -0.25), 1.0),))


def one_joint(kind: str) -> Model:
    """A floating trunk with one child on a joint of type ``kind`` (no contacts)."""
    bodies = (rod("body", 2.0, 0.3, 0.05, along_x=True), rod("leg", 0.5, 0.3))
    joints = (Joint("base", "floating", WORLD, "body", (0, 0, 0), (0, 0, 0), False, None, None, dimension=3),
              Joint("j", kind, "body", "leg", (0.15, 0, 0), (0, 0, 0), kind != "ball", 10.0, None, dimension=3))
    n = 6 + joints[1].dofs
    return Model("one", 3, "absolute", G0, bodies, joints, Task(5, 0.05, free_state(n), free_state(n)))


# ------------------------------------------------------------------------------------- counts

@pytest.mark.parametrize("kind, extra, rows", [("revolute", 8, 2), ("hooke", 4, 1), ("ball", 0, 0)])
def test_each_joint_adds_its_absolute_variables_and_constraint_rows(kind: str, extra: int, rows: int) -> None:
    absolute, relative = transcribe(one_joint(kind), "absolute"), transcribe(one_joint(kind), "relative")
    assert absolute.nz - relative.nz == extra
    assert absolute.node_block("Tc").size == rows and relative.node_block("Tc").size == 0
    blocks = {c.name: c for c in absolute.constraints}
    assert (blocks["joint_constraint"].rows if rows else 0) == rows
    assert ("joint_constraint" in blocks) == bool(rows)
    assert "joint_constraint" not in {c.name for c in relative.constraints}


def test_monoped_sizes_from_the_model() -> None:
    """Relative q: 6 base + 2 hip + 1 knee = 9; absolute: 6 + 3 + 3 = 12, nc = 1 + 2 = 3.
    Per node: 3·nq + nu (3) + nc + s (1) + 13 contact variables (f_n, 8 friction, slip, 3
    penalties). The contact block has K + 4 = 12 rows."""
    for formulation, nq, nc in (("absolute", 12, 3), ("relative", 9, 0)):
        problem = transcribe(monoped(formulation))
        assert problem.nz == 3 * nq + 3 + nc + 1 + 13
        blocks = {c.name: c for c in problem.constraints}
        assert blocks["contact"].rows == 8 + 4
        assert blocks["dynamics"].rows == nq and blocks["defect"].rows == 2 * nq
        # base.z and two world pitches; relative adds the thigh's and shank's sine of world roll
        rows = 3 if formulation == "absolute" else 5
        assert blocks["final_bounds"].rows == rows and blocks["final_bounds"].first == 29
        assert ("joint_constraint" in blocks) == bool(nc)
    assert transcribe(monoped("absolute")).nz - transcribe(monoped("relative")).nz == 4 + 8


# ------------------------------------------------------------------------------ names, bounds

def test_constraint_torques_are_named_and_bounded_by_the_documented_rule() -> None:
    """|T_c| ≤ 2 × model weight × the child's subtree length: hip 2·(6 kg·9.81)·(0.25 + 0.25),
    knee 2·(6·9.81)·0.25, N·m; finite and non-zero."""
    problem = transcribe(monoped("absolute"))
    tc = problem.node_block("Tc")
    assert tc.names == ("hip.0", "knee.0", "knee.1")
    weight = 6.0 * G0
    expected = [2 * weight * 0.5, 2 * weight * 0.25, 2 * weight * 0.25]
    np.testing.assert_allclose(problem.upper[tc.slice], expected, rtol=1e-14)
    np.testing.assert_allclose(problem.lower[tc.slice], [-e for e in expected], rtol=1e-14)


def test_inputs_are_per_coordinate_with_their_limits() -> None:
    limit = 2 * 5.0 * G0 * 0.25
    for formulation in ("absolute", "relative"):
        problem = transcribe(monoped(formulation, max_speed=20.0))
        u = problem.node_block("u")
        assert u.names == ("hip.roll", "hip.pitch", "knee")
        np.testing.assert_allclose(problem.upper[u.slice], [limit] * 3)
        speed = next(c for c in problem.constraints if c.name == "torque_speed")
        assert speed.row_names == ("hip.roll.upper", "hip.roll.lower", "hip.pitch.upper", "hip.pitch.lower",
                                   "knee.upper", "knee.lower")


def joint_posture(model: Model, formulation: str, joints: list[float], rates: list[float] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) of the formulation for joint coordinates (and rates)."""
    rates = rates if rates is not None else [0.0] * len(joints)
    q, v = q_of_joints(model, formulation)(joints, rates)
    return np.array(q).ravel(), np.array(v).ravel()


def node_vector(problem: Problem, q: np.ndarray, v: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
    z = np.zeros(problem.nz)
    z[problem.node_block("q").slice], z[problem.node_block("v").slice] = q, v
    if u is not None:
        z[problem.node_block("u").slice] = u
    return z


def block_at(problem: Problem, name: str, z: np.ndarray) -> np.ndarray:
    block = next(c for c in problem.constraints if c.name == name)
    return np.array(block.kernel(z, problem.param_defaults())).ravel()


JOINTS = [0.1, -0.05, 0.9, 0.2, 0.0, 0.0, 0.25, 0.3, 0.4]
"""Base x, y, z, yaw 0.2, roll 0, pitch 0; hip roll 0.25, hip pitch 0.3; knee 0.4."""


def test_range_of_motion_is_rows_in_absolute_and_bounds_in_relative() -> None:
    hip = ((-0.5, 0.5), (-math.pi / 2, math.pi / 2))
    absolute = transcribe(monoped("absolute", hip_range=hip, knee_range=(0.0, math.pi)))
    relative = transcribe(monoped("relative", hip_range=hip, knee_range=(0.0, math.pi)))
    rows = next(c for c in absolute.constraints if c.name == "range_of_motion")
    assert rows.row_names == ("hip.roll", "hip.pitch", "knee")
    assert rows.lower == (-0.5, -math.pi / 2, 0.0) and rows.upper == (0.5, math.pi / 2, math.pi)
    q, v = joint_posture(absolute.model, "absolute", JOINTS)
    np.testing.assert_allclose(block_at(absolute, "range_of_motion", node_vector(absolute, q, v)),
                               JOINTS[6:], atol=1e-12)
    assert "range_of_motion" not in {c.name for c in relative.constraints}
    qb = relative.node_block("q")
    lower, upper = np.array(relative.lower[qb.slice]), np.array(relative.upper[qb.slice])
    np.testing.assert_array_equal(lower[6:], [-0.5, -math.pi / 2, 0.0])
    np.testing.assert_array_equal(upper[6:], [0.5, math.pi / 2, math.pi])
    # the base is free but for its roll, bounded by the default roll limit (tests/test_roll_limit.py)
    np.testing.assert_array_equal(lower[:6], [-math.inf] * 4 + [-1.3, -math.inf])


def test_torque_speed_rows_use_each_coordinates_rate() -> None:
    """τ(1 − ω/ω_max) − u and u + τ(1 + ω/ω_max) with ω the joint rate, in both formulations."""
    rates = [0.0] * 6 + [1.5, -2.0, 3.0]
    tau = 2 * 5.0 * G0 * 0.25
    u = np.array([1.0, -2.0, 3.0])
    expected = []
    for ui, w in zip(u, rates[6:]):
        expected += [tau * (1 - w / 20.0) - ui, ui + tau * (1 + w / 20.0)]
    for formulation in ("absolute", "relative"):
        problem = transcribe(monoped(formulation, max_speed=20.0))
        q, v = joint_posture(problem.model, formulation, JOINTS, rates)
        np.testing.assert_allclose(block_at(problem, "torque_speed", node_vector(problem, q, v, u)),
                                   expected, atol=1e-10)


def test_final_bounds_read_joint_coordinates_and_world_angles() -> None:
    """With base yaw 0.2 and no roll, the thigh's world rotation is Rz(0.2)·Rx(0.25)·Ry(0.3)
    (ZXY: yaw 0.2, roll 0.25, pitch 0.3) and the shank's Rz(0.2)·Rx(0.25)·Ry(0.3 + 0.4)."""
    for formulation in ("absolute", "relative"):
        problem = transcribe(monoped(formulation))
        block = next(c for c in problem.constraints if c.name == "final_bounds")
        rolls = ("thigh.sin_roll", "shank.sin_roll") if formulation == "relative" else ()
        s = math.sin(1.3)
        assert block.row_names == ("q.base.z", "thigh.pitch", "shank.pitch", *rolls)
        assert block.lower == (0.2, 0.01, -INF, *(-s for _ in rolls))
        assert block.upper == (INF, INF, -0.01, *(s for _ in rolls))
        q, v = joint_posture(problem.model, formulation, JOINTS)
        np.testing.assert_allclose(block_at(problem, "final_bounds", node_vector(problem, q, v)),
                                   [0.9, 0.3, 0.7, *(math.sin(0.25) for _ in rolls)], atol=1e-12)


def test_planar_final_bounds_and_no_block_without_them() -> None:
    model = chain_model(2)
    assert "final_bounds" not in {c.name for c in transcribe(model).constraints}
    body = model.bodies[1].name
    task = dataclasses.replace(model.task, final_body_bounds=((body, "pitch", 0.1, 0.5),),
                               final_joint_bounds=((model.coordinate_names[0], -1.0, 1.0),))
    for formulation in ("absolute", "relative"):
        problem = transcribe(dataclasses.replace(model, task=task), formulation)
        block = next(c for c in problem.constraints if c.name == "final_bounds")
        assert block.row_names == (f"q.{model.coordinate_names[0]}", f"{body}.pitch")
        q, v = joint_posture(model, formulation, [0.3, 0.4])
        np.testing.assert_allclose(block_at(problem, "final_bounds", node_vector(problem, q, v)), [0.3, 0.7],
                                   atol=1e-14)


def test_joint_constraint_rows_vanish_on_mapped_postures_and_not_elsewhere() -> None:
    problem = transcribe(monoped("absolute"))
    q, v = joint_posture(problem.model, "absolute", JOINTS)
    assert np.abs(block_at(problem, "joint_constraint", node_vector(problem, q, v))).max() < 1e-14
    q[9] += 0.1  # the shank's yaw, away from the thigh's: the knee's rows see it
    assert np.abs(block_at(problem, "joint_constraint", node_vector(problem, q, v))).max() > 1e-3


# ------------------------------------------------------------------------------ singularity

class FakeResult(SimpleNamespace):
    def __getitem__(self, name: str) -> np.ndarray:
        return self.blocks[name]


def test_singularity_warning_names_the_body_and_node() -> None:
    q = np.zeros((4, 6))
    q[2, 1] = math.pi / 2 - 0.02                 # body.roll near +π/2 at node 2
    q[3, 4] = 1.0                                 # hip.roll (a Hooke's joint): no Euler triple
    res = FakeResult(layout={"coordinates": ["body.yaw", "body.roll", "body.pitch", "x", "hip.roll", "hip.pitch"]},
                     blocks={"q": q})
    assert consistency.euler_rolls(res.layout) == {"body": 1}
    lines = consistency.singularity_warnings(res)
    assert len(lines) == 1 and lines[0].startswith("body: roll") and "node 2" in lines[0]
    q[2, 1] = 1.0
    assert consistency.singularity_warnings(res) == []
    assert consistency.euler_rolls({"coordinates": ["base.x", "base.z", "base.pitch", "hip"]}) == {}


# ------------------------------------------------------------------------------ drop test

NLP_OPTIONS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.max_iter": 3000}


def straight_guess(problem: Problem) -> np.ndarray:
    """The task's start posture at every node (the final state is free), at rest, s = 1."""
    joints = [0.0 if value is None else value for value in problem.model.task.initial.q]
    q, _ = joint_posture(problem.model, problem.formulation, joints)
    nodes = np.zeros((problem.N, problem.nz))
    nodes[:, problem.node_block("q").slice] = q
    nodes[:, problem.node_block("s").slice] = 1.0
    return nodes.ravel()


@pytest.fixture(scope="module")
def drop() -> dict[str, dict[str, Any]]:
    """Both formulations of the drop test solved by nlpsol from the rest posture."""
    out = {}
    for formulation in ("absolute", "relative"):
        problem = transcribe(monoped(formulation))
        x, p, f, g = problem.flat_nlp()
        nlp = ca.nlpsol(f"drop_{formulation}", "ipopt", {"x": x, "p": p, "f": f, "g": g}, NLP_OPTIONS)
        lbx, ubx, lbg, ubg = problem.bounds()
        sol = nlp(x0=straight_guess(problem), p=problem.param_defaults(), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        out[formulation] = {"problem": problem, "status": nlp.stats()["return_status"],
                            "iterations": nlp.stats()["iter_count"], "f": float(sol["f"]),
                            "x": np.array(sol["x"]).ravel(), "g": np.array(sol["g"]).ravel(),
                            "lam_g": np.array(sol["lam_g"]).ravel(), "lam_x": np.array(sol["lam_x"]).ravel()}
    return out


def nodes_of(run: dict[str, Any], name: str) -> np.ndarray:
    problem = run["problem"]
    return run["x"].reshape(problem.N, problem.nz)[:, problem.node_block(name).slice]


def rows_of(run: dict[str, Any], block: str, row: str) -> np.ndarray:
    c = next(c for c in run["problem"].constraints if c.name == block)
    values = run["g"][c.offset:c.offset + c.count * c.rows].reshape(c.count, c.rows)
    return values[:, c.row_names.index(row)]


@pytest.mark.slow
@pytest.mark.solve
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_drop_test_converges_and_is_physical(drop: dict[str, dict[str, Any]], formulation: str) -> None:
    run = drop[formulation]
    assert run["status"] == "Solve_Succeeded"
    height = rows_of(run, "contact", "foot.height")
    assert height.min() > -1e-7                                  # never below the ground
    f_n = nodes_of(run, "f_n")[:, 0]
    assert np.max(f_n[height > 1e-4], initial=0.0) < 1e-3      # no force (in body weights) in the air
    assert np.max(f_n * height) < 1e-5
    final = run["g"][next(c for c in run["problem"].constraints if c.name == "final_bounds").offset:][:3]
    assert final[0] >= 0.2 - 1e-7 and final[1] >= 0.01 - 1e-7 and final[2] <= -0.01 + 1e-7


@pytest.mark.solve
def test_drop_test_joint_constraints_hold_at_every_node(drop: dict[str, dict[str, Any]]) -> None:
    """Absolute: from the solved world angles alone, the hip's trunk x axis stays ⟂ the thigh's
    y axis (Hooke's) and the knee's thigh y axis stays ⟂ the shank's x and z axes (rotary)."""
    q = nodes_of(drop["absolute"], "q")
    for row in q:
        body, thigh, shank = (zxy(*row[i:i + 3]) for i in (3, 6, 9))
        residuals = [body[:, 0] @ thigh[:, 1], thigh[:, 1] @ shank[:, 0], thigh[:, 1] @ shank[:, 2]]
        assert max(map(abs, residuals)) <= 1e-8
    assert np.abs(rows_of(drop["absolute"], "joint_constraint", "knee.1")).max() <= 1e-8


@pytest.mark.solve
def test_drop_test_objectives_agree(drop: dict[str, dict[str, Any]]) -> None:
    """The drop test's optimum is a landing without contact penalty: objective 0 up to Ipopt's
    bound relaxation of the penalty variables (about 1e-8 per penalty × 1000 × 30 nodes), in
    both formulations, even where they land in different postures (local optima differ)."""
    objectives = [drop[f]["f"] for f in ("absolute", "relative")]
    assert all(abs(f) < 1e-3 for f in objectives)
    assert abs(objectives[0] - objectives[1]) < 1e-5


# ------------------------------------------------------------------------------ generated C

SWING_FINAL = (0.3, 0.6, 0.5)
"""Hip roll, hip pitch, knee at the last node of the swing."""


def swing(formulation: str) -> Model:
    """A fixed-base spatial leg: Hooke's hip on the world, revolute knee, 1 kg × 0.5 m links,
    ±25 N·m; from hanging at rest to SWING_FINAL at rest in 11 steps of 0.05 s, effort only."""
    bodies = (rod("thigh", 1.0, 0.5, 0.02), rod("shank", 1.0, 0.5, 0.02))
    joints = (Joint("hip", "hooke", WORLD, "thigh", (0, 0, 0), (0, 0, 0), True, 25.0, None, dimension=3),
              Joint("knee", "revolute", "thigh", "shank", (0, 0, -0.5), (0, 0, 0), True, 25.0, None, dimension=3))
    task = Task(12, 0.05, State((0.0,) * 3, (0.0,) * 3), State(SWING_FINAL, (0.0,) * 3))
    return Model("swing3d", 3, formulation, G0, bodies, joints, task)


CASADI_TIGHT = {"ipopt.tol": 1e-10, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}


@pytest.fixture(scope="module")
def swing_solvers(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from absgen.build.pipeline import build
    from absgen.runtime import load

    out = tmp_path_factory.mktemp("swing3d")
    folders = {f: build(swing(f), formulation=f, out=out, name=f"swing3d_{f}").path for f in ("absolute", "relative")}
    return {f: SimpleNamespace(folder=path, solver=load(path)) for f, path in folders.items()}


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_generated_swing_reaches_nlpsols_optimum(swing_solvers: dict[str, Any], formulation: str) -> None:
    solver = swing_solvers[formulation].solver
    problem = transcribe(swing(formulation))
    x, p, f, g = problem.flat_nlp()
    nlp = ca.nlpsol(f"swing_{formulation}", "ipopt", {"x": x, "p": p, "f": f, "g": g}, CASADI_TIGHT)
    x0 = solver.initial_guess()
    lbx, ubx, lbg, ubg = problem.bounds()
    sol = nlp(x0=x0, p=problem.param_defaults(), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    assert nlp.stats()["return_status"] == "Solve_Succeeded"
    # nlpsol's options (Ipopt's monotone barrier), not the runtime's SPATIAL_OPTIONS: node 0's
    # a and Tc are not unique, so the same path is what gives the same x there
    res = solver.solve(options={"tol": 1e-10, "mu_strategy": "monotone"})
    assert res.success
    assert abs(res.objective - float(sol["f"])) <= 1e-8 * max(1.0, abs(float(sol["f"])))
    np.testing.assert_allclose(res.x, np.array(sol["x"]).ravel(), atol=1e-6)
    np.testing.assert_allclose(res.joint_angles[-1], SWING_FINAL, atol=1e-9)


@pytest.mark.compile
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_spatial_initial_guess_is_the_joint_space_line_on_the_constraints(
        swing_solvers: dict[str, Any], formulation: str) -> None:
    """Python's and C's straight-line guesses agree; every node's joint coordinates are the
    straight line from rest to SWING_FINAL, and (absolute) every node satisfies φ(q) = 0."""
    from test_capi_guess import Raw

    raw = Raw(swing_solvers[formulation].folder)
    solver = raw.solver
    guess = solver.initial_guess()
    np.testing.assert_allclose(raw.c_guess(), guess, rtol=0, atol=1e-12)
    problem = transcribe(swing(formulation))
    nodes = guess.reshape(problem.N, problem.nz)
    line = np.linspace(np.zeros(3), SWING_FINAL, problem.N)
    np.testing.assert_allclose(solver.joints_of_q(nodes[:, problem.node_block("q").slice]), line, atol=1e-12)
    if formulation == "absolute":
        for z in nodes:
            assert np.abs(block_at(problem, "joint_constraint", z)).max() < 1e-14


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_generated_monoped_is_nlpsols_nlp(drop: dict[str, dict[str, Any]], tmp_path: Path) -> None:
    """The built absolute drop test: its compiled f, g, constraint Jacobian and Lagrangian
    Hessian equal CasADi's flat NLP (the one nlpsol solved) near nlpsol's optimum, and nlpsol's
    optimum is feasible for the compiled solver's bounds.

    Why not the same path or optimum: the drop test's optimum is far from isolated (every landing
    without contact penalty has objective 0, effort weight 0), and its complementarity rows are
    degenerate, so Ipopt's path follows rounding: nlpsol alone took 349, 510 and 1215 iterations
    on identical input on this machine, and a warm start at its own optimum wanders too. The
    exact comparison of optima is made on the smooth spatial swing above."""
    from absgen.build.pipeline import build
    from absgen.runtime import load

    run = drop["absolute"]
    problem = run["problem"]
    solver = load(build(problem.model, formulation="absolute", out=tmp_path, name="monoped3d_absolute").path)
    x, p, f, g = problem.flat_nlp()
    lam = ca.SX.sym("lam", problem.n_g)
    oracle = ca.Function("oracle", [x, p, lam], [f, g, ca.jacobian(g, x), ca.tril(ca.hessian(f + ca.dot(lam, g), x)[0])])
    rng = np.random.default_rng(3)
    point = run["x"] + rng.normal(0.0, 0.05, problem.n_x)
    multipliers = rng.normal(0.0, 1.0, problem.n_g)
    fo, go, jo, ho = (np.array(ca.DM(v).full()) for v in oracle(point, problem.param_defaults(), multipliers))
    fc, gc = solver.evaluate(point)
    assert abs(fc - fo.item()) <= 1e-12 * max(1.0, abs(fo.item()))
    np.testing.assert_allclose(gc, go.ravel(), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(dense(*solver.jacobian(point), (problem.n_g, problem.n_x)), jo, rtol=1e-9, atol=1e-9)
    hess = dense(*solver.hessian(point, multipliers), (problem.n_x, problem.n_x))
    np.testing.assert_allclose(np.tril(hess), ho, rtol=1e-8, atol=1e-8)
    lbx, ubx = solver.default_bounds()
    assert np.all(run["x"] >= lbx - 1e-8) and np.all(run["x"] <= ubx + 1e-8)
    _, g_opt = solver.evaluate(run["x"])
    _, _, lbg, ubg = problem.bounds()
    assert np.all(g_opt >= lbg - 1e-7) and np.all(g_opt <= ubg + 1e-7)


@pytest.mark.compile
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_spatial_kinematics_are_the_body_points(swing_solvers: dict[str, Any], formulation: str) -> None:
    """The compiled kinematics of a spatial model write (x, y, z) per point (POINT_DIM 3), equal
    to the dynamics' body_points at the guess's postures (a 2-column read would overrun the
    buffer and scramble the points)."""
    solver = swing_solvers[formulation].solver
    problem = transcribe(swing(formulation))
    q = solver.initial_guess().reshape(problem.N, problem.nz)[:, problem.node_block("q").slice]
    points = solver.kinematics(q)
    assert solver.layout["dimension"] == 3 and points.shape == (problem.N, 2 * len(problem.model.bodies), 3)
    body_points = problem.dynamics.body_points()
    for k in (0, problem.N // 2, problem.N - 1):
        np.testing.assert_allclose(points[k], np.array(body_points(q[k])).T, atol=1e-12)
