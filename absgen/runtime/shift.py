"""A solution moved forward in time, for receding-horizon (MPC) use (``Solver.shifted``).

After one step of a controller has been applied, the next problem starts where the previous
solution was ``k`` intervals later; its best guess is that solution shifted by k intervals, with
the last points held at the previous final point (and the new first node's entries that the
``start_point`` block holds at 0, backward Euler's a_0, u_0 and forces, at 0). Every per-point
variable block and every multiplier of a block placed along the mesh moves with it; the multipliers of single-instance
blocks (initial, final conditions) stay.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .blocks import held_at_start
from .mesh import stride_of
from .result import Start


def _shift_rows(rows: np.ndarray, by: int) -> np.ndarray:
    """``rows`` (count × width) moved up by ``by`` rows, the last row repeated into the gap."""
    if by == 0:
        return rows.copy()
    moved = np.empty_like(rows)
    moved[:-by] = rows[by:]
    moved[-by:] = rows[-1]
    return moved


def shifted_start(layout: dict[str, Any], x: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray,
                  intervals: int, solver: Any = None) -> Start:
    """The solution (x, lam_g, lam_x) of ``layout`` moved ``intervals`` intervals forward, as a
    Start of the same problem (marked ``neighbour``: its parameters will differ). A uniform mesh
    only: on a refined one the same intervals are not the same durations."""
    if layout.get("mesh") is not None:
        raise ValueError("shifted: the solution is on a non-uniform mesh (Solver.with_mesh or "
                         "refinement), where intervals differ in length; shift a uniform-mesh solution")
    stride = stride_of(layout)
    intervals_total = (layout["N"] - 1) // stride
    if not isinstance(intervals, (int, np.integer)) or isinstance(intervals, bool) or \
            not 0 <= intervals < intervals_total:
        raise ValueError(f"shifted: intervals must be an integer from 0 to {intervals_total - 1}, got {intervals!r}")
    N, nz = layout["N"], layout["nz"]
    by = int(intervals) * stride
    nodes = _shift_rows(np.asarray(x, dtype=float).reshape(N, nz), by)
    nodes[0, held_at_start(layout)] = 0.0  # what start_point holds at 0 stays 0 at the new node 0
    new_x = nodes.ravel()
    new_lam_x = _shift_rows(np.asarray(lam_x, dtype=float).reshape(N, nz), by).ravel()
    new_lam_g = np.array(lam_g, dtype=float)
    moved: list[str] = []
    for block in layout["constraints"]:
        per_interval = block.get("rule", {}).get("count", [block["count"], 0])[1]
        if per_interval == 0 or block["count"] < 2:
            continue
        span = slice(block["offset"], block["offset"] + block["count"] * block["rows"])
        rows = new_lam_g[span].reshape(block["count"], block["rows"])
        new_lam_g[span] = _shift_rows(rows, min(int(intervals) * per_interval, block["count"] - 1)).ravel()
        moved.append(block["name"])
    carried = ("x", "lam_x", *(f"lam_g[{name}]" for name in moved))
    return Start(dict(layout), new_x, new_lam_g, new_lam_x, carried, (), solver, neighbour=True)
