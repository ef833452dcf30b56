"""The trajectory-optimisation NLP, kept in per-node blocks.

Decision vector (N nodes, nz variables per node, node-major)::

    x = [z_0, z_1, ..., z_{N−1}],   z_k = [q_k (nq), v_k (nq), a_k (nq), u_k (nu), Tc_k (nc)]

so n_x = N · nz with nz = 3 nq + nu + nc. Constraint vector, block-major (all instances of one
block, then the next)::

    g = [initial (2 nj) | final (2 nj) | dynamics (nq per node, N nodes)
         | defect (2 nq per interval, N − 1 intervals) | range_of_motion (nr per node, absolute only)]

so n_g = 4 nj + N nq + 2 (N − 1) nq (+ N nr). Objective: Σ_k effort_weight · h · ‖u_k‖².
Runtime parameters p = [h, q_init, v_init, q_final, v_final, effort_weight] (1 + 4 nj + 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from absgen import collocation
from absgen.dynamics import Dynamics, derive
from absgen.model.types import Model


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


@dataclass(frozen=True)
class ConstraintBlock:
    """``count`` instances of ``kernel``; instance i reads nodes first + i … first + i + arity − 1
    and fills rows offset + i·rows … of g, each bounded by ``lower`` ≤ g ≤ ``upper``."""

    name: str
    kernel: ca.Function
    arity: int
    first: int
    count: int
    offset: int
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @property
    def rows(self) -> int:
        return self.kernel.size1_out(0)


@dataclass(frozen=True)
class CostBlock:
    """``count`` instances of a scalar ``kernel`` summed into the objective."""

    name: str
    kernel: ca.Function
    arity: int
    first: int
    count: int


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

    @property
    def formulation(self) -> str:
        return self.dynamics.formulation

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

    @cached_property
    def joint_to_q(self) -> np.ndarray:
        """Matrix mapping joint angles to q (nq × nj): the inverse of the linear joint-angle map."""
        J = ca.Function("J", [self.dynamics.q], [ca.jacobian(self.dynamics.coords.joint_angle, self.dynamics.q)])
        return np.linalg.inv(np.array(J(np.zeros(self.dynamics.nq))))

    def flat_nlp(self) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """(x, p, f, g) of the whole NLP as one SX graph, for CasADi's own nlpsol (a test oracle)."""
        x = ca.SX.sym("x", self.n_x)
        p = ca.SX.sym("p", self.n_p)
        nz = self.nz
        g = []
        for c in self.constraints:
            for i in range(c.count):
                start = (c.first + i) * nz
                g.append(c.kernel(x[start:start + c.arity * nz], p))
        f = ca.SX(0)
        for c in self.costs:
            for i in range(c.count):
                start = (c.first + i) * nz
                f += c.kernel(x[start:start + c.arity * nz], p)
        return x, p, f, ca.vertcat(*g)


def transcribe(model: Model, formulation: str | None = None, nodes: int | None = None,
               name: str | None = None) -> Problem:
    """Derive the dynamics of ``model`` and transcribe its task into a per-node NLP.

    formulation and nodes default to those of the model file; name defaults to the model's.
    """
    dyn = derive(model, formulation or model.formulation)
    N = nodes if nodes is not None else model.task.nodes
    if N < 2:
        raise ValueError(f"nodes: expected an integer >= 2, got {N}")
    params = _param_blocks(model)
    p = ca.SX.sym("p", sum(b.size for b in params))
    ps = {b.name: p[b.offset:b.offset + b.size] for b in params}
    node = _node_blocks(dyn)
    lower, upper = _node_bounds(dyn)
    constraints = _constraint_blocks(dyn, p, ps, N)
    effort = collocation.effort_kernel(dyn, p, ps["h"], ps["effort_weight"])
    costs = (CostBlock("effort", effort, 1, 0, N),)
    return Problem(
        name=name or model.name, model=model, dynamics=dyn, N=N, node=node, params=params,
        lower=lower, upper=upper, constraints=constraints, costs=costs,
    )


def _param_blocks(model: Model) -> tuple[ParamBlock, ...]:
    """Runtime parameters with their defaults from the model's task."""
    t = model.task
    specs = [
        ("h", (t.time_step,), "time step between nodes, s"),
        ("q_init", t.initial.q, "joint angles at the first node, rad"),
        ("v_init", t.initial.v, "joint rates at the first node, rad/s"),
        ("q_final", t.final.q, "joint angles at the last node, rad"),
        ("v_final", t.final.v, "joint rates at the last node, rad/s"),
        ("effort_weight", (t.effort_weight,), "weight of h·Σ‖u‖² in the objective"),
    ]
    blocks, offset = [], 0
    for name, default, text in specs:
        blocks.append(ParamBlock(name, offset, len(default), tuple(map(float, default)), text))
        offset += len(default)
    return tuple(blocks)


def _node_blocks(dyn: Dynamics) -> tuple[Block, ...]:
    """The per-node layout [q, v, a, u, Tc] with names for every entry."""
    names = dyn.coords.names
    actuated = tuple(j.name for j in dyn.coords.model.actuated_joints)
    parts = [
        ("q", names), ("v", names), ("a", names), ("u", actuated),
        ("Tc", tuple(f"Tc{i}" for i in range(dyn.nc))),
    ]
    blocks, offset = [], 0
    for name, entry_names in parts:
        blocks.append(Block(name, offset, len(entry_names), tuple(entry_names)))
        offset += len(entry_names)
    return tuple(blocks)


def _node_bounds(dyn: Dynamics) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per-node variable bounds: torque limits on u; joint ranges on q in relative coordinates."""
    model = dyn.coords.model
    inf = float("inf")
    lo = [-inf] * (3 * dyn.nq)
    hi = [inf] * (3 * dyn.nq)
    if dyn.formulation == "relative":
        for i, joint in enumerate(model.joints):
            if joint.range is not None:
                lo[i], hi[i] = joint.range
    for joint in model.actuated_joints:
        limit = joint.torque_limit if joint.torque_limit is not None else inf
        lo.append(-limit)
        hi.append(limit)
    lo += [-inf] * dyn.nc
    hi += [inf] * dyn.nc
    return tuple(map(float, lo)), tuple(map(float, hi))


def _constraint_blocks(dyn: Dynamics, p: ca.SX, ps: dict[str, ca.SX], N: int
                       ) -> tuple[ConstraintBlock, ...]:
    """All constraint blocks in g order (see module docstring), offsets assigned in sequence."""
    specs: list[tuple[str, ca.Function, int, int, int, tuple, tuple]] = []

    def equality(name: str, kernel: ca.Function, arity: int, first: int, count: int) -> None:
        zeros = (0.0,) * kernel.size1_out(0)
        specs.append((name, kernel, arity, first, count, zeros, zeros))

    equality("initial", collocation.boundary_kernel("initial", dyn, p, ps["q_init"], ps["v_init"]), 1, 0, 1)
    equality("final", collocation.boundary_kernel("final", dyn, p, ps["q_final"], ps["v_final"]), 1, N - 1, 1)
    equality("dynamics", collocation.dynamics_kernel(dyn, p), 1, 0, N)
    equality("defect", collocation.defect_kernel(dyn, p, ps["h"]), 2, 0, N - 1)
    ranged = [i for i, j in enumerate(dyn.coords.model.joints) if j.range is not None]
    if dyn.formulation == "absolute" and ranged:
        joints = dyn.coords.model.joints
        lo = tuple(float(joints[i].range[0]) for i in ranged)
        hi = tuple(float(joints[i].range[1]) for i in ranged)
        specs.append(("range_of_motion", collocation.range_kernel(dyn, p, ranged), 1, 0, N, lo, hi))
    blocks, offset = [], 0
    for name, kernel, arity, first, count, lo, hi in specs:
        blocks.append(ConstraintBlock(name, kernel, arity, first, count, offset, lo, hi))
        offset += count * kernel.size1_out(0)
    return tuple(blocks)
