"""Per-node kernels of the implicit (backward) Euler direct collocation.

Every kernel is a CasADi Function ``(w, p) -> out`` where ``w`` stacks the decision variables of
``arity`` consecutive nodes and ``p`` is the full runtime parameter vector. The driver calls the
same kernel at every node, so generated code does not grow with the number of nodes.

Backward Euler between nodes k−1 and k (time step h):

    q_k = q_{k−1} + h q̇_k,    q̇_k = q̇_{k−1} + h q̈_k

and the dynamics (seed eq. 3.1) hold at every node: M(q_k) q̈_k + C q̇_k + G − B u_k = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from absgen.dynamics import Dynamics


@dataclass(frozen=True)
class NodeSymbols:
    """Symbols of one node's variables, split by block, and their stacking ``z``."""

    q: ca.SX
    v: ca.SX
    a: ca.SX
    u: ca.SX
    Tc: ca.SX

    @property
    def z(self) -> ca.SX:
        return ca.vertcat(self.q, self.v, self.a, self.u, self.Tc)


def node_symbols(dyn: Dynamics, tag: str) -> NodeSymbols:
    """Fresh symbols for one node; ``tag`` keeps the names of different nodes apart."""
    return NodeSymbols(
        q=ca.SX.sym(f"q{tag}", dyn.nq),
        v=ca.SX.sym(f"v{tag}", dyn.nq),
        a=ca.SX.sym(f"a{tag}", dyn.nq),
        u=ca.SX.sym(f"u{tag}", dyn.nu),
        Tc=ca.SX.sym(f"Tc{tag}", dyn.nc),
    )


def _substitute_node(dyn: Dynamics, expr: ca.SX, node: NodeSymbols) -> ca.SX:
    """``expr`` (written in the dynamics' own q, v, a, u, Tc) evaluated at ``node``'s symbols."""
    f = ca.Function("f", [dyn.q, dyn.v, dyn.a, dyn.u, dyn.Tc], [expr])
    return f(node.q, node.v, node.a, node.u, node.Tc)


def dynamics_kernel(dyn: Dynamics, p: ca.SX) -> ca.Function:
    """Residual of seed eq. 3.1 at one node (nq rows, all equalities)."""
    k = node_symbols(dyn, "")
    res = _substitute_node(dyn, dyn.residual(), k)
    return ca.Function("dynamics", [k.z, p], [res], ["w", "p"], ["g"])


def defect_kernel(dyn: Dynamics, p: ca.SX, h: ca.SX) -> ca.Function:
    """Backward-Euler integration defects between two consecutive nodes (2·nq rows)."""
    k0, k1 = node_symbols(dyn, "0"), node_symbols(dyn, "1")
    res = ca.vertcat(k1.q - k0.q - h * k1.v, k1.v - k0.v - h * k1.a)
    return ca.Function("defect", [ca.vertcat(k0.z, k1.z), p], [res], ["w", "p"], ["g"])


def boundary_kernel(name: str, dyn: Dynamics, p: ca.SX, q_ref: ca.SX, v_ref: ca.SX) -> ca.Function:
    """Joint angles and rates at a node equal the parameters ``q_ref``, ``v_ref`` (2·nj rows).

    Boundary states are given in joint space in both formulations, so the same parameters
    mean the same physical state whichever coordinates the problem uses.
    """
    k = node_symbols(dyn, "")
    theta = dyn.coords.joint_angle
    rate = ca.jtimes(theta, dyn.q, dyn.v)
    res = ca.vertcat(_substitute_node(dyn, theta, k) - q_ref, _substitute_node(dyn, rate, k) - v_ref)
    return ca.Function(name, [k.z, p], [res], ["w", "p"], ["g"])


def range_kernel(dyn: Dynamics, p: ca.SX, joints: list[int]) -> ca.Function:
    """Joint angles of the range-limited ``joints`` at one node, to be bounded (absolute only).

    In relative coordinates a joint angle is a coordinate and its range is a variable bound;
    in absolute coordinates it is a difference of two coordinates, hence a constraint (seed §3.2.2).
    """
    k = node_symbols(dyn, "")
    theta = _substitute_node(dyn, dyn.coords.joint_angle, k)
    return ca.Function("range_of_motion", [k.z, p], [theta[joints]], ["w", "p"], ["g"])


def effort_kernel(dyn: Dynamics, p: ca.SX, h: ca.SX, weight: ca.SX) -> ca.Function:
    """Actuator effort of one node, weight · h · ‖u‖² (summed over all nodes)."""
    k = node_symbols(dyn, "")
    return ca.Function("effort", [k.z, p], [weight * h * ca.sumsqr(k.u)], ["w", "p"], ["f"])
