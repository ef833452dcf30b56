"""Per-link sparsity of the Coriolis Hessians ∇²_(q,q̇) (C q̇)_i (seed §3.2.1, fig. 3.2).

Two patterns per link, because they differ:

- ``structural``: CasADi's sparsity of the symbolic Hessian, i.e. what generated code carries;
- ``numeric``: entries of that same exact (automatic-differentiation) Hessian whose value is
  non-zero at any of a few random states (|H| > threshold · max(1, max |H|)). Entries that are
  structurally present but identically zero (terms that cancel only numerically, such as
  cos² + sin² products) drop out here.

numeric ⊆ structural always. The test suite checks ``numeric`` against central finite
differences of the evaluated C q̇, an oracle that uses no derivatives at all.

For models with contacts, ``contact_patterns`` gives the same two patterns of each contact's
Jacobian J_L (its world x and z w.r.t. q in the plane, x, y and z in space) and of the Hessian
of its height z_c w.r.t. q (seed fig. 3.3); for models without, ``contact_note`` says why there
is nothing to show.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from absgen.physics.dynamics import Dynamics

THRESHOLD = 1e-9
"""Relative magnitude below which an evaluated entry counts as zero."""


@dataclass(frozen=True)
class Pattern:
    """Structural and numeric sparsity (same-shape bool arrays) of one matrix expression."""

    structural: np.ndarray
    numeric: np.ndarray

    @property
    def nnz_structural(self) -> int:
        """Entries CasADi stores (what generated code computes)."""
        return int(self.structural.sum())

    @property
    def nnz_numeric(self) -> int:
        """Entries that are really non-zero (at random inputs)."""
        return int(self.numeric.sum())


@dataclass(frozen=True)
class ContactPattern:
    """Contact ``name``: its Jacobian J_L (2 × nq: x and z rows in the plane; 3 × nq: x, y, z in
    space) and ∇²_q z_c (nq × nq)."""

    name: str
    jacobian: Pattern
    height_hessian: Pattern


@dataclass(frozen=True)
class HessianPattern(Pattern):
    """Sparsity of ∇²_z (C q̇)_i, z = (q, q̇), for link (row) ``link`` (0-based) of C q̇.

    structural, numeric: (2 nq × 2 nq) bool arrays. depends_on: bool (2 nq,) — the variables
    (C q̇)_i itself depends on (numerically non-zero gradient entries).
    """

    link: int
    depends_on: np.ndarray

    @property
    def n_dependencies(self) -> int:
        """How many of the 2 nq variables (C q̇)_i depends on."""
        return int(self.depends_on.sum())

    @property
    def mean_row_nnz(self) -> float:
        """Average non-zeros per Hessian row: how many variables each ∂(C q̇)_i/∂z_r involves."""
        return self.nnz_numeric / self.numeric.shape[0]


def variable_names(dyn: Dynamics) -> list[str]:
    """Labels of z = (q, q̇): q1…qn then q̇1…q̇n (1-based, as in the seed's figures)."""
    n = dyn.nq
    return [f"q{i + 1}" for i in range(n)] + [f"q̇{i + 1}" for i in range(n)]


def numeric_pattern(f: ca.Function, points: int, rng: np.random.Generator,
                    threshold: float = THRESHOLD) -> np.ndarray:
    """Entries of ``f``'s first output that are non-zero at any of ``points`` random inputs.

    Inputs are drawn uniformly from [−2, 2] (angles, rates, multipliers alike). Returns a bool
    array of the output's full shape.
    """
    found = np.zeros(f.sparsity_out(0).shape, dtype=bool)
    if found.size == 0:  # an empty block (e.g. a boundary with nothing fixed) has no entries
        return found
    for _ in range(points):
        args = [rng.uniform(-2.0, 2.0, f.size_in(i)) for i in range(f.n_in())]
        value = np.array(ca.densify(f(*args)).full())
        found |= np.abs(value) > threshold * max(1.0, float(np.abs(value).max()))
    return found


def structural_pattern(expr: ca.SX) -> np.ndarray:
    """Bool array of the structural non-zeros of ``expr``."""
    return np.array(ca.DM(expr.sparsity(), 1).full()) != 0


def coriolis_hessians(dyn: Dynamics, points: int = 5, seed: int = 0) -> list[HessianPattern]:
    """Structural and numeric patterns of ∇²_(q,q̇) (C q̇)_i for every link i."""
    z = ca.vertcat(dyn.q, dyn.v)
    rng = np.random.default_rng(seed)
    out = []
    for i in range(dyn.nq):
        hess, grad = ca.hessian(dyn.Cv[i], z)
        f_hess = ca.Function("coriolis_hess", [z], [hess])
        f_grad = ca.Function("coriolis_grad", [z], [grad])
        out.append(HessianPattern(
            link=i,
            structural=structural_pattern(hess),
            numeric=numeric_pattern(f_hess, points, rng),
            depends_on=numeric_pattern(f_grad, points, rng).ravel(),
        ))
    return out


def pattern_of(expr: ca.SX, inputs: list[ca.SX], points: int, rng: np.random.Generator) -> Pattern:
    """Structural and numeric pattern of ``expr`` as a function of ``inputs``."""
    f = ca.Function("pattern", inputs, [expr])
    return Pattern(structural_pattern(expr), numeric_pattern(f, points, rng))


def contact_rows(dyn: Dynamics) -> tuple[str, ...]:
    """The world axes of one contact's rows of J_L: ("x", "z") in the plane, ("x", "y", "z")
    in space (the last is always the height z_c)."""
    return ("x", "y", "z") if dyn.coords.model.dimension == 3 else ("x", "z")


def contact_patterns(dyn: Dynamics, points: int = 5, seed: int = 0) -> list[ContactPattern]:
    """J_L and ∇²_q z_c of every contact (empty list for a model without contacts)."""
    position = getattr(dyn, "contact_position", None)
    contacts = getattr(dyn.coords.model, "contacts", ())
    if position is None or not contacts:
        return []
    rng = np.random.default_rng(seed)
    d = len(contact_rows(dyn))
    out = []
    for k, contact in enumerate(contacts):
        point = position[d * k:d * k + d]
        out.append(ContactPattern(
            name=contact.name,
            jacobian=pattern_of(ca.jacobian(point, dyn.q), [dyn.q], points, rng),
            height_hessian=pattern_of(ca.hessian(point[d - 1], dyn.q)[0], [dyn.q], points, rng),
        ))
    return out


def contact_note(dyn: Dynamics) -> str:
    """What the contact patterns show, or why there are none for this model."""
    if getattr(dyn.coords.model, "contacts", ()):
        rows = " and ".join(contact_rows(dyn)) if len(contact_rows(dyn)) == 2 else "x, y and z"
        return f"shown per contact: J_L ({rows} rows) and the Hessian of the contact height z_c"
    return ("skipped: the model has no contacts, so there is no contact Jacobian J_L or contact "
            "height z_c to differentiate (seed fig. 3.3)")
