"""The compiled solvers against oracles nobody on this project wrote.

- CasADi's own ``nlpsol("ipopt")`` on the identical NLP (``Problem.flat_nlp`` + bounds + parameter
  defaults) from the identical start: same status, objective, primal and dual solution.
- The NLP functions of the generated C (``Solver.evaluate``) against CasADi's flat functions.
- Absolute and relative coordinates are one problem: the optimum of one, mapped linearly into
  the other's variables, is accepted as optimal by the other within a few iterations.
- Independent re-computation of what a solution must satisfy: boundary joint angles (from the
  chain's own definition, not from the layout), backward-Euler defects with the runtime h,
  bounds, and forward kinematics of the chain.

Plus the runtime contract: parameters without rebuild, warm starts, failures as results,
errors that name the culprit, thread safety, and Result.save / Result.load.
"""

from __future__ import annotations

import math
import threading
from pathlib import Path
from typing import Any, Callable

import casadi as ca
import numpy as np
import pytest

from absgen.build.pipeline import BuildReport
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe
from absgen.runtime import Result, Solver, load
from conftest import chain
from helpers import dense, rel_close

pytestmark = [pytest.mark.compile, pytest.mark.solve]

TOL = 1e-10
OPTIONS = {"tol": TOL}
"""Ipopt options of every comparison solve (the generated solver adds print_level 0 itself)."""
CASADI_OPTIONS = {"ipopt.tol": TOL, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}

TORQUE_LIMIT = 25.0  # conftest.chain: every joint limited to ±25 N·m
LINK_LENGTH = 0.5    # conftest.chain: 0.5 m links

CASES = [(2, "absolute"), (2, "relative"), (4, "absolute"), (4, "relative")]
CASE_IDS = [f"pendulum{n}_{f}" for n, f in CASES]

# ------------------------------------------------------------------------------------ helpers

_problems: dict[tuple[int, str], Problem] = {}
_oracles: dict[tuple[int, str], tuple[ca.Function, ca.Function]] = {}
_cold: dict[tuple[int, str], Result] = {}


def problem(n: int, formulation: str) -> Problem:
    """The transcribed NLP of the chain (pure Python/CasADi, no compiled code)."""
    if (n, formulation) not in _problems:
        _problems[(n, formulation)] = transcribe(chain(n), formulation)
    return _problems[(n, formulation)]


def oracle(n: int, formulation: str) -> tuple[ca.Function, ca.Function]:
    """(CasADi nlpsol, CasADi (x, p) → (f, g)) of the identical NLP."""
    if (n, formulation) not in _oracles:
        x, p, f, g = problem(n, formulation).flat_nlp()
        nlp = ca.nlpsol(f"oracle{n}{formulation}", "ipopt", {"x": x, "p": p, "f": f, "g": g}, CASADI_OPTIONS)
        fg = ca.Function(f"fg{n}{formulation}", [x, p], [f, g])
        _oracles[(n, formulation)] = (nlp, fg)
    return _oracles[(n, formulation)]


def casadi_solve(n: int, formulation: str, x0: np.ndarray, p: np.ndarray,
                 bounds: tuple[np.ndarray, ...] | None = None) -> tuple[dict[str, np.ndarray], str]:
    """Solve the identical NLP with CasADi's own Ipopt interface; (solution, return status)."""
    nlp, _ = oracle(n, formulation)
    lbx, ubx, lbg, ubg = bounds if bounds is not None else problem(n, formulation).bounds()
    sol = nlp(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    return ({k: np.array(v, dtype=float).ravel() for k, v in sol.items()},
            nlp.stats()["return_status"])


def casadi_fg(n: int, formulation: str, x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
    _, fg = oracle(n, formulation)
    f, g = fg(x, p)
    return float(f), np.array(g, dtype=float).ravel()


def cold(built: Callable[..., BuildReport], n: int, formulation: str) -> Result:
    """The default solve (straight-line start, tol 1e-10) of one case, solved once per module."""
    if (n, formulation) not in _cold:
        _cold[(n, formulation)] = load(built(n, formulation).path).solve(options=OPTIONS)
    return _cold[(n, formulation)]


def block(solver: Solver, name: str) -> slice:
    entry = next(b for b in solver.layout["node"] if b["name"] == name)
    return slice(entry["offset"], entry["offset"] + entry["size"])


def joint_angles(q: np.ndarray, formulation: str) -> np.ndarray:
    """Joint angles of the chain from its coordinates, by the chain's definition (joint i joins
    link i−1 to link i): relative q are the joint angles; absolute q are world angles, whose
    successive differences are the joint angles."""
    q = np.atleast_2d(q)
    return q.copy() if formulation == "relative" else np.diff(q, axis=1, prepend=0.0)


def map_coordinates(x: np.ndarray, src: Solver, dst: Solver, matrix: np.ndarray) -> np.ndarray:
    """x of ``src`` in ``dst``'s variables: q, v, a multiplied by ``matrix``, u (and Tc) kept."""
    assert src.layout["nz"] == dst.layout["nz"] and src.layout["N"] == dst.layout["N"]
    nodes = x.reshape(src.layout["N"], src.layout["nz"]).copy()
    for name in ("q", "v", "a"):
        nodes[:, block(dst, name)] = nodes[:, block(src, name)] @ matrix.T
    return nodes.ravel()


# ------------------------------------------------------------ generated C vs CasADi nlpsol


@pytest.mark.slow
@pytest.mark.parametrize(("n", "formulation"), CASES, ids=CASE_IDS)
def test_solution_matches_casadi_nlpsol(built, n, formulation):
    solver = load(built(n, formulation).path)
    res = cold(built, n, formulation)
    x0 = solver.initial_guess()
    sol, status = casadi_solve(n, formulation, x0, problem(n, formulation).param_defaults())

    assert status == "Solve_Succeeded"
    assert res.status_name == status and res.success
    # same functions, derivatives and options from the same start: nearly the same iterates
    # (round-off differs between compiled kernels and CasADi's virtual machine, so allow a step
    # or two); the derivatives themselves are compared exactly in test_derivatives_match_casadi.
    assert abs(res.iterations - oracle(n, formulation)[0].stats()["iter_count"]) <= 3
    assert rel_close(res.objective, float(sol["f"][0]), 1e-6)
    assert np.max(np.abs(res.x - sol["x"])) <= 1e-5
    assert np.max(np.abs(res.lam_g - sol["lam_g"])) <= 1e-5 * max(1.0, np.max(np.abs(sol["lam_g"])))
    # the reported objective and constraints are those of the returned x (CasADi's functions)
    f, g = casadi_fg(n, formulation, res.x, res.params)
    assert rel_close(res.objective, f, 1e-10)
    assert np.max(np.abs(res.g - g)) <= 1e-10


@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_active_bounds_and_multipliers_match_casadi(built, formulation):
    """Torque limits tightened at runtime (set_bounds) until they bind: same solution as nlpsol
    with the same bounds, and lam_x is z_L − z_U as documented (CasADi's lam_x is z_U − z_L)."""
    n, limit = 2, 2.0  # the unconstrained optimum needs about 2.6 N·m
    solver = load(built(n, formulation).path)
    prob = problem(n, formulation)
    lbx, ubx, lbg, ubg = prob.bounds()
    u = np.zeros((prob.N, prob.nz), dtype=bool)
    u[:, prob.node_block("u").slice] = True
    lbx[u.ravel()], ubx[u.ravel()] = -limit, limit
    solver.set_bounds(lbx, ubx)
    res = solver.solve(options=OPTIONS)
    sol, status = casadi_solve(n, formulation, solver.initial_guess(), prob.param_defaults(),
                               (lbx, ubx, lbg, ubg))

    assert status == res.status_name == "Solve_Succeeded"
    assert np.max(np.abs(res["u"])) == pytest.approx(limit, abs=1e-6)  # the limit binds
    assert rel_close(res.objective, float(sol["f"][0]), 1e-6)
    assert np.max(np.abs(res.x - sol["x"])) <= 1e-5
    assert np.max(np.abs(res.lam_g - sol["lam_g"])) <= 1e-5 * max(1.0, np.max(np.abs(sol["lam_g"])))
    assert np.max(np.abs(sol["lam_x"])) > 1e-3  # some bound multipliers are non-zero
    assert np.max(np.abs(res.lam_x + sol["lam_x"])) <= 1e-5
    # set_bounds stays on this handle only: a fresh handle solves with the model's limits
    assert np.array_equal(load(built(n, formulation).path).solve(options=OPTIONS).x,
                          cold(built, n, formulation).x)


@pytest.mark.parametrize(("n", "formulation"), CASES, ids=CASE_IDS)
def test_evaluate_matches_casadi_functions(built, n, formulation):
    solver = load(built(n, formulation).path)
    rng = np.random.default_rng(1000 * n + len(formulation))
    params = {"h": 0.03, "q_final": rng.uniform(-2, 2, n), "v_init": rng.uniform(-1, 1, n),
              "effort_weight": 2.5}
    for p in (None, params):
        x = rng.uniform(-2.0, 2.0, solver.layout["n_x"])
        f, g = solver.evaluate(x, p)
        f_ref, g_ref = casadi_fg(n, formulation, x, solver.param_vector(p))
        assert rel_close(f, f_ref, 1e-10)
        assert g.shape == g_ref.shape
        assert np.all(np.abs(g - g_ref) <= 1e-10 * np.maximum(1.0, np.abs(g_ref)))


def test_param_vector_matches_problem_defaults(built):
    """The runtime's parameter defaults (from layout.json) are the Problem's (from the model)."""
    for n, formulation in CASES:
        solver = load(built(n, formulation).path)
        assert np.array_equal(solver.param_vector(), problem(n, formulation).param_defaults())
        lbx, ubx = solver.default_bounds()
        ref = problem(n, formulation).bounds()
        assert np.array_equal(lbx, ref[0]) and np.array_equal(ubx, ref[1])


# ----------------------------------------------------------------- one problem, two coordinates


@pytest.mark.parametrize("n", [2, 4])
@pytest.mark.parametrize(("src", "dst"), [("relative", "absolute"), ("absolute", "relative")])
def test_formulations_are_one_problem(built, n, src, dst):
    """The optimum of ``src``, mapped into ``dst``'s variables, is optimal for ``dst``.

    Absolute angles are sums of joint angles, q_abs = L q_rel with L lower-triangular ones (and
    so are their rates and accelerations); torques are joint torques in both. The start is
    primal only. Ipopt then estimates the equality multipliers by least squares, which at a KKT
    point are exact, so what would keep it from stopping at once is the barrier: with the default
    mu_init = 0.1 the bound multipliers start far from complementarity and it takes a handful of
    iterations to drive mu down. mu_init = 1e-9 starts it at the optimum of the barrier problem
    it must end at. (warm_start_init_point would instead take our multipliers, zeros, as given.)
    """
    s_src, s_dst = load(built(n, src).path), load(built(n, dst).path)
    L = np.tril(np.ones((n, n)))  # the chain's angles add up
    joints = np.random.default_rng(n).uniform(-2, 2, n)
    by_formulation = {src: s_src, dst: s_dst}
    assert np.array_equal(by_formulation["absolute"].joint_jacobian(joints), L)
    assert np.array_equal(by_formulation["relative"].joint_jacobian(joints), np.eye(n))
    to_dst = L if dst == "absolute" else np.linalg.inv(L)

    res = cold(built, n, src)
    assert res.success
    x = map_coordinates(res.x, s_src, s_dst, to_dst)
    assert np.array_equal(x.reshape(-1, s_dst.layout["nz"])[:, block(s_dst, "u")], res["u"])

    # physics first: the mapped trajectory satisfies dst's constraints (CasADi's own evaluation)
    lbx, ubx, lbg, ubg = problem(n, dst).bounds()
    f, g = casadi_fg(n, dst, x, problem(n, dst).param_defaults())
    assert np.all(g >= lbg - 1e-8) and np.all(g <= ubg + 1e-8)
    assert np.all(x >= lbx) and np.all(x <= ubx)
    assert rel_close(f, res.objective, 1e-10)

    again = s_dst.solve(guess=x, options={**OPTIONS, "mu_init": 1e-9})
    assert again.status_name == "Solve_Succeeded"
    assert again.iterations <= 5
    assert rel_close(again.objective, res.objective, 1e-6)
    assert np.max(np.abs(again.x - x)) <= 1e-5
    assert again.iterations < cold(built, n, dst).iterations  # it did not just solve from scratch


@pytest.mark.parametrize("n", [2, 4])
@pytest.mark.parametrize(("src", "dst"), [("absolute", "relative"), ("relative", "absolute")])
def test_guess_from_carries_a_solution_to_the_other_formulation(built, n, src, dst):
    """``dst.guess_from(result)`` (the supported carry-over): joint angles by the chain's own
    definition, dst's dynamics and defects satisfied as well as src's were, the multipliers of
    dynamics and defect transformed into the ones dst converges to, a warm start of 1-3 iterations."""
    s_dst = load(built(n, dst).path)
    res = cold(built, n, src)
    start = s_dst.guess_from(res)
    assert res.to(s_dst).x.tolist() == start.x.tolist()
    assert {"q", "v", "a", "u", "lam_g[dynamics]", "lam_g[defect]", "lam_g[initial]"} <= set(start.carried)
    assert {"lam_x[q]", "lam_x[v]", "lam_x[a]"} <= set(start.reset)

    nodes = start.x.reshape(s_dst.layout["N"], s_dst.layout["nz"])
    for name in ("q", "v", "a"):  # relative q are joint angles; absolute q their running sums
        assert np.max(np.abs(joint_angles(nodes[:, block(s_dst, name)], dst)
                             - joint_angles(res[name], src))) <= 1e-12
    assert np.array_equal(nodes[:, block(s_dst, "u")], res["u"])

    f, g = s_dst.evaluate(start.x)
    assert rel_close(f, res.objective, 1e-10)
    src_defects = max(np.abs(res.constraint(b)).max() for b in ("dynamics", "defect", "initial", "final"))
    assert src_defects <= 1e-10
    for name in ("dynamics", "defect", "initial", "final"):
        c = next(c for c in s_dst.layout["constraints"] if c["name"] == name)
        rows = g[c["offset"]:c["offset"] + c["count"] * c["rows"]]
        assert np.max(np.abs(rows)) <= 1e-10, name

    again = s_dst.solve(guess=start, options=OPTIONS)
    assert again.status_name == "Solve_Succeeded" and again.iterations <= 3
    assert rel_close(again.objective, res.objective, 1e-9)
    assert np.max(np.abs(start.lam_g - again.lam_g)) <= 1e-6 * max(1.0, np.abs(again.lam_g).max())
    assert again.iterations < s_dst.solve(guess=start.x, options=OPTIONS).iterations  # the duals helped


@pytest.fixture(scope="module")
def monopeds(build_root):
    """The chapter's monoped task at 20 nodes in both formulations (joint ranges, contacts, time
    scaling; the sprint example's hip-height bound needs more nodes than 20 to be feasible)."""
    from absgen.build.pipeline import build
    from absgen.model import load_model
    from conftest import EXAMPLES

    model = load_model(EXAMPLES / "monoped2d_chapter.yaml")
    return {f: load(build(model, formulation=f, out=build_root, nodes=20, name=f"monoped20_{f}").path)
            for f in ("absolute", "relative")}


@pytest.mark.slow
@pytest.mark.parametrize(("src", "dst"), [("absolute", "relative"), ("relative", "absolute")])
def test_guess_from_carries_contacts_and_joint_ranges(monopeds, src, dst):
    """Joint ranges are range_of_motion rows in absolute and bounds on q in relative: their
    multipliers move between lam_g and lam_x (sign: z_L − z_U = −λ). Every carried multiplier
    is the one dst converges to, so the warm start needs a handful of iterations."""
    res = monopeds[src].solve(options=OPTIONS)
    assert res.success
    start = monopeds[dst].guess_from(res)
    assert any("range_of_motion" in name for name in start.carried)
    again = monopeds[dst].solve(guess=start, options=OPTIONS)
    assert again.success and rel_close(again.objective, res.objective, 1e-8)
    for name in ("lam_g", "lam_x"):
        carried, converged = getattr(start, name), getattr(again, name)
        assert np.max(np.abs(carried - converged)) <= 1e-6 * np.abs(converged).max(), name
    primal = monopeds[dst].solve(guess=start, warm_start=False, options=OPTIONS)
    assert again.iterations <= 15 and again.iterations < primal.iterations


def test_result_of_another_formulation_is_refused_as_a_guess(built):
    absolute, relative = load(built(2, "absolute").path), load(built(2, "relative").path)
    res = cold(built, 2, "absolute")
    with pytest.raises(ValueError, match=r"another problem .*absolute formulation.*guess_from"):
        relative.solve(guess=res)
    saved = Result(**{**res.__dict__, "layout": {**res.layout, "N": 39}})
    with pytest.raises(ValueError, match=r"another problem.*cannot be carried over"):
        absolute.solve(guess=saved)
    with pytest.raises(ValueError, match=r"cannot carry a solution .*N differs"):
        relative.guess_from(saved)


def test_result_of_another_model_cannot_be_carried_over(built):
    two, four = load(built(2, "relative").path), load(built(4, "relative").path)
    with pytest.raises(ValueError, match=r"cannot carry .*model differs \('pendulum4' vs 'pendulum2'\)"):
        two.guess_from(cold(built, 4, "relative"))
    with pytest.raises(ValueError, match=r"guess: this result belongs to another problem"):
        two.solve(guess=cold(built, 4, "relative"))
    with pytest.raises(TypeError, match=r"guess_from: expected a Result"):
        two.guess_from(np.zeros(four.layout["n_x"]))


# ----------------------------------------------------------------------- runtime parameters


@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_runtime_parameters_without_rebuild(built, formulation):
    n = 2
    report = built(n, formulation)
    folder = Path(report.path)
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in folder.iterdir() if p.is_file()}
    solver = load(folder)
    first = solver.solve(options=OPTIONS)

    q_final, h = np.array([math.pi - 0.4, 0.3]), 0.04
    params = {"q_final": q_final, "h": h}
    res = solver.solve(params=params, options=OPTIONS)
    assert res.success
    N = solver.layout["N"]
    assert h != solver.default_params()["h"][0]

    # the solution honours them, recomputed independently of the solver's joint-space maps
    theta = joint_angles(res["q"], formulation)
    rates = joint_angles(res["v"], formulation)
    assert np.max(np.abs(theta[-1] - q_final)) <= 1e-8
    assert np.max(np.abs(rates[-1])) <= 1e-8                      # v_final default: at rest
    assert np.max(np.abs(theta[0])) <= 1e-8                       # q_init default: hanging
    assert res.t[0] == 0.0 and res.t[-1] == pytest.approx((N - 1) * h, rel=1e-14)
    assert np.allclose(np.diff(res.t), h, rtol=1e-12, atol=0)
    q, v, a = res["q"], res["v"], res["a"]
    assert np.max(np.abs(q[1:] - q[:-1] - h * v[1:])) <= 1e-8     # backward Euler with the new h
    assert np.max(np.abs(v[1:] - v[:-1] - h * a[1:])) <= 1e-8
    assert np.max(np.abs(q[1:] - q[:-1] - 0.05 * v[1:])) > 1e-3   # ...and not with the old one

    # the same NLP in CasADi with the same parameters, from the same start
    sol, status = casadi_solve(n, formulation, solver.initial_guess(params), solver.param_vector(params))
    assert status == res.status_name
    assert rel_close(res.objective, float(sol["f"][0]), 1e-6)
    assert np.max(np.abs(res.x - sol["x"])) <= 1e-5

    # nothing was rebuilt or rewritten, and the handle keeps no parameters between solves
    after = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in folder.iterdir() if p.is_file()}
    assert after == before
    assert np.array_equal(solver.solve(options=OPTIONS).x, first.x)


# ----------------------------------------------------------------------------- warm starts


@pytest.mark.parametrize(("n", "formulation"), [(2, "relative"), (4, "absolute")])
def test_warm_start_from_result(built, n, formulation):
    solver = load(built(n, formulation).path)
    res = cold(built, n, formulation)
    warm = solver.solve(guess=res, options=OPTIONS)
    assert warm.status_name == "Solve_Succeeded"
    assert warm.iterations <= 3 < res.iterations
    assert np.max(np.abs(warm.x - res.x)) <= 1e-8
    # warm_start=False uses the primal solution only: the duals are what made it that fast
    primal = solver.solve(guess=res, warm_start=False, options=OPTIONS)
    assert primal.success
    assert warm.iterations < primal.iterations


def test_warm_start_after_parameter_change(built):
    n, formulation = 2, "relative"
    solver = load(built(n, formulation).path)
    res = cold(built, n, formulation)
    q_final = solver.default_params()["q_final"] + 0.01
    from_scratch = solver.solve(params={"q_final": q_final}, options=OPTIONS)
    warm = solver.solve(params={"q_final": q_final}, guess=res, options=OPTIONS)
    assert from_scratch.success and warm.success
    assert 3 * warm.iterations < from_scratch.iterations
    assert np.max(np.abs(joint_angles(warm["q"], formulation)[-1] - q_final)) <= 1e-8


# ------------------------------------------------------------------- failures and bad input


def test_iteration_limit_is_a_result_not_a_crash(built):
    solver = load(built(2, "relative").path)
    res = solver.solve(options={"max_iter": 3})
    assert res.status_name == "Maximum_Iterations_Exceeded"
    assert res.status == -1 and not res.success
    assert res.iterations == 3
    assert res.x.shape == (solver.layout["n_x"],) and np.all(np.isfinite(res.x))
    assert res.constr_viol > 1e-6  # three iterations do not solve a swing-up
    # the handle is still good for a real solve
    assert np.array_equal(solver.solve(options=OPTIONS).x, cold(built, 2, "relative").x)


def test_bad_options_raise_before_the_solve(built):
    solver = load(built(2, "relative").path)
    with pytest.raises(ValueError, match="no_such_ipopt_option"):
        solver.solve(options={"no_such_ipopt_option": 1})
    with pytest.raises(TypeError, match="'tol'.*number"):
        solver.solve(options={"tol": "tight"})  # a number option given a string
    # nothing sticks to the handle
    assert np.array_equal(solver.solve(options=OPTIONS).x, cold(built, 2, "relative").x)


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"guess": np.zeros(7)}, "guess"),
    ({"params": {"h": [0.05, 0.05]}}, "h"),
    ({"params": {"q_final": [1.0]}}, "q_final"),
    ({"params": {"v_init": np.zeros(3)}}, "v_init"),
    ({"guess": {"q": np.zeros((3, 2))}}, "q"),
    ({"guess": {"u": np.zeros((40, 5))}}, "u"),
], ids=["guess-vector", "h", "q_final", "v_init", "guess-block-q", "guess-block-u"])
def test_wrong_sizes_raise_value_error_naming_them(built, kwargs, name):
    solver = load(built(2, "relative").path)
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        solver.solve(**kwargs)


def test_wrong_sizes_outside_solve(built):
    solver = load(built(2, "relative").path)
    with pytest.raises(ValueError, match=r"\bx\b"):
        solver.evaluate(np.zeros(3))
    with pytest.raises(ValueError, match=r"\bq_init\b"):
        solver.initial_guess({"q_init": [0.0]})
    with pytest.raises(ValueError, match=r"\blbx\b"):
        solver.set_bounds(lbx=np.zeros(4))


# ----------------------------------------------------------------------------------- threads


def _solve_concurrently(solvers: list[Solver], rounds: int) -> list[list[Result]]:
    results: list[list[Result]] = []
    for _ in range(rounds):
        out: list[Any] = [None] * len(solvers)
        errors: list[BaseException] = []
        barrier = threading.Barrier(len(solvers))

        def run(i: int) -> None:
            try:
                barrier.wait()
                out[i] = solvers[i].solve(options=OPTIONS)
            except BaseException as exc:  # re-raised in the main thread
                errors.append(exc)

        threads = [threading.Thread(target=run, args=(i,)) for i in range(len(solvers))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        if errors:
            raise errors[0]
        results.append(out)
    return results


@pytest.mark.parametrize("pair", [("absolute", "absolute"), ("absolute", "relative")],
                         ids=["same-folder", "two-folders"])
def test_threads_give_sequential_results(built, pair):
    n = 4
    sequential = {f: load(built(n, f).path).solve(options=OPTIONS) for f in set(pair)}
    handles = [load(built(n, f).path) for f in pair]
    assert handles[0] is not handles[1]
    for round_results in _solve_concurrently(handles, rounds=3):
        for formulation, res in zip(pair, round_results):
            ref = sequential[formulation]
            assert res.status_name == ref.status_name == "Solve_Succeeded"
            assert res.iterations == ref.iterations
            assert np.array_equal(res.x, ref.x)
            assert np.array_equal(res.lam_g, ref.lam_g)


def test_threads_with_progress_callbacks(built):
    """Each handle's Python callback sees its own solve only, from its own thread."""
    handles = [load(built(4, f).path) for f in ("absolute", "relative")]
    sequential = [h.solve(options=OPTIONS) for h in handles]
    seen: list[list[tuple[int, int]]] = [[], []]
    out: list[Any] = [None, None]
    barrier = threading.Barrier(2)

    def run(i: int) -> None:
        barrier.wait()
        out[i] = handles[i].solve(options=OPTIONS,
                                  progress=lambda it: seen[i].append((threading.get_ident(), it.iteration)))

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i, thread in enumerate(threads):
        assert np.array_equal(out[i].x, sequential[i].x)
        assert [k for _, k in seen[i]] == list(range(sequential[i].iterations + 1))
        assert {ident for ident, _ in seen[i]} == {thread.ident}


# ------------------------------------------------------------------------------ save / load


def test_result_save_load_round_trip(built, tmp_path):
    res = cold(built, 2, "absolute")
    path = tmp_path / "result.npz"
    res.save(path)
    back = Result.load(path)
    for name in ("x", "g", "lam_g", "lam_x", "params"):
        assert np.array_equal(getattr(back, name), getattr(res, name)), name
    for name in ("status", "status_name", "iterations", "objective", "constr_viol", "dual_inf",
                 "solve_time", "eval_time", "evaluations", "layout", "success"):
        assert getattr(back, name) == getattr(res, name), name
    assert np.array_equal(back["q"], res["q"]) and np.array_equal(back.t, res.t)
    assert back.summary() == res.summary()


def test_loaded_result_warm_starts_like_the_original(built, tmp_path):
    """A result read back with ``absgen.runtime.Result.load`` is a guess the solver accepts."""
    res = cold(built, 2, "absolute")
    res.save(tmp_path / "result.npz")
    back = Result.load(tmp_path / "result.npz")
    solver = load(built(2, "absolute").path)
    assert np.array_equal(solver.solve(guess=back, options=OPTIONS).x,
                          solver.solve(guess=res, options=OPTIONS).x)


def test_result_save_without_suffix_loads_back(built, tmp_path):
    """``save(path)`` promises ``Result.load`` gives it back, whatever the path's suffix."""
    res = cold(built, 2, "absolute")
    path = tmp_path / "result"
    res.save(path)
    assert np.array_equal(Result.load(path).x, res.x)


# ------------------------------------------------------------------ constraints, kinematics


@pytest.mark.parametrize(("n", "formulation"), CASES, ids=CASE_IDS)
def test_constraints_satisfied(built, n, formulation):
    res = cold(built, n, formulation)
    assert res.success
    lbx, ubx, lbg, ubg = problem(n, formulation).bounds()
    for g in (res.g, casadi_fg(n, formulation, res.x, res.params)[1]):  # C's and CasADi's
        assert np.all(g >= lbg - 1e-8) and np.all(g <= ubg + 1e-8)
    assert np.all(np.abs(res["u"]) <= TORQUE_LIMIT)
    assert np.all(res.x >= lbx) and np.all(res.x <= ubx)
    assert res.constr_viol <= 1e-8
    # boundary states from the chain's definition: hanging at rest → upright at rest
    theta, rates = joint_angles(res["q"], formulation), joint_angles(res["v"], formulation)
    upright = np.r_[math.pi, np.zeros(n - 1)]
    assert np.max(np.abs(theta[0])) <= 1e-8 and np.max(np.abs(rates[0])) <= 1e-8
    assert np.max(np.abs(theta[-1] - upright)) <= 1e-8 and np.max(np.abs(rates[-1])) <= 1e-8


@pytest.mark.parametrize(("n", "formulation"), CASES, ids=CASE_IDS)
def test_kinematics_of_the_chain(built, n, formulation):
    """Body origins and tips from the generated C against the chain's geometry: link i hangs
    from the tip of link i−1 and points along (−sin φ, −cos φ) at world angle φ."""
    solver = load(built(n, formulation).path)
    rng = np.random.default_rng(n)
    theta = rng.uniform(-math.pi, math.pi, (5, n))            # joint angles
    phi = np.cumsum(theta, axis=1)                            # world angles
    q = theta if formulation == "relative" else phi
    step = LINK_LENGTH * np.stack([-np.sin(phi), -np.cos(phi)], axis=-1)   # (rows, n, 2)
    tips = np.cumsum(step, axis=1)
    origins = tips - step
    expected = np.stack([origins, tips], axis=2).reshape(len(q), 2 * n, 2)
    assert np.allclose(solver.kinematics(q), expected, rtol=0, atol=1e-12)
    # the solved swing-up ends with the last tip straight above the pivot
    end = solver.kinematics(cold(built, n, formulation)["q"][-1])[0, -1]
    assert np.allclose(end, [0.0, n * LINK_LENGTH], atol=1e-8)


@pytest.mark.parametrize(("n", "formulation"), CASES, ids=CASE_IDS)
def test_derivatives_match_casadi(built, n, formulation):
    """The Jacobian and Lagrangian Hessian the C driver assembles from per-node kernels equal
    CasADi's own derivatives of the flat NLP, entry by entry, at a random point."""
    import casadi as ca

    solver = load(built(n, formulation).path)
    prob = problem(n, formulation)
    x, p, f, g = prob.flat_nlp()
    lam, sigma = ca.SX.sym("lam", g.numel()), ca.SX.sym("sigma")
    jac = ca.Function("jac_g", [x, p], [ca.jacobian(g, x)])
    hess = ca.Function("hess_l", [x, p, lam, sigma], [ca.tril(ca.hessian(sigma * f + ca.dot(lam, g), x)[0])])
    rng = np.random.default_rng(7)
    xv, lv, pv = rng.normal(size=prob.n_x), rng.normal(size=prob.n_g), prob.param_defaults()
    J = dense(*solver.jacobian(xv), (prob.n_g, prob.n_x))
    H = dense(*solver.hessian(xv, lv, sigma=0.7), (prob.n_x, prob.n_x))
    np.testing.assert_allclose(J, np.array(jac(xv, pv)), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(H, np.array(hess(xv, pv, lv, 0.7)), rtol=1e-10, atol=1e-9)
    rows, cols, _ = solver.hessian(xv, lv)
    assert np.all(rows >= cols), "Ipopt expects the lower triangle"
