"""Which constraint rows a solution violates, by block, row name and node.

When Ipopt stops without converging (an infeasible problem, a failed restoration, the iteration
limit), the largest violation alone does not say what to change in the model or the task; the
rows that stay violated do ("final_bounds base.z at node 29: 0.05 below 0.2"). The row names and
bounds are layout.json's, the values the result's g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

DEFAULT_TOLERANCE = 1e-6
"""Violations at or below this are not reported (Ipopt's own constr_viol_tol is 1e-4, its tol 1e-8)."""


@dataclass(frozen=True)
class Violation:
    """Row ``row`` of instance ``instance`` of constraint block ``block``, which reads nodes from
    ``node`` on, has ``value`` outside [lower, upper]."""

    block: str
    row: str
    instance: int
    node: int
    value: float
    lower: float
    upper: float

    @property
    def amount(self) -> float:
        """How far the value is outside its bounds (> 0)."""
        return max(self.lower - self.value, self.value - self.upper, 0.0)

    def describe(self) -> str:
        """One line for people, e.g. ``final_bounds base.z at node 29: 0.05, below its lower bound 0.2 by 0.15``."""
        if math.isnan(self.value):
            return f"{self.block} {self.row} at node {self.node}: NaN"
        side = f"below its lower bound {self.lower:.6g}" if self.value < self.lower else \
            f"above its upper bound {self.upper:.6g}"
        return f"{self.block} {self.row} at node {self.node}: {self.value:.6g}, {side} by {self.amount:.3g}"


def _bounds(values: list[Any] | None, rows: int, missing: float) -> np.ndarray:
    """A bound list of layout.json (None: unbounded) as a float array of ``rows``."""
    if values is None:
        return np.full(rows, missing)
    return np.array([missing if v is None else float(v) for v in values], dtype=float)


def violated_rows(layout: dict[str, Any], g: np.ndarray, tolerance: float = DEFAULT_TOLERANCE,
                  limit: int | None = 10) -> list[Violation]:
    """Every constraint row of ``g`` outside its bounds by more than ``tolerance`` (a NaN value
    counts as violated), the worst first, at most ``limit`` (None: all)."""
    if not (isinstance(tolerance, (int, float)) and tolerance >= 0 and math.isfinite(tolerance)):
        raise ValueError(f"tolerance: expected a finite number >= 0, got {tolerance!r}")
    found: list[Violation] = []
    for block in layout["constraints"]:
        count, rows = block["count"], block["rows"]
        values = np.asarray(g[block["offset"]:block["offset"] + count * rows], dtype=float).reshape(count, rows)
        lower = _bounds(block.get("lower"), rows, -math.inf)
        upper = _bounds(block.get("upper"), rows, math.inf)
        excess = np.maximum(lower - values, values - upper)
        bad = np.argwhere((excess > tolerance) | np.isnan(values))
        names = block.get("row_names") or [f"row {r}" for r in range(rows)]
        for instance, row in bad:
            found.append(Violation(block["name"], str(names[row]), int(instance),
                                   int(block["first"] + instance * block.get("stride", 1)),
                                   float(values[instance, row]), float(lower[row]), float(upper[row])))
    found.sort(key=lambda v: -math.inf if math.isnan(v.value) else -v.amount)
    return found if limit is None else found[:limit]
