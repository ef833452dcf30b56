"""Problem size of the transcribed NLP in both formulations (seed §3.2.2, "problem size").

Totals come from the same place the compiled solver's do: ``Problem.n_x``, ``Problem.n_g`` and
the ``nnz_jac`` / ``nnz_hess`` of ``layout_of`` (the structural non-zeros of every block's
Jacobian and lower-triangular Lagrangian Hessian, times its instance count). Per block it also
reports the numerically non-zero entries of one instance (``sparsity.numeric_pattern`` at random
inputs), which shows how many of the structural non-zeros are identically zero.

"Per node" is one interior node's share of the repeating blocks, i.e. those with one instance
per node or per interval (dynamics, defect, range of motion, effort); the boundary blocks
(initial, final) occur once and are left out of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from absgen.analysis.sparsity import numeric_pattern
from absgen.nlp.kernels import kernel_functions
from absgen.nlp.layout import layout_of
from absgen.nlp.problem import Problem


@dataclass(frozen=True)
class BlockSize:
    """One constraint or cost block: instances, rows and non-zeros of one instance."""

    name: str
    kind: str
    count: int
    rows: int
    jac: int
    hess: int
    jac_numeric: int
    hess_numeric: int


@dataclass(frozen=True)
class ProblemSize:
    """Sizes of one formulation's NLP: totals (as in layout.json) and per-node shares."""

    formulation: str
    N: int
    nz: int
    n_x: int
    n_g: int
    nnz_jac: int
    nnz_hess: int
    blocks: tuple[BlockSize, ...]

    def per_node(self) -> dict[str, int]:
        """Variables, constraints and non-zeros of one interior node (see module docstring)."""
        repeating = [b for b in self.blocks if b.count >= self.N - 1]
        return {
            "variables": self.nz,
            "constraints": sum(b.rows for b in repeating if b.kind == "constraint"),
            "nnz_jac": sum(b.jac for b in repeating if b.kind == "constraint"),
            "nnz_hess": sum(b.hess for b in repeating),
        }

    def totals(self) -> dict[str, int]:
        """Whole-NLP variables, constraints and Jacobian / Hessian non-zeros."""
        return {"variables": self.n_x, "constraints": self.n_g, "nnz_jac": self.nnz_jac,
                "nnz_hess": self.nnz_hess}


def problem_size(problem: Problem, points: int = 3, seed: int = 0,
                 functions: dict[str, dict[str, ca.Function]] | None = None) -> ProblemSize:
    """Measure ``problem``: totals from its layout, and every block's non-zeros.

    functions: ``kernel_functions(problem)`` when the caller has built them already (as for
    ``counts.kernel_counts``); else built here.
    """
    functions = functions if functions is not None else kernel_functions(problem)
    layout = layout_of(problem, functions)
    rng = np.random.default_rng(seed)
    blocks = [_block_size(c.name, "constraint", c.count, c.rows, functions[c.name], points, rng)
              for c in problem.constraints]
    blocks += [_block_size(c.name, "cost", c.count, 1, functions[c.name], points, rng)
               for c in problem.costs]
    return ProblemSize(
        formulation=problem.formulation, N=problem.N, nz=problem.nz, n_x=layout["n_x"],
        n_g=layout["n_g"], nnz_jac=layout["nnz_jac"], nnz_hess=layout["nnz_hess_distinct"], blocks=tuple(blocks),
    )


def _block_size(name: str, kind: str, count: int, rows: int, fs: dict[str, ca.Function],
                points: int, rng: np.random.Generator) -> BlockSize:
    """Structural and numeric non-zeros of one instance of a block's Jacobian and Hessian.

    A cost's "Jacobian" is its gradient, which codegen stores dense.
    """
    jac_num = int(numeric_pattern(fs["jac"], points, rng).sum())
    hess_num = int(numeric_pattern(fs["hess"], points, rng).sum())
    return BlockSize(name, kind, count, rows, fs["jac"].nnz_out(0), fs["hess"].nnz_out(0),
                     jac_num, hess_num)


def ratios(absolute: ProblemSize, relative: ProblemSize) -> dict[str, float]:
    """absolute / relative for every total (variables, constraints, nnz_jac, nnz_hess)."""
    a, r = absolute.totals(), relative.totals()
    return {k: a[k] / r[k] if r[k] else float("nan") for k in a}
