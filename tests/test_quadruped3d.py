"""The spatial quadruped with a tail of issue 9 (examples/quadruped3d.yaml and _sprint), at the
problem level (building it takes minutes: benchmarks/bench_quadruped.py does that).

Every expected number below is derived by hand from the issue's description of the robot, not
from the code under test:

- joint-space coordinates: a floating base (6), seven Hooke's joints (spine, tail-body,
  tail-tail, four hips: 2 each) and four rotary knees (1 each): 6 + 14 + 4 = 24;
- absolute coordinates: 6 for the front segment (position and three world angles), 3 world
  angles for each of the 11 other bodies: 6 + 33 = 39;
- constraint rows (absolute only): a Hooke's joint 1, a rotary joint 2: 7 + 8 = 15;
- actuated coordinates: every joint's but the base's: 14 + 4 = 18;
- four feet with K = 8 friction directions: K + 4 = 12 contact rows and 13 contact variables
  (f_n, 8 friction, slip, 3 penalties) per foot;
- the limits and the drop test's final bounds as the issue states them.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from pinocchio_models import mass_and_bias, pinocchio_model

from absgen.physics.coordinates import q_of_joints
from absgen.physics.dynamics import derive
from absgen.model import load_model
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PI = math.pi
INF = math.inf

HOOKES = ("spine", "tail_base", "tail_mid", "hip_fl", "hip_fr", "hip_hl", "hip_hr")
KNEES = ("knee_fl", "knee_fr", "knee_hl", "knee_hr")

ISSUE_LIMITS = {
    # spine pitch/yaw ±π/3, tail–body ±π/3, tail–tail ±π/2
    "spine.pitch": (-PI / 3, PI / 3), "spine.yaw": (-PI / 3, PI / 3),
    "tail_base.pitch": (-PI / 3, PI / 3), "tail_base.yaw": (-PI / 3, PI / 3),
    "tail_mid.pitch": (-PI / 2, PI / 2), "tail_mid.yaw": (-PI / 2, PI / 2),
    # hip abduction ±π/4, hip pitch ±π/2; front knee [0, π], hind knee [−π, 0]
    **{f"hip_{leg}.roll": (-PI / 4, PI / 4) for leg in ("fl", "fr", "hl", "hr")},
    **{f"hip_{leg}.pitch": (-PI / 2, PI / 2) for leg in ("fl", "fr", "hl", "hr")},
    "knee_fl": (0.0, PI), "knee_fr": (0.0, PI), "knee_hl": (-PI, 0.0), "knee_hr": (-PI, 0.0),
}

DROP_FINAL_BOUNDS = {
    "q.base.z": (0.2, INF),
    # front legs: upper-leg world pitch ≥ 0.01, lower-leg ≤ −0.01; hind legs: signs flipped
    "thigh_fl.pitch": (0.01, INF), "calf_fl.pitch": (-INF, -0.01),
    "thigh_fr.pitch": (0.01, INF), "calf_fr.pitch": (-INF, -0.01),
    "thigh_hl.pitch": (-INF, -0.01), "calf_hl.pitch": (0.01, INF),
    "thigh_hr.pitch": (-INF, -0.01), "calf_hr.pitch": (0.01, INF),
}


@pytest.fixture(scope="module")
def drop() -> dict[str, Problem]:
    model = load_model(EXAMPLES / "quadruped3d.yaml")
    return {f: transcribe(model, f) for f in ("absolute", "relative")}


def block(problem: Problem, name: str):
    return next(c for c in problem.constraints if c.name == name)


def node_vector(problem: Problem, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    z = np.zeros(problem.nz)
    z[problem.node_block("q").slice], z[problem.node_block("v").slice] = q, v
    return z


def evaluate(problem: Problem, name: str, z: np.ndarray) -> np.ndarray:
    return np.array(block(problem, name).kernel(z, problem.param_defaults())).ravel()


def posture(problem: Problem, joints: list[float], rates: list[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    rates = [0.0] * len(joints) if rates is None else rates
    q, v = q_of_joints(problem.model, problem.formulation)(joints, rates)
    return np.array(q).ravel(), np.array(v).ravel()


# ------------------------------------------------------------------------------------ counts

def test_the_model_is_the_issues_robot(drop: dict[str, Problem]) -> None:
    model = drop["absolute"].model
    assert len(model.bodies) == 12 and len(model.contacts) == 4
    assert sorted(j.name for j in model.joints if j.type == "hooke") == sorted(HOOKES)
    assert sorted(j.name for j in model.joints if j.type == "revolute") == sorted(KNEES)
    assert model.n_coordinates == 6 + 2 * 7 + 4 == 24
    assert {c.friction for c in model.contacts} == {1.3}
    masses = {b.name: b.mass for b in model.bodies}
    assert masses["front"] == masses["hind"] == 13.0 and masses["tail1"] == 0.4 and masses["tail2"] == 0.2
    assert model.task.nodes == 20
    assert (model.task.nodes - 1) * model.task.time_step == pytest.approx(1.0, abs=1e-12)
    assert model.task.time_scaling == (0.8, 1.2)


def test_sizes_per_node_from_the_model(drop: dict[str, Problem]) -> None:
    """Per node: 3·nq + nu (18) + nc + s (1) + 4 × 13 contact variables."""
    for formulation, nq, nc in (("absolute", 6 + 3 * 11, 7 + 2 * 4), ("relative", 24, 0)):
        problem = drop[formulation]
        assert problem.dynamics.nq == nq and problem.dynamics.nc == nc
        assert problem.nz == 3 * nq + 18 + nc + 1 + 4 * 13
        assert problem.n_x == 20 * problem.nz
        # one bound per variable of a node: a per-joint (not per-coordinate) torque limit once made
        # these shorter than nz, and the runtime refused the layout ("bounds have nz entries")
        assert len(problem.lower) == len(problem.upper) == problem.nz
        assert block(problem, "contact").rows == 4 * (8 + 4)
        assert block(problem, "dynamics").rows == nq and block(problem, "defect").rows == 2 * nq
        assert ("joint_constraint" in {c.name for c in problem.constraints}) == bool(nc)
    # the issue's per-joint count: each rotary joint adds 8, each Hooke's 4 variables per node
    assert drop["absolute"].nz - drop["relative"].nz == 8 * 4 + 4 * 7


def test_constraint_torques_and_inputs_are_named_per_joint(drop: dict[str, Problem]) -> None:
    absolute = drop["absolute"]
    names = absolute.node_block("Tc").names
    assert len(names) == 15
    for joint in HOOKES:
        assert sum(n.rsplit(".", 1)[0] == joint for n in names) == 1
    for joint in KNEES:
        assert sum(n.rsplit(".", 1)[0] == joint for n in names) == 2
    for problem in drop.values():
        u = problem.node_block("u")
        assert u.size == 18 and "knee_hl" in u.names and "hip_fl.roll" in u.names and "spine.yaw" in u.names
        # ±2 body weights × 1 m: 2 × 27.818 kg × 9.81 m/s²
        np.testing.assert_allclose(problem.upper[u.slice], 2 * 27.818 * 9.81, rtol=1e-6)
        np.testing.assert_allclose(problem.lower[u.slice], -2 * 27.818 * 9.81, rtol=1e-6)


# ------------------------------------------------------------------------------------ limits

def test_limits_are_relative_bounds_with_the_issues_values(drop: dict[str, Problem]) -> None:
    relative = drop["relative"]
    qb = relative.node_block("q")
    lower = dict(zip(qb.names, relative.lower[qb.slice]))
    upper = dict(zip(qb.names, relative.upper[qb.slice]))
    for name, (lo, hi) in ISSUE_LIMITS.items():
        assert (lower[name], upper[name]) == pytest.approx((lo, hi), abs=1e-15), name
    assert all(math.isinf(lower[f"base.{c}"]) for c in ("x", "y", "z", "yaw", "pitch"))
    # the base's roll: the default roll limit (issue 19; tests/test_roll_limit.py)
    assert (lower["base.roll"], upper["base.roll"]) == (-1.3, 1.3)


def test_limits_are_absolute_rows_with_the_issues_values(drop: dict[str, Problem]) -> None:
    absolute = drop["absolute"]
    rows = block(absolute, "range_of_motion")
    assert set(rows.row_names) == set(ISSUE_LIMITS) and rows.count == 20
    for name, lo, hi in zip(rows.row_names, rows.lower, rows.upper):
        assert (lo, hi) == pytest.approx(ISSUE_LIMITS[name], abs=1e-15), name
    # the rows read the joint coordinates: evaluated on a mapped posture they return them
    model = absolute.model
    rng = np.random.default_rng(9)
    joints = [0.1, -0.2, 0.9, 0.2, 0.05, -0.1] + list(rng.uniform(-0.5, 0.5, 18))
    q, v = posture(absolute, joints)
    values = dict(zip(rows.row_names, evaluate(absolute, "range_of_motion", node_vector(absolute, q, v))))
    for name, value in values.items():
        assert value == pytest.approx(joints[model.coordinate_names.index(name)], abs=1e-10), name


def test_drop_final_bounds_are_rows_with_the_hind_signs_flipped(drop: dict[str, Problem]) -> None:
    for problem in drop.values():
        rows = block(problem, "final_bounds")
        assert rows.first == 19 and rows.count == 1
        rolls = {} if problem.formulation == "absolute" else {  # the bounded legs' sine of world roll
            f"{body}.sin_roll": (-math.sin(1.3), math.sin(1.3)) for body, *_ in problem.model.task.final_body_bounds}
        assert dict(zip(rows.row_names, zip(rows.lower, rows.upper))) == {**DROP_FINAL_BOUNDS, **rolls}


def test_final_bounds_read_world_pitch(drop: dict[str, Problem]) -> None:
    """Level base (yaw 0.2, roll 0, pitch 0), no hip roll: a thigh's world pitch is its hip
    pitch, a calf's is hip pitch − knee (the knees turn about −y)."""
    for problem in drop.values():
        joints = [0.0] * 24
        joints[2], joints[3] = 0.7, 0.2
        names = problem.model.coordinate_names
        hips = {"fl": 0.3, "fr": 0.35, "hl": -0.4, "hr": -0.45}
        knees = {"fl": 0.5, "fr": 0.6, "hl": -0.7, "hr": -0.8}
        for leg, hip in hips.items():
            joints[names.index(f"hip_{leg}.pitch")] = hip
            joints[names.index(f"knee_{leg}")] = knees[leg]
        q, v = posture(problem, joints)
        got = dict(zip(block(problem, "final_bounds").row_names,
                       evaluate(problem, "final_bounds", node_vector(problem, q, v))))
        assert got["q.base.z"] == pytest.approx(0.7, abs=1e-12)
        for leg, hip in hips.items():
            assert got[f"thigh_{leg}.pitch"] == pytest.approx(hip, abs=1e-12)
            assert got[f"calf_{leg}.pitch"] == pytest.approx(hip - knees[leg], abs=1e-12)


# ------------------------------------------------------------------------------ the start

def test_the_mapped_start_satisfies_the_joint_constraints(drop: dict[str, Problem]) -> None:
    absolute = drop["absolute"]
    start = list(absolute.model.task.initial.q)
    assert start[:6] == [0, 0, 1.0, 0.2, 0, 0] and not any(start[6:])
    q, v = posture(absolute, start)
    z = node_vector(absolute, q, v)
    assert np.abs(evaluate(absolute, "joint_constraint", z)).max() < 1e-14
    # every body turned 0.2 rad in yaw, level
    names = absolute.dynamics.coords.names
    for body in absolute.model.bodies:
        assert q[names.index(f"{body.name}.yaw")] == pytest.approx(0.2, abs=1e-14)
        assert q[names.index(f"{body.name}.roll")] == pytest.approx(0.0, abs=1e-14)
        assert q[names.index(f"{body.name}.pitch")] == pytest.approx(0.0, abs=1e-14)
    q[names.index("calf_hl.yaw")] += 0.1  # the calf turned away from its thigh: a knee's rows see it
    assert np.abs(evaluate(absolute, "joint_constraint", node_vector(absolute, q, v))).max() > 1e-3


def test_the_sprint_starts_standing_on_four_feet() -> None:
    """The sprint file's start (its comment derives it): every foot at z = 0, every leg in
    range, the body at h = (0.254 + 0.247) cos 0.4."""
    model = load_model(EXAMPLES / "quadruped3d_sprint.yaml")
    start = list(model.task.initial.q)
    assert start[2] == pytest.approx((0.254 + 0.247) * math.cos(0.4), abs=1e-15)
    for name, value in zip(model.coordinate_names, start):
        if name in ISSUE_LIMITS:
            lo, hi = ISSUE_LIMITS[name]
            assert lo <= value <= hi, name
    dyn = derive(model, "relative")
    points = np.array(dyn.body_points()(start))
    bodies = [b.name for b in model.bodies]
    for leg in ("fl", "fr", "hl", "hr"):
        tip = points[:, 2 * bodies.index(f"calf_{leg}") + 1]
        assert tip[2] == pytest.approx(0.0, abs=1e-12), leg
    assert model.task.distance == 5.0 and model.task.nodes == 50


SPRINT_BASE_RANGE = {"base.x": (-INF, INF), "base.y": (-0.5, 0.5), "base.z": (0.35, INF),
                     "base.yaw": (-0.5, 0.5), "base.roll": (-0.5, 0.5), "base.pitch": (-0.7, 0.7)}
"""The sprint file's floating-base range as its comment states it (m and rad): a 1 m lane, the
spine at least 0.35 m up, a heading within 0.5 rad of +x, the front segment's roll and pitch
within a lean."""


@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_the_sprint_base_range_bounds_every_node(formulation: str) -> None:
    """examples/quadruped3d_sprint.yaml's base range is a plain variable bound on the first six
    coordinates at all 50 nodes in both formulations (in absolute coordinates the last three are
    the front segment's world angles, which the floating base's angles are), the standing start
    lies inside it, and the drop test (examples/quadruped3d.yaml) has no such range (only the
    default roll limit)."""
    problem = transcribe(load_model(EXAMPLES / "quadruped3d_sprint.yaml"), formulation)
    q = problem.node_block("q")
    first_six = ("base.x", "base.y", "base.z") + (
        ("front.yaw", "front.roll", "front.pitch") if formulation == "absolute" else
        ("base.yaw", "base.roll", "base.pitch"))
    assert q.names[:6] == first_six
    lbx, ubx, _, _ = problem.bounds()
    at = (np.arange(problem.N)[:, None] * problem.nz + q.offset + np.arange(6)).ravel()
    expected = np.array(list(SPRINT_BASE_RANGE.values()))
    assert problem.N == 50
    np.testing.assert_array_equal(lbx[at].reshape(problem.N, 6), np.tile(expected[:, 0], (problem.N, 1)))
    np.testing.assert_array_equal(ubx[at].reshape(problem.N, 6), np.tile(expected[:, 1], (problem.N, 1)))
    start = np.array(load_model(EXAMPLES / "quadruped3d_sprint.yaml").task.initial.q[:6], float)
    assert np.all(expected[:, 0] < start) and np.all(start < expected[:, 1])
    drop = transcribe(load_model(EXAMPLES / "quadruped3d.yaml"), formulation)
    lbx_drop, ubx_drop, _, _ = drop.bounds()
    base = drop.node_block("q").offset + np.arange(6)   # node 0: the final node has the drop's z >= 0.2
    # free but for the roll, which has the default roll limit (issue 19; tests/test_roll_limit.py)
    np.testing.assert_array_equal(lbx_drop[base], [-INF] * 4 + [-1.3, -INF])
    np.testing.assert_array_equal(ubx_drop[base], [INF] * 4 + [1.3, INF])


# ------------------------------------------------------------------------------ dynamics

def test_relative_dynamics_equal_pinocchio_at_random_states() -> None:
    """M (CRBA) and C q̇ + G (RNEA at q̈ = 0) of the quadruped, relative coordinates, to 1e-9."""
    model = load_model(EXAMPLES / "quadruped3d.yaml")
    model = dataclasses.replace(model, formulation="relative")
    dyn = derive(model, "relative")
    pm, _, index = pinocchio_model(model)
    functions = dyn.functions()
    rng = np.random.default_rng(2026)
    for _ in range(3):
        q, v = rng.uniform(-1.2, 1.2, dyn.nq), rng.uniform(-2, 2, dyn.nq)
        M_pin, h_pin = mass_and_bias(pm, index, q, v)
        np.testing.assert_allclose(np.array(functions["mass_matrix"](q)), M_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.array(functions["bias"](q, v)).ravel(), h_pin, rtol=0, atol=1e-9)


# ------------------------------------------------------------------------------ size estimate

@pytest.mark.slow
@pytest.mark.parametrize("example, formulation", [("monoped3d", "absolute"), ("monoped3d", "relative"),
                                                  ("quadruped3d", "absolute")])
def test_spatial_size_estimate_errs_high_on_the_real_kernels(example: str, formulation: str) -> None:
    """absgen.model.limits' spatial coefficients against what codegen really writes: never
    lower, at most 1.5x higher. (The relative quadruped takes ~30 s to generate, too long here:
    benchmarks/bench_quadruped.py measured 21.3 MB against the estimate's 21.6 MB.)"""
    from absgen.codegen import generate as codegen
    from absgen.model.limits import estimate_build

    model = load_model(EXAMPLES / f"{example}.yaml")
    files = codegen.generated_files(transcribe(model, formulation))
    real = sum(len(text) for name, text in files.items() if "_kernels" in name)
    estimate = estimate_build(model, formulation=formulation).c_bytes
    assert real <= estimate <= 1.5 * real
