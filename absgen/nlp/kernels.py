"""The NLP's per-block kernels as the C functions the solver evaluates: values, Jacobians, Hessians.

For every constraint block its values, Jacobian and Hessian of λᵀg; for every cost block its value,
gradient and Hessian; plus the body kinematics used for plots and the maps between joint
coordinates and q (``joint_map_functions``). One CasADi Function per block and role, never per
node. absgen.codegen turns these into C; analysis/ counts their operations and nonzeros. This module
does the maths and writes no files.
"""

from __future__ import annotations

import casadi as ca

from absgen.physics.coordinates import q_of_joints
from absgen.nlp.problem import ConstraintBlock, CostBlock, Problem


def kernel_functions(problem: Problem) -> dict[str, dict[str, ca.Function]]:
    """Per block: the C functions to generate, keyed by role (value, jac, hess).

    Constraint hess(w, p, λ) = tril(∇²_w λᵀg); cost hess(w, p, σ) = tril(σ ∇²_w f); both lower
    triangles, as Ipopt expects. Values and gradients are dense so the driver copies them
    straight into Ipopt's arrays; Jacobians and Hessians keep their sparsity.
    """
    out: dict[str, dict[str, ca.Function]] = {}
    for block in problem.constraints:
        out[block.name] = _constraint_functions(problem.name, block)
    for block in problem.costs:
        out[block.name] = _cost_functions(problem.name, block)
    return out


CSE = {"cse": True}
"""Common-subexpression elimination on every generated function: about 40 % fewer operations."""


def _symbols(block: ConstraintBlock | CostBlock) -> tuple[ca.SX, ca.SX]:
    f = block.kernel
    return ca.SX.sym("w", f.size1_in(0)), ca.SX.sym("p", f.size1_in(1))


def _constraint_functions(prefix: str, block: ConstraintBlock) -> dict[str, ca.Function]:
    w, p = _symbols(block)
    g = block.kernel(w, p)
    lam = ca.SX.sym("lam", g.numel())
    hess = ca.tril(ca.jacobian(ca.gradient(ca.dot(lam, g), w), w, {"symmetric": True}))
    name = f"{prefix}_{block.name}"
    return {
        "value": ca.Function(f"{name}_g", [w, p], [ca.densify(g)], ["w", "p"], ["g"], CSE),
        "jac": ca.Function(f"{name}_jac", [w, p], [ca.jacobian(g, w)], ["w", "p"], ["jac_g_w"], CSE),
        "hess": ca.Function(f"{name}_hess", [w, p, lam], [hess], ["w", "p", "lam"], ["hess"], CSE),
    }


def _cost_functions(prefix: str, block: CostBlock) -> dict[str, ca.Function]:
    w, p = _symbols(block)
    f = block.kernel(w, p)
    sigma = ca.SX.sym("sigma")
    hess = ca.tril(sigma * ca.jacobian(ca.gradient(f, w), w, {"symmetric": True}))
    name = f"{prefix}_{block.name}"
    return {
        "value": ca.Function(f"{name}_f", [w, p], [ca.densify(f)], ["w", "p"], ["f"], CSE),
        "jac": ca.Function(f"{name}_grad", [w, p], [ca.densify(ca.gradient(f, w))], ["w", "p"], ["grad_f_w"], CSE),
        "hess": ca.Function(f"{name}_hess", [w, p, sigma], [hess], ["w", "p", "sigma"], ["hess"], CSE),
    }


def kinematics_function(problem: Problem) -> ca.Function:
    """World (x, z) of every body's origin and tip: q (nq) → points (2 × 2·nbodies)."""
    f = problem.dynamics.body_points()
    q = ca.SX.sym("q", problem.dynamics.nq)
    return ca.Function(f"{problem.name}_body_points", [q], [ca.densify(f(q))], ["q"], ["points"], CSE)


JOINT_MAP_ROLES: tuple[str, ...] = ("q_of_joints", "joints_of_q", "joint_jacobian")
"""The joint-space maps' roles, in generation order (``joint_map_functions``)."""


def joint_map_name(prefix: str, role: str) -> str:
    """The CasADi (and C) name of the joint-space map ``role`` of model ``prefix``."""
    return f"{prefix}_{role}_kernel"


def joint_map_functions(problem: Problem) -> dict[str, ca.Function]:
    """The maps between joint coordinates (nj, the task's and the user's common ground) and the
    formulation's q (nq), keyed by role:

    - ``q_of_joints``: (joints, joint_rates) → (q, v = J(joints) · joint_rates)
    - ``joints_of_q``: (q, v) → (joints, joint_rates = ∂joints/∂q · v)
    - ``joint_jacobian``: joints → J = ∂q/∂joints (nq × nj, dense)

    The CasADi names end in ``_kernel``: the C API's ``<name>_q_of_joints`` etc. wrap them.
    Both maps are nonlinear in general (3D absolute angles); in the plane they are linear, so J
    is constant. joints_of_q is the coordinates' own joint-angle expression (the one the
    boundary and range rows use); q_of_joints rebuilds q from the world angles of the relative
    formulation, whose coordinates are the joint coordinates.
    """
    dyn = problem.dynamics
    joint_angle = dyn.coords.joint_angle
    j = ca.SX.sym("joints", joint_angle.numel())
    jd = ca.SX.sym("joint_rates", j.numel())
    q_of_j = q_of_joints(problem.model, dyn.formulation)(j, jd)[0]
    name = problem.name
    jacobian = ca.densify(ca.jacobian(q_of_j, j))
    return {
        "q_of_joints": ca.Function(
            joint_map_name(name, "q_of_joints"), [j, jd], [ca.densify(q_of_j), ca.densify(ca.jtimes(q_of_j, j, jd))],
            ["joints", "joint_rates"], ["q", "v"], CSE),
        "joints_of_q": ca.Function(
            joint_map_name(name, "joints_of_q"), [dyn.q, dyn.v],
            [ca.densify(joint_angle), ca.densify(ca.jtimes(joint_angle, dyn.q, dyn.v))],
            ["q", "v"], ["joints", "joint_rates"], CSE),
        "joint_jacobian": ca.Function(joint_map_name(name, "joint_jacobian"), [j], [jacobian], ["joints"], ["dq_djoints"], CSE),
    }


DYNAMICS_TERMS_OUTPUTS = ("M", "h", "B", "JL", "Jc", "Jc_dot_v", "phi", "energy")
"""Outputs of ``dynamics_terms_function`` in order (the C API's argument order after q, v)."""


def dynamics_terms_function(problem: Problem) -> ca.Function:
    """The terms of seed eq. 3.1 at one state, for re-simulating a result (absgen.runtime.audit) and for
    C users: (q, v) (nq each) → M (nq × nq), h = C q̇ + G (nq), B (nq × nu), J_L (nl × nq,
    nl = dimension · ncontact), J_c (nc × nq), J̇_c q̇ (nc), φ(q) (nc) and energy (2: kinetic,
    potential), every output dense, matrices column by column (CasADi's order).

    With them M q̈ = B u + J_Lᵀ λ + J_cᵀ T_c − h, and in absolute coordinates T_c follows from
    the KKT system with J_c q̈ = −J̇_c q̇ (φ̈ = 0). The C API's ``<name>_dynamics_terms`` wraps
    this ``_kernel``; it is not an NLP block, so the driver never calls it during a solve.
    """
    dyn = problem.dynamics
    q, v = ca.SX.sym("q", dyn.nq), ca.SX.sym("v", dyn.nq)
    own = [dyn.M, dyn.Cv + dyn.G, dyn.B, dyn.JL, dyn.Jc, ca.jtimes(dyn.Jc @ dyn.v, dyn.q, dyn.v),
           dyn.phi, ca.vertcat(dyn.kinetic, dyn.potential)]
    at_state = ca.Function("terms", [dyn.q, dyn.v], own)(q, v)
    return ca.Function(f"{problem.name}_dynamics_terms_kernel", [q, v], [ca.densify(t) for t in at_state],
                       ["q", "v"], list(DYNAMICS_TERMS_OUTPUTS), CSE)
