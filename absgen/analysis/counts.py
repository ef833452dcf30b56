"""Operation counts of the dynamics terms, one documented way (seed §3.2.1, fig. 3.1).

What is counted: the expression is made the only output of a CasADi SX ``Function`` built with
the option ``{"cse": True}`` (common-subexpression elimination, as codegen compiles every kernel)
from the symbols it depends on. The count is the number of instructions in that Function's
algorithm (``Function.n_instructions()``) minus those whose op code is ``OP_INPUT`` (reading an
input), ``OP_OUTPUT`` (writing an output) or ``OP_CONST`` (loading a constant). Every remaining
instruction is one scalar operation, whatever its cost: +, −, ×, /, neg, sq, twice, sin, cos
all count 1. Only structurally non-zero entries of the output are computed, so for M both
triangles of the stored matrix count, and an empty expression (φ of a planar model) counts 0
and is reported as not applicable.

The per-node kernels the compiled solver evaluates (the dynamics residual, its Jacobian and the
Hessian of λᵀg) are counted the same way from ``kernels.kernel_functions``, because the solver
never evaluates M or C q̇ on their own.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import casadi as ca

from absgen.physics.dynamics import Dynamics
from absgen.nlp.kernels import kernel_functions
from absgen.nlp.problem import Problem

EXCLUDED_OPS = (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST)
"""Instructions that move data rather than compute: not counted."""

OP_NAMES = {getattr(ca, n): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}
"""CasADi op code → short lowercase name (``OP_MUL`` → ``mul``)."""

TERMS: tuple[tuple[str, str], ...] = (
    ("M", "mass matrix M(q)"),
    ("Cv", "Coriolis and centrifugal term C(q, q̇) q̇"),
    ("G", "gravity term G(q)"),
    ("B", "actuation map B(q)"),
    ("phi", "joint constraints φ(q)"),
    ("Jc", "joint-constraint Jacobian J_c(q)"),
    ("JL", "contact Jacobian J_L(q)"),
    ("inverse", "inverse dynamics M q̈ + C q̇ + G (as compiled)"),
)
"""(key, description) of every dynamics term counted, in report order."""

KERNEL_ROLES: tuple[tuple[str, str], ...] = (
    ("value", "dynamics residual g"),
    ("jac", "its Jacobian ∂g/∂w"),
    ("hess", "Hessian of λᵀg"),
)
"""(role, description) of the dynamics-kernel functions counted."""


@dataclass(frozen=True)
class OpCount:
    """Operations of one expression; ``operations`` is None when the term does not apply."""

    key: str
    description: str
    operations: int | None
    by_op: dict[str, int] = field(default_factory=dict)
    note: str = ""


def count_function(f: ca.Function) -> tuple[int, dict[str, int]]:
    """(operations, operations by op name) of an SX Function, counted as the module says."""
    kinds: Counter[str] = Counter()
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op not in EXCLUDED_OPS:
            kinds[OP_NAMES.get(op, str(op))] += 1
    return sum(kinds.values()), dict(sorted(kinds.items()))


def count_expression(name: str, inputs: list[ca.SX], expr: ca.SX) -> tuple[int, dict[str, int]]:
    """Operations to evaluate ``expr`` from ``inputs``: a CSE'd Function with ``expr`` as output."""
    f = ca.Function(name, inputs, [expr], {"cse": True})
    return count_function(f)


def term_counts(dyn: Dynamics) -> list[OpCount]:
    """Operation counts of every term of ``TERMS`` for one formulation's dynamics."""
    inputs = {"M": [dyn.q], "Cv": [dyn.q, dyn.v], "G": [dyn.q], "B": [dyn.q], "phi": [dyn.q],
              "Jc": [dyn.q], "JL": [dyn.q], "inverse": [dyn.q, dyn.v, dyn.a]}
    exprs = {"M": dyn.M, "Cv": dyn.Cv, "G": dyn.G, "B": dyn.B, "phi": dyn.phi, "Jc": dyn.Jc,
             "JL": contact_jacobian(dyn), "inverse": dyn.inverse}
    out = []
    for key, text in TERMS:
        if exprs[key].nnz() == 0:
            out.append(OpCount(key, text, None, note=_empty_note(key, dyn)))
            continue
        ops, by_op = count_expression(key, inputs[key], exprs[key])
        out.append(OpCount(key, text, ops, by_op))
    return out


def contact_jacobian(dyn: Dynamics) -> ca.SX:
    """J_L of the model's contacts (2·ncontact × nq in the plane, 3·ncontact × nq in space),
    empty when it has none (or the dynamics predate contacts)."""
    JL = getattr(dyn, "JL", None)
    return JL if JL is not None else ca.SX(0, dyn.nq)


def _empty_note(key: str, dyn: Dynamics) -> str:
    """Why an empty term does not apply (planar joints need no constraints, seed §3.2.2; nor
    does any joint in relative coordinates, nor ball and free joints in absolute ones)."""
    if key in ("phi", "Jc") and dyn.coords.model.dimension == 2:
        return "n/a: planar revolute and floating joints need no joint constraints in either formulation"
    if key in ("phi", "Jc") and dyn.formulation == "relative":
        return "n/a: joint coordinates satisfy every joint by construction (no constraints)"
    if key in ("phi", "Jc"):
        return "n/a: ball and floating joints need no constraints in absolute coordinates"
    if key == "JL":
        return "n/a: the model has no contacts"
    return "n/a: the expression is empty for this model"


def kernel_counts(problem: Problem,
                  functions: dict[str, dict[str, ca.Function]] | None = None) -> list[OpCount]:
    """Operations of the compiled dynamics kernel: value, Jacobian and Lagrangian Hessian.

    functions: ``kernel_functions(problem)`` when the caller has built them already (``absgen
    compare`` shares one build with ``sizes.problem_size``: it is the costly step); else built here.
    """
    functions = (functions if functions is not None else kernel_functions(problem))["dynamics"]
    out = []
    for role, text in KERNEL_ROLES:
        ops, by_op = count_function(functions[role])
        out.append(OpCount(f"dynamics.{role}", text, ops, by_op))
    return out


def reduction(absolute: int | None, relative: int | None) -> float | None:
    """Percentage fewer operations in absolute than in relative coordinates (negative: more)."""
    if absolute is None or not relative:
        return None
    return 100.0 * (relative - absolute) / relative
