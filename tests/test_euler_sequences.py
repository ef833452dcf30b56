"""A body's Euler sequence (issue 19, item 1): ``euler`` in a 3D model file names the Tait–Bryan
sequence of that body's world angles in the absolute formulation (and a floating base's own
angles in both), so a motion that passes ZXY's singular attitude (a body on its side, roll ±π/2)
can use a sequence singular elsewhere. Checked here against things written apart from absgen:
the rotations against their own definition (R = R_a1 R_a2 R_a3, det E = ±cos θ2), the relative
floating base against Pinocchio (a composite of the sequence's revolutes), the absolute dynamics
against the relative ones (same body points from mapped states and in simulation), and a swing
through ZXY's singular attitude solved by CasADi's nlpsol in both formulations (same optimum).
Every test is small: three- to four-body trees, one ten-node solve per formulation."""

from __future__ import annotations

import json
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from helpers import QResult
from pinocchio_models import mass_and_bias, pinocchio_model
from test_examples3d import nlpsol_plain
from test_spatial_dynamics import absolute_state, accelerations, assert_same_motion, body_points, random_tree, rk4

from absgen.analysis.consistency import euler_rolls, roll_bound_warnings, singularity_warnings
from absgen.model import ModelError, load_model, parse_model
from absgen.model.joints import EULER_SEQUENCES, euler_angle_names, singular_angle
from absgen.nlp.kernels import kernel_functions
from absgen.nlp.layout import layout_of
from absgen.nlp.transcription import roll_limits, transcribe
from absgen.physics import rotations
from absgen.physics.coordinates import build_coordinates, q_of_joints
from absgen.physics.dynamics import derive
from absgen.physics.pose_warnings import model_warnings

ROOT = Path(__file__).resolve().parent.parent
OTHERS = tuple(s for s in EULER_SEQUENCES if s != "ZXY")


# ------------------------------------------------------------------ the sequences themselves

@pytest.mark.parametrize("name", EULER_SEQUENCES)
def test_each_sequence_is_its_product_of_axis_rotations_and_inverts(name: str) -> None:
    """R(θ) = R_a1(θ1) R_a2(θ2) R_a3(θ3) written out here from the letters, euler_angles gives θ
    back (numpy and CasADi), and |det E| = |cos θ2|: singular at the middle angle ±π/2."""
    sequence = rotations.sequence_named(name)
    assert sequence.angle_names == euler_angle_names(name)
    assert sequence.angle_names[1] == singular_angle(name)
    assert {"X": "roll", "Y": "pitch", "Z": "yaw"}[name[1]] == singular_angle(name)
    rng = np.random.default_rng(1)
    for _ in range(5):
        angles = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        by_hand = np.eye(3)
        for letter, angle in zip(name, angles):
            by_hand = by_hand @ rotations.elementary("XYZ".index(letter), angle)
        R = rotations.rotation_matrix(sequence, angles)
        np.testing.assert_allclose(R, by_hand, atol=1e-14)
        np.testing.assert_allclose(rotations.euler_angles(sequence, R), angles, atol=1e-12)
        np.testing.assert_allclose(np.array(rotations.euler_angles(sequence, ca.DM(R))).ravel(), angles, atol=1e-12)
        assert abs(abs(rotations.map_determinant(sequence, angles)) - abs(math.cos(angles[1]))) < 1e-12
    assert abs(rotations.map_determinant(sequence, [0.3, math.pi / 2, -0.2])) < 1e-12


def test_the_schema_offers_exactly_the_registered_sequences() -> None:
    schema = json.loads((ROOT / "absgen" / "model" / "schema.json").read_text())
    assert schema["$defs"]["body3"]["properties"]["euler"]["enum"] == list(EULER_SEQUENCES)
    assert tuple(rotations.TAIT_BRYAN) == EULER_SEQUENCES
    assert rotations.sequence_named("ZXY") is rotations.SPATIAL


# ------------------------------------------------------------------ dynamics against oracles

@pytest.mark.parametrize("name", OTHERS)
def test_a_floating_base_in_another_sequence_has_pinocchios_dynamics(name: str) -> None:
    """Relative M and C q̇ + G of a floating tree whose base turns in ``name`` equal Pinocchio's
    for PX·PY·PZ and the sequence's three revolutes, to 1e-9."""
    model = random_tree(4, 3, True, eulers=(name,))
    assert model.coordinate_names[3:6] == tuple(f"j0.{a}" for a in euler_angle_names(name))
    dyn = derive(model, "relative")
    pm, _, index = pinocchio_model(model)
    mass, bias = dyn.functions()["mass_matrix"], dyn.functions()["bias"]
    rng = np.random.default_rng(7)
    for _ in range(2):
        q, v = rng.uniform(-1.2, 1.2, dyn.nq), rng.uniform(-2, 2, dyn.nq)
        M_pin, h_pin = mass_and_bias(pm, index, q, v)
        np.testing.assert_allclose(np.array(mass(q)), M_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.array(bias(q, v)).ravel(), h_pin, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", OTHERS)
@pytest.mark.parametrize("floating", [True, False])
def test_absolute_angles_in_another_sequence_map_to_the_relative_state(name: str, floating: bool) -> None:
    """With every body's world angles in ``name`` (the next body in the next sequence): the
    absolute names follow each body's order, φ = 0 and J_c q̇ = 0 at mapped relative states, the
    bodies are where the relative formulation puts them, q_of_joints is that map and
    joint_angle its inverse (round trip to 1e-12)."""
    others = OTHERS[OTHERS.index(name):] + OTHERS[:OTHERS.index(name)]
    model = random_tree(3, 4, floating, eulers=others)
    dyn_abs, dyn_rel = derive(model, "absolute"), derive(model, "relative")
    absolute = dyn_abs.coords
    for joint in model.joints:
        angles = absolute.names[absolute.coordinate_slice(joint.name)][-3:]
        assert angles == tuple(f"{joint.child}.{a}" for a in euler_angle_names(model.body(joint.child).euler))
    assert_same_motion(model, dyn_abs, dyn_rel, np.random.default_rng(30))
    to_q = q_of_joints(model, "absolute")   # and q_of_joints is that map
    rng = np.random.default_rng(31)
    for _ in range(3):
        q_rel, v_rel = rng.uniform(-0.6, 0.6, dyn_rel.nq), rng.uniform(-1, 1, dyn_rel.nq)
        q_abs, v_abs = absolute_state(model, q_rel, v_rel)
        mapped_q, mapped_v = (np.array(x).ravel() for x in to_q(q_rel, v_rel))
        np.testing.assert_allclose(mapped_q, q_abs, atol=1e-12)
        np.testing.assert_allclose(mapped_v, v_abs, atol=1e-12)


@pytest.mark.parametrize("name", ["ZYX", "XZY"])
def test_both_formulations_trace_the_same_bodies_in_another_sequence(name: str) -> None:
    """From equivalent states under the same torques, the absolute formulation (every body and the
    floating base in ``name``, an index-reduced DAE) and the relative one trace the same body
    points for 0.1 s to 1e-6."""
    model = random_tree(11, 4, True, kinds=("revolute", "hooke", "ball"), eulers=(name,))
    dyn_abs, dyn_rel = derive(model, "absolute"), derive(model, "relative")
    rng = np.random.default_rng(5)
    q_rel, v_rel = rng.uniform(-0.4, 0.4, dyn_rel.nq), rng.uniform(-1, 1, dyn_rel.nq)
    u = rng.uniform(-0.5, 0.5, dyn_rel.nu)
    q_abs, v_abs = absolute_state(model, q_rel, v_rel)
    points_abs, points_rel = body_points(dyn_abs), body_points(dyn_rel)
    relative = rk4(accelerations(dyn_rel), q_rel, v_rel, u, 1e-3, 100)
    absolute = rk4(accelerations(dyn_abs), q_abs, v_abs, u, 1e-3, 100)
    moved = 0.0
    for (qr, _), (qa, _) in zip(relative, absolute):
        pr = np.array(points_rel(qr)).ravel()
        np.testing.assert_allclose(np.array(points_abs(qa)).ravel(), pr, atol=1e-6)
        moved = max(moved, np.abs(pr - np.array(points_rel(q_rel)).ravel()).max())
    assert moved > 1e-3


# ------------------------------------------------------------------ model files and the guard

MONOPED = (ROOT / "examples" / "monoped3d.yaml").read_text()
ABDUCTED = MONOPED.replace("  final:\n    q: free\n", "  final:\n    q: [0, 0, 1.0, 0.2, 0, 0, 1.4, 0, 0]\n", 1)
"""The drop test with its hip abducted 1.4 rad at the end: thigh and shank on their side (ZXY roll 1.4)."""


def _with_euler(text: str, bodies: dict[str, str]) -> str:
    for body, euler in bodies.items():
        text = text.replace(f"  {body}: {{", f"  {body}: {{euler: {euler}, ", 1)
    return text


def test_the_singular_start_warning_and_bounds_follow_the_sequence() -> None:
    """ZXY bodies rolled 1.4 rad on the straight line are warned about and bounded in roll; the
    same bodies in ZYX are regular there, bounded in pitch, and warned about in pitch instead."""
    assert "final:\n    q: [0, 0, 1.0, 0.2, 0, 0, 1.4" in ABDUCTED
    zxy = parse_model(ABDUCTED)
    assert {message.split("'")[1] for _, message in model_warnings(zxy)} == {"thigh", "shank"}
    zyx = parse_model(_with_euler(ABDUCTED, {"thigh": "ZYX", "shank": "ZYX"}))
    assert zyx.body("thigh").euler == "ZYX" and zyx.body("body").euler == "ZXY"
    assert model_warnings(zyx) == []
    problem = transcribe(zyx, "absolute")
    names = problem.dynamics.coords.names
    assert names[3:12] == ("body.yaw", "body.roll", "body.pitch", "thigh.yaw", "thigh.pitch", "thigh.roll",
                           "shank.yaw", "shank.pitch", "shank.roll")
    bounded = {names[i] for i in roll_limits(problem.dynamics)}
    assert bounded == {"body.roll", "thigh.pitch", "shank.pitch"}
    assert euler_rolls({"coordinates": list(names)}) == {"body": 4, "thigh": 7, "shank": 10}
    # final_bounds on a world angle pick it by name in either formulation: the ZYX thigh's pitch
    # (the drop test bounds it) is q's thigh.pitch, and in relative coordinates the same value
    i = zyx.body_angle_names("thigh").index("pitch")
    coords = problem.dynamics.coords
    pitch = ca.Function("pitch", [coords.q], [ca.jacobian(coords.frames["thigh"].orientation.angles[i], coords.q)])
    assert np.flatnonzero(np.array(pitch(np.zeros(coords.nq))).ravel()).tolist() == [names.index("thigh.pitch")]
    rel = build_coordinates(zyx, "relative")
    joints = np.array([0, 0, 1.0, 0.2, 0.1, -0.2, 0.7, 0.4, 0.3])
    value = float(ca.Function("p", [rel.q], [rel.frames["thigh"].orientation.angles[i]])(joints))
    q_abs = np.array(q_of_joints(zyx, "absolute")(joints, 0 * joints)[0]).ravel()
    assert abs(value - q_abs[names.index("thigh.pitch")]) < 1e-12 and abs(value) > 0.05
    # a ZYX thigh pitched to the vertical on the straight line: the warning names its pitch
    pitched = _with_euler(MONOPED.replace("  final:\n    q: free\n", "  final:\n    q: [0, 0, 1.0, 0.2, 0, 0, 0, 1.5, 0]\n", 1),
                          {"thigh": "ZYX"})
    (warning,) = model_warnings(parse_model(pitched))
    assert "body 'thigh' to world pitch +1.3" in warning[1] and "ZYX" in warning[1]


def test_a_floating_base_in_zyx_names_and_bounds_its_pitch() -> None:
    model = parse_model(_with_euler(MONOPED, {"body": "ZYX"}))
    assert model.coordinate_names[:6] == ("base.x", "base.y", "base.z", "base.yaw", "base.pitch", "base.roll")
    for form in ("absolute", "relative"):
        problem = transcribe(model, form)
        names = problem.dynamics.coords.names
        owner = "body" if form == "absolute" else "base"
        assert names[3:6] == (f"{owner}.yaw", f"{owner}.pitch", f"{owner}.roll")
        assert {names[i] for i in roll_limits(problem.dynamics)} >= {f"{owner}.pitch"}
        assert f"{owner}.roll" not in {names[i] for i in roll_limits(problem.dynamics)}
    # the consistency check's report names the bounded angle, pitch
    problem = transcribe(model, "relative")
    layout = layout_of(problem, kernel_functions(problem))
    q = np.zeros((layout["N"], layout["nq"]))
    q[3, 4] = 1.3
    res = QResult(layout, q)
    (line,) = roll_bound_warnings(res)
    assert line.startswith("base: pitch +1.3000 rad rests on its bound at 1 node(s)")
    q[3, 4] = math.pi / 2 - 0.01
    (line,) = singularity_warnings(res)
    assert line.startswith("base: pitch +1.5608 rad at node 3") and "singularity pitch = ±π/2" in line


@pytest.mark.parametrize("value", ["1e308", ".nan", '"ZYX\\n"', "zyx", "[Z, Y, X]", '"ZY\\"X"', "null"])
def test_hostile_sequence_values_are_refused_at_the_field(value: str) -> None:
    with pytest.raises(ModelError) as error:
        parse_model(_with_euler(MONOPED, {"thigh": value}))
    assert "bodies.thigh.euler" in str(error.value)


def test_bad_and_misplaced_sequences_are_refused_with_the_fix() -> None:
    with pytest.raises(ModelError) as error:
        parse_model(_with_euler(MONOPED, {"thigh": "ZXZ"}))
    assert "euler" in str(error.value) and "ZYX" in str(error.value)
    planar = (ROOT / "examples" / "pendulum2.yaml").read_text()
    with pytest.raises(ModelError) as error:
        parse_model(planar.replace("  lower:\n", "  lower:\n    euler: ZYX\n", 1))
    assert "euler" in str(error.value) and "3D" in str(error.value)


# ------------------------------------------------------------------ a swing through ZXY's singularity

SIDEWAYS = """
name: sideways
dimension: 3
formulation: absolute
bodies:
  arm: {mass: 1.0, length: 0.5, radius: 0.02, euler: EULER}
joints:
  shoulder: {type: revolute, axis: [1, 0, 0], parent: world, child: arm, parent_point: [0, 0, 0], torque_limit: 20}
task:
  nodes: 10
  time_step: 0.1
  initial: {q: [0], v: [0]}
  final: {q: [1.5707963267948966], v: [0]}
  objective: {effort: 1.0}
"""
"""An arm hanging from the world on a revolute joint about x, swung in 0.9 s to the horizontal
(+y): at the end its world roll is π/2, ZXY's singular attitude."""


def test_a_swing_to_the_side_is_singular_in_zxy_and_solves_in_zyx() -> None:
    """ZXY: the check warns (the arm's roll passes its 1.3 rad limit on the way to π/2), and
    without that bound Ipopt stops at its first iterate (Invalid_Number_Detected). ZYX: no warning, the arm's middle angle (pitch)
    stays 0, and both formulations reach the same optimum (CasADi nlpsol)."""
    zxy = parse_model(SIDEWAYS.replace("EULER", "ZXY"))
    (warning,) = model_warnings(zxy)
    assert "body 'arm' to world roll" in warning[1] and "ZXY" in warning[1]
    # unbounded, ZXY cannot even start: the last node sits on roll = π/2, where E is singular
    unbounded = parse_model(SIDEWAYS.replace("euler: EULER", "euler: ZXY, roll_limit: null"))
    assert nlpsol_plain(transcribe(unbounded, "absolute")).status != 0
    model = parse_model(SIDEWAYS.replace("EULER", "ZYX"))
    assert model_warnings(model) == []
    results = {form: nlpsol_plain(transcribe(model, form)) for form in ("absolute", "relative")}
    assert all(r.status == 0 for r in results.values()), {f: r.status_name for f, r in results.items()}
    absolute = results["absolute"]
    names = list(absolute.layout["coordinates"])
    assert names == ["arm.yaw", "arm.pitch", "arm.roll"]
    q = absolute["q"]
    assert abs(q[-1, names.index("arm.roll")] - math.pi / 2) < 1e-8
    assert np.abs(q[:, names.index("arm.pitch")]).max() < 1e-8  # far from ZYX's singularity
    assert singularity_warnings(absolute) == [] and roll_bound_warnings(absolute) == []
    rel = results["relative"].objective
    assert abs(absolute.objective - rel) <= 1e-6 * abs(rel) and rel > 0


def test_load_model_reads_euler_from_a_file(tmp_path: Path) -> None:
    path = tmp_path / "sideways.yaml"
    path.write_text(SIDEWAYS.replace("EULER", "YZX"))
    assert load_model(path).body("arm").euler == "YZX"
    assert build_coordinates(load_model(path), "absolute").names == ("arm.pitch", "arm.yaw", "arm.roll")


def test_the_robot_hash_changes_only_for_a_body_that_names_another_sequence() -> None:
    from absgen.model.digest import model_sha256
    default = parse_model(MONOPED)
    assert model_sha256(parse_model(_with_euler(MONOPED, {"thigh": "ZXY"}))) == model_sha256(default)
    assert model_sha256(parse_model(_with_euler(MONOPED, {"thigh": "ZYX"}))) != model_sha256(default)


def test_the_generated_solver_of_a_zyx_body_swings_it_to_the_side(tmp_path: Path) -> None:
    """absgen build (generated C, about 2 s) of the ZYX swing: the compiled absolute solver
    reaches CasADi nlpsol's relative optimum from its default start, its coordinates in ZYX order
    and the arm's middle angle, pitch, at 0 throughout (|cos| = 1, no bound reached)."""
    from absgen.analysis.consistency import consistency
    from absgen.build.pipeline import build
    from absgen.runtime import load

    model = parse_model(SIDEWAYS.replace("EULER", "ZYX"))
    solver = load(build(model, formulation="absolute", out=tmp_path, name="sideways_zyx").path)
    res = solver.solve()
    assert res.success, res.status_name
    assert list(res.layout["coordinates"]) == ["arm.yaw", "arm.pitch", "arm.roll"]
    report = consistency(res)
    assert report["min_abs_cos_roll"] > 1 - 1e-9 and report["rolls_on_bound"] == 0
    reference = nlpsol_plain(transcribe(model, "relative")).objective
    assert abs(res.objective - reference) <= 1e-6 * reference
