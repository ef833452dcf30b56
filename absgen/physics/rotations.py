"""Rotations from Euler angles: rotation matrices and angular-velocity maps, in CasADi and numpy.

An :class:`EulerSequence` names the axes of successive *intrinsic* rotations (each about the
frame produced by the ones before): angles θ = (θ1, …, θk) about axes a1, …, ak give the
world-from-body rotation

    R(θ) = R_a1(θ1) R_a2(θ2) ⋯ R_ak(θk),

and the angular velocity is linear in the angle rates, ω = E(θ) θ̇, with

    world frame: column i of E is R_a1(θ1) ⋯ R_a(i−1)(θ(i−1)) ê_ai,
    body frame:  E_body = Rᵀ E_world  (column i is (R_a(i+1) ⋯ R_ak)ᵀ ê_ai).

E is singular where det E = 0; for three distinct axes det E = ±cos θ2 (the middle angle).

Sequences:

- ``PLANAR`` (``Y``): one angle about +y, the planar models' pitch (x–z plane, z up). R is
  ``rotation_y`` and E = ê_y, so a planar body's ω is (0, θ̇, 0) and rotations compose by
  adding angles — the 2D special case, never singular.
- ``SPATIAL`` (``ZXY``: yaw ψ about z, then roll φ about the new x, then pitch θ about the new
  y; R = R_z(ψ) R_x(φ) R_y(θ)), absgen's choice for 3D world angles. Its singularity is at roll
  φ = ±π/2 (a body turned on its side), not at pitch ±π/2 as for the aerospace ZYX: a legged
  robot's links swing widely in pitch (a thigh or calf passes horizontal in a stride, a trunk
  pitches on landing) but roll little (hip abduction, trunk roll: a fraction of π/2), and
  hanging, standing and level poses have φ = 0, where |det E| = 1 is largest. Pitch is
  applied last, so with ψ = φ = 0 the matrix is the planar ``rotation_y(θ)``: a 2D model
  written in 3D has the same pitch.
- ``TAIT_BRYAN``: every sequence of three distinct axes (ZXY, ZYX, YXZ, YZX, XYZ, XZY), each
  angle named after its axis (x roll, y pitch, z yaw), singular where its middle angle is ±π/2:
  a body whose motion passes ZXY's singularity (turned on its side) names another in its
  model file's ``euler`` (ZYX is singular at pitch ±π/2, XZY and YZX at yaw ±π/2).

Every function takes either CasADi (SX, MX or DM) or numpy/float angles and answers in kind.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import casadi as ca
import numpy as np

Frame = Literal["world", "body"]


@dataclass(frozen=True)
class EulerSequence:
    """Successive intrinsic rotations about body axes ``axes`` (0 = x, 1 = y, 2 = z), the angles
    called ``angle_names``; ``name`` spells the axes (``ZXY``)."""

    name: str
    axes: tuple[int, ...]
    angle_names: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(self.axes) != len(self.angle_names) or not all(a in (0, 1, 2) for a in self.axes):
            raise ValueError(f"EulerSequence {self.name!r}: one axis in 0..2 per angle name")
        if any(a == b for a, b in zip(self.axes, self.axes[1:])):
            raise ValueError(f"EulerSequence {self.name!r}: successive axes must differ")

    @property
    def size(self) -> int:
        """Number of angles."""
        return len(self.axes)

    @property
    def unit_axes(self) -> tuple[tuple[float, float, float], ...]:
        """The axes as unit vectors: ((0, 0, 1), (1, 0, 0), (0, 1, 0)) for ZXY."""
        return tuple(_unit(a) for a in self.axes)


PLANAR = EulerSequence("Y", (1,), ("pitch",))
"""The planar pitch about +y."""
SPATIAL = EulerSequence("ZXY", (2, 0, 1), ("yaw", "roll", "pitch"))
"""absgen's 3D world angles: yaw, roll, pitch (singular at roll ±π/2; see the module docstring)."""


_ANGLE_NAMES = ("roll", "pitch", "yaw")
"""The name of an angle about x, y, z (``absgen.model.joints.AXIS_SUFFIXES``)."""
TAIT_BRYAN: dict[str, EulerSequence] = {
    name: SPATIAL if name == SPATIAL.name else EulerSequence(
        name, tuple("XYZ".index(c) for c in name), tuple(_ANGLE_NAMES["XYZ".index(c)] for c in name))
    for name in ("ZXY", "ZYX", "YXZ", "YZX", "XYZ", "XZY")}
"""Every Tait–Bryan sequence by name (``absgen.model.joints.EULER_SEQUENCES``), ``SPATIAL`` for
ZXY; each angle named after its axis, singular where the middle angle is ±π/2."""


def sequence_named(name: str) -> EulerSequence:
    """The spatial sequence called ``name`` (a body's ``euler``): ``SPATIAL`` for "ZXY"."""
    try:
        return TAIT_BRYAN[name]
    except KeyError:
        raise ValueError(f"unknown Euler sequence {name!r} (allowed: {', '.join(TAIT_BRYAN)})") from None


def sequence_about(axes: tuple[tuple[float, float, float], ...]) -> EulerSequence:
    """The sequence of rotations about the given unit axes: ``PLANAR`` for ((0, 1, 0),);
    ValueError for axes that are not a registered sequence."""
    for sequence in (PLANAR, *TAIT_BRYAN.values()):
        if tuple(axes) == sequence.unit_axes:
            return sequence
    raise ValueError(f"no Euler sequence about the axes {axes} (known: {PLANAR.name}, {', '.join(TAIT_BRYAN)})")


def elementary(axis: int, angle: Any) -> Any:
    """R_axis(angle), the rotation by ``angle`` about x (0), y (1) or z (2) (right-handed)."""
    if _is_casadi(angle):
        c, s = ca.cos(angle), ca.sin(angle)
        rows = _elementary_rows(axis, c, s)
        return ca.vertcat(*[ca.horzcat(*row) for row in rows])
    c, s = np.cos(angle), np.sin(angle)
    return np.array(_elementary_rows(axis, c, s), dtype=float)


def rotation_y(theta: Any) -> Any:
    """World-from-body rotation about +y: body x̂ maps to (cos θ, 0, −sin θ)."""
    return elementary(1, theta)


def rotation_matrix(sequence: EulerSequence, angles: Any) -> Any:
    """R(θ) = R_a1(θ1) ⋯ R_ak(θk), world from body (3 × 3)."""
    R = None
    for i, axis in enumerate(sequence.axes):
        Ri = elementary(axis, _entry(angles, i))
        R = Ri if R is None else R @ Ri
    return R


def angular_velocity_map(sequence: EulerSequence, angles: Any, frame: Frame = "world") -> Any:
    """E(θ) (3 × k) with ω = E(θ) θ̇, ω in world (default) or body coordinates."""
    if frame not in ("world", "body"):
        raise ValueError(f"frame must be 'world' or 'body', got {frame!r}")
    casadi = _is_casadi(angles)
    if frame == "body":
        return _body_map(sequence, angles, casadi)
    columns, R = [], None
    for i, axis in enumerate(sequence.axes):
        unit = ca.DM(_unit(axis)) if casadi else np.array(_unit(axis))
        columns.append(unit if R is None else R @ unit)  # R = rotations applied before this one
        Ri = elementary(axis, _entry(angles, i))
        R = Ri if R is None else R @ Ri
    return ca.horzcat(*columns) if casadi else np.column_stack(columns)


def _body_map(sequence: EulerSequence, angles: Any, casadi: bool) -> Any:
    """E_body = Rᵀ E_world built directly: column i is (R_a(i+1) ⋯ R_ak)ᵀ ê_ai, accumulated from
    the last rotation back (a few operations, where Rᵀ E would multiply out two products)."""
    columns: list[Any] = [None] * sequence.size
    P = None  # R_a(i+1) ⋯ R_ak
    for i in reversed(range(sequence.size)):
        axis = sequence.axes[i]
        unit = ca.DM(_unit(axis)) if casadi else np.array(_unit(axis))
        columns[i] = unit if P is None else P.T @ unit
        Ri = elementary(axis, _entry(angles, i))
        P = Ri if P is None else Ri @ P
    return ca.horzcat(*columns) if casadi else np.column_stack(columns)


def angular_velocity(sequence: EulerSequence, angles: Any, rates: Any, frame: Frame = "world") -> Any:
    """ω = E(θ) θ̇ (3-vector) in the world (default) or body frame."""
    E = angular_velocity_map(sequence, angles, frame)
    return E @ (rates if _is_casadi(E) else np.asarray(rates, dtype=float).reshape(-1))


def map_determinant(sequence: EulerSequence, angles: Any) -> Any:
    """det E(θ) of a three-angle sequence (±cos of the middle angle), 0 at its singularity; 1.0
    for the one-angle planar sequence, which is never singular."""
    if sequence.size != 3:
        return 1.0
    E = angular_velocity_map(sequence, angles)
    return ca.det(E) if _is_casadi(E) else float(np.linalg.det(E))


def rotation_about(axis: tuple[float, float, float], angle: Any) -> Any:
    """Rotation by ``angle`` about the unit vector ``axis`` (Rodrigues: I + sin θ [a]× + (1 − cos θ)
    [a]×²); the elementary rotation when the axis is +x, +y or +z, so those stay as simple."""
    a = tuple(float(x) for x in axis)
    for k in range(3):
        if a == _unit(k):
            return elementary(k, angle)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    if _is_casadi(angle):
        return ca.DM.eye(3) + ca.sin(angle) * ca.DM(K) + (1 - ca.cos(angle)) * ca.DM(K @ K)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def euler_angles(sequence: EulerSequence, R: Any) -> Any:
    """The angles θ of ``sequence`` with R(θ) = R (the inverse of ``rotation_matrix``), for the
    planar and every Tait–Bryan sequence. With axes (a, b, c) and ε = +1 for a cyclic order
    (xyz, yzx, zxy), −1 otherwise: θ2 = asin(ε R_ac) ∈ [−π/2, π/2], θ1 = atan2(−ε R_bc, R_cc),
    θ3 = atan2(−ε R_ab, R_aa) (valid away from the singularity cos θ2 = 0). ZXY: φ = asin R21,
    θ = atan2(−R20, R22), ψ = atan2(−R01, R11). PLANAR: θ = atan2(R02, R00)."""
    casadi = _is_casadi(R)
    atan2, asin = (ca.atan2, ca.asin) if casadi else (np.arctan2, np.arcsin)
    if sequence is PLANAR:
        angles = [atan2(R[0, 2], R[0, 0])]
    elif sequence.name in TAIT_BRYAN and sequence == TAIT_BRYAN[sequence.name]:
        a, b, c = sequence.axes
        cyclic = (b - a) % 3 == 1  # ε = +1: the signs as written, so ZXY's expressions stay as they were
        middle = asin(middle_angle_sine(sequence, R))
        angles = ([atan2(-R[b, c], R[c, c]), middle, atan2(-R[a, b], R[a, a])] if cyclic
                  else [atan2(R[b, c], R[c, c]), middle, atan2(R[a, b], R[a, a])])
    else:
        raise ValueError(f"no inverse for the Euler sequence {sequence.name}")
    return ca.vertcat(*angles) if casadi else np.array(angles, dtype=float)


def middle_angle_sine(sequence: EulerSequence, R: Any) -> Any:
    """sin θ2 of a Tait–Bryan ``sequence``'s middle angle with R(θ) = R: ε R_ac (``euler_angles``'
    asin argument), an entry of R, smooth everywhere, where asin's derivative is not at θ2 = ±π/2.
    ZXY: sin(roll) = R21."""
    a, b, c = sequence.axes
    return R[a, c] if (b - a) % 3 == 1 else -R[a, c]


def skew(s: Any) -> Any:
    """[s]×, the matrix of s × · (the inverse of ``vee``)."""
    rows = [[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]]
    if _is_casadi(s):
        return ca.vertcat(*[ca.horzcat(*row) for row in rows])
    return np.array(rows, dtype=float)


def vee(S: Any) -> Any:
    """The vector s of a skew-symmetric matrix S = [s]× (s × x = S x): (S32, S13, S21)."""
    if _is_casadi(S):
        return ca.vertcat(S[2, 1], S[0, 2], S[1, 0])
    S = np.asarray(S)
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def _elementary_rows(axis: int, c: Any, s: Any) -> list[list[Any]]:
    """Rows of the rotation about ``axis`` with cos c and sin s."""
    if axis == 0:
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == 1:
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    if axis == 2:
        return [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    raise ValueError(f"axis must be 0 (x), 1 (y) or 2 (z), got {axis!r}")


def _unit(axis: int) -> tuple[float, float, float]:
    """ê_axis as a tuple."""
    return tuple(1.0 if k == axis else 0.0 for k in range(3))  # type: ignore[return-value]


def _entry(angles: Any, i: int) -> Any:
    """Angle i of a CasADi vector, numpy array, sequence or (for one angle) a scalar."""
    if _is_casadi(angles):
        return angles[i]
    values = np.atleast_1d(np.asarray(angles, dtype=float)).reshape(-1)
    return values[i]


def _is_casadi(value: Any) -> bool:
    """True for CasADi SX, MX and DM values (answers stay symbolic / CasADi)."""
    return isinstance(value, (ca.SX, ca.MX, ca.DM))
