"""The ball-joint double pendulum of issue 19 (examples/pendulum_ball3d.yaml) and the guard that
makes it converge: in the relative formulation a ball joint's own ZXY roll is bounded like a
body's world roll (absgen.nlp.transcription.roll_limits), so neither formulation can run into
roll ±π/2, where the ball's angle-rate map is singular. Checked with CasADi's nlpsol (no generated
C): 21- and 40-node meshes, about 5 s in all."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from test_examples3d import nlpsol_plain

from absgen.model import load_model, parse_model
from absgen.model.types import DEFAULT_ROLL_LIMIT
from absgen.nlp.transcription import transcribe

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "pendulum_ball3d.yaml"

ISSUE_MODEL = """
name: ball_swing
dimension: 3
formulation: relative
bodies:
  upper: {mass: 1.0, length: 0.5, radius: 0.02}
  lower: {mass: 1.0, length: 0.5, radius: 0.02}
joints:
  shoulder: {type: ball, parent: world, child: upper, actuated: true, torque_limit: 20SHOULDER}
  elbow: {parent: upper, child: lower, torque_limit: 10}
task:
  nodes: 40
  time_step: 0.05
  initial: {q: [0, 0, 0, 0]}
  final: {q: [1.5707963267948966, 0, 3.141592653589793, 0]}
"""
"""The model as a new user writes it (no speed limit): a 2 s swing-up to upright with a quarter
turn of the shoulder's yaw. Without the guard its relative solve ran 3000 iterations to
Maximum_Iterations_Exceeded with the shoulder's roll at ±π/2 and beyond."""


def _q_bounds(problem, name: str) -> tuple[np.ndarray, np.ndarray]:
    """The variable bounds of q entry ``name`` at every node."""
    lbx, ubx, _, _ = problem.bounds()
    block = problem.node_block("q")
    index = block.slice.start + list(block.names).index(name)
    lower = np.asarray(lbx).reshape(problem.N, problem.nz)[:, index]
    upper = np.asarray(ubx).reshape(problem.N, problem.nz)[:, index]
    return lower, upper


def test_a_ball_joints_own_roll_is_bounded_in_relative_coordinates() -> None:
    """Relative: shoulder.roll within ±DEFAULT_ROLL_LIMIT at every node (its yaw and pitch free);
    a range on the roll wins; roll_limit null on the child removes the bound. Absolute: the
    child's world roll carries the same bound, the same angle for a ball on the world."""
    model = parse_model(ISSUE_MODEL.replace("SHOULDER", ""))
    relative = transcribe(model, "relative")
    lower, upper = _q_bounds(relative, "shoulder.roll")
    assert np.all(lower == -DEFAULT_ROLL_LIMIT) and np.all(upper == DEFAULT_ROLL_LIMIT)
    for free in ("shoulder.yaw", "shoulder.pitch", "elbow"):
        assert np.all(np.isinf(_q_bounds(relative, free)[1]))
    absolute = transcribe(model, "absolute")
    assert np.all(_q_bounds(absolute, "upper.roll")[1] == DEFAULT_ROLL_LIMIT)
    ranged = transcribe(parse_model(ISSUE_MODEL.replace("SHOULDER", ", range: {roll: [-0.4, 0.9]}")), "relative")
    lower, upper = _q_bounds(ranged, "shoulder.roll")
    assert np.all(lower == -0.4) and np.all(upper == 0.9)
    unguarded = parse_model(ISSUE_MODEL.replace("SHOULDER", "").replace(
        "upper: {mass: 1.0, length: 0.5, radius: 0.02}", "upper: {mass: 1.0, length: 0.5, radius: 0.02, roll_limit: null}"))
    assert np.all(np.isinf(_q_bounds(transcribe(unguarded, "relative"), "shoulder.roll")[1]))


def test_the_issues_swing_up_converges_in_relative_coordinates() -> None:
    """The new user's file: with the guard the relative solve converges from the straight line
    (about 130 iterations; 3000 and Maximum_Iterations_Exceeded without it), its roll within the
    bound."""
    result = nlpsol_plain(transcribe(parse_model(ISSUE_MODEL.replace("SHOULDER", "")), "relative"))
    assert result.status == 0, result.status_name
    roll = result["q"][:, list(result.layout["coordinates"]).index("shoulder.roll")]
    assert np.abs(roll).max() <= DEFAULT_ROLL_LIMIT * (1 + 1e-7)  # Ipopt relaxes bounds by 1e-8


def test_the_example_reaches_the_same_optimum_in_both_formulations() -> None:
    """examples/pendulum_ball3d.yaml from the straight line: both formulations converge to one
    optimum (objectives within 1e-6, the same joint motion within 1e-4 rad), positive, with the
    final posture the file asks for."""
    model = load_model(EXAMPLE)
    results = {form: nlpsol_plain(transcribe(model, form)) for form in ("absolute", "relative")}
    assert all(r.status == 0 for r in results.values()), {f: r.status_name for f, r in results.items()}
    absolute, relative = results["absolute"].objective, results["relative"].objective
    assert relative > 0 and abs(absolute - relative) <= 1e-6 * relative
    q = results["relative"]["q"]
    np.testing.assert_allclose(q[-1], model.task.final.q, atol=1e-8)
    np.testing.assert_allclose(results["relative"]["u"], results["absolute"]["u"], atol=1e-4 * np.abs(q).max())
