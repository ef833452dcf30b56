"""The spatial monoped's drop test (examples/monoped3d.yaml, its own 30 nodes), solved in both
formulations, against checks written here rather than taken from the code under test.

- Joint constraints from axis dot products of rotation matrices built in this file (ZXY Euler
  angles; Hooke's hip: body x̂ ⟂ thigh ŷ; knee about −y: thigh x̂, ẑ ⟂ shank ŷ), at every node.
- The foot (hip + R_thigh·(0, 0, −l) + R_shank·(0, 0, −l), this file's kinematics) never below
  the ground; no normal force on a foot in the air (the consistency report, and the contact
  rows read by name); the final bounds (trunk ≥ 0.2 m up, thigh world pitch ≥ 0.01, shank world
  pitch ≤ −0.01, world pitch taken from this file's rotation matrices).
- Re-simulation: RK4 of ``Dynamics.functions()['forward']`` under the optimised torques (held
  piecewise constant, backward Euler's u_k acting over (k − 1, k]) over the first intervals,
  which are in flight (the contact forces there are checked to be zero), traces the optimum's
  body points to within RESIM_TOL.
- The generated solver (absolute; compiling the relative one takes 2–4 minutes here, so the
  benchmark covers it) converges from its default start with its default options in far fewer
  iterations (about 110) than the monotone barrier's Restoration_Failed after 442.
- A 2D model written as a 3D model (examples/pendulum2.yaml's double pendulum, 12 nodes,
  revolute joints about +y): the same objective (1e-6), joint angles and torques (1e-5) in
  each formulation.

All optima come from CasADi's own nlpsol on ``Problem.flat_nlp`` (no compiler), with the
generated solver's spatial defaults for this penalty-only task (adaptive barrier, the Hessian
floor of PENALTY_ONLY_OPTIONS), wrapped in a Result with the problem's
own layout so that the consistency report reads rows by name exactly as for a generated
solver's result. About 40 s for the two solves, plus one absolute build (15–45 s).
"""

from __future__ import annotations

import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from helpers import X, Y, rodrigues, world_pitch, zxy

from absgen.build.pipeline import build
from absgen.analysis.consistency import consistency, contact_rows, rows
from absgen.nlp.kernels import joint_map_functions, kernel_functions
from absgen.nlp.layout import layout_of
from absgen.model import load_model
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe
from absgen.runtime import SPATIAL_OPTIONS, Result, load
from absgen.runtime.options import PENALTY_ONLY_OPTIONS

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "monoped3d.yaml"
LEG = 0.25
"""Thigh and shank length of examples/monoped3d.yaml, m."""
AXIS_TOL = 1e-7
FORCE_TOL = 1e-4
"""N: a normal force this small on a foot in the air is numerical noise of the penalty."""
RESIM_TOL = 0.03
"""m over RESIM_INTERVALS intervals: backward Euler's own error in a free fall is g h² k / 2
(0.014 m at k = 5, h = 0.7/29 s), so RK4 of the continuous dynamics differs by about that:
measured 0.012 m (absolute) and 0.014 m (relative) at k = 5, growing about linearly in k."""
RESIM_INTERVALS = 5


def rotations(q: np.ndarray, formulation: str) -> dict[str, np.ndarray]:
    """World rotations of body, thigh, shank at one node, from this file's rules."""
    if formulation == "absolute":
        return {b: zxy(*q[3 + 3 * i:6 + 3 * i]) for i, b in enumerate(("body", "thigh", "shank"))}
    body = zxy(*q[3:6])
    thigh = body @ rodrigues(X, q[6]) @ rodrigues(Y, q[7])   # Hooke's: roll about the body's x, then the turned y
    shank = thigh @ rodrigues(Y, -q[8])                      # knee about −y
    return {"body": body, "thigh": thigh, "shank": shank}


def foot(q: np.ndarray, R: dict[str, np.ndarray]) -> np.ndarray:
    """World foot position: the hip at the trunk's COM (q[0:3]), two links of LEG along −z."""
    down = np.array([0.0, 0.0, -LEG])
    return q[:3] + R["thigh"] @ down + R["shank"] @ down


def nlpsol_result(problem: Problem) -> Result:
    """Solve ``problem`` from the straight line (this file's: joint coordinates held at q_init)
    with CasADi's nlpsol and wrap the optimum in a Result on the problem's own layout."""
    model = problem.model
    x, p, f, g = problem.flat_nlp()
    q0 = np.array(model.task.initial.q, dtype=float)
    z = np.zeros(problem.nz)
    z[problem.node_block("q").slice] = np.asarray(joint_map_functions(problem)["q_of_joints"](q0, 0 * q0)[0]).ravel()
    z[problem.node_block("s").slice] = 1.0
    lbx, ubx, lbg, ubg = problem.bounds()
    params = problem.param_defaults()
    options = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.max_iter": 1000,
               **{f"ipopt.{k}": v for k, v in {**SPATIAL_OPTIONS, **PENALTY_ONLY_OPTIONS}.items()}}
    solver = ca.nlpsol("drop", "ipopt", {"x": x, "p": p, "f": f, "g": g}, options)
    t0 = time.perf_counter()
    sol = solver(x0=np.tile(z, problem.N), p=params, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    elapsed = time.perf_counter() - t0
    stats = solver.stats()
    xs, gs = np.asarray(sol["x"]).ravel(), np.asarray(sol["g"]).ravel()
    violation = max(np.max(np.maximum(lbx - xs, 0)), np.max(np.maximum(xs - ubx, 0)),
                    np.max(np.maximum(lbg - gs, 0)), np.max(np.maximum(gs - ubg, 0)))
    status = stats["return_status"]
    return Result(layout=layout_of(problem, kernel_functions(problem)), x=xs, g=gs,
                  lam_g=np.asarray(sol["lam_g"]).ravel(), lam_x=np.asarray(sol["lam_x"]).ravel(), params=params,
                  status=0 if status == "Solve_Succeeded" else 1 if status == "Solved_To_Acceptable_Level" else -1,
                  status_name=status, iterations=int(stats["iter_count"]), objective=float(sol["f"]),
                  constr_viol=float(violation), dual_inf=float("nan"), solve_time=elapsed, eval_time=0.0)


@pytest.fixture(scope="module")
def drops() -> dict[str, tuple[Problem, Result]]:
    """The drop test transcribed and solved once per formulation."""
    model = load_model(EXAMPLE)
    out = {}
    for form in ("absolute", "relative"):
        problem = transcribe(model, form)
        out[form] = (problem, nlpsol_result(problem))
    return out


FORMULATIONS = ("absolute", "relative")


@pytest.mark.slow
@pytest.mark.parametrize("form", FORMULATIONS)
def test_drop_solves(drops: dict, form: str) -> None:
    _, res = drops[form]
    assert res.success, res.status_name
    assert res.constr_viol < 1e-6


@pytest.mark.parametrize("form", FORMULATIONS)
def test_joint_axes_hold_at_every_node(drops: dict, form: str) -> None:
    _, res = drops[form]
    for q in res["q"]:
        R = rotations(q, form)
        hip = R["body"][:, 0] @ R["thigh"][:, 1]
        knee = (R["thigh"][:, 0] @ R["shank"][:, 1], R["thigh"][:, 2] @ R["shank"][:, 1])
        assert abs(hip) < AXIS_TOL and max(map(abs, knee)) < AXIS_TOL, (hip, knee)


@pytest.mark.parametrize("form", FORMULATIONS)
def test_foot_above_ground_and_no_force_in_the_air(drops: dict, form: str) -> None:
    _, res = drops[form]
    heights = np.array([foot(q, rotations(q, form))[2] for q in res["q"]])
    assert heights.min() > -1e-6
    np.testing.assert_allclose(contact_rows(res, "contact", "height")[:, 0], heights, atol=1e-9)
    airborne = heights > 1e-3
    assert airborne.any() and (~airborne).any()   # it falls, then lands
    weight = 6.0 * 9.81                       # f_n is in model weights (6 kg × g₀)
    force = res["f_n"][:, 0] * weight
    assert np.max(force[airborne]) < FORCE_TOL * weight
    report = consistency(res, tol=1e-3)
    assert report["max_force_off_ground"] < FORCE_TOL * weight
    assert report["min_height"] > -1e-6
    assert report["max_joint_constraint_residual"] is None or report["max_joint_constraint_residual"] < AXIS_TOL


@pytest.mark.parametrize("form", FORMULATIONS)
def test_final_bounds_met(drops: dict, form: str) -> None:
    _, res = drops[form]
    q = res["q"][-1]
    R = rotations(q, form)
    assert q[2] >= 0.2 - 1e-6
    assert world_pitch(R["thigh"]) >= 0.01 - 1e-6
    assert world_pitch(R["shank"]) <= -0.01 + 1e-6
    named = rows(res, "final_bounds", ["q.base.z", "thigh.pitch", "shank.pitch"])[0]
    np.testing.assert_allclose(named, [q[2], world_pitch(R["thigh"]), world_pitch(R["shank"])], atol=1e-8)


@pytest.mark.parametrize("form", FORMULATIONS)
def test_optimum_resimulates(drops: dict, form: str) -> None:
    problem, res = drops[form]
    dyn = problem.dynamics
    forward, points = dyn.functions()["forward"], dyn.body_points()
    h = res.params[0] * res["s"][:, 0]
    assert np.max(np.abs(res["f_n"][:RESIM_INTERVALS + 1])) < 1e-6   # in flight: no contact force
    q, v = res["q"][0].copy(), res["v"][0].copy()

    def rate(q_: np.ndarray, v_: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return v_, np.asarray(forward(q_, v_, u)).ravel()

    for k in range(1, RESIM_INTERVALS + 1):
        u, dt = res["u"][k], h[k]
        k1 = rate(q, v, u)
        k2 = rate(q + dt / 2 * k1[0], v + dt / 2 * k1[1], u)
        k3 = rate(q + dt / 2 * k2[0], v + dt / 2 * k2[1], u)
        k4 = rate(q + dt * k3[0], v + dt * k3[1], u)
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v = v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        gap = np.max(np.abs(np.asarray(points(q)) - np.asarray(points(res["q"][k]))))
        assert gap < RESIM_TOL, (k, gap)


@pytest.mark.slow
def test_generated_solver_converges_from_its_default_start(tmp_path: Path) -> None:
    """The compiled absolute drop test, default start and options: with Ipopt's monotone
    barrier (the default before SPATIAL_OPTIONS) it ends in Restoration_Failed after 442
    iterations; with the adaptive one it converges in about 110."""
    solver = load(build(EXAMPLE, formulation="absolute", out=tmp_path, name="drop_absolute").path)
    res = solver.solve()
    assert res.success, res.status_name
    assert res.iterations < 400
    report = consistency(res, tol=1e-3)
    assert report["max_force_off_ground"] < FORCE_TOL * 6.0 * 9.81
    assert report["max_joint_constraint_residual"] < AXIS_TOL


# ------------------------------------------------ a 2D model written as a 3D model (axes along y)

PENDULUM_2D = """
name: swing2
dimension: 2
formulation: relative
bodies:
  upper: {mass: 1.0, length: 0.5, com: [0, -0.25], inertia: 0.0208333}
  lower: {mass: 1.0, length: 0.5}
joints:
  shoulder: {parent: world, child: upper, parent_point: [0, 0], torque_limit: 20}
  elbow: {parent: upper, child: lower, torque_limit: 10, range: [-3.0, 3.0]}
task:
  nodes: 12
  time_step: 0.15
  initial: {q: [0, 0], v: [0, 0]}
  final: {q: [3.141592653589793, 0]}
  objective: {effort: 1.0}
"""
"""examples/pendulum2.yaml's double pendulum swing-up on 12 nodes (for speed)."""

PENDULUM_3D = """
name: swing3
dimension: 3
formulation: relative
bodies:
  upper: {mass: 1.0, length: 0.5, com: [0, 0, -0.25], inertia: [0.0208333, 0.0208333, 0.001]}
  lower: {mass: 1.0, length: 0.5, inertia: [0.0208333333333333, 0.0208333333333333, 0.001]}
joints:
  shoulder: {type: revolute, axis: [0, 1, 0], parent: world, child: upper, parent_point: [0, 0, 0], torque_limit: 20}
  elbow: {type: revolute, axis: [0, 1, 0], parent: upper, child: lower, torque_limit: 10, range: [-3.0, 3.0]}
task:
  nodes: 12
  time_step: 0.15
  initial: {q: [0, 0], v: [0, 0]}
  final: {q: [3.141592653589793, 0]}
  objective: {effort: 1.0}
"""
"""The same in space: revolute joints about +y (a positive angle turns +z towards +x, as in the
plane), Iyy as the 2D inertia (0.5²/12; the default rod's for the lower link), Ixx and Izz
arbitrary (a planar motion never excites them)."""


def swing(text: str, form: str) -> tuple[Result, np.ndarray]:
    """The optimum of ``text`` in ``form`` and its joint angles (N × 2)."""
    from absgen.model import parse_model
    problem = transcribe(parse_model(text), form)
    res = nlpsol_plain(problem)
    joints = joint_map_functions(problem)["joints_of_q"]
    return res, np.array([np.asarray(joints(q, 0 * q)[0]).ravel() for q in res["q"]])


def nlpsol_plain(problem: Problem) -> Result:
    """nlpsol from the straight line in joint space (every node mapped), Ipopt's defaults."""
    task = problem.model.task
    q0, q1 = np.array(task.initial.q, float), np.array(task.final.q, float)
    qmap = joint_map_functions(problem)["q_of_joints"]
    z = np.zeros((problem.N, problem.nz))
    rate = (q1 - q0) / (task.time_step * (problem.N - 1))
    for k, j in enumerate(np.linspace(q0, q1, problem.N)):
        q, v = qmap(j, rate)
        z[k, problem.node_block("q").slice] = np.asarray(q).ravel()
        z[k, problem.node_block("v").slice] = np.asarray(v).ravel()
    x, p, f, g = problem.flat_nlp()
    lbx, ubx, lbg, ubg = problem.bounds()
    solver = ca.nlpsol("swing", "ipopt", {"x": x, "p": p, "f": f, "g": g},
                       {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-10})
    sol = solver(x0=z.ravel(), p=problem.param_defaults(), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    status = solver.stats()["return_status"]
    return Result(layout=layout_of(problem, kernel_functions(problem)), x=np.asarray(sol["x"]).ravel(),
                  g=np.asarray(sol["g"]).ravel(), lam_g=np.asarray(sol["lam_g"]).ravel(),
                  lam_x=np.asarray(sol["lam_x"]).ravel(), params=problem.param_defaults(),
                  status=0 if status == "Solve_Succeeded" else -1, status_name=status,
                  iterations=int(solver.stats()["iter_count"]), objective=float(sol["f"]),
                  constr_viol=0.0, dual_inf=float("nan"), solve_time=0.0, eval_time=0.0)


@pytest.mark.parametrize("form", FORMULATIONS)
def test_planar_model_written_in_3d_gives_the_same_solution(form: str) -> None:
    flat, flat_joints = swing(PENDULUM_2D, form)
    space, space_joints = swing(PENDULUM_3D, form)
    assert flat.success and space.success, (flat.status_name, space.status_name)
    assert abs(flat.objective - space.objective) <= 1e-6 * max(1.0, abs(flat.objective))
    # the spatial absolute joint angles are atan2 values in (−π, π]: the upright π may read −π
    np.testing.assert_allclose(np.angle(np.exp(1j * (space_joints - flat_joints))), 0.0, atol=1e-5)
    np.testing.assert_allclose(space["u"], flat["u"], atol=1e-5 * max(1.0, np.max(np.abs(flat["u"]))))
