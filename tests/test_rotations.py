"""absgen.physics.rotations against independent references: Rodrigues' formula for elementary rotations,
Pinocchio's roll-pitch-yaw matrix and its angular-velocity Jacobian, and ω = vee(Ṙ Rᵀ) from
finite differences and from CasADi's own derivative."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from helpers import rodrigues

from absgen.physics import rotations
from absgen.physics.rotations import PLANAR, SPATIAL, EulerSequence

ZYX = EulerSequence("ZYX", (2, 1, 0), ("yaw", "pitch", "roll"))  # Pinocchio's rpy, R = Rz(y) Ry(p) Rx(r)
SEQUENCES = [PLANAR, SPATIAL, ZYX, EulerSequence("XZ", (0, 2), ("a", "b"))]
RNG = np.random.default_rng(20261214)


def reference_matrix(sequence: EulerSequence, angles: np.ndarray) -> np.ndarray:
    """Intrinsic composition: the product of elementary rotations in sequence order."""
    R = np.eye(3)
    for axis, angle in zip(sequence.axes, angles):
        R = R @ rodrigues(np.eye(3)[axis], angle)
    return R


def random_angles(sequence: EulerSequence, scale: float = math.pi) -> np.ndarray:
    return RNG.uniform(-scale, scale, sequence.size)


def symbolic(sequence: EulerSequence) -> tuple[ca.SX, ca.SX]:
    theta = ca.SX.sym("theta", sequence.size)
    return theta, ca.SX.sym("rate", sequence.size)


@pytest.mark.parametrize("sequence", SEQUENCES, ids=lambda s: s.name)
def test_matrices_are_rotations_and_match_the_product_of_elementary_rotations(sequence: EulerSequence) -> None:
    theta, _ = symbolic(sequence)
    R_sx = ca.Function("R", [theta], [rotations.rotation_matrix(sequence, theta)])
    for _ in range(20):
        angles = random_angles(sequence)
        R = rotations.rotation_matrix(sequence, angles)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(R, reference_matrix(sequence, angles), atol=1e-14)
        np.testing.assert_allclose(np.array(R_sx(angles)), R, atol=1e-15)


def test_zyx_matches_pinocchio_rpy() -> None:
    """Pinocchio's rpyToMatrix(r, p, y) = Rz(y) Ry(p) Rx(r), a third-party reference."""
    for _ in range(20):
        yaw, pitch, roll = RNG.uniform(-3, 3, 3)
        np.testing.assert_allclose(rotations.rotation_matrix(ZYX, [yaw, pitch, roll]),
                                   pin.rpy.rpyToMatrix(roll, pitch, yaw), atol=1e-14)


def test_zyx_rate_map_matches_pinocchio_rpy_jacobian() -> None:
    """pin.rpy.computeRpyJacobian maps (ṙ, ṗ, ẏ) to ω in the world (WORLD) or body (LOCAL) frame."""
    for _ in range(20):
        yaw, pitch, roll = RNG.uniform(-1.5, 1.5, 3)
        for frame, reference in (("world", pin.ReferenceFrame.WORLD), ("body", pin.ReferenceFrame.LOCAL)):
            J = pin.rpy.computeRpyJacobian(np.array([roll, pitch, yaw]), reference)
            E = rotations.angular_velocity_map(ZYX, [yaw, pitch, roll], frame)
            np.testing.assert_allclose(E, J[:, ::-1], atol=1e-14)  # our rates are (ẏ, ṗ, ṙ)


@pytest.mark.parametrize("sequence", SEQUENCES, ids=lambda s: s.name)
def test_angular_velocity_is_vee_of_rdot_rt_by_finite_differences(sequence: EulerSequence) -> None:
    """ω_world = vee(Ṙ Rᵀ) and ω_body = vee(Rᵀ Ṙ), Ṙ by central differences along θ(t) = θ + t θ̇."""
    h = 1e-6
    for _ in range(10):
        angles, rates = random_angles(sequence), RNG.normal(size=sequence.size)
        R = rotations.rotation_matrix(sequence, angles)
        Rdot = (rotations.rotation_matrix(sequence, angles + h * rates)
                - rotations.rotation_matrix(sequence, angles - h * rates)) / (2 * h)
        np.testing.assert_allclose(rotations.angular_velocity(sequence, angles, rates, "world"),
                                   rotations.vee(Rdot @ R.T), atol=1e-8)
        np.testing.assert_allclose(rotations.angular_velocity(sequence, angles, rates, "body"),
                                   rotations.vee(R.T @ Rdot), atol=1e-8)


@pytest.mark.parametrize("sequence", SEQUENCES, ids=lambda s: s.name)
def test_angular_velocity_map_equals_casadi_derivative(sequence: EulerSequence) -> None:
    """The same identity exactly: Ṙ = Σ ∂R/∂θ_i θ̇_i from CasADi's forward derivative."""
    theta, rate = symbolic(sequence)
    R = rotations.rotation_matrix(sequence, theta)
    Rdot = ca.reshape(ca.jtimes(ca.reshape(R, 9, 1), theta, rate), 3, 3)
    check = ca.Function("check", [theta, rate], [
        rotations.angular_velocity(sequence, theta, rate, "world") - rotations.vee(Rdot @ R.T),
        rotations.angular_velocity(sequence, theta, rate, "body") - rotations.vee(R.T @ Rdot),
        Rdot @ R.T + (Rdot @ R.T).T,  # Ṙ Rᵀ is skew-symmetric
    ])
    for _ in range(10):
        for residual in check(random_angles(sequence), RNG.normal(size=sequence.size)):
            assert np.max(np.abs(np.array(residual))) <= 1e-13


def test_planar_sequence_is_rotation_about_y() -> None:
    """The 2D special case: R = rotation_y(θ), x̂ ↦ (cos θ, 0, −sin θ), ω = (0, θ̇, 0)."""
    for theta in RNG.uniform(-4, 4, 10):
        c, s = math.cos(theta), math.sin(theta)
        explicit = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        np.testing.assert_allclose(rotations.rotation_matrix(PLANAR, theta), explicit, atol=0)
        np.testing.assert_allclose(rotations.rotation_y(theta), explicit, atol=0)
        np.testing.assert_allclose(rotations.rotation_y(theta) @ [1, 0, 0], [c, 0, -s], atol=0)
        for frame in ("world", "body"):
            np.testing.assert_allclose(rotations.angular_velocity_map(PLANAR, [theta], frame), [[0], [1], [0]],
                                       atol=1e-15)
        # a 2D model written in 3D: zero yaw and roll give the planar pitch
        np.testing.assert_allclose(rotations.rotation_matrix(SPATIAL, [0.0, 0.0, theta]), explicit, atol=1e-15)
        np.testing.assert_allclose(rotations.angular_velocity(SPATIAL, [0.0, 0.0, theta], [0.0, 0.0, 0.7]),
                                   [0.0, 0.7, 0.0], atol=1e-15)
    theta = ca.SX.sym("theta")
    same = ca.simplify(rotations.rotation_y(theta) - ca.vertcat(
        ca.horzcat(ca.cos(theta), 0, ca.sin(theta)), ca.horzcat(0, 1, 0), ca.horzcat(-ca.sin(theta), 0, ca.cos(theta))))
    assert all(same[i].is_zero() for i in range(9))


def test_spatial_sequence_is_singular_at_roll_not_pitch() -> None:
    """det E = cos(roll) for yaw-roll-pitch: 1 in hanging, standing and level poses and with a link
    pitched horizontal (±π/2), 0 only for a body on its side; ZYX is singular at pitch ±π/2."""
    for yaw, roll, pitch in RNG.uniform(-3, 3, (10, 3)):
        assert rotations.map_determinant(SPATIAL, [yaw, roll, pitch]) == pytest.approx(math.cos(roll), abs=1e-14)
    for pitch in (0.0, math.pi / 2, -math.pi / 2, math.pi):
        assert abs(rotations.map_determinant(SPATIAL, [0.2, 0.0, pitch])) == pytest.approx(1.0, abs=1e-14)
        assert abs(rotations.map_determinant(ZYX, [0.2, pitch, 0.0])) == pytest.approx(abs(math.cos(pitch)), abs=1e-14)
    assert rotations.map_determinant(SPATIAL, [0.0, math.pi / 2, 0.3]) == pytest.approx(0.0, abs=1e-15)
    assert rotations.map_determinant(PLANAR, [1.0]) == 1.0


def test_casadi_and_numpy_answers_agree() -> None:
    theta, rate = symbolic(SPATIAL)
    f = ca.Function("f", [theta, rate], [rotations.angular_velocity_map(SPATIAL, theta, "body"),
                                         rotations.angular_velocity(SPATIAL, theta, rate)])
    angles, rates = random_angles(SPATIAL), RNG.normal(size=3)
    E, w = f(angles, rates)
    np.testing.assert_allclose(np.array(E), rotations.angular_velocity_map(SPATIAL, angles, "body"), atol=1e-15)
    np.testing.assert_allclose(np.array(w).ravel(), rotations.angular_velocity(SPATIAL, angles, rates), atol=1e-15)


def test_sequences_and_errors() -> None:
    assert rotations.sequence_about(((0.0, 1.0, 0.0),)) is PLANAR
    assert rotations.sequence_about(((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))) is SPATIAL
    with pytest.raises(ValueError, match="no Euler sequence about the axes"):
        rotations.sequence_about(((1.0, 0.0, 0.0),))
    with pytest.raises(ValueError, match="successive axes must differ"):
        EulerSequence("ZZ", (2, 2), ("a", "b"))
    with pytest.raises(ValueError, match="one axis in 0..2 per angle name"):
        EulerSequence("W", (3,), ("a",))
    with pytest.raises(ValueError, match="frame must be 'world' or 'body'"):
        rotations.angular_velocity_map(PLANAR, [0.0], "parent")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="axis must be 0"):
        rotations.elementary(5, 0.1)
