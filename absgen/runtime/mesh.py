"""The run-time mesh of a compiled solver: interval count m and per-interval duration fractions.

A build fixes the scheme and the kernels, never the mesh. A mesh is m ≥ 1 intervals and
fractions f_0 … f_{m−1} (each finite and > 0, Σ f = 1 within FRACTION_SUM_TOLERANCE); interval
k lasts h_k = h·(m·f_k), so the horizon stays h·m; the uniform mesh (fractions None) uses h
itself, bit for bit, and gives exactly the NLP of a build with N = m·stride + 1 points.

Every block's placement is affine in m (layout.json ``rule``): first = first0 + first1·m,
count = count0 + count1·m; constraint offsets are cumulative in block order. A block whose
kernel reads h (``reads_h``) gets, per instance, the step of its interval (``instance_interval``):
an instance of more than one point starting at node n belongs to interval n // stride; a
one-point instance at node n to the interval that ends there, max(⌈n / stride⌉ − 1, 0) (so
backward Euler's effort at node n and the duration term at an interval's last point use that
interval's step, as its time scale s_n does), clamped to m − 1.

This module is pure Python + numpy: it is copied into every generated folder with the runtime
(in its ``_absgen_runtime/`` copy of this package) and the C driver (NAME_create_mesh) applies the same rules.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

FRACTION_SUM_TOLERANCE = 1e-9
"""|Σ f − 1| allowed in the fractions of a mesh."""


def stride_of(layout: Mapping[str, Any]) -> int:
    """Points per interval after its start (1 for implicit Euler and trapezoidal)."""
    entry = layout.get("collocation")
    return int(entry["stride"]) if entry else 1


def build_intervals(layout: Mapping[str, Any]) -> int:
    """The interval count of the build's own mesh, (N − 1) / stride of layout.json."""
    return (int(layout["N"]) - 1) // stride_of(layout)


def check_intervals(intervals: Any, layout: Mapping[str, Any]) -> int:
    """``intervals`` as an int in [1, layout max_intervals]; a ValueError (TypeError for a
    non-integer) saying what is allowed otherwise."""
    limit = int(layout.get("max_intervals", build_intervals(layout)))
    if isinstance(intervals, bool) or not isinstance(intervals, (int, np.integer)):
        raise TypeError(f"intervals: expected an integer in [1, {limit}], got {intervals!r}")
    if not 1 <= int(intervals) <= limit:
        raise ValueError(f"intervals: expected an integer in [1, {limit}] (the largest mesh this "
                         f"solver's sizes allow), got {int(intervals)}")
    return int(intervals)


def check_fractions(fractions: Any, intervals: int) -> np.ndarray:
    """``fractions`` as a float array of length ``intervals``, every entry finite and > 0 and
    their sum 1 within FRACTION_SUM_TOLERANCE (summed left to right, as the C driver does); a
    ValueError naming the first bad entry otherwise."""
    if isinstance(fractions, (str, bytes)) or not isinstance(fractions, (Sequence, np.ndarray)):
        raise TypeError(f"fractions: expected a sequence of {intervals} positive numbers summing "
                        f"to 1, got {type(fractions).__name__}")
    try:
        given = np.asarray(fractions)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise TypeError(f"fractions: expected {intervals} real numbers ({exc})") from None
    if given.dtype.kind == "O" and given.size and not all(
            isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
            for v in given.ravel()):
        raise TypeError(f"fractions: expected {intervals} real numbers, got an entry that is not one")
    if given.dtype.kind not in "iufO":
        what = "complex numbers" if given.dtype.kind == "c" else f"dtype {given.dtype}"
        raise TypeError(f"fractions: expected {intervals} real numbers, got {what}")
    f = given.astype(float)
    if f.ndim != 1 or f.size != intervals:
        raise ValueError(f"fractions: expected {intervals} numbers (one per interval), got shape "
                         f"{f.shape}")
    for k, value in enumerate(f):
        if not math.isfinite(value) or value <= 0.0:
            raise ValueError(f"fractions[{k}]: expected a finite number > 0, got {float(value)!r}")
    total = 0.0
    for value in f:
        total += float(value)
    if abs(total - 1.0) > FRACTION_SUM_TOLERANCE:
        raise ValueError(f"fractions: expected a sum of 1 (within {FRACTION_SUM_TOLERANCE:g}), "
                         f"got {total!r}; divide them by their sum")
    return f


def steps(h: float, intervals: int, fractions: Sequence[float] | None) -> np.ndarray:
    """h_k of every interval: h itself on the uniform mesh, h·(m·f_k) otherwise (the C
    driver's arithmetic, so both agree to the bit)."""
    if fractions is None:
        return np.full(intervals, float(h))
    return np.array([float(h) * (float(intervals) * float(f)) for f in fractions])


def instance_interval(block: Mapping[str, Any], i: int, stride: int, intervals: int) -> int:
    """The interval whose step instance ``i`` of ``block`` reads (module docstring)."""
    n = int(block["first"]) + i * int(block.get("stride", 1))
    k = n // stride if int(block["arity"]) > 1 else max(-(-n // stride) - 1, 0)
    return min(k, intervals - 1)


def placement(rule: Mapping[str, Sequence[int]], m: int) -> tuple[int, int]:
    """(first, count) of a block at m intervals by its placement rule (layout.json ``rule``)."""
    return rule["first"][0] + rule["first"][1] * m, rule["count"][0] + rule["count"][1] * m


def _place(block: dict[str, Any], m: int) -> None:
    block["first"], block["count"] = placement(block["rule"], m)


def layout_at_mesh(layout: Mapping[str, Any], intervals: int | None = None,
                   fractions: Sequence[float] | None = None) -> dict[str, Any]:
    """The effective layout of ``layout`` (a build's layout.json) at the mesh (``intervals``,
    ``fractions``): N, n_x, n_g, nnz_jac, nnz_hess, every block's first / count / offset and
    ``collocation`` intervals / mesh_nodes at that mesh, plus "intervals" and, for a
    non-uniform mesh, "mesh" (the fractions). nnz_hess_distinct is None unless the mesh is the
    build's own (it needs the kernels' patterns; Solver fills it from the compiled structure).
    intervals None: the build's; fractions None: uniform."""
    m = build_intervals(layout) if intervals is None else check_intervals(intervals, layout)
    mesh = None if fractions is None else check_fractions(fractions, m)
    out = copy.deepcopy(dict(layout))
    out.pop("mesh", None)
    stride = stride_of(layout)
    offset = 0
    for c in out["constraints"]:
        _place(c, m)
        c["offset"] = offset
        offset += c["count"] * c["rows"]
    for c in out["costs"]:
        _place(c, m)
    out["N"] = m * stride + 1
    out["n_x"] = out["N"] * out["nz"]
    out["n_g"] = offset
    out["nnz_jac"] = sum(c["count"] * c["jac"] for c in out["constraints"])
    out["nnz_hess"] = sum(c["count"] * c["hess"] for c in (*out["constraints"], *out["costs"]))
    if m != build_intervals(layout):
        out["nnz_hess_distinct"] = None
    out["intervals"] = m
    if "collocation" in out:
        out["collocation"]["intervals"] = m
        out["collocation"]["mesh_nodes"] = m + 1
    if mesh is not None:
        out["mesh"] = [float(f) for f in mesh]
    return out


def fractions_of(layout: Mapping[str, Any]) -> np.ndarray:
    """The mesh fractions of a layout: its "mesh", or uniform 1/m."""
    if layout.get("mesh") is not None:
        return np.array(layout["mesh"], dtype=float)
    m = int(layout.get("intervals", build_intervals(layout)))
    return np.full(m, 1.0 / m)


def layout_steps(layout: Mapping[str, Any], h: float) -> np.ndarray:
    """h_k of every interval of a (possibly effective) layout at step parameter h."""
    m = int(layout.get("intervals", build_intervals(layout)))
    return steps(h, m, layout.get("mesh"))
