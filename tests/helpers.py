"""Helpers shared by the test modules: small independent re-computations, written once.

Import them by module name (pytest puts tests/ on sys.path, as for ``pinocchio_models``):
``from helpers import ancestry, dm``.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from absgen.model import WORLD, Model


def rotational(model: Model) -> dict[str, int]:
    """Body name → index of the coordinate that turns it relative to its parent (pitch for the
    floating base, the joint angle for a revolute joint)."""
    out, start = {}, 0
    for joint in model.joints:
        out[joint.child] = start + joint.dofs - 1
        start += joint.dofs
    return out


def ancestry(model: Model) -> np.ndarray:
    """L (nq × nq) with q_abs = L q_rel, from the model's tree: a body's world angle is the sum of
    the relative angles from the base to it; a floating base's x and z are the same in both
    formulations. For a fixed-base chain L is lower-triangular ones (nq = nj)."""
    index = rotational(model)
    L = np.eye(model.n_coordinates)
    for joint in model.joints:
        row = index[joint.child]
        parent = joint.parent
        while parent != WORLD:
            L[row, index[parent]] = 1.0
            parent = model.joint_of(parent).parent
    return L


def dm(x: ca.DM) -> np.ndarray:
    """A CasADi value as a dense numpy array."""
    return np.array(ca.DM(x).full())


def rel_close(a: float, b: float, tol: float) -> bool:
    """|a − b| ≤ tol · max(1, |b|)."""
    return abs(a - b) <= tol * max(1.0, abs(b))


def dense(rows: np.ndarray, cols: np.ndarray, values: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Triplets to a dense matrix, adding duplicates as Ipopt does."""
    out = np.zeros(shape)
    np.add.at(out, (rows, cols), values)
    return out


X, Y, Z = np.eye(3)
"""World axes, for ``rodrigues``."""


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """R = I + sin θ K + (1 − cos θ) K², K = [axis]× (a unit axis): written apart from absgen's matrices."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def zxy(yaw: float, roll: float, pitch: float) -> np.ndarray:
    """World-from-body rotation R = Rz(yaw) Rx(roll) Ry(pitch), the docs' Euler sequence."""
    return rodrigues(Z, yaw) @ rodrigues(X, roll) @ rodrigues(Y, pitch)


def world_pitch(R: np.ndarray) -> float:
    """The pitch of the ZXY triple of R: R[2, :] = (−cos r sin p, sin r, cos r cos p)."""
    return float(np.arctan2(-R[2, 0], R[2, 2]))


# A small spatial model: a floating trunk with one Hooke's-jointed leg and a foot contact.
LEG3D = """\
name: leg3d
dimension: 3
formulation: relative
bodies:
  trunk: {mass: 5.0, tip: [0.4, 0, 0], radius: 0.05}
  thigh: {mass: 0.6, length: 0.25, radius: 0.01}
joints:
  base: {type: floating, parent: world, child: trunk}
  hip: {type: hooke, parent: trunk, child: thigh, parent_point: [0.2, 0, 0], torque_limit: 10}
contacts:
  foot: {body: thigh}
task:
  nodes: 10
  time_step: 0.05
  initial: {q: [0, 0, 1, 0, 0, 0, 0, 0]}
  final: {q: free, v: free}
"""


def valid_option_value(name: str, entry: dict) -> str | int | float:
    """A value of Ipopt option ``name`` that its entry of the linked Ipopt's option table
    (``absgen.runtime.option_table``) admits, for corpora generated from that table: the first
    value the model-file allow-list allows when it restricts the option, else the first listed
    text, ``"x"`` for free text, or a number strictly inside the option's range."""
    from absgen.runtime import MODEL_FILE_OPTIONS

    restricted = MODEL_FILE_OPTIONS.get(name)
    if restricted:
        return restricted[0]
    if entry["type"] == "string":
        return entry["values"][0] if entry.get("values") else "x"
    lo, hi = entry["lower"], entry["upper"]
    if entry["type"] == "integer":
        first = 1 if lo is None else math.floor(lo) + 1 if entry["strict_lower"] else math.ceil(lo)
        return first if hi is None or first <= hi else math.floor(hi)
    if lo is not None and hi is not None:
        return (lo + hi) / 2
    return 1.0 if lo is None and hi is None else lo + 1.0 if hi is None else hi - 1.0


class QResult:
    """The two things the roll-bound checks (``absgen.analysis.consistency``) read of a Result:
    its layout and its q."""

    def __init__(self, layout: dict, q: np.ndarray) -> None:
        self.layout, self._q = layout, q

    def __getitem__(self, name: str) -> np.ndarray:
        assert name == "q"
        return self._q
