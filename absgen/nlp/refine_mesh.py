"""Mesh arithmetic of refinement: which intervals to split, the new fractions, and a result
carried onto the new mesh.

A mesh is m intervals with duration fractions f_0 … f_{m−1} (each > 0, Σ f = 1) of the horizon;
interval k spans θ ∈ [Θ_k, Θ_k + f_k] of the normalised horizon θ ∈ [0, 1], Θ_k = Σ_{j<k} f_j.
A scheme with ``stride`` points per interval (layout ``collocation``: 1 for implicit Euler and
trapezoidal) puts its points at θ = Θ_k + tau_j f_k, so a mesh of m intervals has
N = m · stride + 1 points (the rows of every node array). Everything here works in θ, never in
seconds: the duration h · m and any time scaling s_k are the NLP's business (``refine`` keeps
the duration by scaling h).

The audit reports N − 1 point-to-point intervals; mesh interval k owns audit intervals
k·stride … k·stride + stride − 1, and its score is their worst (``interval_scores``).

Interpolation (``interpolate_nodes``) follows the scheme's own reading of an interval:
states q and v by the polynomial through the interval's points (a straight line for a stride of
1), every other block (a, u, forces, constraint torques, time scales) by the scheme's control
interpolation (implicit Euler: the interval's end value, constant; trapezoidal: linear;
Hermite–Simpson and Radau: the Lagrange polynomial through the control points). A new point that
coincides with an old one (within ``COINCIDENT`` of the horizon) takes the old values exactly,
so a result carried onto its own mesh, or onto a split of it, keeps every one of its nodes.

This module needs only numpy and absgen's pure-Python mesh, schemes and audit modules (the
run-time mesh rules, the Lagrange weights, the control interpolation the audit also reads).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from absgen.runtime import mesh as _mesh
from absgen.runtime.audit import control_weights
from absgen.nlp.schemes import lagrange_weights

STATE_BLOCKS = ("q", "v")
"""Node blocks interpolated as states (the collocation polynomial); every other block is
interpolated as the scheme interpolates its controls."""

COINCIDENT = 1e-12
"""Two points closer than this (as a fraction of the horizon) are the same point."""

MAX_PIECES = 16
"""Most pieces one interval is split into in one round."""


# ------------------------------------------------------------------------------ the mesh


def tau_of(layout: Mapping[str, Any]) -> list[float]:
    """Fractions of an interval at its points (stride + 1 values, 0 … 1)."""
    entry = layout.get("collocation")
    if isinstance(entry, Mapping) and "tau" in entry:
        return [float(t) for t in entry["tau"]]
    return [0.0, 1.0]


def fractions_of(layout: Mapping[str, Any]) -> np.ndarray:
    """The mesh fractions of a layout (``layout["mesh"]``, uniform 1/m when absent or null),
    checked to be one per interval."""
    fractions = _mesh.fractions_of(layout)
    m = _mesh.build_intervals(layout)
    if fractions.shape != (m,):
        raise ValueError(f"layout mesh: expected {m} fractions (one per interval), got {fractions.shape}")
    return fractions


def is_uniform(fractions: np.ndarray) -> bool:
    """True when every fraction is 1/m (to 1e-12 relative): the mesh a build makes by itself,
    which the runtime takes as ``fractions=None`` so that it uses h bit for bit."""
    m = fractions.size
    return bool(np.all(np.abs(fractions * m - 1.0) <= 1e-12))


def checked_fractions(fractions: Sequence[float] | np.ndarray) -> np.ndarray:
    """``fractions`` as a float array, refused unless there is at least one, each is finite and
    > 0 and they sum to 1 (``absgen.runtime.mesh.check_fractions``, the runtime's and the C driver's rule)."""
    f = np.asarray(fractions, dtype=float)
    if f.ndim != 1 or f.size < 1:
        raise ValueError(f"mesh fractions: expected a non-empty list of numbers, got shape {f.shape}")
    return _mesh.check_fractions(f, f.size)


def interval_starts(fractions: np.ndarray) -> np.ndarray:
    """Θ_0 … Θ_m: where every interval starts, and 1 at the end (m + 1 values)."""
    starts = np.concatenate([[0.0], np.cumsum(fractions)])
    starts[-1] = 1.0  # Σ f = 1 within rounding: the horizon ends at 1 exactly
    return starts


def point_positions(fractions: np.ndarray, tau: Sequence[float]) -> np.ndarray:
    """θ of every point (m · stride + 1 values) of the mesh ``fractions`` under a scheme whose
    points sit at ``tau`` of each interval."""
    starts = interval_starts(fractions)
    inner = np.asarray(tau[1:], dtype=float)
    points = (starts[:-1, None] + inner[None, :] * fractions[:, None]).ravel()
    points[-1] = 1.0
    return np.concatenate([[0.0], points])


# ---------------------------------------------------------------------------- split rule


def interval_scores(score: np.ndarray, stride: int) -> np.ndarray:
    """Per mesh interval, the worst audit score (``Audit.score()``: > 1 fails, inf unresolved)
    of its ``stride`` point-to-point sub-intervals."""
    s = np.asarray(score, dtype=float)
    if s.size % stride:
        raise ValueError(f"audit of {s.size} intervals does not fit a mesh of stride {stride}")
    return np.nan_to_num(s, nan=math.inf).reshape(-1, stride).max(axis=1)


def split_pieces(scores: np.ndarray, *, uniform: bool = False, pieces: int = 2, neighbours: int = 0,
                 budget: int | None = None) -> np.ndarray:
    """How many pieces each mesh interval becomes (≥ 1 each): ``pieces`` for every interval whose
    score fails (> 1) and for the ``neighbours`` intervals on either side of it, or for every
    interval when ``uniform``; 1 otherwise.

    Neighbours matter because an optimiser spends the discretisation error where the mesh is
    coarse: on pendulum2 (Hermite–Simpson, 39 intervals) splitting only the failing interval moved
    the failure to the next interval, round after round (docs/refinement.md).

    ``budget`` caps the total number of intervals: the failing intervals (with their neighbours)
    are then split worst first until the next one would exceed it (uniform refinement is all or
    nothing). The result is all ones (nothing to split) when nothing fails or nothing fits.
    """
    scores = np.asarray(scores, dtype=float)
    m = scores.size
    out = np.ones(m, dtype=int)
    if uniform:
        if budget is None or m * pieces <= budget:
            out[:] = pieces
        return out
    total = m
    for k in np.argsort(-scores, kind="stable"):
        if not scores[k] > 1.0:
            break
        window = np.arange(max(k - neighbours, 0), min(k + neighbours + 1, m))
        fresh = window[out[window] == 1]
        if budget is not None and total + fresh.size * (pieces - 1) > budget:
            break
        out[fresh] = pieces
        total += fresh.size * (pieces - 1)
    return out


def split_fractions(fractions: np.ndarray, pieces: np.ndarray) -> np.ndarray:
    """The mesh with interval k cut into ``pieces[k]`` equal parts (fractions f_k / pieces_k)."""
    pieces = np.asarray(pieces, dtype=int)
    if pieces.shape != fractions.shape or np.any(pieces < 1):
        raise ValueError(f"split: expected one piece count ≥ 1 per interval ({fractions.size}), got {pieces!r}")
    return np.repeat(fractions / pieces, pieces)


# ------------------------------------------------------------------------- interpolation


def _weights(rule: str, tau: Sequence[float], points: Sequence[int], x: float) -> list[tuple[int, float]]:
    """(point index within the interval, weight) of a value at fraction ``x`` of an interval.

    rule: "polynomial" (through every point, linear for a stride of 1), or a control
    interpolation of layout ``collocation``: "zero_order_hold_end", "linear", "lagrange"
    (through ``points``)."""
    stride = len(tau) - 1
    if rule != "polynomial":
        return control_weights(rule, list(tau), list(points), x)
    if stride == 1:
        return [(0, 1.0 - x), (1, x)]
    return list(enumerate(lagrange_weights(tuple(tau), x)))


def control_rule(layout: Mapping[str, Any]) -> tuple[str, list[int]]:
    """The scheme's control interpolation and its control points (layout ``collocation``;
    implicit Euler's zero-order hold of the end value when the layout has no table)."""
    entry = layout.get("collocation")
    if not isinstance(entry, Mapping):
        return "zero_order_hold_end", [1]
    stride = _mesh.stride_of(layout)
    return (str(entry.get("control_interpolation", "zero_order_hold_end")),
            [int(p) for p in entry.get("control_points", range(stride + 1))])


def interpolate_nodes(nodes: np.ndarray, layout: Mapping[str, Any], old: np.ndarray,
                      new: np.ndarray) -> np.ndarray:
    """The per-node array ``nodes`` (N_old × nz) of a result on mesh ``old`` (fractions) carried
    onto mesh ``new``: (N_new × nz), by the rules of the module docstring."""
    old, new = checked_fractions(old), checked_fractions(new)
    stride, tau = _mesh.stride_of(layout), tau_of(layout)
    if nodes.shape[0] != old.size * stride + 1:
        raise ValueError(f"nodes: expected {old.size * stride + 1} rows for {old.size} intervals, "
                         f"got {nodes.shape[0]}")
    rule, points = control_rule(layout)
    state_cols = np.zeros(nodes.shape[1], dtype=bool)
    for block in layout["node"]:
        if block["name"] in STATE_BLOCKS:
            state_cols[block["offset"]:block["offset"] + block["size"]] = True
    theta_old, theta_new = point_positions(old, tau), point_positions(new, tau)
    starts = interval_starts(old)
    out = np.empty((theta_new.size, nodes.shape[1]))
    for i, theta in enumerate(theta_new):
        j = int(np.argmin(np.abs(theta_old - theta)))
        if abs(theta_old[j] - theta) <= COINCIDENT:
            out[i] = nodes[j]
            continue
        k = int(np.clip(np.searchsorted(starts, theta, side="right") - 1, 0, old.size - 1))
        x = (theta - starts[k]) / old[k]
        first = k * stride
        state = sum(w * nodes[first + p] for p, w in _weights("polynomial", tau, points, x))
        other = sum(w * nodes[first + p] for p, w in _weights(rule, tau, points, x))
        out[i] = np.where(state_cols, state, other)
    return out


def interpolate_x(result: Any, new: np.ndarray) -> np.ndarray:
    """A result's primal solution carried onto the mesh ``new`` (fractions): the x vector
    (N_new · nz) of the same problem at that mesh."""
    lay = result.layout
    nodes = np.asarray(result.x, dtype=float).reshape(lay["N"], lay["nz"])
    return interpolate_nodes(nodes, lay, fractions_of(lay), new).ravel()
