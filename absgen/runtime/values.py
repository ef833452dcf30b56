"""Checks on every value handed to the compiled C: real, finite, of the right size, inside its
range. Each refusal names the argument, what is allowed and what was given.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np


def describe(value: Any) -> str:
    """A short, safe description of a user value for an error message."""
    text = repr(value)
    return f"{type(value).__name__} {text[:60] + '...' if len(text) > 60 else text}"


def real_array(value: Any, what: str) -> np.ndarray:
    """``value`` as a float array, refusing what would silently change on its way to C:
    None, strings and other non-numbers, booleans, and complex numbers (TypeError)."""
    if value is None:
        raise TypeError(f"{what}: expected real numbers, got None")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise TypeError(f"{what}: expected an array of real numbers, got {describe(value)}") from exc
    if arr.dtype.kind == "O":
        for item in arr.ravel():
            if isinstance(item, (bool, np.bool_)) or not isinstance(item, (int, float, np.integer, np.floating)):
                raise TypeError(f"{what}: expected real numbers, got {describe(item)}")
        try:
            return arr.astype(float)
        except OverflowError:  # a Python int beyond the double range
            raise ValueError(f"{what}: expected finite numbers, got an integer too large for a double") from None
    if arr.dtype.kind == "c":
        raise TypeError(f"{what}: expected real numbers, got complex values (dtype {arr.dtype}); "
                        "pass np.real(...) if the imaginary part is meant to be dropped")
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{what}: expected real numbers, got dtype {arr.dtype} ({describe(value)})")
    return arr.astype(float)


def place_text(what: str, indices: np.ndarray, locate: Callable[[int], str] | None) -> str:
    """``what[i] (where)`` for the first offending index, and how many more there are."""
    i = int(indices[0])
    place = f"{what}[{i}]" + (f" ({locate(i)})" if locate else "")
    return place + (f" and {indices.size - 1} more" if indices.size > 1 else "")


def vector(value: Any, size: int, what: str, allow_inf: bool = False,
            locate: Callable[[int], str] | None = None) -> np.ndarray:
    """A real vector of ``size`` finite numbers (±inf too when ``allow_inf``; never NaN)."""
    arr = real_array(value, what)
    if arr.size != size:
        raise ValueError(f"{what}: expected {size} values, got {arr.size} (shape {arr.shape})")
    arr = np.ascontiguousarray(arr.ravel())
    bad = np.flatnonzero(np.isnan(arr) if allow_inf else ~np.isfinite(arr))
    if bad.size:
        kind = "no NaN" if allow_inf else "finite numbers"
        raise ValueError(f"{what}: expected {kind}, got {arr[bad[0]]} at {place_text(what, bad, locate)}")
    return arr


def _short(value: float) -> str:
    """A range end as people write it: 1e-06 → 1e-6, 1e+08 → 1e8."""
    return f"{value:g}".replace("e+0", "e").replace("e-0", "e-").replace("e+", "e")


def _range_text(lower: float | None, upper: float | None) -> str:
    return f"[{'-inf' if lower is None else _short(lower)}, {'inf' if upper is None else _short(upper)}]"


def check_range(name: str, values: np.ndarray, block: Mapping[str, Any]) -> None:
    """Refuse parameter values outside the inclusive range layout.json gives each element."""
    lowers = block.get("lower") or [None] * values.size
    uppers = block.get("upper") or [None] * values.size
    for i, (v, lo, hi) in enumerate(zip(values, lowers, uppers)):
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            where = f"params[{name!r}]" + (f"[{i}]" if values.size > 1 else "")
            raise ValueError(f"{where}: expected a value in {_range_text(lo, hi)}, got {float(v)!r}")


def check_order(lbx: np.ndarray, ubx: np.ndarray, locate: Callable[[int], str]) -> None:
    """Variable bounds must satisfy lbx <= ubx, lbx < inf and ubx > -inf everywhere."""
    for test, text in ((lbx > ubx, "lbx <= ubx"), (lbx == math.inf, "lbx < inf"),
                       (ubx == -math.inf, "ubx > -inf")):
        bad = np.flatnonzero(test)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"bounds: expected {text}, got lbx = {lbx[i]}, ubx = {ubx[i]} at "
                             f"{place_text('lbx', bad, locate)}")
