"""Maximal coordinates transcribed and solved (issue 22, third step: the Python API and
``absgen build|solve -f maximal``; model files and ``absgen compare`` do not offer it yet).

- the transcription's additions (``absgen.nlp.maximal_rows``), by hand: norm multipliers
  unbounded, joint forces within 2 weights plus every contact's cap, rotational torques as in the
  absolute formulation; a ball joint's ZXY roll bounded by a range row, as relative coordinates
  bound it on q;
- the problem's sizes by hand, and CasADi's nlpsol on it (no generated C) against the relative
  formulation's optimum on a small spatial arm: implicit Euler's optima of the two converge to one
  another at first order (the gap halves with the step), so they are discretisations of one
  optimum;
- the generated C solver (``absgen.build``) against nlpsol on the identical NLP;
- the CLI: ``-f maximal`` refused for a planar model; ``absgen solve -f maximal --save`` and the
  result loaded back.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from test_examples3d import nlpsol_plain

from absgen.model import parse_model
from absgen.nlp import collocation
from absgen.nlp.transcription import constraint_torque_limits, subtree_length, transcribe
from absgen.physics.dynamics import derive

ARM = """
name: arm3d
dimension: 3
formulation: relative
bodies:
  upper: {mass: 1.0, length: 0.5, radius: 0.02}
  lower: {mass: 1.0, length: 0.5, radius: 0.02}
joints:
  shoulder: {type: hooke, parent: world, child: upper, torque_limit: 20}
  elbow: {parent: upper, child: lower, torque_limit: 10}
task:
  nodes: NODES
  time_step: STEP
  initial: {q: [0, 0, 0]}
  final: {q: [0.3, 0.5, 0.4]}
"""
"""A two-link arm on a Hooke's shoulder and a revolute elbow, swung to a nearby pose in 1 s: one
optimum, which the relative and absolute formulations reach alike."""

BALL = ARM.replace("type: hooke, parent: world, child: upper, torque_limit: 20",
                   "type: ball, parent: world, child: upper, actuated: true").replace("[0, 0, 0]", "[0, 0, 0, 0]").replace(
    "[0.3, 0.5, 0.4]", "[0.3, 0.2, 0.5, 0.4]")


def arm(nodes: int = 21, step: float = 0.05, text: str = ARM):
    return parse_model(text.replace("NODES", str(nodes)).replace("STEP", str(step)))


def test_multiplier_bounds_by_row_kind() -> None:
    model = arm()
    dyn = derive(model, "maximal")
    limits = dict(zip(dyn.coords.constraint_names, constraint_torque_limits(dyn)))
    weight = 2.0 * 9.81  # two bodies of 1 kg
    assert math.isinf(limits["upper.norm"]) and math.isinf(limits["lower.norm"])
    for joint in ("shoulder", "elbow"):
        for axis in "xyz":
            assert limits[f"{joint}.force.{axis}"] == pytest.approx(2 * weight)  # no contacts
    assert limits["shoulder.0"] == pytest.approx(2 * weight * subtree_length(model, "upper"))
    assert limits["shoulder.0"] == pytest.approx(2 * weight * 1.0)
    assert limits["elbow.0"] == limits["elbow.1"] == pytest.approx(2 * weight * 0.5)
    assert collocation.MAX_NORMAL_FORCE > 0


def test_the_arms_problem_by_hand() -> None:
    """2 bodies × 7 = 14 coordinates; rows 2 norms + (3 + 1) + (3 + 2) = 11; 3 inputs; per node
    q, v, a, u, Tc: 3·14 + 3 + 11 = 56 variables; no range rows (no ranges, no Euler triple)."""
    problem = transcribe(arm(), "maximal")
    assert problem.nz == 56 and problem.N == 21
    names = [b.name for b in problem.constraints]
    assert "range_of_motion" not in names
    phi = next(b for b in problem.constraints if b.name == "joint_constraint")
    assert phi.count == 21 and len(phi.row_names) == 11


def test_a_ball_joints_roll_is_a_range_row() -> None:
    problem = transcribe(arm(text=BALL), "maximal")
    block = next(b for b in problem.constraints if b.name == "range_of_motion")
    assert block.row_names == ("shoulder.roll",) and block.count == problem.N
    assert block.lower == (-1.3,) and block.upper == (1.3,)


@pytest.mark.slow
def test_the_optimum_is_the_relative_formulations_to_first_order() -> None:
    """nlpsol on the arm at h = 0.05 and 0.025 (21 and 41 nodes over 1 s): both formulations
    converge, and the gap between their objectives halves with h (measured 1.084 → 0.546, and
    0.292 at h = 0.0125), so both discretise one optimum. About 15 s."""
    gaps = []
    for nodes, step in ((21, 0.05), (41, 0.025)):
        model = arm(nodes, step)
        relative, maximal = (nlpsol_plain(transcribe(model, f)) for f in ("relative", "maximal"))
        assert relative.success and maximal.success, (relative.status_name, maximal.status_name)
        gaps.append(maximal.objective - relative.objective)
        norms = np.linalg.norm(maximal["q"].reshape(nodes, 2, 7)[:, :, 3:], axis=2)
        np.testing.assert_allclose(norms, 1.0, atol=1e-8)  # the norm rows hold at every node
        coords = derive(model, "maximal").coords
        joints = ca.Function("joints", [coords.q], [coords.joint_angle])
        np.testing.assert_allclose(np.array(joints(maximal["q"][-1])).ravel(), [0.3, 0.5, 0.4], atol=1e-8)
    assert gaps[0] > 0 and 1.6 < gaps[0] / gaps[1] < 2.4, gaps


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_the_generated_solver_reaches_nlpsols_optimum(tmp_path) -> None:
    """The compiled maximal solver from the default start against nlpsol on the same NLP: the
    same objective and solution. About 10 s (one small build)."""
    import absgen

    model = arm()
    reference = nlpsol_plain(transcribe(model, "maximal"))
    absgen.build(model, formulation="maximal", out=tmp_path, name="arm3d_maximal")
    result = absgen.load(tmp_path / "arm3d_maximal").solve()
    assert result.success and reference.success
    assert result.objective == pytest.approx(reference.objective, rel=1e-7)
    np.testing.assert_allclose(result["q"], reference["q"], atol=1e-5)
    np.testing.assert_allclose(result.joint_angles[-1], [0.3, 0.5, 0.4], atol=1e-8)


def _cli(*args: str):
    from click.testing import CliRunner

    from absgen.cli.main import main

    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_the_cli_refuses_maximal_for_a_planar_model(tmp_path) -> None:
    from conftest import EXAMPLES

    result = _cli("build", str(EXAMPLES / "pendulum2.yaml"), "-f", "maximal", "--out", str(tmp_path))
    assert result.exit_code != 0
    assert "maximal coordinates are written for 3D models" in result.output
    assert not any(tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_absgen_solve_f_maximal_saves_a_result_that_loads(tmp_path) -> None:
    """``absgen solve MODEL -f maximal --save`` on the arm: solved, saved, loaded back with its
    solver, joint angles at the final pose, audited. About 12 s (one small build)."""
    import absgen
    from absgen.runtime import Result

    model_file = tmp_path / "arm3d.yaml"
    model_file.write_text(ARM.replace("NODES", "21").replace("STEP", "0.05"))
    saved = tmp_path / "arm.npz"
    result = _cli("solve", str(model_file), "-f", "maximal", "--out", str(tmp_path / "out"), "--save", str(saved))
    assert result.exit_code == 0, result.output
    solver = absgen.load(tmp_path / "out" / "arm3d")
    assert solver.formulation == "maximal"
    loaded = Result.load(saved, solver=solver)
    assert loaded.success
    np.testing.assert_allclose(loaded.joint_angles[-1], [0.3, 0.5, 0.4], atol=1e-8)
    # The audit re-simulates every interval (its start projection solves the KKT system: the
    # maximal M is singular along each quaternion) and the joints and norms hold along it.
    audit = loaded.audit()
    assert audit.resolved.all()
    assert np.abs(audit.simulation_residual).max() < 1e-6
    assert audit.constraint_drift.max() < 1e-3  # measured 5.5e-5: index-reduced, unstabilised
