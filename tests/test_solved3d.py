"""Solved spatial motions of issue 9 (the quadruped's drop test and sprint, the monoped's sprint,
both formulations each), checked against today's transcription and against this file's own
kinematics.

Solving them takes minutes to hours (docs/benchmarks.md, "Spatial quadruped"), so the solutions
are stored: ``tests/solved/<example>_<formulation>.npz``, each written by
``tests/solved/make_solved.py`` from a solve of the generated solver (its route, status,
iterations and the absgen commit are in the file's ``meta``). Nothing below trusts the solver
that produced them:

- **The NLP, evaluated by CasADi** (tests/nlp_oracle.py, each kernel block applied to its node
  windows as ``Problem.flat_nlp`` assembles them, no compiled code): x within its bounds and g
  within its bounds to FEASIBILITY_TOL; the stored objective is f(x); and the Lagrangian's
  gradient with the stored multipliers vanishes (stationarity to STATIONARITY_TOL, scaled by the
  largest multiplier), so each file is a local optimum of the problem absgen transcribes *now*.
  A change to the transcription that moves the optimum fails here: run make_solved.py again.
- **Joint constraints** of the absolute formulation from rotation matrices built here (ZXY
  Euler angles, Rodrigues rotations about each joint's axes): a rotary joint's axis is the same
  line in parent and child, a Hooke's joint's two axes stay perpendicular, at every node.
- **Feet** from this file's forward kinematics of the model's bodies, joints and contact points
  (both formulations: world angles, or joint coordinates composed down the tree): never below
  the ground, no normal force on a foot in the air (more than AIR up; the f_n block read by
  name), force × height at the relaxed complementarity's tolerance everywhere, and on the
  ground wherever it pushes.
- **The task**: a sprint's base covers the distance and ends level; a drop test's final bounds
  (base height, world pitch of each leg, signs flipped behind) hold, world pitch again from
  this file's rotations.
- **The consistency report** on a Result with the problem's own layout (rows by name) agrees:
  dynamics and joint-constraint residuals, the lowest foot and the largest force off the ground.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import rodrigues, world_pitch, zxy
from nlp_oracle import stationarity, values

from absgen.analysis.consistency import consistency
from absgen.nlp.kernels import kernel_functions
from absgen.nlp.layout import layout_of
from absgen.model import WORLD, Model, load_model
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe
from absgen.runtime import Result

ROOT = Path(__file__).resolve().parent
EXAMPLES = ROOT.parent / "examples"
SOLVED = ROOT / "solved"

CASES = [(example, form) for example in ("monoped3d_sprint", "quadruped3d", "quadruped3d_sprint")
         for form in ("absolute", "relative")]
"""Every stored solution this module expects: a missing file fails, it is not skipped."""

FEASIBILITY_TOL = 1e-6
"""Bounds and constraint rows: Ipopt stops at a violation of 1e-8 (tol) or 1e-4
(constr_viol_tol, acceptable level); the stored solutions reach below 1e-7."""
STATIONARITY_TOL = 1e-6
"""Largest |∇f + Jᵀλ − z_L + z_U| over max(1, largest |λ|, |z|): Ipopt's tol (1e-8) applies to its
scaled problem (gradient-based scaling of f and g), so the unscaled residual is looser."""
AXIS_TOL = 1e-7
HEIGHT_TOL = 1e-6
"""m: no foot may be lower than −HEIGHT_TOL."""
ON_GROUND = 1e-5
"""m: a foot that pushes (more than 1 % of the largest normal force) is within this of the
ground (the stored solutions: within 2.5e-6)."""
AIR = 1e-3
"""m: a foot this high is in the air. The contact model relaxes f_n · height ≤ π_c with the
penalty π_c (seed eq. 3.4), so a foot microns up may still carry a little force: the quadruped
sprint's absolute optimum has 0.077 body weights on a foot 2.4 µm up (product 2e-7)."""
FORCE_TOL = 1e-3
"""The largest normal force allowed on a foot in the air, in the f_n block's unit (body weights,
absgen.nlp.collocation): 1e-3 of the robot's weight; the stored solutions have at most 2e-7."""
PRODUCT_TOL = 1e-5
"""Body weights × m: the largest f_n · height at any node (the stored solutions: ≤ 4.4e-6)."""


# ------------------------------------------------------------------------ kinematics here


def zxy_angles(R: np.ndarray) -> tuple[float, float, float]:
    """(yaw, roll, pitch) of R = Rz Rx Ry away from the singularity: R[2, 1] = sin roll,
    R[0, 1] = −cos roll sin yaw, R[1, 1] = cos roll cos yaw."""
    return (float(np.arctan2(-R[0, 1], R[1, 1])), float(np.arcsin(np.clip(R[2, 1], -1, 1))), world_pitch(R))


def rotations(model: Model, q: np.ndarray, names: tuple[str, ...], form: str) -> dict[str, np.ndarray]:
    """World rotation of every body at one node: from its own ZXY angles (absolute; the base's
    child's are ``<body>.yaw`` …) or composed down the tree from joint coordinates (relative:
    parent rotation, joint orientation, then a rotation about each of the joint's axes)."""
    R: dict[str, np.ndarray] = {WORLD: np.eye(3)}
    if form == "absolute":
        for body in model.bodies:
            R[body.name] = zxy(*(q[names.index(f"{body.name}.{a}")] for a in ("yaw", "roll", "pitch")))
        return R
    start = 0
    for joint in model.joints:
        angles = q[start:start + joint.dofs]
        start += joint.dofs
        if joint.type == "floating":
            R[joint.child] = zxy(*angles[3:6])
            continue
        turn = R[joint.parent] @ np.array(joint.orientation)
        for axis, angle in zip(joint.joint_axes, angles):
            turn = turn @ rodrigues(axis, angle)
        R[joint.child] = turn
    return R


def origins(model: Model, q: np.ndarray, R: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """World position of every body frame's origin: the base's child at (x, y, z) = q[0:3],
    every other child where its attachment point meets its parent's."""
    o = {WORLD: np.zeros(3)}
    for joint in model.joints:
        if joint.type == "floating":
            o[joint.child] = np.array(q[:3], dtype=float)
            continue
        o[joint.child] = (o[joint.parent] + R[joint.parent] @ np.array(joint.parent_point)
                          - R[joint.child] @ np.array(joint.child_point))
    return o


def feet(model: Model, q: np.ndarray, names: tuple[str, ...], form: str) -> np.ndarray:
    """World position of every contact point (contacts × 3) at one node."""
    R = rotations(model, q, names, form)
    o = origins(model, q, R)
    return np.array([o[c.body] + R[c.body] @ np.array(c.point) for c in model.contacts])


# ------------------------------------------------------------------------------ fixtures


@cache
def case(example: str, form: str) -> dict[str, Any]:
    """The stored solution, its problem transcribed now, and f, g evaluated by CasADi."""
    path = SOLVED / f"{example}_{form}.npz"
    assert path.exists(), f"{path} is missing: run tests/solved/make_solved.py {example} {form}"
    with np.load(path) as data:
        stored = {k: np.array(data[k]) for k in ("x", "lam_g", "lam_x", "params")}
        meta = json.loads(str(data["meta"]))
    model = load_model(EXAMPLES / f"{example}.yaml")
    problem = transcribe(model, form)
    sizes = (stored["x"].size, stored["lam_g"].size, stored["params"].size)
    assert sizes == (problem.n_x, problem.n_g, problem.n_p), (
        f"{path.name}: sizes {sizes} are not the transcription's {(problem.n_x, problem.n_g, problem.n_p)}; "
        f"the problem changed: run tests/solved/make_solved.py {example} {form}")
    f, g = values(problem, stored["x"], stored["params"])
    nodes = stored["x"].reshape(problem.N, problem.nz)
    return {**stored, "meta": meta, "model": model, "problem": problem, "f": f, "g": g, "nodes": nodes,
            "q": nodes[:, problem.node_block("q").slice]}


def names_of(problem: Problem) -> tuple[str, ...]:
    return tuple(problem.node_block("q").names)


# --------------------------------------------------------------------------------- tests


@pytest.mark.parametrize(("example", "form"), CASES)
def test_stored_solution_is_feasible_for_todays_nlp(example: str, form: str) -> None:
    c = case(example, form)
    lbx, ubx, lbg, ubg = c["problem"].bounds()
    x, g = c["x"], c["g"]
    assert np.all(x >= lbx - FEASIBILITY_TOL) and np.all(x <= ubx + FEASIBILITY_TOL)
    worst = max(float(np.max(lbg - g)), float(np.max(g - ubg)))
    assert worst <= FEASIBILITY_TOL, f"largest constraint violation {worst:.3g}"
    assert c["f"] == pytest.approx(c["meta"]["objective"], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize(("example", "form"), CASES)
def test_stored_solution_is_stationary_for_todays_nlp(example: str, form: str) -> None:
    c = case(example, form)
    residual = stationarity(c["problem"], c["x"], c["lam_g"], c["lam_x"], c["params"])
    scale = max(1.0, float(np.max(np.abs(c["lam_g"]))), float(np.max(np.abs(c["lam_x"]))))
    worst = int(np.argmax(np.abs(residual)))
    node, entry = divmod(worst, c["problem"].nz)
    assert abs(residual[worst]) <= STATIONARITY_TOL * scale, (
        f"|dL/dx| = {abs(residual[worst]):.3g} at node {node}, entry {entry} (multipliers up to {scale:.3g})")


@pytest.mark.parametrize("example", ["monoped3d_sprint", "quadruped3d", "quadruped3d_sprint"])
def test_joint_axes_hold_at_every_node(example: str) -> None:
    c = case(example, "absolute")
    model, names = c["model"], names_of(c["problem"])
    worst = 0.0
    for q in c["q"]:
        R = rotations(model, q, names, "absolute")
        for joint in model.joints:
            if joint.type == "floating":
                continue
            frame = R[joint.parent] @ np.array(joint.orientation)
            axes = joint.joint_axes
            if joint.type == "revolute":      # one line in both bodies
                worst = max(worst, float(np.max(np.abs(frame @ axes[0] - R[joint.child] @ axes[0]))))
            elif joint.type == "hooke":       # the parent's first axis ⟂ the child's second
                worst = max(worst, abs(float((frame @ axes[0]) @ (R[joint.child] @ axes[1]))))
    assert worst <= AXIS_TOL


@pytest.mark.parametrize(("example", "form"), CASES)
def test_feet_above_ground_and_no_force_in_the_air(example: str, form: str) -> None:
    c = case(example, form)
    model, problem = c["model"], c["problem"]
    height = np.array([feet(model, q, names_of(problem), form)[:, 2] for q in c["q"]]) - model.task.ground_height
    force = c["nodes"][:, problem.node_block("f_n").slice]
    assert height.min() >= -HEIGHT_TOL
    airborne = height > AIR
    assert airborne.any() and (~airborne).any(), "a motion with contact changes"
    assert float(np.max(force[airborne], initial=0.0)) <= FORCE_TOL
    assert float(np.max(force * np.maximum(height, 0.0))) <= PRODUCT_TOL
    pushing = force > 0.01 * force.max()      # and where a foot pushes, this file puts it on the ground
    assert pushing.any() and float(np.max(np.abs(height[pushing]))) <= ON_GROUND


@pytest.mark.parametrize(("example", "form"), CASES)
def test_the_task_is_met(example: str, form: str) -> None:
    c = case(example, form)
    model, task, q = c["model"], c["model"].task, c["q"]
    names = names_of(c["problem"])
    start, end = q[0], q[-1]
    if task.distance is not None:
        assert end[0] - start[0] >= task.distance - FEASIBILITY_TOL
    R = rotations(model, end, names, form)
    base = model.joints[0].child
    for i, wanted in enumerate(task.final.q[:6]):     # the base's own coordinates
        if wanted is not None:
            value = end[i] if i < 3 else zxy_angles(R[base])[i - 3]
            assert value == pytest.approx(wanted, abs=FEASIBILITY_TOL)
    for name, lower, upper in task.final_joint_bounds:
        assert name == "base.z"
        assert lower - FEASIBILITY_TOL <= end[2] <= upper + FEASIBILITY_TOL
    for body, angle, lower, upper in task.final_body_bounds:
        assert angle == "pitch"
        assert lower - FEASIBILITY_TOL <= world_pitch(R[body]) <= upper + FEASIBILITY_TOL


@pytest.mark.slow
@pytest.mark.parametrize(("example", "form"), CASES)
def test_consistency_report_agrees(example: str, form: str) -> None:
    c = case(example, form)
    problem = c["problem"]
    layout = layout_of(problem, kernel_functions(problem))
    res = Result(layout=layout, x=c["x"], g=c["g"], lam_g=c["lam_g"], lam_x=c["lam_x"], params=c["params"],
                 status=0, status_name="stored", iterations=c["meta"]["iterations"], objective=c["f"],
                 constr_viol=0.0, dual_inf=float("nan"), solve_time=0.0, eval_time=0.0)
    report = consistency(res, tol=AIR)
    assert report["max_dynamics_residual"] <= FEASIBILITY_TOL
    if form == "absolute":
        assert report["max_joint_constraint_residual"] <= FEASIBILITY_TOL
    else:
        assert report["max_joint_constraint_residual"] is None
    weight = sum(b.mass for b in c["model"].bodies) * c["model"].gravity
    assert report["min_height"] >= -HEIGHT_TOL
    assert report["max_force_off_ground"] <= FORCE_TOL * weight          # newtons in the report


BEFORE_AFTER = {
    ("monoped3d_sprint", "relative"): (18.663239430599837, 13.049475568740647, 9.224358242561834),
    ("monoped3d_sprint", "absolute"): (7.010925067572243, 6.988584794936301, 9.224358122788471),
    ("quadruped3d", "absolute"): (-0.0009599751416082943, -0.0009599739423048337, -6.541875949631578e-09),
    ("quadruped3d", "relative"): (-0.000959975916513836, -0.0009599747166495138, -6.541706390481324e-09),
    ("quadruped3d_sprint", "relative"): (46.87941488631696, 44.35290526040493, 9.229071603072420),
    ("quadruped3d_sprint", "absolute"): (11.866467099935033, 10.149373056153227, 3.1777204196212705e-07),
}
"""(objective before, objective after, the largest normal force on a foot at node 0 before, body
weights) of each file regenerated for issue 19's start_point (meta ``previous``), each
warm-started from the earlier optimum with node 0 held (make_solved.py --from-stored).

The drop tests start in the air: their node-0 forces were 0 already (the complementarity row
held them), only a_0, u_0 and T_c,0 were free, and the optimum is the same (4 and 30 iterations,
objective within 1.3e-6 relative). The sprints start standing, and nothing held the force at
t = 0: the relative files had 9.22 (monoped) and 9.23 (quadruped, 2,519 N on every foot) body
weights there, the absolute quadruped's happened to be 3e-7. Each earlier motion, node 0 held,
is feasible for today's NLP with the same objective (node 0's variables tied nothing), but its
multipliers of node 0's rows are not today's, and from there Ipopt walked on to another local
optimum: monoped relative 18.66 → 13.05 (210 iterations), absolute 7.01 → 6.99 (185); quadruped
relative 46.88 → 44.35 (424 iterations, 469 s on a loaded machine), absolute 11.87 → 10.15 (3326
iterations, 2090 s loaded), which also brought the absolute sprint's tail segments (world roll
1.76–1.77 rad before, past the singularity) inside the default roll limit of 1.3 rad."""
STANDING = {"monoped3d_sprint", "quadruped3d_sprint"}
"""Examples whose feet stand on the ground at t = 0 (a drop test's are in the air)."""


@pytest.mark.parametrize(("example", "form"), CASES)
def test_the_first_node_holds_nothing_free_and_the_file_says_what_changed(example: str, form: str) -> None:
    """Issue 19, item 4: every entry the start_point block holds (backward Euler's a_0, u_0, T_c,0
    and the forces of node 0, which enter no defect) is 0 in the stored file, and s_0 = s_1. The
    regenerated file keeps the earlier one's meta (``previous``) with what it had there: a free
    a_0, and on a foot standing at t = 0 a normal force held by nothing (the relative quadruped
    sprint's had 9.23 body weights, 2,519 N, on every foot; the monoped sprints' 9.22), and the
    objective it changed from (BEFORE_AFTER: every stored file was regenerated)."""
    from absgen.runtime.blocks import held_at_start

    c = case(example, form)
    problem = c["problem"]
    layout = layout_of(problem, kernel_functions(problem))
    held = held_at_start(layout)
    assert held and np.all(np.abs(c["nodes"][0, held]) <= 1e-9)
    s = problem.node_block("s").offset
    assert c["nodes"][0, s] == pytest.approx(c["nodes"][1, s], abs=1e-9)
    previous = c["meta"]["previous"]
    first = previous["first_node"]
    assert max(abs(v) for k, v in first.items() if k.startswith("a.")) > 1.0  # a_0 was anything
    forces = [v for k, v in first.items() if k.startswith("f_n.")]
    before, after, force = BEFORE_AFTER[(example, form)]
    assert max(forces) == pytest.approx(force, rel=1e-9, abs=1e-15)
    if example not in STANDING:
        assert max(abs(f) for f in forces) < 1e-6  # in the air: complementarity held it at 0
    assert previous["objective"] == pytest.approx(before, rel=1e-12)
    assert c["meta"]["objective"] == pytest.approx(after, rel=1e-12)
    if example not in STANDING:
        assert after == pytest.approx(before, rel=1e-5)  # the same optimum
