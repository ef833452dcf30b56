"""The physics audit of a solve, boiled down to the numbers a table row carries.

``Result.audit()`` (``absgen.runtime.audit``) reports per interval; ``absgen compare`` (every seeded
solve and the motion solve of both formulations) and ``absgen sweep`` (every task) keep only its
worst figures and its verdict: ``AuditSummary.of(result.audit())``. The worst position and
velocity errors are the largest over the intervals (joint space: rad, or m for a translation;
rad/s or m/s); the worst energy error is the signed energy from nowhere of the interval where
its magnitude is largest (J), also as a percentage of the audit's energy scale (the tolerance,
``absgen.runtime.audit.ENERGY_TOLERANCE``, is 1 % of it). A number the audit could not compute (every
interval unresolved) is NaN, and the verdict is then FAIL, as the audit's own.

numpy only: the sweep workers import this module.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

SWEEP_COLUMNS = ("audit", "audit_position_error", "audit_velocity_error", "audit_energy_error",
                 "audit_energy_percent", "audit_failing")
"""The audit's columns of a sweep row (``AuditSummary.sweep_columns``): the verdict (PASS or
FAIL), the worst position error, velocity error, energy error (J) and energy error (% of the
energy scale), and how many intervals fail."""


@dataclass(frozen=True)
class AuditSummary:
    """Worst figures and verdict of one audit (see the module docstring for the units)."""

    scheme: str
    passed: bool
    intervals: int
    failing: int
    unresolved: int
    position_error: float
    position_interval: int | None
    velocity_error: float
    energy_error: float
    energy_interval: int | None
    energy_scale: float
    energy_limit: float
    position_tolerance: float
    energy_tolerance: float
    elapsed: float

    @classmethod
    def of(cls, audit: Any) -> AuditSummary:
        """The summary of an ``absgen.runtime.audit.Audit``."""
        position, ip = _worst(np.asarray(audit.position_error, dtype=float))
        velocity, _ = _worst(np.asarray(audit.velocity_error, dtype=float))
        energy = np.asarray(audit.energy_error, dtype=float)
        _, ie = _worst(np.abs(energy))
        return cls(
            scheme=str(audit.scheme), passed=bool(audit.passed), intervals=int(np.size(audit.position_error)),
            failing=int(np.size(audit.failing)), unresolved=int(np.sum(~np.asarray(audit.resolved))),
            position_error=position, position_interval=ip, velocity_error=velocity,
            energy_error=math.nan if ie is None else float(energy[ie]), energy_interval=ie,
            energy_scale=float(audit.energy_scale), energy_limit=float(audit.energy_limit),
            position_tolerance=float(audit.position_tolerance),
            energy_tolerance=float(audit.energy_tolerance), elapsed=float(audit.elapsed))

    @property
    def verdict(self) -> str:
        """PASS or FAIL."""
        return "PASS" if self.passed else "FAIL"

    @property
    def energy_percent(self) -> float:
        """|worst energy error| in % of the energy scale (the tolerance is 100·energy_tolerance %)."""
        if not math.isfinite(self.energy_error) or self.energy_scale <= 0:
            return math.nan
        return 100.0 * abs(self.energy_error) / self.energy_scale

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready, with the verdict and the energy percentage."""
        return {**asdict(self), "verdict": self.verdict, "energy_percent": self.energy_percent}

    def sweep_columns(self) -> dict[str, Any]:
        """The values of ``SWEEP_COLUMNS`` for a sweep row."""
        values = (self.verdict, self.position_error, self.velocity_error, self.energy_error,
                  self.energy_percent, self.failing)
        return dict(zip(SWEEP_COLUMNS, values))


def _worst(values: np.ndarray) -> tuple[float, int | None]:
    """The largest finite value and its index; (NaN, None) when there is none."""
    finite = np.isfinite(values)
    if not finite.any():
        return math.nan, None
    i = int(np.argmax(np.where(finite, values, -np.inf)))
    return float(values[i]), i


def summarise(result: Any) -> AuditSummary:
    """Audit ``result`` (``Result.audit()``, default tolerances) and summarise it."""
    return AuditSummary.of(result.audit())
