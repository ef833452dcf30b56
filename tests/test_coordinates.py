"""Body orientations as rotations (absgen.physics.coordinates with absgen.physics.rotations): each frame's matrix
is rotation_y of the body's world angle, found here apart from the code (sums of joint angles
along the tree, or the absolute coordinate itself), and its angular-velocity Jacobian gives
ω = vee(Ṙ Rᵀ) with Ṙ from CasADi's own derivative of that matrix."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from absgen.physics import rotations
from absgen.physics.coordinates import build_coordinates
from absgen.model import WORLD, Model, parse_model

HOPPER = """\
name: hop
dimension: 2
formulation: absolute
bodies:
  body: {mass: 5, length: 0.4, com: [0, 0.2]}
  thigh: {mass: 1, length: 0.3}
  shank: {mass: 0.5, length: 0.3}
  tail: {mass: 0.3, length: 0.2}
joints:
  base: {type: floating, parent: world, child: body}
  hip: {parent: body, child: thigh, parent_point: [0, 0]}
  knee: {parent: thigh, child: shank, child_point: [0.01, 0.02]}
  wag: {parent: body, child: tail, parent_point: [-0.1, 0.1]}
task:
  nodes: 5
  time_step: 0.1
  initial: {q: [0, 0.5, 0, 0.4, -0.8, 0]}
  final: {q: [1, 0.5, 0, 0.4, -0.8, 0]}
"""

CHAIN = HOPPER.replace("  base: {type: floating, parent: world, child: body}\n",
                       "  base: {parent: world, child: body, parent_point: [0.1, 1.0]}\n").replace(
    "[0, 0.5, 0, 0.4, -0.8, 0]", "[0, 0.4, -0.8, 0]").replace("[1, 0.5, 0, 0.4, -0.8, 0]", "[1, 0.4, -0.8, 0]")

RNG = np.random.default_rng(7)


def world_angles(model: Model, formulation: str, q: np.ndarray) -> dict[str, float]:
    """Each body's world pitch: the sum of joint angles from the world (relative), or its own
    coordinate, the last one its joint owns (absolute); a floating base's pitch in both."""
    angles: dict[str, float] = {WORLD: 0.0}
    start = 0
    for joint in model.joints:
        own = q[start:start + joint.dofs]
        start += joint.dofs
        relative = formulation == "relative" and joint.parent != WORLD
        angles[joint.child] = angles[joint.parent] + own[-1] if relative else own[-1]
    return angles


@pytest.mark.parametrize("text", [HOPPER, CHAIN], ids=["floating", "fixed"])
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_frames_carry_rotation_y_of_the_world_angle(text: str, formulation: str) -> None:
    model = parse_model(text)
    coords = build_coordinates(model, formulation)
    out = []
    for body in model.bodies:
        orientation = coords.frames[body.name].orientation
        assert orientation.sequence is rotations.PLANAR and orientation.angles.shape == (1, 1)
        out += [orientation.matrix, orientation.angles]
    f = ca.Function("f", [coords.q], out)
    for _ in range(5):
        q = RNG.uniform(-2, 2, coords.nq)
        expected = world_angles(model, formulation, q)
        values = f(q)
        for i, body in enumerate(model.bodies):
            np.testing.assert_allclose(np.array(values[2 * i]), rotations.rotation_y(expected[body.name]), atol=1e-14)
            assert float(values[2 * i + 1]) == pytest.approx(expected[body.name], abs=1e-14)


@pytest.mark.parametrize("text", [HOPPER, CHAIN], ids=["floating", "fixed"])
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_omega_jacobian_is_vee_of_rdot_rt(text: str, formulation: str) -> None:
    """ω = J_ω q̇ = vee(Ṙ Rᵀ), Ṙ = ∂R/∂q q̇ by CasADi; in the plane ω = (0, θ̇, 0)."""
    model = parse_model(text)
    coords = build_coordinates(model, formulation)
    v = ca.SX.sym("v", coords.nq)
    residuals, planar = [], []
    for body in model.bodies:
        orientation = coords.frames[body.name].orientation
        R = orientation.matrix
        Rdot = ca.reshape(ca.jtimes(ca.reshape(R, 9, 1), coords.q, v), 3, 3)
        omega = orientation.omega_jacobian @ v
        residuals.append(omega - rotations.vee(Rdot @ R.T))
        planar.append(ca.vertcat(omega[0], omega[2], omega[1] - ca.jtimes(orientation.angles, coords.q, v)))
    f = ca.Function("f", [coords.q, v], [ca.vertcat(*residuals), ca.vertcat(*planar)])
    for _ in range(5):
        residual, off_plane = f(RNG.uniform(-2, 2, coords.nq), RNG.normal(size=coords.nq))
        assert np.max(np.abs(np.array(residual))) <= 1e-13
        assert np.max(np.abs(np.array(off_plane))) == 0.0


def test_floating_base_origin_and_pitch_are_its_coordinates() -> None:
    model = parse_model(HOPPER)
    for formulation in ("absolute", "relative"):
        coords = build_coordinates(model, formulation)
        frame = coords.frames["body"]
        f = ca.Function("f", [coords.q], [frame.origin, frame.orientation.angles])
        origin, pitch = f([0.3, 0.7, -0.2, 0, 0, 0])
        np.testing.assert_array_equal(np.array(origin).ravel(), [0.3, 0.0, 0.7])
        assert float(pitch) == -0.2


def test_the_planar_angular_jacobian_is_the_angle_gradient_itself() -> None:
    """The y row of J_ω is ∂θ/∂q node for node, which keeps the generated C of planar models
    byte-identical to the scalar-angle derivation (tests/test_codegen.py's goldens check the C)."""
    coords = build_coordinates(parse_model(CHAIN), "relative")
    for frame in coords.frames.values():
        row = frame.orientation.omega_jacobian[1, :]
        assert ca.is_equal(row, ca.jacobian(frame.orientation.angles, coords.q), 10)
