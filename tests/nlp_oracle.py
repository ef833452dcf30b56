"""A transcribed problem evaluated by CasADi itself, kernel block by kernel block: the oracle that
checks a stored solution against the NLP absgen transcribes today, with no compiled code.

``values`` gives f and g at x exactly as ``Problem.flat_nlp`` assembles them (each block's
kernel applied to its instances' node windows, in block order); ``stationarity`` gives Ipopt's
dual residual ∇f + Jᵀλ_g − z_L + z_U with absgen's bound multipliers (``Result.lam_x`` is
z_L − z_U, docs/c-api.md), by reverse-mode differentiation of each kernel. A local optimum has
that residual at zero, up to Ipopt's tolerance.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from absgen.nlp.problem import Problem


def windows(problem: Problem, block: object, x: np.ndarray) -> np.ndarray:
    """The node window (arity · nz) of every instance of ``block``, one column each."""
    nz = problem.nz
    starts = [(block.first + i * block.stride) * nz for i in range(block.count)]
    return np.stack([x[s:s + block.arity * nz] for s in starts], axis=1)


def values(problem: Problem, x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
    """(f, g) of ``problem`` at ``x`` with parameters ``p``."""
    g = [np.asarray(c.kernel.map(c.count)(windows(problem, c, x), p)).T.ravel() for c in problem.constraints]
    f = sum(float(np.sum(np.asarray(c.kernel.map(c.count)(windows(problem, c, x), p)))) for c in problem.costs)
    return f, np.concatenate(g)


def _pullback(kernel: ca.Function, weighted: bool) -> ca.Function:
    """(window, p, λ) ↦ ∂(λᵀ kernel(window, p))/∂window (λ = 1 for a scalar cost)."""
    w = ca.SX.sym("w", kernel.size1_in(0))
    p = ca.SX.sym("p", kernel.size1_in(1))
    lam = ca.SX.sym("lam", kernel.size1_out(0))
    out = kernel(w, p)
    return ca.Function("pullback", [w, p, lam], [ca.gradient(ca.dot(lam, out) if weighted else out, w)])


def stationarity(problem: Problem, x: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray,
                 p: np.ndarray) -> np.ndarray:
    """∇f(x) + J(x)ᵀ lam_g − lam_x (lam_x = z_L − z_U), the gradient of the Lagrangian."""
    nz = problem.nz
    residual = -np.array(lam_x, dtype=float)

    def scatter(block: object, grads: np.ndarray) -> None:
        for i in range(block.count):
            start = (block.first + i * block.stride) * nz
            residual[start:start + block.arity * nz] += grads[:, i]

    offset = 0
    for c in problem.constraints:
        lam = lam_g[offset:offset + c.count * c.rows].reshape(c.count, c.rows).T
        offset += c.count * c.rows
        scatter(c, np.asarray(_pullback(c.kernel, True).map(c.count)(windows(problem, c, x), p, lam)))
    for c in problem.costs:
        ones = np.ones((1, c.count))
        scatter(c, np.asarray(_pullback(c.kernel, False).map(c.count)(windows(problem, c, x), p, ones)))
    return residual
