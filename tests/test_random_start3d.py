"""The absolute formulation's seeded random start is the relative start's motion exactly (issue 19,
item 2): the joint-space postures through the compiled ``q_of_joints`` (not its linearisation),
so the joint constraints hold at every node, and the constraint torques the least-squares
balance of the dynamics rows.

The oracle for "the relative start" is written here from its definition (the straight line in
joint space plus N(0, 0.5²) noise from ``numpy.random.default_rng(seed)`` at interior nodes; in
relative coordinates q is the joint coordinates), not read from the code under test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from absgen.build.pipeline import build
from absgen.model import load_model
from absgen.runtime import Solver, load

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def quadruped(tmp_path_factory: pytest.TempPathFactory) -> Solver:
    out = tmp_path_factory.mktemp("quadruped3d")
    return load(build(load_model(EXAMPLES / "quadruped3d.yaml"), formulation="absolute", out=out).path)


def _block(solver: Solver, g: np.ndarray, name: str) -> np.ndarray:
    c = next(c for c in solver.layout["constraints"] if c["name"] == name)
    return g[c["offset"]:c["offset"] + c["count"] * c["rows"]].reshape(c["count"], c["rows"])


def _relative_start(solver: Solver, seed: int) -> np.ndarray:
    """Joint coordinates of the relative formulation's random_guess(seed), N × nj."""
    lay = solver.layout
    q_init = np.array(solver.default_params()["q_init"])
    final = np.where(lay["boundary"]["final"]["q"], solver.default_params()["q_final"], q_init)
    noise = np.random.default_rng(seed).normal(0.0, 0.5, size=(lay["N"], lay["nj"]))
    noise[[0, -1]] = 0.0
    return np.linspace(q_init, final, lay["N"]) + noise


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_absolute_random_start_is_the_relative_one_on_the_constraints(quadruped: Solver, seed: int) -> None:
    solver, lay = quadruped, quadruped.layout
    x = solver.random_guess(seed)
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
