"""The trajectory-optimisation NLP, kept in per-node blocks.

Decision vector (N nodes, nz variables per node, node-major)::

    x = [z_0, z_1, ..., z_{N−1}],   z_k = [q_k (nq), v_k (nq), a_k (nq), u_k (nu), Tc_k (nc), ...]

where the dots are the time scale s_k and the per-contact variables when the task has them
(collocation.node_sizes), so n_x = N · nz. Constraint vector, block-major (all instances of
one block, then the next); for a fixed-base chain::

    g = [initial (2 nj) | final (2 nj) | dynamics (nq per node, nodes 1 … N − 1)
         | defect (2 nq per interval, N − 1 intervals) | start_point (a_0, u_0: nq + nu)
         | range_of_motion (nr per node, absolute only)]

so n_g = 4 nj + (N − 1) nq + 2 (N − 1) nq + nq + nu (+ N nr) with backward Euler, whose node 0
has no dynamics rows (its a_0 enters no defect; transcription._start_point holds it at 0). Objective: Σ_k effort_weight · h · ‖u_k‖².
Runtime parameters p = [h, q_init, v_init, q_final, v_final, effort_weight] (1 + 4 nj + 1).
Legged tasks add blocks and parameters; docs/architecture.md tabulates all of them.

Spatial models (and any formulation with joint constraints, nc > 0) add, after ``defect``, the
block ``joint_constraint``: φ(q_k) = 0 at every node (nc rows, ``Coordinates.constraint_names``),
then ``joint_constraint_rate``: J_c q̇_0 = 0 at the first node (rows ``<row>.rate``; the rates of
later nodes follow from φ = 0 at consecutive nodes, see collocation.joint_constraint_rate_kernel),
and the node block Tc holds the constraint torques, bounded by ``constraint_torque_limits``
(N·m, unscaled). u has one entry per coordinate of every actuated joint
(``actuated_coordinates``); torque limits, torque–speed rows and ranges of motion are per
joint-space coordinate. A task with final bounds (``Task.final_joint_bounds`` /
``final_body_bounds``) adds the block ``final_bounds`` at the last node (in relative spatial
coordinates with the sine of each such body's world roll, ``transcription.final_roll_bodies``).

This module holds the NLP's data: ``Problem`` and its blocks (``Block`` of the node vector,
``ParamBlock`` of p, ``ConstraintBlock`` of g, ``CostBlock`` of the objective).
``transcription.transcribe`` builds one from a model; ``constraint_torque_limits``,
``actuated_coordinates`` and ``PARAM_RANGES`` are there too.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from absgen.model.types import Model
from absgen.nlp.schemes import DEFAULT_SCHEME, SCHEMES, Scheme
from absgen.physics.dynamics import Dynamics


@dataclass(frozen=True)
class Block:
    """A named slice ``[offset, offset + size)`` of a vector, with a name for each entry."""

    name: str
    offset: int
    size: int
    names: tuple[str, ...]

    @property
    def slice(self) -> slice:
        return slice(self.offset, self.offset + self.size)


@dataclass(frozen=True)
class ParamBlock:
    """A named slice of the parameter vector and its default value (from the model file)."""

    name: str
    offset: int
    size: int
    default: tuple[float, ...]
    description: str
    lower: tuple[float | None, ...] = ()
    upper: tuple[float | None, ...] = ()
    """Inclusive range of every element (None: unbounded); see ``transcription.PARAM_RANGES``."""


@dataclass(frozen=True)
class ConstraintBlock:
    """``count`` instances of ``kernel``; instance i reads nodes first + i·stride … first +
    i·stride + arity − 1 and fills rows offset + i·rows … of g, each bounded by ``lower`` ≤ g ≤
    ``upper``. ``row_names`` names the rows of one instance in kernel order (written to
    layout.json), set where the block is built, from the same selection that built its kernel.
    ``stride`` is 1 but for per-interval blocks of a scheme with interior points."""

    name: str
    kernel: ca.Function
    arity: int
    first: int
    count: int
    offset: int
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    row_names: tuple[str, ...]
    stride: int = 1
    first_m: int = 0
    """Placement rule in the interval count m: first = first0 + first_m·m (``Problem.rule``)."""
    count_m: int = 0
    """count = count0 + count_m·m: a per-point block has stride·m + 1 instances, a per-interval m."""

    def __post_init__(self) -> None:
        names = self.row_names
        if len(names) != self.rows or len(set(names)) != len(names):
            raise RuntimeError(f"constraint block {self.name!r}: {len(names)} row names "
                               f"({len(set(names))} distinct) for {self.rows} rows")

    @property
    def rows(self) -> int:
        return self.kernel.size1_out(0)


@dataclass(frozen=True)
class CostBlock:
    """``count`` instances of a scalar ``kernel`` summed into the objective; instance i reads
    nodes first + i·stride … (as ConstraintBlock)."""

    name: str
    kernel: ca.Function
    arity: int
    first: int
    count: int
    stride: int = 1
    first_m: int = 0
    count_m: int = 0
    """Placement rule in m, as ConstraintBlock's."""


@dataclass(frozen=True)
class Problem:
    """One transcribed NLP. Sizes: N nodes, nz per node, n_x, n_g, n_p (see module docstring)."""

    name: str
    model: Model
    dynamics: Dynamics
    N: int
    node: tuple[Block, ...]
    params: tuple[ParamBlock, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    constraints: tuple[ConstraintBlock, ...]
    costs: tuple[CostBlock, ...]
    scheme: Scheme = SCHEMES[DEFAULT_SCHEME]
    """The collocation scheme; N counts its points (every point is a node of x)."""

    @property
    def intervals(self) -> int:
        """Mesh intervals: (N − 1) / stride."""
        return (self.N - 1) // self.scheme.stride

    @property
    def formulation(self) -> str:
        return self.dynamics.formulation

    def rule(self, block: ConstraintBlock | CostBlock) -> dict[str, list[int]]:
        """The block's placement as affine rules in the interval count m (layout.json "rule"):
        ``{"first": [first0, first1], "count": [count0, count1]}`` with first = first0 +
        first1·m and count = count0 + count1·m; at this problem's m they give its first and
        count. The run-time mesh (absgen.runtime.mesh, NAME_create_mesh) places blocks by them."""
        m = self.intervals
        first0, count0 = block.first - block.first_m * m, block.count - block.count_m * m
        if first0 < 0 or count0 < 0:
            raise RuntimeError(f"block {block.name!r}: placement rule gives first0 = {first0}, "
                               f"count0 = {count0} at m = {m}")
        return {"first": [first0, block.first_m], "count": [count0, block.count_m]}

    @property
    def nz(self) -> int:
        return sum(b.size for b in self.node)

    @property
    def n_x(self) -> int:
        return self.N * self.nz

    @property
    def n_g(self) -> int:
        return sum(c.count * c.rows for c in self.constraints)

    @property
    def n_p(self) -> int:
        return sum(b.size for b in self.params)

    def node_block(self, name: str) -> Block:
        return next(b for b in self.node if b.name == name)

    def param_defaults(self) -> np.ndarray:
        return np.concatenate([np.asarray(b.default, dtype=float) for b in self.params])

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Default (lbx, ubx, lbg, ubg) of the full NLP."""
        lbx = np.tile(np.asarray(self.lower), self.N)
        ubx = np.tile(np.asarray(self.upper), self.N)
        lbg = np.concatenate([np.tile(c.lower, c.count) for c in self.constraints])
        ubg = np.concatenate([np.tile(c.upper, c.count) for c in self.constraints])
        return lbx, ubx, lbg, ubg

    def flat_nlp(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """(x, p, f, g) of the whole NLP as one SX graph, for CasADi's own nlpsol (a test oracle)."""
        x = ca.SX.sym("x", self.n_x)
        p = ca.SX.sym("p", self.n_p)
        nz = self.nz
        g = []
        for c in self.constraints:
            for i in range(c.count):
                start = (c.first + i * c.stride) * nz
                g.append(c.kernel(x[start:start + c.arity * nz], p))
        f = ca.SX(0)
        for c in self.costs:
            for i in range(c.count):
                start = (c.first + i * c.stride) * nz
                f += c.kernel(x[start:start + c.arity * nz], p)
        return x, p, f, ca.vertcat(*g)
