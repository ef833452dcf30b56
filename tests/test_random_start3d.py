"""Seeded random starts in space (issue 19).

The absolute formulation's random start is the relative start's motion exactly (item 2): the
joint-space postures through the compiled ``q_of_joints`` (not its linearisation), so the joint
constraints hold at every node, and the constraint torques the least-squares balance of the
dynamics rows. The oracle for "the relative start" is written here from its definition (the
straight line in joint space plus N(0, 0.5²) noise from ``numpy.random.default_rng(seed)`` at
interior nodes, ``smooth=False``; in relative coordinates q is the joint coordinates), not read
from the code under test.

The default start in space is smooth and lifted (``smooth=True``): the perturbation is a sum of
four sine modes over the task, and every interior node is raised along the base's z until no
contact point and no body origin is below the ground. Its oracle is the definition again, and
the heights are Pinocchio's forward kinematics of the start's joint coordinates
(tests/pinocchio_models.py), not absgen's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pinocchio as pin

from absgen.build.pipeline import build
from absgen.model import Model, load_model
from absgen.runtime import Solver, load
from pinocchio_models import pinocchio_model

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def quadruped(tmp_path_factory: pytest.TempPathFactory) -> Solver:
    out = tmp_path_factory.mktemp("quadruped3d")
    return load(build(load_model(EXAMPLES / "quadruped3d.yaml"), formulation="absolute", out=out).path)


@pytest.fixture(scope="module")
def monoped(tmp_path_factory: pytest.TempPathFactory) -> Solver:
    out = tmp_path_factory.mktemp("monoped3d")
    return load(build(load_model(EXAMPLES / "monoped3d.yaml"), formulation="relative", out=out).path)


def _block(solver: Solver, g: np.ndarray, name: str) -> np.ndarray:
    c = next(c for c in solver.layout["constraints"] if c["name"] == name)
    return g[c["offset"]:c["offset"] + c["count"] * c["rows"]].reshape(c["count"], c["rows"])


def _line(solver: Solver) -> np.ndarray:
    """The straight line in joint space between the task's end postures, N × nj."""
    lay = solver.layout
    q_init = np.array(solver.default_params()["q_init"])
    final = np.where(lay["boundary"]["final"]["q"], solver.default_params()["q_final"], q_init)
    return np.linspace(q_init, final, lay["N"])


def _relative_start(solver: Solver, seed: int) -> np.ndarray:
    """Joint coordinates of the relative formulation's random_guess(seed, smooth=False), N × nj."""
    lay = solver.layout
    noise = np.random.default_rng(seed).normal(0.0, 0.5, size=(lay["N"], lay["nj"]))
    noise[[0, -1]] = 0.0
    return _line(solver) + noise


def _smooth_unlifted(solver: Solver, seed: int) -> np.ndarray:
    """Joint coordinates of random_guess(seed, smooth=True) before the lift, N × nj: the line plus
    Σ_m c_m sin(mπ t), m = 1 … 4, t = k/(N − 1) (equal steps), c_m ~ N(0, 0.5² · 2/4)."""
    lay = solver.layout
    weights = np.random.default_rng(seed).normal(0.0, 0.5 * np.sqrt(0.5), size=(4, lay["nj"]))
    t = np.arange(lay["N"]) / (lay["N"] - 1)
    noise = np.sin(np.pi * np.outer(t, np.arange(1, 5))) @ weights
    noise[[0, -1]] = 0.0
    return _line(solver) + noise


def _pinocchio_heights(model: Model, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per node (rows of joint coordinates), the least height of a contact point and of a body
    origin, by Pinocchio's forward kinematics (a body's origin: its parent joint's frame moved by
    −child_point, as tests/pinocchio_models.py places the body)."""
    built = pinocchio_model(model)
    pm, data = built.model, built.model.createData()
    feet, origins = [], []
    for row in joints:
        qp = np.zeros(pm.nq)
        qp[built.index] = row
        pin.framesForwardKinematics(pm, data, qp)
        feet.append(min(data.oMf[f].translation[2] for f in built.frames))
        origins.append(min(data.oMi[pm.getJointId(j.name)].act(-np.asarray(j.child_point, float))[2]
                           for j in model.joints))
    return np.array(feet), np.array(origins)


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.parametrize("fixture", ["quadruped", "monoped"])
def test_the_smooth_start_is_lifted_just_clear_of_the_ground(fixture: str, request: pytest.FixtureRequest) -> None:
    """The default spatial start (smooth) is the smooth perturbation of its definition with only
    the base's z changed; Pinocchio finds no contact point and no body origin below the ground at
    any node, and every node it lifted touches the ground with its lowest point (the least lift).
    Some seeds' unlifted starts do put a foot below the ground, so the lift is exercised."""
    solver: Solver = request.getfixturevalue(fixture)
    lay = solver.layout
    model = load_model(EXAMPLES / f"{lay['name']}.yaml")
    z = lay["joint_coordinates"].index("base.z")
    below = 0
    for seed in range(10):
        x = solver.random_guess(seed)
        np.testing.assert_array_equal(x, solver.random_guess(seed, smooth=True))
        q = x.reshape(lay["N"], lay["nz"])[:, :lay["nq"]]
        joints = solver.joints_of_q(q)
        unlifted = _smooth_unlifted(solver, seed)
        lift = joints[:, z] - unlifted[:, z]
        assert lift.min() >= -1e-12 and lift[0] == lift[-1] == 0.0
        # the same posture but for the base's height (compared in q: where the perturbation turns
        # a body past roll ±π/2, joints_of_q reads back the other Euler triple of that rotation)
        expected = unlifted.copy()
        expected[:, z] += lift
        np.testing.assert_allclose(q, solver.q_of_joints(expected), atol=1e-9)
        feet, origins = _pinocchio_heights(model, joints)
        lowest = np.minimum(feet, origins)
        assert lowest.min() >= -1e-9
        np.testing.assert_allclose(lowest[lift > 1e-12], 0.0, atol=1e-9)
        unlifted_feet, unlifted_origins = _pinocchio_heights(model, unlifted)
        below += int((np.minimum(unlifted_feet, unlifted_origins) < -1e-3).sum())
    assert below > 0


@pytest.mark.slow
@pytest.mark.compile
def test_the_white_start_is_per_node_and_the_smooth_one_moves_less(monoped: Solver) -> None:
    """smooth=False is the per-node start bit for bit (the plane's default), and the smooth one
    moves much less from node to node: its largest joint rate is under the white start's by
    a factor of several (rates are backward differences of the postures)."""
    lay = monoped.layout
    white = monoped.random_guess(3, smooth=False).reshape(lay["N"], lay["nz"])
    np.testing.assert_allclose(white[:, :lay["nq"]], _relative_start(monoped, 3), rtol=0, atol=0)
    smooth = monoped.random_guess(3).reshape(lay["N"], lay["nz"])
    rates = slice(lay["nq"], 2 * lay["nq"])
    assert np.abs(smooth[:, rates]).max() < np.abs(white[:, rates]).max() / 3
    for bad in ("yes", 1, 0.0):
        with pytest.raises(TypeError, match="smooth: expected None, True or False"):
            monoped.random_guess(0, smooth=bad)


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_absolute_random_start_is_the_relative_one_on_the_constraints(quadruped: Solver, seed: int) -> None:
    solver, lay = quadruped, quadruped.layout
    x = solver.random_guess(seed, smooth=False)
    nodes = x.reshape(lay["N"], lay["nz"])
    q = nodes[:, :lay["nq"]]
    np.testing.assert_allclose(solver.joints_of_q(q), _relative_start(solver, seed), atol=1e-12)
    _, g = solver.evaluate(x)
    assert np.abs(_block(solver, g, "joint_constraint")).max() <= 1e-12
    # every world roll is the principal one, in [−π/2, π/2], even where the relative start
    # turns a body beyond it (the other representation of the same rotation)
    rolls = [i for i, n in enumerate(lay["coordinates"]) if n.endswith(".roll")]
    assert np.abs(q[:, rolls]).max() <= np.pi / 2
    # rates and accelerations are the scheme's backward differences: the defects hold
    assert np.abs(_block(solver, g, "defect")).max() <= 1e-9
    # constraint torques: within their bounds, and no worse a balance than none at all
    tc = next(b for b in lay["node"] if b["name"] == "Tc")
    torques = nodes[:, tc["offset"]:tc["offset"] + tc["size"]]
    lower, upper = solver.bounds()
    span = np.add.outer(np.arange(lay["N"]) * lay["nz"], np.arange(tc["offset"], tc["offset"] + tc["size"]))
    assert np.all(torques >= lower[span]) and np.all(torques <= upper[span]) and np.abs(torques).max() > 0
    unbalanced = nodes.copy()
    unbalanced[:, tc["offset"]:tc["offset"] + tc["size"]] = 0.0
    _, g0 = solver.evaluate(unbalanced.ravel())
    assert np.linalg.norm(_block(solver, g, "dynamics")) < np.linalg.norm(_block(solver, g0, "dynamics"))


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("seed", [None, 8])
def test_the_relative_drop_test_lands_with_every_world_roll_bounded(monoped: Solver, seed: int | None) -> None:
    """The relative monoped's drop test from the straight line (Restoration_Failed after 1,172
    iterations before the Hessian's floor, PENALTY_ONLY_OPTIONS, and the final roll rows) and
    from seed 8 (Infeasible_Problem_Detected at 95 before, the thigh rolled past −π/2 at the last
    node and its world pitch read as −2.8): Solve_Succeeded to the clean landing, and the last
    node's world rolls within the default 1.3 rad by Pinocchio's kinematics (asin R21 of each
    body's placement; docs/benchmarks.md, "A floor on the Hessian's regularisation, and the final
    roll in relative coordinates")."""
    guess = None if seed is None else monoped.random_guess(seed)
    res = monoped.solve(guess=guess, options={"max_iter": 1000})
    assert res.status_name == "Solve_Succeeded", (res.status_name, res.iterations)
    assert abs(res.objective) < 1e-3                     # 1000 × penalties of ~0: a clean landing
    model = load_model(EXAMPLES / "monoped3d.yaml")
    built = pinocchio_model(model)
    data = built.model.createData()
    qp = np.zeros(built.model.nq)
    qp[built.index] = monoped.joints_of_q(res["q"])[-1]
    pin.forwardKinematics(built.model, data, qp)
    rolls = [np.arcsin(data.oMi[built.model.getJointId(j.name)].rotation[2, 1]) for j in model.joints]
    assert np.abs(rolls).max() <= 1.3 + 1e-6
