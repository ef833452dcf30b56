"""The objective as a person reads it: its terms (effort, time, penalty), and why a term that cannot
be negative sometimes is.

Every cost block of the NLP is its weight parameter (``<name>_weight``) times a sum, so a term is
the objective evaluated at the same x with that weight alone (exact, no formula repeated here).
The effort (Σ h‖u‖²), the duration (Σ h·s) and the contact penalties (Σ of variables bounded below
by 0) cannot be negative; a small negative value comes from Ipopt's bound relaxation
(``bound_relax_factor``, default 1e-8: bounds are loosened by that much relative to
max(1, |bound|), and with ``honor_original_bounds`` off, Ipopt 3.14's default, the solution keeps
it). The drop test's objective −0.00036 is such a case: the penalty variables sit about 4e-9
below 0, times a penalty weight of 1000 over 30 nodes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

BOUND_RELAX_FACTOR = 1e-8
"""Ipopt's default ``bound_relax_factor``."""


@dataclass(frozen=True)
class Term:
    """One cost block's share of the objective; ``shown``: the value a person should read (0 when
    ``value`` is below 0 by no more than Ipopt's bound relaxation explains), ``note`` says why."""

    name: str
    value: float
    shown: float
    note: str = ""

    def describe(self) -> str:
        return f"{self.name} {self.shown:.6g}" + (f" ({self.note})" if self.note else "")


def objective_terms(result: Any, solver: Any) -> list[Term]:
    """The objective of ``result`` split into its cost blocks (layout "costs"), each evaluated by
    ``solver`` (the result's problem) with its weight alone. A block without a ``<name>_weight``
    parameter is reported as what remains of the objective."""
    layout = result.layout
    weights = {b["name"] for b in layout["params"]}
    base = {b["name"]: np.array(result.param(b["name"]), dtype=float) for b in layout["params"]}
    terms, weighted = [], []
    for cost in layout["costs"]:
        weight = f"{cost['name']}_weight"
        if weight not in weights:
            continue
        alone = {**base, **{f"{c['name']}_weight": np.zeros(1) for c in layout["costs"]
                            if f"{c['name']}_weight" in weights}, weight: base[weight]}
        value, _ = solver.evaluate(result.x, params=alone)
        weighted.append(cost["name"])
        terms.append(_readable(cost["name"], float(value), result, float(base[weight][0])))
    rest = [c["name"] for c in layout["costs"] if c["name"] not in weighted]
    if rest:
        remainder = result.objective - sum(t.value for t in terms)
        terms.append(Term(" + ".join(rest), remainder, remainder))
    return terms


def _readable(name: str, value: float, result: Any, weight: float) -> Term:
    """A term with ``value`` clipped to 0 where it is negative by no more than the bound relaxation
    of its variables explains: for the penalty, every penalty variable's relaxed bound times the
    weight, the penalties' own weights and the number of them; for effort and time, rounding."""
    if value >= 0:
        return Term(name, value, value)
    allowance = 1e-12 * max(1.0, abs(result.objective))
    if name == "penalty":
        blocks = [b["name"] for b in result.layout["node"] if b["name"].startswith("pen_")]
        if blocks:
            count = sum(result[b].size for b in blocks)
            scale = float(np.max(result.param("contact_penalties"))) if any(
                p["name"] == "contact_penalties" for p in result.layout["params"]) else 1.0
            allowance += 2 * BOUND_RELAX_FACTOR * weight * scale * count
            lowest = min(float(np.min(result[b])) for b in blocks)
            if lowest < -2 * BOUND_RELAX_FACTOR:  # below what the relaxation allows: not explained
                return Term(name, value, value, f"penalty variables down to {lowest:.1e}, below their bound 0")
    if -value <= allowance:
        return Term(name, value, 0.0, f"{value:.1e}: variables up to {BOUND_RELAX_FACTOR:g} past their bound 0, "
                                      "Ipopt's bound relaxation")
    return Term(name, value, value)

