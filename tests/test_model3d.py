"""The 3D model file format (dimension: 3): the examples with hand-derived counts, inertia and
orientation forms checked against hand-computed tensors and matrices, per-coordinate limits,
final-node bounds, the planar prismatic axis, size estimates, and hostile 3D input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import LEG3D

from absgen.physics import dynamics
from absgen.model import ModelError, ModelProblem, check_size, parse_model
from absgen.model.limits import estimate_build, variables_per_node
from absgen.model.loader import load_model

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

# --------------------------------------------------------------------------------------------
# The examples, counted by hand from the issue's description of the robots

# (relative coordinates, absolute coordinates, bodies, actuated coordinates, contacts,
#  absolute joint-constraint rows)
# monoped: base 6 + Hooke's hip 2 + knee 1 = 9; absolute 6 + 3 angles for thigh and shank = 12;
#   actuated hip 2 + knee 1 = 3; rows: Hooke 1 + rotary 2 = 3.
# quadruped: base 6 + spine 2 + two tail joints 2 + 2 + four hips 2 each + four knees = 24;
#   absolute 6 + 3 x 11 bodies = 39; actuated 24 - 6 = 18; rows: 7 Hooke's + 4 rotary x 2 = 15.
COUNTS = {
    "monoped3d": (9, 12, 3, 3, 1, 3),
    "monoped3d_sprint": (9, 12, 3, 3, 1, 3),
    "quadruped3d": (24, 39, 12, 18, 4, 15),
    "quadruped3d_sprint": (24, 39, 12, 18, 4, 15),
}


@pytest.mark.parametrize("stem", sorted(COUNTS))
def test_example_loads_with_hand_counted_sizes(stem: str) -> None:
    relative, absolute, bodies, actuated, contacts, rows = COUNTS[stem]
    model = load_model(EXAMPLES / f"{stem}.yaml")
    assert model.dimension == 3 and model.name == stem
    assert model.n_coordinates == relative
    assert len(model.bodies) == bodies and len(model.contacts) == contacts
    assert sum(len(j.coordinate_torque_limits) for j in model.joints) == actuated
    assert sum(j.kind.absolute_coordinates for j in model.joints) == absolute
    assert sum(j.kind.constraint_torques for j in model.joints) == rows
    assert len(model.task.initial.q) == relative


@pytest.mark.parametrize("stem", ["monoped3d", "quadruped3d"])
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_example_derives_in_both_formulations(stem: str, formulation: str) -> None:
    """derive() accepts the loaded model; its mass matrix at the initial state is symmetric
    positive definite (a physical model), of the hand-counted size."""
    relative, absolute, *_, rows = COUNTS[stem]
    model = load_model(EXAMPLES / f"{stem}.yaml")
    derived = dynamics.derive(model, formulation)
    assert derived.nq == (absolute if formulation == "absolute" else relative)
    assert derived.nc == (rows if formulation == "absolute" else 0)
    q = np.zeros(derived.nq)
    q[2] = 1.0
    M = np.array(derived.functions()["mass_matrix"](q))
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0


def test_monoped_numbers_are_the_issues() -> None:
    """Masses, lengths, limits and task numbers traced to issue 9 (and the rule stated in the file)."""
    model = load_model(EXAMPLES / "monoped3d.yaml")
    assert [(b.name, b.mass) for b in model.bodies] == [("body", 5.0), ("thigh", 0.6), ("shank", 0.4)]
    assert model.body("body").tip == (0.2, 0.0, 0.0) and model.body("body").length == 0.4
    assert model.body("thigh").length == model.body("shank").length == 0.25
    weight_rule = 2 * model.total_mass * 9.81 * 1.0
    hip, knee = model.joints[1], model.joints[2]
    assert hip.coordinate_names == ("hip.roll", "hip.pitch") and hip.type == "hooke"
    assert hip.coordinate_torque_limits == knee.coordinate_torque_limits * 2 == (pytest.approx(weight_rule),) * 2
    assert hip.coordinate_max_speeds == (20.0, 20.0)
    assert hip.coordinate_ranges == (None, (-math.pi / 2, math.pi / 2))
    assert knee.coordinate_ranges == ((0.0, math.pi),)
    assert model.contacts[0].friction == 1.0
    task = model.task
    assert task.nodes == 30 and task.time_step * 29 == pytest.approx(0.7) and task.time_scaling == (0.8, 1.2)
    assert task.initial.q == (0, 0, 1.0, 0.2, 0, 0, 0, 0, 0) and task.initial.v == (0.0,) * 9
    assert task.final_joint_bounds == (("base.z", 0.2, math.inf),)
    assert task.final_body_bounds == (("thigh", "pitch", 0.01, math.inf), ("shank", "pitch", -math.inf, -0.01))
    assert (task.effort_weight, task.penalty_weight) == (0.0, 1000.0)


def test_knee_sign_makes_the_drop_tests_final_leg_reachable() -> None:
    """With every joint at zero but hip pitch t and knee k (inside their ranges), the shank's
    world pitch is t - k: the final bounds (thigh >= 0.01, shank <= -0.01) hold at t = 0.1,
    k = 0.3. Read from the derived kinematics (the shank's tip moves forward, +x)."""
    model = load_model(EXAMPLES / "monoped3d.yaml")
    points = dynamics.derive(model, "relative").body_points()
    q = np.array([0, 0, 1.0, 0, 0, 0, 0, 0.1, 0.3])
    p = np.array(points(q))  # columns: origin, tip per body
    knee, foot = p[:, 3], p[:, 5]
    shank = foot - knee
    assert math.atan2(-shank[0], -shank[2]) == pytest.approx(0.1 - 0.3)


def test_quadruped_numbers_are_the_issues() -> None:
    model = load_model(EXAMPLES / "quadruped3d.yaml")
    masses = {b.name: b.mass for b in model.bodies}
    assert masses["front"] == masses["hind"] == 13.0 and (masses["tail1"], masses["tail2"]) == (0.4, 0.2)
    lengths = {b.name: b.length for b in model.bodies}
    assert lengths["front"] == pytest.approx(0.31) and lengths["tail1"] == pytest.approx(0.38)
    assert (lengths["thigh_fl"], lengths["calf_fl"], lengths["thigh_hl"], lengths["calf_hl"]) == (0.254, 0.247, 0.281, 0.287)
    assert {c.friction for c in model.contacts} == {1.3}
    joint = {j.name: j for j in model.joints}
    third, half, quarter = math.pi / 3, math.pi / 2, math.pi / 4
    assert joint["spine"].coordinate_names == ("spine.pitch", "spine.yaw")
    assert joint["spine"].coordinate_ranges == ((-third, third),) * 2
    assert joint["tail_base"].coordinate_ranges == ((-third, third),) * 2
    assert joint["tail_mid"].coordinate_ranges == ((-half, half),) * 2
    assert joint["hip_hl"].coordinate_ranges == ((-quarter, quarter), (-half, half))
    assert joint["knee_fl"].coordinate_ranges == ((0.0, math.pi),) and joint["knee_hr"].coordinate_ranges == ((-math.pi, 0.0),)
    assert model.task.nodes == 20 and model.task.time_step * 19 == pytest.approx(1.0)
    signs = {body: (lo, hi) for body, _, lo, hi in model.task.final_body_bounds}
    assert signs["thigh_fl"] == (0.01, math.inf) and signs["thigh_hl"] == (-math.inf, -0.01)


@pytest.mark.parametrize("stem", ["monoped3d_sprint", "quadruped3d_sprint"])
def test_sprint_starts_standing_on_the_ground(stem: str) -> None:
    """The initial pose puts every foot at z = 0 (the derivation in the file's comment)."""
    model = load_model(EXAMPLES / f"{stem}.yaml")
    points = np.array(dynamics.derive(model, "relative").body_points()(np.array(model.task.initial.q, float)))
    names = [b.name for b in model.bodies]
    for contact in model.contacts:
        assert points[2, 2 * names.index(contact.body) + 1] == pytest.approx(0.0, abs=1e-12)
    assert model.task.distance == 5.0 and model.task.nodes == 50 and model.task.time_step == 0.04


# --------------------------------------------------------------------------------------------
# A small 3D model to vary



def _problems(text: str) -> tuple[ModelProblem, ...]:
    with pytest.raises(ModelError) as info:
        parse_model(text, source="leg3d.yaml")
    return info.value.problems


def test_small_model_loads_with_defaults() -> None:
    model = parse_model(LEG3D)
    trunk, thigh = model.bodies
    assert trunk.length == pytest.approx(0.4) and trunk.com == pytest.approx((0.2, 0.0, 0.0))
    assert thigh.tip == (0.0, 0.0, -0.25) and thigh.com == (0.0, 0.0, -0.125)
    assert model.joints[1].parent_point == (0.2, 0.0, 0.0)
    assert model.contacts[0].point == (0.0, 0.0, -0.25)
    assert model.coordinate_names[:6] == ("base.x", "base.y", "base.z", "base.yaw", "base.roll", "base.pitch")


def test_radius_makes_a_solid_cylinder_along_the_link() -> None:
    """m r^2 / 2 about the link's axis, m (3 r^2 + l^2) / 12 across it (by hand)."""
    model = parse_model(LEG3D)
    trunk, thigh = model.bodies
    assert trunk.inertia == pytest.approx((5 * 0.05**2 / 2, 5 * (3 * 0.05**2 + 0.4**2) / 12,
                                           5 * (3 * 0.05**2 + 0.4**2) / 12), rel=1e-12)
    assert thigh.inertia == pytest.approx((0.6 * (3e-4 + 0.0625) / 12,) * 2 + (0.6 * 1e-4 / 2,), rel=1e-12)
    tilted = parse_model(LEG3D.replace("tip: [0.4, 0, 0]", "tip: [0.3, 0.4, 0]")).bodies[0]
    moments, axes = np.linalg.eigh(np.array(tilted.inertia_matrix))
    assert moments == pytest.approx(sorted([5 * 0.05**2 / 2] + [5 * (3 * 0.05**2 + 0.25) / 12] * 2))
    assert abs(axes[:, 0] @ np.array([0.6, 0.8, 0.0])) == pytest.approx(1.0)  # smallest about the tip


def test_inertia_forms_agree() -> None:
    """Moments with products and the same tensor as a 3 x 3 list build the same Body."""
    triple = parse_model(LEG3D.replace("radius: 0.01}", "inertia: [0.3, 0.2, 0.25], products: [0.01, -0.02, 0.03]}"))
    full = parse_model(LEG3D.replace(
        "radius: 0.01}", "inertia: [[0.3, 0.01, -0.02], [0.01, 0.2, 0.03], [-0.02, 0.03, 0.25]]}"))
    assert triple.bodies[1] == full.bodies[1]
    assert triple.bodies[1].products == (0.01, -0.02, 0.03)


def _hip_rotation(orientation: str) -> np.ndarray:
    text = LEG3D.replace("torque_limit: 10}", f"torque_limit: 10, orientation: {orientation}}}")
    return np.array(parse_model(text).joints[1].orientation)


def test_orientation_forms_agree_with_hand_rotations() -> None:
    yaw, roll, pitch = 0.3, -0.2, 0.5
    c, s = math.cos, math.sin
    rz = np.array([[c(yaw), -s(yaw), 0], [s(yaw), c(yaw), 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]])
    ry = np.array([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]])
    np.testing.assert_allclose(_hip_rotation(f"{{yaw: {yaw}, roll: {roll}, pitch: {pitch}}}"), rz @ rx @ ry, atol=1e-15)
    np.testing.assert_allclose(_hip_rotation(f"{{axis: [0, 0, 2], angle: {yaw}}}"), rz, atol=1e-15)
    rows = ", ".join(f"[{', '.join(f'{x:.7f}' for x in row)}]" for row in rz)  # rounded to 1e-7
    np.testing.assert_allclose(_hip_rotation(f"{{matrix: [{rows}]}}"), rz, atol=1e-7)
    exact = _hip_rotation(f"{{matrix: [{rows}]}}")
    np.testing.assert_allclose(exact.T @ exact, np.eye(3), atol=1e-14)  # projected onto a rotation


def test_axes_are_normalised_and_name_the_coordinates() -> None:
    text = LEG3D.replace("torque_limit: 10}", "torque_limit: 10, axes: [[0, 2, 0], [0, 0, 0.5]]}")
    hip = parse_model(text).joints[1]
    assert hip.axes == ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    assert hip.coordinate_names == ("hip.pitch", "hip.yaw")
    tilted = parse_model(LEG3D.replace("torque_limit: 10}", "torque_limit: 10, axes: [[1, 1, 0], [-1, 1, 0]]}"))
    np.testing.assert_allclose(tilted.joints[1].axes, [[2**-0.5, 2**-0.5, 0], [-(2**-0.5), 2**-0.5, 0]], atol=1e-15)
    assert tilted.joints[1].coordinate_names == ("hip.roll", "hip.pitch")  # not basis axes: the row's names


def test_per_coordinate_limits_reach_the_joint_properties() -> None:
    text = (LEG3D.replace("torque_limit: 10}", "torque_limit: {roll: 5}, max_speed: {pitch: 3},\n"
                          "        range: {roll: [-0.5, 0.5]}}")
            .replace("  nodes: 10", "  nodes: 10\n  torque_limit: 7"))
    hip = parse_model(text).joints[1]
    assert hip.coordinate_torque_limits == (5.0, 7.0)
    assert hip.coordinate_max_speeds == (None, 3.0)
    assert hip.coordinate_ranges == ((-0.5, 0.5), None)
    ball = parse_model(LEG3D.replace("type: hooke", "type: ball").replace(", torque_limit: 10", "")
                       .replace("0, 0, 0, 0, 0]}", "0, 0, 0, 0, 0, 0]}"))
    assert ball.joints[1].coordinate_names == ("hip.yaw", "hip.roll", "hip.pitch")
    assert ball.joints[1].coordinate_torque_limits == ()  # a ball joint is unactuated by default


def test_other_spatial_joint_types_load() -> None:
    fixed = parse_model(LEG3D.replace("type: hooke", "type: fixed").replace(", torque_limit: 10", "")
                        .replace("0, 0, 0, 0, 0]}", "0, 0, 0]}"))
    assert fixed.joints[1].dofs == 0 and fixed.n_coordinates == 6
    slider = parse_model(LEG3D.replace("type: hooke", "type: prismatic, axis: [0, 0, -3], range: [0, 0.2]")
                         .replace("0, 0, 0, 0, 0]}", "0, 0, 0, 0.1]}"))
    assert slider.joints[1].axes == ((0.0, 0.0, -1.0),) and slider.joints[1].coordinate_ranges == ((0.0, 0.2),)


def test_final_bounds_in_2d() -> None:
    text = """\
name: hopper
dimension: 2
formulation: absolute
bodies:
  body: {mass: 5.0, length: 0.3}
  thigh: {mass: 0.6, length: 0.25}
joints:
  base: {type: floating, parent: world, child: body}
  hip: {parent: body, child: thigh, parent_point: [0, 0]}
task:
  nodes: 10
  time_step: 0.05
  initial: {q: [0, 1, 0, 0]}
  final: {q: free}
  final_bounds:
    joints: {base.z: [0.2, .inf], hip: [-1, 1]}
    bodies: {thigh: {pitch: [0.01, .inf]}}
"""
    task = parse_model(text).task
    assert task.final_joint_bounds == (("base.z", 0.2, math.inf), ("hip", -1.0, 1.0))
    assert task.final_body_bounds == (("thigh", "pitch", 0.01, math.inf),)
    problems = _problems(text.replace("{thigh: {pitch:", "{thigh: {yaw:"))
    assert [str(p) for p in problems] == [
        ("leg3d.yaml:17: task.final_bounds.bodies.thigh.yaw: 'yaw' is a 3D world angle; a 2D body has only pitch "
        "(allowed: pitch)")]


CART_POLE = """\
name: cartpole
dimension: 2
formulation: relative
bodies:
  cart: {mass: 1.0, length: 0.1}
  pole: {mass: 0.1, length: 0.5}
joints:
  slide: {type: prismatic, parent: world, child: cart, axis: [2, 0], range: [-1, 1], torque_limit: 20}
  pivot: {parent: cart, child: pole, parent_point: [0, 0], actuated: false}
task:
  nodes: 20
  time_step: 0.05
  initial: {q: [0, 0]}
  final: {q: [0, 3.14159]}
"""


def test_a_cart_pole_loads_with_its_axis() -> None:
    model = parse_model(CART_POLE)
    slide = model.joints[0]
    assert slide.type == "prismatic" and slide.axes == ((1.0, 0.0, 0.0),)
    assert slide.coordinate_ranges == ((-1.0, 1.0),) and slide.coordinate_torque_limits == (20.0,)
    assert model.coordinate_names == ("slide", "pivot")
    tilted = parse_model(CART_POLE.replace("axis: [2, 0]", "axis: [3, -4]")).joints[0]
    assert tilted.axes == ((0.6, 0.0, -0.8),)


# --------------------------------------------------------------------------------------------
# Sizes


def _star(legs: int, nodes: int, formulation: str = "absolute") -> str:
    """A 3D trunk on a floating base with ``legs`` one-link legs (revolute hips)."""
    bodies = "".join(f"  leg{i}: {{mass: 0.1, length: 0.2, radius: 0.01}}\n" for i in range(legs))
    joints = "".join(f"  hip{i}: {{parent: trunk, child: leg{i}}}\n" for i in range(legs))
    return (f"name: star\ndimension: 3\nformulation: {formulation}\nbodies:\n"
            f"  trunk: {{mass: 5.0, tip: [0.4, 0, 0], radius: 0.05}}\n{bodies}"
            f"joints:\n  base: {{type: floating, parent: world, child: trunk}}\n{joints}"
            f"task:\n  nodes: {nodes}\n  time_step: 0.01\n  initial: {{q: free}}\n  final: {{q: free}}\n")


def test_spatial_size_estimates() -> None:
    """The quadruped (12 bodies) at N = 20 passes in both formulations; a 64-body 3D model at
    N = 2000 is refused. Per node of the absolute quadruped, by hand: q, v, a of 39 coordinates,
    18 inputs, 15 constraint torques, 4 contacts of 6 + 8 and a time scale: 117 + 18 + 15 + 56 + 1."""
    quadruped = load_model(EXAMPLES / "quadruped3d.yaml")
    assert variables_per_node(quadruped, "absolute") == 207
    assert variables_per_node(quadruped, "relative") == 3 * 24 + 18 + 56 + 1
    for formulation in ("absolute", "relative"):
        check_size(quadruped, 20, formulation)
        assert estimate_build(quadruped, 20, formulation).compile_seconds < 1800
    big = parse_model(_star(63, 10))  # 64 bodies: loads at 10 nodes (775 variables per node) ...
    assert variables_per_node(big) == 3 * (6 + 63 * 3) + 63 + 63 * 2 + 1
    with pytest.raises(ModelError, match=r"use at most \d+ nodes"):  # ... not at 2000 (120 GB)
        check_size(big, 2000)
    with pytest.raises(ModelError) as info:
        parse_model(_star(63, 2000))
    assert any(p.path == "task.nodes" and "to solve" in p.message for p in info.value.problems)


# --------------------------------------------------------------------------------------------
# Hostile 3D input: each a ModelError naming file, line, field and what to do

HOSTILE: dict[str, tuple[str, str, int, str]] = {
    # id: (text replaced, replacement, line, expected substring of "file:line: field: message")
    "point_2d_in_3d": ("length: 0.25, radius", "length: 0.25, com: [0, -0.1], radius", 6,
                       "bodies.thigh.com: expected 3 values [x, y, z], got 2 (a 3D model)"),
    "scalar_inertia": ("radius: 0.01}", "inertia: 0.1}", 6,
                       "bodies.thigh.inertia: expected a list, got 0.1 (a 3D body's inertia is [Ixx, Iyy, Izz]"),
    "no_inertia": ("length: 0.25, radius: 0.01}", "length: 0.25}", 6,
                   "bodies.thigh: a 3D body needs its inertia: give inertia: [Ixx, Iyy, Izz]"),
    "inertia_and_radius": ("radius: 0.01}", "radius: 0.01, inertia: [1, 1, 1]}", 6,
                           "bodies.thigh.radius: give inertia or radius, not both"),
    "not_positive_definite": ("radius: 0.01}", "inertia: [0.1, 0.1, 0]}", 6,
                              "bodies.thigh.inertia: the inertia tensor is not positive definite"),
    "products_break_triangle": ("radius: 0.01}", "inertia: [1, 1, 1], products: [0.9, 0, 0]}", 6,
                                "bodies.thigh.inertia: the inertia tensor is not a physical body's"),
    "moments_break_triangle": ("radius: 0.01}", "inertia: [1, 1, 3]}", 6, "the triangle inequality (3 > 1 + 1)"),
    "asymmetric_3x3": ("radius: 0.01}", "inertia: [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]}", 6,
                       "bodies.thigh.inertia: a 3 x 3 inertia must be symmetric"),
    "zero_axis": ("torque_limit: 10}", "torque_limit: 10, axes: [[0, 0, 0], [0, 1, 0]]}", 9,
                  "joints.hip.axes[0]: axis [0, 0, 0] is zero; expected a non-zero direction [x, y, z]"),
    "hooke_not_perpendicular": ("torque_limit: 10}", "torque_limit: 10, axes: [[1, 0, 0], [1, 1, 0]]}", 9,
                                "joints.hip.axes: a hooke joint's two axes must be perpendicular"),
    "axis_on_hooke": ("torque_limit: 10}", "torque_limit: 10, axis: [1, 0, 0]}", 9,
                      "joints.hip.axis: 'axis' is not allowed on a hooke joint (allowed: type, parent, child"),
    "not_a_rotation": ("torque_limit: 10}", "torque_limit: 10, orientation: {matrix: [[1, 0, 0], [0, 1, 0], [0, 0.5, 1]]}}",
                       9, ("joints.hip.orientation.matrix: matrix [[1, 0, 0], [0, 1, 0], [0, 0.5, 1]] is not a rotation: "
                       "its rows are not orthonormal")),
    "reflection": ("torque_limit: 10}", "torque_limit: 10, orientation: {matrix: [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}}",
                   9, "is a reflection (determinant −1), not a rotation; flip the sign of one row"),
    "two_orientation_forms": ("torque_limit: 10}", "torque_limit: 10, orientation: {yaw: 1, axis: [0, 0, 1]}}", 9,
                              "joints.hip.orientation: give one form of orientation, got angles and axis-angle"),
    "angle_without_axis": ("torque_limit: 10}", "torque_limit: 10, orientation: {angle: 1}}", 9,
                           "an axis-angle orientation needs both axis: [x, y, z] and angle: (rad)"),
    "range_beyond_pi": ("torque_limit: 10}", "torque_limit: 10, range: {pitch: [-4, 4]}}", 9,
                        "joints.hip.range.pitch: expected bounds within -pi to pi"),
    "range_unknown_coordinate": ("torque_limit: 10}", "torque_limit: 10, range: {yaw: [-1, 1]}}", 9,
                                 "joints.hip.range.yaw: unknown field 'yaw' (allowed: roll, pitch: the coordinates"),
    "range_as_list_on_hooke": ("torque_limit: 10}", "torque_limit: 10, range: [-1, 1]}", 9,
                               "a hooke joint's range is a mapping from coordinate (roll, pitch) to [lower, upper]"),
    "speed_without_limit": ("torque_limit: 10}", "torque_limit: {roll: 10}, max_speed: 20}", 9,
                            "joints.hip.max_speed: max_speed of coordinate 'pitch' needs a finite torque limit"),
    "floating_not_at_world": ("base: {type: floating, parent: world, child: trunk}\n  hip: {type: hooke, parent: trunk",
                              "base: {type: hooke, parent: world, child: trunk}\n  hip: {type: floating, parent: trunk",
                              9, "joints.hip.parent: a floating joint must have parent 'world'"),
    "floating_axis": ("parent: world, child: trunk}", "parent: world, child: trunk, axis: [1, 0, 0]}", 8,
                      "joints.base.axis: 'axis' is not allowed on a floating joint"),
    "state_length": ("q: [0, 0, 1, 0, 0, 0, 0, 0]", "q: [0, 0, 1, 0, 0, 0, 0]", 15,
                     ("task.initial.q: expected 8 values (one per coordinate: base.x, base.y, base.z, base.yaw, "
                     "base.roll, base.pitch, hip.roll, hip.pitch), got 7")),
    "final_bounds_unknown_coordinate": ("final: {q: free, v: free}",
                                        "final: {q: free, v: free}\n  final_bounds: {joints: {base.h: [0, 1]}}", 17,
                                        "task.final_bounds.joints.base.h: unknown coordinate 'base.h' (allowed: base.x"),
    "final_bounds_unknown_body": ("final: {q: free, v: free}",
                                  "final: {q: free, v: free}\n  final_bounds: {bodies: {shin: {pitch: [0, 1]}}}", 17,
                                  "task.final_bounds.bodies.shin: unknown body 'shin' (allowed: trunk, thigh)"),
    "final_bounds_unknown_angle": ("final: {q: free, v: free}",
                                   "final: {q: free, v: free}\n  final_bounds: {bodies: {thigh: {tilt: [0, 1]}}}", 17,
                                   "unknown field 'tilt' (allowed: yaw, roll, pitch)"),
    "final_bounds_order": ("final: {q: free, v: free}",
                           "final: {q: free, v: free}\n  final_bounds: {joints: {base.z: [1, 0.2]}}", 17,
                           "task.final_bounds.joints.base.z: expected [lower, upper] with lower < upper, got [1, 0.2]"),
    "torque_mapping_on_revolute": ("type: hooke, parent: trunk, child: thigh, parent_point: [0.2, 0, 0], torque_limit: 10",
                                   "parent: trunk, child: thigh, parent_point: [0.2, 0, 0], torque_limit: {pitch: 1}", 9,
                                   "joints.hip.torque_limit: a revolute joint has one coordinate: torque_limit is one number"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_3d_input_is_refused_with_its_line(case: str) -> None:
    old, new, line, expected = HOSTILE[case]
    assert old in LEG3D, case
    text = LEG3D.replace(old, new, 1)
    if case == "torque_mapping_on_revolute":
        text = text.replace("0, 0, 0, 0, 0, 0, 0, 0]", "0, 0, 0, 0, 0, 0, 0]")
    problems = _problems(text)
    matching = [p for p in problems if expected in str(p)]
    assert matching, "\n".join(map(str, problems))
    assert matching[0].line == line and matching[0].file == "leg3d.yaml"


MINIMAL_2D = """\
name: leg
dimension: 2
formulation: relative
bodies:
  thigh: {mass: 2.0, length: 0.4}
joints:
  hip: {parent: world, child: thigh}
task:
  nodes: 10
  time_step: 0.05
  initial: {q: [0]}
  final: {q: [1]}
"""

WRONG_DIMENSION = {
    "orientation_in_2d": ("child: thigh}", "child: thigh, orientation: {yaw: 1}}", 7,
                          ("joints.hip.orientation: unknown field 'orientation' (allowed: type, parent, child, "
                          "parent_point, child_point, actuated, torque_limit, range, max_speed); 'orientation' is only "
                          "in a 3D model (dimension: 3)")),
    "hooke_in_2d": ("parent: world", "type: hooke, parent: world", 7,
                    ("joints.hip.type: unknown value 'hooke' (allowed: revolute, floating, prismatic); 'hooke' is only "
                    "in a 3D model (dimension: 3)")),
    "axis_on_2d_revolute": ("child: thigh}", "child: thigh, axis: [1, 0]}", 7,
                            "'axis' is only on a prismatic joint in 2D (any axis in a 3D model)"),
    "tip_in_2d": ("length: 0.4}", "length: 0.4, tip: [0, -0.4]}", 5,
                  "bodies.thigh.tip: unknown field 'tip' (allowed: mass, length, com, inertia); 'tip' is only in a 3D model"),
    "zero_prismatic_axis": ("parent: world, child: thigh}", "type: prismatic, parent: world, child: thigh, axis: [0, 0]}",
                            7, "joints.hip.axis: axis [0, 0] is zero; expected a non-zero direction [x, z]"),
    "point_3d_in_2d_is_unchanged": ("child: thigh}", "child: thigh, child_point: [0, 0, 0]}", 7,
                                    "joints.hip.child_point: expected 2 values [x, z], got 3"),
}


@pytest.mark.parametrize("case", sorted(WRONG_DIMENSION))
def test_fields_of_the_other_dimension_are_refused(case: str) -> None:
    old, new, line, expected = WRONG_DIMENSION[case]
    assert old in MINIMAL_2D
    problems = _problems(MINIMAL_2D.replace(old, new, 1))
    matching = [p for p in problems if expected in str(p)]
    assert matching, "\n".join(map(str, problems))
    assert matching[0].line == line


def test_a_3d_file_refuses_a_2d_scalar_point_length_in_the_contact() -> None:
    problems = _problems(LEG3D.replace("foot: {body: thigh}", "foot: {body: thigh, point: [0, -0.25]}"))
    assert [str(p) for p in problems] == [
        "leg3d.yaml:11: contacts.foot.point: expected 3 values [x, y, z], got 2 (a 3D model)"]


def test_the_docs_3d_example_loads() -> None:
    """docs/model-format.md's complete 3D example is a valid model with the counts it claims."""
    text = (ROOT / "docs" / "model-format.md").read_text(encoding="utf-8")
    section = text[text.index("## 3D models"):]
    block = section[section.index("```yaml\n") + len("```yaml\n"):]
    model = parse_model(block[:block.index("```")], source="model-format.md")
    assert model.name == "hopper3d" and model.n_coordinates == 9
    hip = model.joint_of("thigh")
    assert hip.coordinate_torque_limits == (60.0, 117.72) and hip.coordinate_max_speeds == (20.0, 20.0)


def test_schema_3d_joint_is_the_spatial_table() -> None:
    """$defs/joint3's type enum is the spatial registry, its fields are the table's vocabulary,
    and every spatial row's fields are among them; the 2D prismatic joint adds only axis."""
    from absgen.model import schema
    from absgen.model.joints import (
        COMMON_FIELDS,
        GEOMETRY_FIELDS,
        OPTIONAL_FIELDS,
        joint_types,
    )

    defs = schema()["$defs"]
    joint3 = defs["joint3"]["properties"]
    assert joint3["type"]["enum"] == list(joint_types(3))
    assert set(joint3) == {*COMMON_FIELDS, *OPTIONAL_FIELDS, *GEOMETRY_FIELDS}
    for kind in joint_types(3).values():
        assert set(kind.fields) | set(kind.geometry) <= set(joint3)
    assert set(defs["planar_prismatic_joint"]["properties"]) - set(defs["joint"]["properties"]) == {"axis"}
    assert joint_types(2)["prismatic"].geometry == ("axis",)


PLANAR_CHAIN = """\
name: chain
dimension: 2
formulation: relative
bodies:
  link1: {mass: 1.0, length: 0.5}
  link2: {mass: 2.0, length: 0.3, com: [0.05, -0.1], inertia: 0.02}
joints:
  j1: {parent: world, child: link1}
  j2: {parent: link1, child: link2}
task:
  nodes: 10
  time_step: 0.05
  initial: {q: [0, 0]}
  final: {q: [1, 0]}
"""

SPATIAL_CHAIN = """\
name: chain
dimension: 3
formulation: relative
bodies:
  link1: {mass: 1.0, length: 0.5, inertia: [0.0208333333333333333, 0.0208333333333333333, 0.001]}
  link2: {mass: 2.0, length: 0.3, com: [0.05, 0, -0.1], inertia: [0.02, 0.02, 0.001]}
joints:
  j1: {parent: world, child: link1, axis: [0, 1, 0]}
  j2: {parent: link1, child: link2}
task:
  nodes: 10
  time_step: 0.05
  initial: {q: [0, 0]}
  final: {q: [1, 0]}
"""


@pytest.mark.parametrize("formulation", ["relative", "absolute"])
def test_a_planar_model_written_in_3d_has_the_same_dynamics(formulation: str) -> None:
    """The 2D file and its 3D transcription (axes along y, [x, z] -> [x, 0, z], Iyy as in 2D)
    give the same mass matrix and gravity terms in the pitch coordinates (relative: the joint
    angles; absolute: each body's world pitch, the last of its three ZXY angles)."""
    planar = dynamics.derive(parse_model(PLANAR_CHAIN), formulation).functions()
    spatial = dynamics.derive(parse_model(SPATIAL_CHAIN), formulation).functions()
    pitch = [0, 1] if formulation == "relative" else [2, 5]
    for q2 in ([0.3, -0.7], [1.2, 0.4]):
        q3 = np.zeros(2 if formulation == "relative" else 6)
        q3[pitch] = q2
        M2, M3 = np.array(planar["mass_matrix"](q2)), np.array(spatial["mass_matrix"](q3))
        np.testing.assert_allclose(M3[np.ix_(pitch, pitch)], M2, atol=1e-12)
        np.testing.assert_allclose(np.array(spatial["gravity"](q3))[pitch], np.array(planar["gravity"](q2)), atol=1e-12)
