"""The collocation schemes absgen transcribes with, as a table of coefficients.

Every scheme splits the horizon into intervals of duration h_k = h·s_k (the mesh NODES are the
interval ends) and puts ``stride`` collocation POINTS in each interval after its start, at
fractions ``tau[1:]`` of the interval; the start (``tau[0] = 0``) is the previous interval's
last point. Every point is a node of the NLP with the full per-node layout (q, v, a, u, Tc,
contact variables …) and the dynamics hold at every point (but the first where
``start_collocated`` is False). One defect kernel per interval reads its ``stride + 1`` points and imposes, for the state x = (q, v) with derivative f = (v, a),

    x_i = x_0 + h_k Σ_j A[i−1][j] f_j,   i = 1 … stride,  j = 0 … stride

(A has one row per point after the start and one column per point of the interval, start
included). Integrals of the running costs use the quadrature weights ``b`` (per point of the
interval, Σ b = 1) times h_k. The controls (u, and the contact forces, which are per point in
the same way) are interpolated between the points by ``control_interpolation``:

- ``zero_order_hold_end``: u(t) = u at the interval's end (backward Euler's own reading);
- ``linear``: straight line between the interval's two ends;
- ``lagrange``: the polynomial through the points listed in ``control_points`` (indices into
  ``tau``).

A Scheme is plain data (``entry`` is what layout.json records), so the audit and mesh
refinement ask it how to read a result instead of re-deriving it.

| scheme | stride | points in [0, 1] | order | exact for |
|---|---|---|---|---|
| implicit_euler | 1 | 0, 1 | 1 | — |
| trapezoidal | 1 | 0, 1 | 2 | linear u |
| hermite_simpson | 2 | 0, ½, 1 (Lobatto IIIA) | 4 on states (3 on controls) | quadratic u, cubic x |
| radau3 | 3 | 0, (4 − √6)/10, (4 + √6)/10, 1 (Radau IIA) | 5 | quadratic u |
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from absgen.model.types import DEFAULT_SCHEME
from absgen.runtime.audit import (
    lagrange_weights,  # the one rule; the audit in a folder needs it too
)


@dataclass(frozen=True)
class Scheme:
    """One collocation scheme (see the module docstring for the meaning of each field).

    tau: stride + 1 fractions of the interval, tau[0] = 0, tau[-1] = 1.
    A: stride rows × (stride + 1) columns of integration coefficients.
    b: stride + 1 quadrature weights of the interval's points (Σ b = 1).
    order: the scheme's order of accuracy at the mesh nodes (states).
    control_interpolation / control_points: how u (and forces) vary inside an interval.
    """

    name: str
    tau: tuple[float, ...]
    A: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    order: int
    control_interpolation: str
    control_points: tuple[int, ...]
    description: str

    @property
    def stride(self) -> int:
        """Points per interval after its start (= nodes between two mesh nodes, + 1)."""
        return len(self.tau) - 1

    @property
    def start_collocated(self) -> bool:
        """True when the interval's start point enters the defects through its rates: A's first
        column is not all zero (trapezoidal, Hermite–Simpson). False for backward Euler and
        Radau IIA, whose first point's acceleration enters no defect, so the problem's first node
        carries no dynamics (``transcription``: its a, T_c and forces are held at 0, see
        ``collocation.start_point_kernel``)."""
        return any(row[0] != 0.0 for row in self.A)

    @property
    def arity(self) -> int:
        """Points read by one interval's defect kernel."""
        return len(self.tau)

    def points(self, nodes: int) -> int:
        """Number of NLP nodes (collocation points) for ``nodes`` mesh nodes (interval ends)."""
        return (nodes - 1) * self.stride + 1

    def point_fractions(self, intervals: int) -> list[float]:
        """Fraction of the horizon at every point, for ``intervals`` equal intervals."""
        return [(k + self.tau[j]) / intervals for k in range(intervals)
                for j in range(0 if k == 0 else 1, self.arity)]

    def entry(self) -> dict[str, Any]:
        """The JSON-ready record of this scheme (layout.json ``collocation``)."""
        return {"scheme": self.name, "stride": self.stride, "order": self.order,
                "tau": list(self.tau), "A": [list(row) for row in self.A], "b": list(self.b),
                "control_interpolation": self.control_interpolation,
                "control_points": list(self.control_points)}


_S6 = math.sqrt(6.0)

SCHEMES: dict[str, Scheme] = {
    "implicit_euler": Scheme(
        "implicit_euler", (0.0, 1.0), ((0.0, 1.0),), (0.0, 1.0), 1, "zero_order_hold_end", (1,),
        "backward Euler: x_1 = x_0 + h f_1 (the seed's scheme; the default)"),
    "trapezoidal": Scheme(
        "trapezoidal", (0.0, 1.0), ((0.5, 0.5),), (0.5, 0.5), 2, "linear", (0, 1),
        "trapezoidal rule: x_1 = x_0 + h (f_0 + f_1)/2"),
    "hermite_simpson": Scheme(
        "hermite_simpson", (0.0, 0.5, 1.0),
        ((5.0 / 24.0, 1.0 / 3.0, -1.0 / 24.0), (1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0)),
        (1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0), 4, "lagrange", (0, 1, 2),
        "Hermite–Simpson, separated form (3-stage Lobatto IIIA): the midpoint has its own "
        "variables"),
    "radau3": Scheme(
        "radau3", (0.0, (4.0 - _S6) / 10.0, (4.0 + _S6) / 10.0, 1.0),
        ((0.0, (88.0 - 7.0 * _S6) / 360.0, (296.0 - 169.0 * _S6) / 1800.0, (-2.0 + 3.0 * _S6) / 225.0),
         (0.0, (296.0 + 169.0 * _S6) / 1800.0, (88.0 + 7.0 * _S6) / 360.0, (-2.0 - 3.0 * _S6) / 225.0),
         (0.0, (16.0 - _S6) / 36.0, (16.0 + _S6) / 36.0, 1.0 / 9.0)),
        (0.0, (16.0 - _S6) / 36.0, (16.0 + _S6) / 36.0, 1.0 / 9.0), 5, "lagrange", (1, 2, 3),
        "Radau IIA with 3 collocation points (order 5); the interval's start is not a "
        "collocation point"),
}
"""Every scheme by name (``task.collocation`` and ``absgen build --scheme`` take these names)."""


def scheme(name: str) -> Scheme:
    """The scheme called ``name``; a ValueError naming the allowed ones otherwise."""
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown collocation scheme {name!r}; expected one of "
                         f"{', '.join(SCHEMES)}") from None


def scheme_of_layout(layout: dict[str, Any]) -> Scheme:
    """The scheme a layout.json was built with: its ``collocation`` entry, implicit Euler when
    absent (layouts of the default scheme keep their pre-scheme bytes)."""
    entry = layout.get("collocation")
    return scheme(entry["scheme"] if entry else DEFAULT_SCHEME)


def control_weights(s: Scheme, fraction: float) -> list[float]:
    """Weights over the interval's ``arity`` points of u at ``fraction`` ∈ [0, 1] of an interval,
    by the scheme's control interpolation (the audit's reading of the controls)."""
    weights = [0.0] * s.arity
    if s.control_interpolation == "zero_order_hold_end":
        weights[-1] = 1.0
    elif s.control_interpolation == "linear":
        weights[0], weights[-1] = 1.0 - fraction, fraction
    else:
        nodes = tuple(s.tau[i] for i in s.control_points)
        for i, w in zip(s.control_points, lagrange_weights(nodes, fraction)):
            weights[i] = w
    return weights
