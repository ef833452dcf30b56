"""The derived equations as sympy expressions, for people: print, simplify, typeset in LaTeX.

absgen derives in CasADi SX (fast, and what the C is generated from); this module translates
an SX expression into sympy by replaying the expression graph instruction by instruction, so
``derive(model, "absolute")`` can be read as the mathematics it is::

    eqs = equations(derive(model, "absolute"))
    sympy.pprint(sympy.simplify(eqs["M"]))
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import sympy

from absgen.physics.dynamics import Dynamics

_UNARY: dict[int, Callable[[sympy.Expr], sympy.Expr]] = {
    ca.OP_ASSIGN: lambda a: a, ca.OP_NEG: lambda a: -a, ca.OP_SIN: sympy.sin,
    ca.OP_COS: sympy.cos, ca.OP_TAN: sympy.tan, ca.OP_SQ: lambda a: a**2,
    ca.OP_TWICE: lambda a: 2 * a, ca.OP_SQRT: sympy.sqrt, ca.OP_EXP: sympy.exp,
    ca.OP_LOG: sympy.log, ca.OP_INV: lambda a: 1 / a, ca.OP_FABS: sympy.Abs,
    ca.OP_ATAN: sympy.atan, ca.OP_ASIN: sympy.asin, ca.OP_ACOS: sympy.acos,
}
_BINARY: dict[int, Callable[[sympy.Expr, sympy.Expr], sympy.Expr]] = {
    ca.OP_ADD: lambda a, b: a + b, ca.OP_SUB: lambda a, b: a - b,
    ca.OP_MUL: lambda a, b: a * b, ca.OP_DIV: lambda a, b: a / b,
    ca.OP_POW: lambda a, b: a**b, ca.OP_CONSTPOW: lambda a, b: a**b,
    ca.OP_ATAN2: sympy.atan2, ca.OP_FMIN: sympy.Min, ca.OP_FMAX: sympy.Max,
}


def to_sympy(expr: ca.SX, inputs: list[ca.SX]) -> sympy.Matrix:
    """``expr`` as a sympy Matrix of the same shape, in symbols named after ``inputs``' entries
    (``q_0`` for the first entry of an SX symbol vector named ``q``)."""
    f = ca.Function("f", inputs, [ca.densify(expr)])
    symbols = [[sympy.Symbol(str(x[i])) for i in range(x.numel())] for x in inputs]
    out = [sympy.Integer(0)] * expr.numel()
    work: dict[int, sympy.Expr] = {}
    for k in range(f.n_instructions()):
        op, args, dest = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[dest[0]] = symbols[args[0]][args[1]]
        elif op == ca.OP_OUTPUT:
            out[dest[1]] = work[args[0]]
        elif op == ca.OP_CONST:
            work[dest[0]] = sympy.nsimplify(f.instruction_constant(k), rational=False)
        elif op in _UNARY:
            work[dest[0]] = _UNARY[op](work[args[0]])
        elif op in _BINARY:
            work[dest[0]] = _BINARY[op](work[args[0]], work[args[1]])
        else:
            raise NotImplementedError(f"CasADi operation {op} has no sympy translation yet")
    # CasADi lists the entries column by column
    return sympy.Matrix(expr.size2(), expr.size1(), out).T


def equations(dyn: Dynamics) -> dict[str, sympy.Matrix]:
    """M, C q̇, G and B of seed eq. 3.1 (and J_L when the model has contacts) in sympy."""
    inputs = [dyn.q, dyn.v]
    eqs = {"M": to_sympy(dyn.M, inputs), "Cv": to_sympy(dyn.Cv, inputs),
           "G": to_sympy(dyn.G, inputs), "B": to_sympy(dyn.B, inputs)}
    if dyn.JL.size1():
        eqs["JL"] = to_sympy(dyn.JL, inputs)
    return eqs
