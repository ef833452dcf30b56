"""The transcribed NLP against hand-derived sizes and an independent numpy re-computation.

- sizes: n_x = N·(3 nq + nu + nc), n_g = 4 nj + N nq + 2 (N − 1) nq (+ N nr in absolute);
- ``flat_nlp()`` rows re-computed here: backward-Euler defects, boundary joint angles and rates,
  dynamics residuals from ``Dynamics.functions()``, range rows, the effort objective;
- the two formulations are one problem under the linear change of variables q_abs = L q_rel
  (L: ancestry matrix, lower-triangular ones for a chain): same objective, and each constraint
  block of one is an invertible linear image of the other's (dynamics by L⁻ᵀ, virtual work).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np
import pytest

from absgen.model import WORLD, Model, chain_model, parse_model
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe

from helpers import ancestry

# Non-uniform three-link chain; hip unactuated (an acrobot with a wrist), ranges on two joints.
# Written as text so the tests below can count its joints, actuators and ranges by hand.
PARTLY_UNACTUATED = """\
name: acro
dimension: 2
formulation: relative
bodies:
  a: {mass: 2.3, length: 0.7, com: [0.04, -0.31], inertia: 0.11}
  b: {mass: 0.9, length: 0.45}
  c: {mass: 1.6, length: 0.6, com: [0.03, -0.41]}
joints:
  hip: {parent: world, child: a, actuated: false}
  knee: {parent: a, child: b, torque_limit: 7}
  ankle: {parent: b, child: c, child_point: [0.01, 0.02]}
task:
  nodes: 7
  time_step: 0.05
  initial: {q: [0, 0, 0]}
  final: {q: [1, 0.5, -0.5]}
"""

RANGED = """\
name: ranged
dimension: 2
formulation: absolute
bodies:
  a: {mass: 1.3, length: 0.5}
  b: {mass: 0.8, length: 0.4, com: [0.02, -0.15], inertia: 0.02}
  c: {mass: 0.5, length: 0.3}
  d: {mass: 0.4, length: 0.25}
joints:
  j1: {parent: world, child: a, torque_limit: 30}
  j2: {parent: a, child: b, range: [-2.0, 1.5], torque_limit: 20}
  j3: {parent: b, child: c}
  j4: {parent: c, child: d, range: [-1.0, 2.5], actuated: false}
task:
  nodes: 9
  time_step: 0.04
  torque_limit: 12
  initial: {q: [0, 0, 0, 0]}
  final: {q: [3.0, 0.5, 0, -0.5]}
"""

# name -> (model factory, nj, nu, indices of range-limited joints), the counts read off by hand
CASES: dict[str, tuple[Callable[[], Model], int, int, list[int]]] = {
    "chain1": (lambda: chain_model(1, nodes=5), 1, 1, []),
    "chain2": (lambda: chain_model(2, nodes=6), 2, 2, []),
    "chain5": (lambda: chain_model(5, nodes=4), 5, 5, []),
    "partly_unactuated": (lambda: parse_model(PARTLY_UNACTUATED), 3, 2, []),
    "ranged": (lambda: parse_model(RANGED), 4, 3, [1, 3]),
}
FORMULATIONS = ["absolute", "relative"]


def random_params(problem: Problem, rng: np.random.Generator) -> np.ndarray:
    """A random parameter vector in the documented order [h, q_init, v_init, q_final, v_final, w]."""
    nj = problem.model.n_joints
    return np.concatenate([[rng.uniform(0.01, 0.2)], rng.normal(size=4 * nj), [rng.uniform(0.5, 2.0)]])


def nlp_functions(problem: Problem) -> ca.Function:
    x, p, f, g = problem.flat_nlp()
    return ca.Function("nlp", [x, p], [f, g])


def evaluate(nlp: ca.Function, x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
    f, g = nlp(x, p)
    return float(f), np.array(g.full()).ravel()


# --------------------------------------------------------------------------------------------
# Sizes and bounds


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_sizes_follow_the_documented_formula(case: str, formulation: str) -> None:
    make, nj, nu, ranged = CASES[case]
    model = make()
    problem = transcribe(model, formulation)
    N, nq, nc = model.task.nodes, nj, 0  # planar: one coordinate per joint, no joint constraints
    nr = len(ranged) if formulation == "absolute" else 0
    assert (problem.N, problem.dynamics.nq, problem.dynamics.nu, problem.dynamics.nc) == (N, nq, nu, nc)
    assert problem.nz == 3 * nq + nu + nc
    assert problem.n_x == N * (3 * nq + nu + nc)
    # backward Euler: no dynamics rows at node 0, whose a and u are held at 0 (start_point)
    assert problem.n_g == 4 * nj + (N - 1) * nq + 2 * (N - 1) * nq + (nq + nu) + N * nr
    assert problem.n_p == 1 + 4 * nj + 1
    x, p, f, g = problem.flat_nlp()
    assert (x.numel(), p.numel(), f.numel(), g.numel()) == (problem.n_x, problem.n_p, 1, problem.n_g)
    lbx, ubx, lbg, ubg = problem.bounds()
    assert lbx.shape == ubx.shape == (problem.n_x,) and lbg.shape == ubg.shape == (problem.n_g,)


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_bounds(case: str, formulation: str) -> None:
    """Ranges are q bounds in relative and range_of_motion rows in absolute; torque limits bound
    u; every other variable is free and every other row an equality."""
    make, nj, nu, ranged = CASES[case]
    model = make()
    problem = transcribe(model, formulation)
    N, nq = problem.N, nj
    lbx, ubx, lbg, ubg = problem.bounds()
    lo, hi = lbx.reshape(N, -1), ubx.reshape(N, -1)
    q_lo, q_hi = np.full(nq, -np.inf), np.full(nq, np.inf)
    if formulation == "relative":
        for i in ranged:
            q_lo[i], q_hi[i] = model.joints[i].range
    limits = np.array([j.torque_limit if j.torque_limit is not None else np.inf
                       for j in model.joints if j.actuated])
    assert limits.size == nu
    expected_lo = np.concatenate([q_lo, np.full(2 * nq, -np.inf), -limits])
    expected_hi = np.concatenate([q_hi, np.full(2 * nq, np.inf), limits])
    for k in range(N):
        np.testing.assert_array_equal(lo[k], expected_lo)
        np.testing.assert_array_equal(hi[k], expected_hi)
    n_eq = 4 * nj + (N - 1) * nq + 2 * (N - 1) * nq + nq + nu  # node 0: start_point, no dynamics
    np.testing.assert_array_equal(lbg[:n_eq], 0.0)
    np.testing.assert_array_equal(ubg[:n_eq], 0.0)
    if formulation == "absolute" and ranged:
        rows_lo = lbg[n_eq:].reshape(N, len(ranged))
        rows_hi = ubg[n_eq:].reshape(N, len(ranged))
        for k in range(N):
            np.testing.assert_array_equal(rows_lo[k], [model.joints[i].range[0] for i in ranged])
            np.testing.assert_array_equal(rows_hi[k], [model.joints[i].range[1] for i in ranged])
    else:
        assert lbg.size == n_eq


def test_ranged_example_really_has_limits() -> None:
    """Guard for the cases above: the hand-written limits were read as intended."""
    model = parse_model(RANGED)
    assert [j.range for j in model.joints] == [None, (-2.0, 1.5), None, (-1.0, 2.5)]
    assert [j.torque_limit for j in model.joints] == [30.0, 20.0, 12.0, None]


# --------------------------------------------------------------------------------------------
# flat_nlp rows, re-computed in numpy


def joint_angles(model: Model, formulation: str, q: np.ndarray) -> np.ndarray:
    """Joint angles of the (N × nq) coordinates q, by hand: child world angle − parent's."""
    if formulation == "relative":
        return q.copy()
    index = {j.child: i for i, j in enumerate(model.joints)}
    out = q.copy()
    for i, joint in enumerate(model.joints):
        if joint.parent != WORLD:
            out[:, i] = q[:, i] - q[:, index[joint.parent]]
    return out


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_flat_nlp_rows_match_an_independent_recomputation(case: str, formulation: str) -> None:
    make, nj, nu, ranged = CASES[case]
    model = make()
    problem = transcribe(model, formulation)
    nlp = nlp_functions(problem)
    fs = problem.dynamics.functions()
    N, nq = problem.N, nj
    nr = len(ranged) if formulation == "absolute" else 0
    rng = np.random.default_rng(5)
    x = rng.normal(size=problem.n_x)
    p = random_params(problem, rng)
    f, g = evaluate(nlp, x, p)

    # x = [z_0 .. z_{N-1}], z_k = [q (nq), v (nq), a (nq), u (nu)]
    nodes = x.reshape(N, 3 * nq + nu)
    q, v, a, u = nodes[:, :nq], nodes[:, nq:2 * nq], nodes[:, 2 * nq:3 * nq], nodes[:, 3 * nq:]
    h, w = p[0], p[-1]
    q_init, v_init, q_final, v_final = p[1:-1].reshape(4, nj)

    theta = joint_angles(model, formulation, q)
    rate = joint_angles(model, formulation, v)  # linear map, so rates map the same way
    initial = np.concatenate([theta[0] - q_init, rate[0] - v_init])
    final = np.concatenate([theta[-1] - q_final, rate[-1] - v_final])
    dynamics = np.concatenate([
        np.array(fs["mass_matrix"](q[k]).full()) @ a[k] + np.array(fs["bias"](q[k], v[k]).full()).ravel()
        - np.array(fs["actuation"](q[k]).full()) @ u[k]
        for k in range(1, N)  # backward Euler: node 0's a_0 enters no defect, so no dynamics there
    ])
    defect = np.concatenate([
        np.concatenate([q[k] - q[k - 1] - h * v[k], v[k] - v[k - 1] - h * a[k]]) for k in range(1, N)
    ])
    start = np.concatenate([a[0], u[0]])  # start_point: held at 0
    ranges = theta[:, ranged].ravel() if nr else np.zeros(0)

    expected = np.concatenate([initial, final, dynamics, defect, start, ranges])
    assert g.shape == expected.shape
    nd = (N - 1) * nq
    np.testing.assert_allclose(g[:4 * nj], expected[:4 * nj], rtol=0, atol=1e-12)
    np.testing.assert_allclose(g[4 * nj:4 * nj + nd], dynamics, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(g[4 * nj + nd:], expected[4 * nj + nd:], rtol=0, atol=1e-12)
    assert f == pytest.approx(w * h * float(np.sum(u**2)), rel=1e-12)


def test_constraint_blocks_tile_g_in_the_documented_order() -> None:
    model = parse_model(RANGED)
    problem = transcribe(model, "absolute")
    N, nj = problem.N, model.n_joints
    nu = len(model.actuated_joints)
    dyn, dfc = 4 * nj + (N - 1) * nj, 4 * nj + 3 * (N - 1) * nj
    expected = [("initial", 0, 2 * nj), ("final", 2 * nj, 2 * nj), ("dynamics", 4 * nj, nj),
                ("defect", dyn, 2 * nj), ("start_point", dfc, nj + nu),
                ("range_of_motion", dfc + nj + nu, 2)]
    assert [(c.name, c.offset, c.rows) for c in problem.constraints] == expected
    assert [(c.first, c.count, c.arity) for c in problem.constraints] == [
        (0, 1, 1), (N - 1, 1, 1), (1, N - 1, 1), (0, N - 1, 2), (0, 1, 2), (0, N, 1)]


# --------------------------------------------------------------------------------------------
# The two formulations are one problem under a linear change of variables


@pytest.mark.parametrize("case", sorted(CASES))
def test_formulations_are_one_problem_under_a_change_of_variables(case: str) -> None:
    make, nj, nu, ranged = CASES[case]
    model = make()
    rel, ab = transcribe(model, "relative"), transcribe(model, "absolute")
    nlp_rel, nlp_abs = nlp_functions(rel), nlp_functions(ab)
    N, nq = rel.N, nj
    L = ancestry(model)
    np.testing.assert_array_equal(L, np.tril(np.ones((nq, nq))))  # every case is a chain
    Linv_T = np.linalg.inv(L).T
    rng = np.random.default_rng(6)
    for _ in range(3):
        x_rel = rng.normal(size=rel.n_x)
        p = random_params(rel, rng)
        nodes = x_rel.reshape(N, -1).copy()
        for s in (slice(0, nq), slice(nq, 2 * nq), slice(2 * nq, 3 * nq)):
            nodes[:, s] = nodes[:, s] @ L.T
        x_abs = nodes.ravel()
        f_rel, g_rel = evaluate(nlp_rel, x_rel, p)
        f_abs, g_abs = evaluate(nlp_abs, x_abs, p)
        assert f_abs == pytest.approx(f_rel, rel=1e-12)

        o_dyn, o_def = 4 * nj, 4 * nj + (N - 1) * nq  # no dynamics rows at node 0
        o_start = o_def + 2 * (N - 1) * nq
        o_end = o_start + nq + nu  # start_point: a_0 and u_0
        # boundary rows are in joint space in both
        np.testing.assert_allclose(g_abs[:o_dyn], g_rel[:o_dyn], rtol=0, atol=1e-12)
        # dynamics residual: virtual work r_relᵀ δq_rel = r_absᵀ δq_abs, so r_abs = L⁻ᵀ r_rel
        r_rel = g_rel[o_dyn:o_def].reshape(N - 1, nq)
        r_abs = g_abs[o_dyn:o_def].reshape(N - 1, nq)
        np.testing.assert_allclose(r_abs, r_rel @ Linv_T.T, rtol=0, atol=1e-9)
        # defects are linear in q, v, a: d_abs = L d_rel (q part and v part)
        d_rel = g_rel[o_def:o_start].reshape(N - 1, 2, nq)
        d_abs = g_abs[o_def:o_start].reshape(N - 1, 2, nq)
        np.testing.assert_allclose(d_abs, d_rel @ L.T, rtol=0, atol=1e-12)
        # the start rows are a_0 (mapped like a) and u_0
        np.testing.assert_allclose(g_abs[o_start:o_start + nq], L @ g_rel[o_start:o_start + nq], atol=1e-12)
        np.testing.assert_array_equal(g_abs[o_start + nq:o_end], g_rel[o_start + nq:o_end])
        # absolute range rows are the relative coordinates that relative bounds directly
        if ranged:
            np.testing.assert_allclose(g_abs[o_end:].reshape(N, -1),
                                       x_rel.reshape(N, -1)[:, ranged], rtol=0, atol=1e-12)
        assert g_abs.size == o_end + N * len(ranged) and g_rel.size == o_end

    # and the bounds agree: relative q bounds are absolute range rows
    lbx_r, ubx_r, _, _ = rel.bounds()
    _, _, lbg_a, ubg_a = ab.bounds()
    if ranged:
        np.testing.assert_array_equal(lbg_a[o_end:].reshape(N, -1), lbx_r.reshape(N, -1)[:, ranged])
        np.testing.assert_array_equal(ubg_a[o_end:].reshape(N, -1), ubx_r.reshape(N, -1)[:, ranged])


@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_joint_maps_are_the_tree_sums(formulation: str) -> None:
    """kernels.joint_map_functions: ∂q/∂joints is L (ancestry, from the parent structure) in
    absolute, I in relative, at any point; q_of_joints is that linear map, and joints_of_q
    inverts it, rates too."""
    from absgen.nlp.kernels import joint_map_functions

    model = parse_model(RANGED)
    maps = joint_map_functions(transcribe(model, formulation))
    expected = ancestry(model) if formulation == "absolute" else np.eye(model.n_joints)
    rng = np.random.default_rng(3)
    for _ in range(5):
        joints, rates = rng.uniform(-3, 3, model.n_joints), rng.uniform(-5, 5, model.n_joints)
        np.testing.assert_array_equal(np.array(maps["joint_jacobian"](joints)), expected)
        q, v = (np.array(a).ravel() for a in maps["q_of_joints"](joints, rates))
        np.testing.assert_allclose(q, expected @ joints, rtol=0, atol=1e-14)
        np.testing.assert_allclose(v, expected @ rates, rtol=0, atol=1e-14)
        back, back_rates = (np.array(a).ravel() for a in maps["joints_of_q"](q, v))
        np.testing.assert_allclose(back, joints, rtol=0, atol=1e-14)
        np.testing.assert_allclose(back_rates, rates, rtol=0, atol=1e-14)


def test_feasible_relative_point_maps_to_a_feasible_absolute_point() -> None:
    """Zero residuals map to zero residuals: build an exactly feasible relative point by
    stepping the backward-Euler recursion with CasADi's rootfinder, map it, and check both."""
    model = chain_model(3, nodes=5)
    rel, ab = transcribe(model, "relative"), transcribe(model, "absolute")
    N, nq = rel.N, 3
    fs = rel.dynamics.functions()
    p = rel.param_defaults().copy()
    h = p[0]
    rng = np.random.default_rng(7)
    u = rng.normal(size=(N, nq))
    q, v = np.zeros((N, nq)), np.zeros((N, nq))
    a = np.zeros((N, nq))
    q[0], v[0] = rng.normal(size=nq), rng.normal(size=nq)
    u[0] = 0.0  # backward Euler's node 0: a_0 and u_0 enter no defect and are held at 0
    # implicit step: v_k = v_{k-1} + h a(q_{k-1} + h v_k, v_k, u_k)
    vk = ca.MX.sym("vk", nq)  # MX: 'forward' solves numerically, so it takes numbers or MX
    v_prev, q_prev, uk = ca.MX.sym("vp", nq), ca.MX.sym("qp", nq), ca.MX.sym("uk", nq)
    residual = vk - v_prev - h * fs["forward"](q_prev + h * vk, vk, uk)
    step = ca.rootfinder("step", "newton", {"x": vk, "p": ca.vertcat(v_prev, q_prev, uk), "g": residual},
                         {"abstol": 1e-14})
    for k in range(1, N):
        v[k] = np.array(step(v[k - 1], ca.vertcat(v[k - 1], q[k - 1], u[k])).full()).ravel()
        q[k] = q[k - 1] + h * v[k]
        a[k] = (v[k] - v[k - 1]) / h
    p[1:1 + nq], p[1 + nq:1 + 2 * nq] = q[0], v[0]
    p[1 + 2 * nq:1 + 3 * nq], p[1 + 3 * nq:1 + 4 * nq] = q[-1], v[-1]
    x_rel = np.hstack([q, v, a, u]).ravel()
    L = ancestry(model)
    x_abs = np.hstack([q @ L.T, v @ L.T, a @ L.T, u]).ravel()
    _, g_rel = evaluate(nlp_functions(rel), x_rel, p)
    _, g_abs = evaluate(nlp_functions(ab), x_abs, p)
    assert np.abs(g_rel).max() < 1e-9
    assert np.abs(g_abs).max() < 1e-9


def test_a_constraint_block_refuses_row_names_that_do_not_name_its_rows() -> None:
    """A block's row names (layout.json's ``row_names``) are one distinct name per kernel row:
    too few, too many or repeated names are an internal error when the block is built."""
    from dataclasses import replace

    block = next(c for c in transcribe(chain_model(2), "absolute").constraints if c.name == "dynamics")
    assert block.rows == 2 and len(block.row_names) == 2
    for names in ((block.row_names[0],), (*block.row_names, "extra"), (block.row_names[0],) * 2):
        with pytest.raises(RuntimeError, match="row names"):
            replace(block, row_names=names)


def test_a_boundary_without_given_entries_has_no_block() -> None:
    """The drop test leaves the whole final state free: no `final` block (it would have no rows,
    and its bounds would be a zero-length C array, which ISO C forbids), and g has no empty block."""
    from absgen.model import load_model

    model = load_model(Path(__file__).parent.parent / "examples" / "monoped3d.yaml")
    assert all(v is None for v in model.task.final.q + model.task.final.v)
    for formulation in ("absolute", "relative"):
        problem = transcribe(model, formulation)
        names = [c.name for c in problem.constraints]
        assert "initial" in names and "final" not in names
        assert all(c.rows > 0 for c in problem.constraints)
