"""Which decision variables of a transcribed problem are free in effect, read from the NLP's own
sparsity (not from a list of names): a test and a reviewer's tool (tests/test_free_variables.py).

A variable is *tied* when the motion pins it down:

1. it enters a ``defect`` row (the Jacobian of the defect block has a non-zero in its column):
   the states q, v and the rates the scheme integrates; or
2. its bounds fix it (lower = upper); or
3. it enters an equality row (dynamics, joint constraints, boundary, start rows, …) that is
   not *absorbed* (below).

A row set is absorbed by *slack* variables when they can always meet it whatever the others
are: a slack enters no defect, has no bounds, enters neither the objective nor any inequality
row, only equalities; a maximum matching of equality rows to slacks (by the Jacobian's
structure) marks the rows each slack can meet. An absorbed row ties no one: backward Euler's
a_0 absorbs node 0's dynamics rows, so u_0, T_c,0 and the forces of node 0 are held by those
rows in name only. A slack is itself tied when every other variable of its absorbed rows is
(a row a_0 = 0 fixes a_0; node 0's dynamics with a free f_0 do not).

Variables of a node block that enters no equality or defect row at any node are the inequality slacks
of the contact model by design (the penalties π and the slip speed γ: each is pinned by its
inequality rows and the objective, not by the motion); they are reported apart (``slack_blocks``).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from absgen.nlp.problem import Problem


@dataclass(frozen=True)
class Freedom:
    """What ``free_variables`` found: ``free`` as (node, block, entry name) triples, the node
    blocks left apart as inequality slacks, and the (node, block) pairs that enter a defect."""

    free: tuple[tuple[int, str, str], ...]
    slack_blocks: tuple[str, ...]
    in_defects: frozenset[tuple[int, str]]


def _structure(problem: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols) of the constraint Jacobian's structural non-zeros and the columns the
    objective's gradient depends on, from the whole NLP as CasADi assembles it."""
    x, _, f, g = problem.flat_nlp()
    rows, cols = ca.jacobian(g, x).sparsity().get_triplet()
    grad = ca.jacobian(f, x).sparsity().get_triplet()[1]
    return np.asarray(rows), np.asarray(cols), np.asarray(grad)


def _matching(rows: np.ndarray, cols: np.ndarray, n_rows: int) -> np.ndarray:
    """A maximum matching of rows to columns along the edges (rows[i], cols[i]) (Kuhn's
    augmenting paths; the slacks are few): match[row] = its column, −1 when unmatched."""
    edges: dict[int, list[int]] = {}
    for r, c in zip(rows.tolist(), cols.tolist()):
        edges.setdefault(c, []).append(r)
    owner: dict[int, int] = {}  # row → column

    def augment(col: int, seen: set[int]) -> bool:
        for row in edges[col]:
            if row not in seen:
                seen.add(row)
                if row not in owner or augment(owner[row], seen):
                    owner[row] = col
                    return True
        return False

    for col in edges:
        augment(col, set())
    match = np.full(n_rows, -1)
    for row, col in owner.items():
        match[row] = col
    return match


def free_variables(problem: Problem) -> Freedom:
    """The variables of ``problem`` that nothing ties (module docstring), by node and block."""
    rows, cols, grad = _structure(problem)
    lbx, ubx, lbg, ubg = problem.bounds()
    n_x, n_g, nz = problem.n_x, problem.n_g, problem.nz
    defect = np.zeros(n_g, bool)
    for c in problem.constraints:
        if c.name == "defect":
            defect[c.offset:c.offset + c.count * c.rows] = True
    equality = (lbg == ubg) & ~defect
    in_defect = np.zeros(n_x, bool)
    in_defect[cols[defect[rows]]] = True
    in_inequality = np.zeros(n_x, bool)
    in_inequality[cols[~(lbg == ubg)[rows]]] = True
    in_equality = np.zeros(n_x, bool)
    in_equality[cols[equality[rows]]] = True
    in_objective = np.zeros(n_x, bool)
    in_objective[grad] = True
    fixed = lbx == ubx
    slack = (~in_defect & np.isinf(lbx) & np.isinf(ubx) & ~in_objective & ~in_inequality
             & in_equality)
    keep = equality[rows] & slack[cols]
    match = _matching(rows[keep], cols[keep], n_g)  # row → the slack column meeting it, or −1
    absorbed = match >= 0
    tied = in_defect | fixed
    tied[cols[(equality & ~absorbed)[rows]]] = True
    for row in np.flatnonzero(absorbed):
        others = cols[(rows == row) & ~slack[cols]]
        if np.all(tied[others]):
            tied[match[row]] = True
    blocks = problem.node
    pinned = (in_equality | in_defect).reshape(problem.N, nz)
    slack_blocks = tuple(b.name for b in blocks if b.size and not pinned[:, b.slice].any())
    free = []
    for i in np.flatnonzero(~tied):
        node, k = divmod(int(i), nz)
        block = next(b for b in blocks if b.offset <= k < b.offset + b.size)
        if block.name not in slack_blocks:
            free.append((node, block.name, block.names[k - block.offset]))
    entered = frozenset((int(i) // nz, next(b.name for b in blocks if b.offset <= int(i) % nz < b.offset + b.size))
                        for i in np.flatnonzero(in_defect))
    return Freedom(tuple(free), slack_blocks, entered)
