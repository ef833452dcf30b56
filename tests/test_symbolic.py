"""The sympy view of the derived equations: same values as CasADi, and the textbook double
pendulum when simplified."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy

from absgen.physics.dynamics import derive
from absgen.model import chain_model, load_model
from absgen.physics.symbolic import equations

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.parametrize("formulation", ["absolute", "relative"])
@pytest.mark.parametrize("model", [chain_model(3), load_model(EXAMPLES / "hop2d.yaml")],
                         ids=["chain3", "hop2d"])
def test_sympy_equations_evaluate_like_casadi(model, formulation: str) -> None:
    dyn = derive(model, formulation)
    eqs = equations(dyn)
    q = sympy.symbols([str(dyn.q[i]) for i in range(dyn.nq)])
    v = sympy.symbols([str(dyn.v[i]) for i in range(dyn.nq)])
    rng = np.random.default_rng(3)
    for name, matrix in eqs.items():
        numeric = sympy.lambdify([q, v], matrix, "numpy")
        reference = ca.Function("ref", [dyn.q, dyn.v], [getattr(dyn, name)])
        for _ in range(5):
            qs, vs = rng.normal(size=dyn.nq), rng.normal(size=dyn.nq)
            np.testing.assert_allclose(np.array(numeric(qs, vs), dtype=float),
                                       np.array(reference(qs, vs)), atol=1e-12, err_msg=name)


def test_absolute_double_pendulum_is_the_textbook_one() -> None:
    """Uniform rods of mass m and length l in world angles θ1, θ2 (by hand, Lagrange):
    M = [[m l²/3 + m l², m l²/2 cos(θ1 − θ2)], [·, m l²/3]],
    C q̇ = m l²/2 sin(θ1 − θ2) [θ̇2², −θ̇1²], G = m g l [3/2 sin θ1, 1/2 sin θ2]
    (angles from the downward vertical, so the potential is −m g z with z = −l cos θ)."""
    m, l, g = 1.0, 0.5, 9.81  # noqa: E741 (the docstring's l)
    eqs = equations(derive(chain_model(2, mass=m, length=l), "absolute"))
    t1, t2, w1, w2 = sympy.symbols("q_0 q_1 v_0 v_1")
    M = sympy.Matrix([[m * l**2 / 3 + m * l**2, m * l**2 / 2 * sympy.cos(t1 - t2)],
                      [m * l**2 / 2 * sympy.cos(t1 - t2), m * l**2 / 3]])
    Cv = sympy.Matrix([m * l**2 / 2 * sympy.sin(t1 - t2) * w2**2,
                       -m * l**2 / 2 * sympy.sin(t1 - t2) * w1**2])
    G = sympy.Matrix([1.5 * m * g * l * sympy.sin(t1), 0.5 * m * g * l * sympy.sin(t2)])
    for name, expected in (("M", M), ("Cv", Cv), ("G", G)):
        difference = sympy.simplify(sympy.expand_trig(eqs[name] - expected))
        assert all(abs(float(e)) < 1e-12 for e in difference), (name, difference)
