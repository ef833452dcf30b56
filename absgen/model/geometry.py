"""Geometry of a model file's bodies and joints, from plain (schema-checked) data.

Shared by the semantic checks (``spatial``), which call these on values that may be wrong and
report what is wrong, and by ``assemble``, which calls them on checked values. Everything here is
plain Python and numpy on floats; nothing raises on user input (a problem comes back as text).

- Vectors: a 2D file writes ``[x, z]`` (stored as (x, 0, z)), a 3D file ``[x, y, z]``.
- Directions (``axis``, ``axes``, an orientation's axis) are normalised; a zero one is refused.
- Orientations (the joint frame in the parent's): ZXY angles ``{yaw, roll, pitch}``, a matrix
  ``{matrix: rows}`` (a proper rotation to ``ROTATION_TOLERANCE``, then projected onto the
  nearest exact rotation), or ``{axis, angle}``.
- Inertia: ``[Ixx, Iyy, Izz]`` (+ ``products``), a 3 × 3 list, or ``radius`` (a uniform solid
  cylinder along the link). A physical tensor is positive definite and its principal moments
  satisfy the triangle inequalities (each at most the sum of the other two).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .types import IDENTITY, Mat3, Vec3

ROTATION_TOLERANCE = 1e-6
"""How far from orthonormal (|RᵀR − I| entries) a written rotation matrix may be (rounding)."""
PERPENDICULAR_TOLERANCE = 1e-6
"""Largest |a1·a2| of a Hooke's joint's normalised axes; a2 is then made exactly perpendicular."""
SYMMETRY_TOLERANCE = 1e-9
"""Largest |I − Iᵀ| entry (relative to the largest entry) of a 3 × 3 inertia."""
PHYSICAL_TOLERANCE = 1e-9
"""Relative slack on positive definiteness and the triangle inequalities (a thin rod's Izz = 0
is not positive definite; a flat plate's Izz = Ixx + Iyy is allowed)."""
ZERO_LENGTH = 1e-9
"""A direction shorter than this is zero."""


def vector(values: Sequence[float], dimension: int) -> Vec3:
    """A file point as (x, y, z): ``[x, z]`` in 2D, ``[x, y, z]`` in 3D."""
    if dimension == 2:
        x, z = values
        return (float(x), 0.0, float(z))
    x, y, z = values
    return (float(x), float(y), float(z))


def direction(values: Sequence[float], dimension: int) -> Vec3 | None:
    """The unit vector along a file direction, or None if it is (numerically) zero."""
    v = np.array(vector(values, dimension))
    norm = float(np.linalg.norm(v))
    if not math.isfinite(norm) or norm < ZERO_LENGTH:
        return None
    return _tuple(v / norm)


def hooke_axes(a1: Vec3, a2: Vec3) -> tuple[Vec3, Vec3] | None:
    """(a1, a2) with a2 made exactly perpendicular to a1, or None if they are not perpendicular
    to PERPENDICULAR_TOLERANCE."""
    u, w = np.array(a1), np.array(a2)
    if abs(float(u @ w)) > PERPENDICULAR_TOLERANCE:
        return None
    w = w - (u @ w) * u
    return a1, _tuple(w / np.linalg.norm(w))


def rotation_zxy(yaw: float, roll: float, pitch: float) -> Mat3:
    """R = Rz(yaw) Rx(roll) Ry(pitch), the world (here: parent) from body rotation of ZXY angles."""
    cz, sz, cx, sx, cy, sy = (math.cos(yaw), math.sin(yaw), math.cos(roll), math.sin(roll),
                              math.cos(pitch), math.sin(pitch))
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return _matrix(rz @ rx @ ry)


def rotation_axis_angle(axis: Vec3, angle: float) -> Mat3:
    """Rodrigues' rotation by ``angle`` about the unit ``axis``."""
    k = np.array(axis)
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return _matrix(np.eye(3) + math.sin(angle) * cross + (1 - math.cos(angle)) * cross @ cross)


def orientation(spec: Mapping[str, Any]) -> tuple[Mat3 | None, str | None]:
    """(R, None) for a checked-shape orientation mapping, or (None, what is wrong)."""
    forms = [name for name, keys in (("angles", ("yaw", "roll", "pitch")), ("matrix", ("matrix",)),
                                     ("axis-angle", ("axis", "angle"))) if any(k in spec for k in keys)]
    if len(forms) > 1:
        return None, (f"give one form of orientation, got {' and '.join(forms)} (allowed: {{yaw, roll, "
                      "pitch}, {matrix: [[..], [..], [..]]} or {axis: [x, y, z], angle: ..})")
    if "matrix" in spec:
        return _proper_rotation(spec["matrix"])
    if "axis" in spec or "angle" in spec:
        if "axis" not in spec or "angle" not in spec:
            return None, "an axis-angle orientation needs both axis: [x, y, z] and angle: (rad)"
        unit = direction(spec["axis"], 3)
        if unit is None:
            return None, "the orientation's axis is zero (expected a non-zero [x, y, z])"
        return rotation_axis_angle(unit, float(spec["angle"])), None
    return rotation_zxy(*(float(spec.get(k, 0.0)) for k in ("yaw", "roll", "pitch"))), None


def _proper_rotation(rows: Sequence[Sequence[float]]) -> tuple[Mat3 | None, str | None]:
    """The nearest exact rotation to ``rows`` if they are one to ROTATION_TOLERANCE."""
    R = np.array(rows, dtype=float)
    error = float(np.abs(R.T @ R - np.eye(3)).max())
    if error > ROTATION_TOLERANCE:
        return None, (f"matrix {_show(R)} is not a rotation: its rows are not orthonormal (|RᵀR − I| up to "
                      f"{error:.3g}, allowed {ROTATION_TOLERANCE:g}); write a rotation's rows, or use "
                      "{yaw, roll, pitch} angles")
    if np.linalg.det(R) < 0:
        return None, (f"matrix {_show(R)} is a reflection (determinant −1), not a rotation; "
                      "flip the sign of one row")
    u, _, vt = np.linalg.svd(R)
    return _matrix(u @ vt), None


def cylinder_inertia(mass: float, length: float, radius: float, along: Vec3) -> np.ndarray:
    """A uniform solid cylinder's inertia about its centre, axis ``along`` (unit): m r²/2 about
    the axis, m (3 r² + l²)/12 across it: I = I⊥·1 + (I∥ − I⊥) a aᵀ."""
    axial, transverse = mass * radius**2 / 2, mass * (3 * radius**2 + length**2) / 12
    a = np.array(along)
    matrix = (axial - transverse) * np.outer(a, a)
    matrix[np.diag_indices(3)] = transverse * (1 - a**2) + axial * a**2  # exact on a basis axis
    return matrix


def inertia_tensor(spec: Mapping[str, Any], length: float, tip: Vec3) -> tuple[np.ndarray | None, str | None]:
    """The 3 × 3 inertia about the COM of a 3D body spec (schema-checked shapes), or (None, why)."""
    if "radius" in spec:
        along = _unit(tip)
        return cylinder_inertia(float(spec["mass"]), length, float(spec["radius"]), along), None
    values = spec["inertia"]
    rows = [v for v in values if isinstance(v, list)]
    if rows and len(rows) != len(values):
        return None, "write inertia as three moments [Ixx, Iyy, Izz] or as three rows [[..], [..], [..]], not a mix"
    if rows:
        if "products" in spec:
            return None, "products go with inertia [Ixx, Iyy, Izz]; a 3 x 3 inertia already holds them"
        matrix = np.array(rows, dtype=float)
        scale = max(1.0, float(np.abs(matrix).max()))
        if float(np.abs(matrix - matrix.T).max()) > SYMMETRY_TOLERANCE * scale:
            return None, f"a 3 x 3 inertia must be symmetric, got {_show(matrix)}"
        return (matrix + matrix.T) / 2, None
    ixx, iyy, izz = (float(v) for v in values)
    ixy, ixz, iyz = (float(v) for v in spec.get("products", (0.0, 0.0, 0.0)))
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]), None


def physical_problem(matrix: np.ndarray) -> str | None:
    """None if ``matrix`` is a rigid body's inertia: positive definite, principal moments each at
    most the sum of the other two; else what is wrong."""
    moments = np.linalg.eigvalsh(matrix)
    scale = max(float(np.abs(moments).max()), 1e-300)
    if moments.min() <= PHYSICAL_TOLERANCE * scale:
        return (f"the inertia tensor is not positive definite (principal moments {_show(moments)}); "
                "a 3D body needs all three moments > 0 (a thin rod's Izz = 0 is not enough: give "
                "radius for a uniform cylinder, or positive moments)")
    a, b, c = sorted(float(m) for m in moments)
    if c > (a + b) * (1 + PHYSICAL_TOLERANCE):
        return (f"the inertia tensor is not a physical body's: its principal moments {_show(moments)} break "
                f"the triangle inequality ({c:.6g} > {a:.6g} + {b:.6g}); each moment must be at most the "
                "sum of the other two (check the moments and products)")
    return None


def principal_and_products(matrix: np.ndarray) -> tuple[Vec3, Vec3]:
    """((Ixx, Iyy, Izz), (Ixy, Ixz, Iyz)) of a symmetric 3 × 3."""
    return ((float(matrix[0, 0]), float(matrix[1, 1]), float(matrix[2, 2])),
            (float(matrix[0, 1]), float(matrix[0, 2]), float(matrix[1, 2])))


def _unit(v: Vec3) -> Vec3:
    n = math.sqrt(sum(x * x for x in v))
    return (0.0, 0.0, -1.0) if n < ZERO_LENGTH else (v[0] / n, v[1] / n, v[2] / n)


def _tuple(v: np.ndarray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _matrix(m: np.ndarray) -> Mat3:
    rows = tuple(_tuple(r) for r in m)
    return rows if rows != IDENTITY else IDENTITY  # type: ignore[return-value]


def _show(values: np.ndarray) -> str:
    """A vector or matrix as the user would write it in YAML, to 6 significant digits."""
    array = np.asarray(values, dtype=float)
    if array.ndim == 1:
        return "[" + ", ".join(f"{x:.6g}" for x in array) + "]"
    return "[" + ", ".join(_show(row) for row in array) + "]"
