"""The run-time mesh (issue 10 item 2): one build serves any interval count and any mesh.

Oracles: the transcription itself at another node count (absgen.nlp.transcription.transcribe,
the code path of a build with that N), sizes counted by hand from one instance's kernel sizes, a
build with N fixed in its model file, CasADi's own nlpsol on an NLP assembled here instance by
instance with each interval's step, and the C entry point called directly through cffi.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

from absgen.runtime import mesh
from absgen.build.pipeline import build
from absgen.codegen.generate import kernel_functions
from absgen.nlp.layout import layout_of
from absgen.model import load_model
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"


# ------------------------------------------------------------------------------ builds


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """pendulum2 as in its file (50 nodes), the same file with ``nodes: 20`` (both named
    pendulum2, in two folders) and pendulum2 under Hermite–Simpson."""
    root = tmp_path_factory.mktemp("mesh")
    text = (EXAMPLES / "pendulum2.yaml").read_text()
    fixed = root / "fixed" / "pendulum2.yaml"
    fixed.parent.mkdir()
    assert "  nodes: 50 " in text
    fixed.write_text(text.replace("  nodes: 50 ", "  nodes: 20 ", 1))
    return {
        "default": build(EXAMPLES / "pendulum2.yaml", out=root / "default").path,
        "fixed": build(fixed, out=root / "fixed_out").path,
        "hs": build(EXAMPLES / "pendulum2.yaml", out=root / "hs", scheme="hermite_simpson",
                    name="pendulum2_hs").path,
    }


@pytest.fixture(scope="module")
def solvers(folders: dict[str, Path]) -> dict[str, Any]:
    from absgen.runtime import load
    return {key: load(path) for key, path in folders.items()}


def random_x(n: int, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, n)


def dense_jacobian(solver: Any, x: np.ndarray) -> np.ndarray:
    rows, cols, values = solver.jacobian(x)
    out = np.zeros((solver.layout["n_g"], solver.layout["n_x"]))
    np.add.at(out, (rows, cols), values)
    return out


# ------------------------------------------------------------------------------ sizes


def hand_sizes(problem: Problem) -> dict[str, int]:
    """n_x, n_g and the Jacobian triplets from one instance's kernel sizes times the counts of
    a transcription at that node count (nz per node; rows and Jacobian non-zeros per instance)."""
    n_x = problem.N * problem.nz
    n_g = sum(c.count * c.kernel.size1_out(0) for c in problem.constraints)
    nnz = 0
    for c in problem.constraints:
        w = ca.SX.sym("w", c.kernel.size1_in(0))
        p = ca.SX.sym("p", problem.n_p)
        nnz += c.count * ca.jacobian(c.kernel(w, p), w).nnz()
    return {"N": problem.N, "n_x": n_x, "n_g": n_g, "nnz_jac": nnz}


@pytest.mark.parametrize("example, scheme, intervals", [
    ("pendulum2", None, (1, 7, 49, 120)),
    ("hop2d", None, (1, 5, 29, 44)),
    ("hop2d", "radau3", (1, 4, 11)),
])
def test_sizes_at_other_meshes_equal_a_transcription_at_that_node_count(
        example: str, scheme: str | None, intervals: tuple[int, ...]) -> None:
    """layout_at_mesh of the build's layout at m equals the layout a build at m intervals would
    write (every block's first, count, offset; n_x, n_g, nnz_jac, nnz_hess), and n_x, n_g and
    nnz_jac equal a count by hand from per-instance kernel sizes."""
    model = load_model(EXAMPLES / f"{example}.yaml")
    build_problem = transcribe(model, scheme=scheme)
    base = layout_of(build_problem, kernel_functions(build_problem))
    for m in intervals:
        problem = transcribe(model, scheme=scheme, nodes=m + 1)
        expected = layout_of(problem, kernel_functions(problem))
        got = mesh.layout_at_mesh(base, m)
        assert got["intervals"] == m
        for key in ("N", "n_x", "n_g", "nnz_jac", "nnz_hess", "constraints", "costs", "max_intervals"):
            assert got[key] == expected[key], (m, key)
        assert got.get("collocation") == expected.get("collocation")
        assert {k: got[k] for k in ("N", "n_x", "n_g", "nnz_jac")} == hand_sizes(problem)


def test_pendulum_sizes_by_the_formula_of_the_problem_docstring() -> None:
    """Relative pendulum2 (nj = nq = 2, an elbow range as a bound, no torque-speed rows):
    n_g = 4 nj + (N − 1) nq + 2 (N − 1) nq + nq + nu with N = m + 1 (no dynamics rows at node 0,
    whose a_0 and u_0 the start_point block holds at 0)."""
    model = load_model(EXAMPLES / "pendulum2.yaml")
    problem = transcribe(model)
    base = layout_of(problem, kernel_functions(problem))
    assert [c["name"] for c in base["constraints"]] == ["initial", "final", "dynamics", "defect", "start_point"]
    for m in (1, 3, 10, 1000):
        N = m + 1
        lay = mesh.layout_at_mesh(base, m)
        assert lay["N"] == N and lay["n_x"] == N * base["nz"]
        assert lay["n_g"] == 4 * 2 + (N - 1) * 2 + 2 * (N - 1) * 2 + 2 + 2


@pytest.mark.slow
def test_compiled_sizes_follow_the_mesh(solvers: dict[str, Any]) -> None:
    """The C handle's own sizes (NAME_nx, NAME_ng, ...) at m equal the transcription's."""
    model = load_model(EXAMPLES / "pendulum2.yaml")
    for key, scheme in (("default", None), ("hs", "hermite_simpson")):
        for m in (2, 19, 77):
            s = solvers[key].with_mesh(intervals=m)
            problem = transcribe(model, scheme=scheme, nodes=m + 1)
            assert s.intervals == m
            assert {k: s.layout[k] for k in ("N", "n_x", "n_g", "nnz_jac")} == hand_sizes(problem)
            fn = s._fn
            assert fn["nx"](s._handle) == problem.n_x and fn["ng"](s._handle) == problem.n_g
            assert fn["nodes"](s._handle) == problem.N


# ------------------------------------------------------------------------------ same NLP


def test_uniform_run_time_mesh_is_the_nlp_of_a_build_with_that_n(folders: dict[str, Path],
                                                                   solvers: dict[str, Any]) -> None:
    """The 50-node build at 19 intervals and the build with nodes: 20 in its file: byte-equal
    kernels; equal bounds, f, g, Jacobian and Hessian at a random x (bit for bit: same kernels,
    same p); the same optimum (objective to 1e-9, x to 1e-6)."""
    for f in sorted(folders["fixed"].glob("pendulum2_kernels*")):
        assert f.read_bytes() == (folders["default"] / f.name).read_bytes(), f.name
    assert (folders["fixed"] / "pendulum2_solver.c").read_bytes() == \
        (folders["default"] / "pendulum2_solver.c").read_bytes()
    fixed = solvers["fixed"]
    run = solvers["default"].with_mesh(intervals=19)
    assert run.layout["N"] == fixed.layout["N"] == 20
    for key in ("n_x", "n_g", "nnz_jac", "nnz_hess", "nnz_hess_distinct", "constraints", "costs"):
        assert run.layout[key] == fixed.layout[key], key
    for a, b in zip(run.bounds(), fixed.bounds()):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(run._g_bounds, fixed._g_bounds):
        np.testing.assert_array_equal(a, b)
    x = random_x(fixed.layout["n_x"])
    fa, ga = run.evaluate(x)
    fb, gb = fixed.evaluate(x)
    assert fa == fb
    np.testing.assert_array_equal(ga, gb)
    for a, b in zip(run.jacobian(x), fixed.jacobian(x)):
        np.testing.assert_array_equal(a, b)
    lam = random_x(fixed.layout["n_g"], seed=5)
    for a, b in zip(run.hessian(x, lam), fixed.hessian(x, lam)):
        np.testing.assert_array_equal(a, b)
    ra, rb = run.solve(), fixed.solve()
    assert ra.success and rb.success
    assert abs(ra.objective - rb.objective) <= 1e-9 * max(1.0, abs(rb.objective))
    np.testing.assert_allclose(ra.x, rb.x, atol=1e-6)
    np.testing.assert_array_equal(ra.t, rb.t)


def test_the_build_mesh_through_with_mesh_is_the_original(solvers: dict[str, Any]) -> None:
    """with_mesh(intervals=build's m) gives the build's own layout; the original solver is
    untouched by another mesh's handle."""
    s = solvers["default"]
    before = dict(s.layout)
    other = s.with_mesh(intervals=5)
    assert other.layout["N"] == 6 and s.layout == before and s.intervals == 49
    assert s.with_mesh(intervals=49).layout == s.layout
    assert s.layout["intervals"] == 49 and "mesh" not in s.layout
    assert {k: v for k, v in s.layout.items() if k != "intervals"} == s._build_layout
    assert other.with_mesh().intervals == 5
    np.testing.assert_allclose(other.mesh, np.full(5, 0.2))


# ------------------------------------------------------------------------------ non-uniform


def fractions_for(m: int, seed: int = 11) -> np.ndarray:
    f = np.random.default_rng(seed).uniform(0.3, 2.0, m)
    return f / f.sum()


def stepped_nlp(problem: Problem, p: np.ndarray, steps: np.ndarray,
                interval: dict[str, Any]) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(x, f, g) of ``problem`` with each block instance evaluated at p whose h entry is the
    step of the interval ``interval[block](i)`` names (written out per block in the tests)."""
    h_at = next(b.offset for b in problem.params if b.name == "h")
    x = ca.SX.sym("x", problem.n_x)
    nz = problem.nz

    def p_of(name: str, i: int) -> ca.DM:
        q = np.array(p, dtype=float)
        if name in interval:
            q[h_at] = steps[interval[name](i)]
        return ca.DM(q)

    g, f = [], ca.SX(0)
    for c in problem.constraints:
        for i in range(c.count):
            start = (c.first + i * c.stride) * nz
            g.append(c.kernel(x[start:start + c.arity * nz], p_of(c.name, i)))
    for c in problem.costs:
        for i in range(c.count):
            start = (c.first + i * c.stride) * nz
            f += c.kernel(x[start:start + c.arity * nz], p_of(c.name, i))
    return x, f, ca.vertcat(*g)


def check_against_hand_built(solver: Any, problem: Problem, fractions: np.ndarray,
                             interval: dict[str, Any]) -> None:
    p = solver.param_vector()
    m = len(fractions)
    h = p[next(b["offset"] for b in solver.layout["params"] if b["name"] == "h")]
    steps = np.array([h * (m * f) for f in fractions])
    x, f, g = stepped_nlp(problem, p, steps, interval)
    fun = ca.Function("nlp", [x], [f, g, ca.jacobian(g, x)])
    xr = random_x(problem.n_x, seed=7)
    if "s" in [b.name for b in problem.node]:  # time scales near 1, as the bounds want
        nodes = xr.reshape(problem.N, problem.nz)
        nodes[:, problem.node_block("s").slice] = 1.0 + 0.1 * nodes[:, problem.node_block("s").slice]
    f_ref, g_ref, J_ref = (np.array(v) for v in fun(xr))
    f_c, g_c = solver.evaluate(xr)
    assert f_c == pytest.approx(f_ref.item(), rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(g_c, g_ref.ravel(), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dense_jacobian(solver, xr), J_ref, rtol=1e-12, atol=1e-12)
    # and the uniform mesh's values differ (the steps do matter)
    _, g_uniform = solver.with_mesh(intervals=m).evaluate(xr)
    assert not np.allclose(g_uniform, g_c)


def test_non_uniform_mesh_equals_a_hand_built_nlp_and_casadi_solves_it(solvers: dict[str, Any]) -> None:
    """pendulum2 (backward Euler) at 12 intervals of random lengths: f, g and the Jacobian of
    the C driver equal an NLP assembled here with interval i's defect at h_i and node n's effort
    at the step of the interval ending at n (node 0: interval 0); CasADi's nlpsol (Ipopt) on
    that NLP finds the C solve's optimum; Result.t is the cumsum of h·m·f."""
    m = 12
    fr = fractions_for(m)
    s = solvers["default"].with_mesh(intervals=m, fractions=fr)
    assert s.layout["mesh"] == list(fr)
    np.testing.assert_array_equal(s.mesh, fr)
    problem = transcribe(load_model(EXAMPLES / "pendulum2.yaml"), nodes=m + 1)
    interval = {"defect": lambda i: i, "effort": lambda n: max(n - 1, 0)}
    check_against_hand_built(s, problem, fr, interval)

    res = s.solve()
    assert res.success
    h = res.param("h")[0]
    np.testing.assert_allclose(res.t, np.concatenate([[0.0], np.cumsum(h * m * fr)]), rtol=1e-14)
    assert res.t[-1] == pytest.approx(h * m, rel=1e-12)
    np.testing.assert_array_equal(res.mesh, fr)
    np.testing.assert_allclose(res.audit().duration, h * m * fr, rtol=1e-13)
    guess = s.random_guess(1).reshape(m + 1, -1)
    blocks = {b["name"]: slice(b["offset"], b["offset"] + b["size"]) for b in s.layout["node"]}
    q, v = guess[:, blocks["q"]], guess[:, blocks["v"]]
    np.testing.assert_allclose(v[1:], np.diff(q, axis=0) / (h * m * fr)[:, None], rtol=1e-12)

    p = s.param_vector()
    x, f, g = stepped_nlp(problem, p, np.array([h * (m * v) for v in fr]), interval)
    nlp = ca.nlpsol("mesh", "ipopt", {"x": x, "f": f, "g": g},
                    {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"})
    lbx, ubx = s.bounds()
    lbg, ubg = s._g_bounds
    sol = nlp(x0=s.initial_guess(), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    assert nlp.stats()["success"]
    assert float(sol["f"]) == pytest.approx(res.objective, rel=1e-6)
    np.testing.assert_allclose(np.array(sol["x"]).ravel(), res.x, atol=1e-4)


def test_refused_guess_from_another_mesh(solvers: dict[str, Any]) -> None:
    """A result at another mesh is another problem: solve(guess=result) refuses it."""
    s = solvers["default"].with_mesh(intervals=6)
    res = s.solve()
    other = solvers["default"].with_mesh(intervals=6, fractions=fractions_for(6))
    with pytest.raises(ValueError, match="another problem"):
        other.solve(guess=res)
    with pytest.raises(ValueError, match="another problem"):
        solvers["default"].solve(guess=res)


def test_hermite_simpson_at_run_time_intervals(folders: dict[str, Path], solvers: dict[str, Any]) -> None:
    """A strided scheme: at 9 intervals (uniform) f and g equal the transcription's flat NLP at
    that node count (the strided blocks' placement), and it solves; at a non-uniform mesh f, g and
    the Jacobian equal the hand-built NLP (interval i's defect and effort quadrature at h_i);
    Result.t puts the midpoints at half their interval."""
    model = load_model(EXAMPLES / "pendulum2.yaml")
    m = 9
    s = solvers["hs"].with_mesh(intervals=m)
    problem = transcribe(model, scheme="hermite_simpson", nodes=m + 1)
    x, p, f, g = problem.flat_nlp()
    xr = random_x(problem.n_x, seed=2)
    f_ref, g_ref = (np.array(v) for v in ca.Function("flat", [x, p], [f, g])(xr, s.param_vector()))
    f_c, g_c = s.evaluate(xr)
    assert f_c == pytest.approx(f_ref.item(), rel=1e-12)
    np.testing.assert_allclose(g_c, g_ref.ravel(), rtol=1e-12, atol=1e-12)
    horizon = {"h": 1.96 / m}  # the file's 1.96 s over m intervals (h·m is the duration)
    assert s.solve(params=horizon).success

    fr = fractions_for(m, seed=4)
    nonuniform = solvers["hs"].with_mesh(intervals=m, fractions=fr)
    check_against_hand_built(nonuniform, problem, fr, {"defect": lambda i: i, "effort": lambda i: i})
    res = nonuniform.solve(params=horizon)
    assert res.success
    h = res.param("h")[0]
    t = res.t
    np.testing.assert_allclose(t[::2], np.concatenate([[0.0], np.cumsum(h * m * fr)]), rtol=1e-13)
    np.testing.assert_allclose(t[1::2], t[:-1:2] + 0.5 * h * m * fr, rtol=1e-13)


# ------------------------------------------------------------------------------ hostile input


@pytest.mark.parametrize("intervals, error", [
    (0, ValueError), (-3, ValueError), (10**9, ValueError), (2**31, ValueError),
    (2.5, TypeError), (True, TypeError), ("4", TypeError), (None, None),
])
def test_bad_interval_counts_refused_in_python(solvers: dict[str, Any], intervals: Any,
                                               error: type | None) -> None:
    s = solvers["default"]
    if error is None:
        assert s.with_mesh(intervals=intervals).intervals == 49
        return
    with pytest.raises(error, match="intervals: expected an integer in \\[1, 1000000\\]"):
        s.with_mesh(intervals=intervals)


@pytest.mark.parametrize("fractions, match", [
    ([0.5, math.nan, 0.5], r"fractions\[1\]: expected a finite number > 0, got nan"),
    ([0.5, -0.25, 0.75], r"fractions\[1\]: expected a finite number > 0"),
    ([0.5, 0.0, 0.5], r"fractions\[1\]: expected a finite number > 0"),
    ([0.5, math.inf, 0.5], r"fractions\[1\]"),
    ([0.5, 0.5], r"expected 3 numbers \(one per interval\)"),
    ([[0.5, 0.25, 0.25]], r"expected 3 numbers"),
    ([0.3, 0.3, 0.3], r"expected a sum of 1"),
    ([0.5, 0.5, 1e-8], r"expected a sum of 1"),
])
def test_bad_fractions_refused_in_python(solvers: dict[str, Any], fractions: Any, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        solvers["default"].with_mesh(intervals=3, fractions=fractions)


def test_bad_fraction_types_refused(solvers: dict[str, Any]) -> None:
    for bad in ("abc", 0.5, {"a": 1.0}, [1j, 0.5, 0.5], ["0.5", "0.25", "0.25"], [0.5, "0.25", 0.25],
                np.array([0.5, 0.25, 0.25], dtype=complex), [0.5, None, 0.5], np.array([b"1", b"0", b"0"])):
        with pytest.raises(TypeError, match="fractions"):
            solvers["default"].with_mesh(intervals=3, fractions=bad)


def test_create_mesh_in_c_returns_null_on_bad_input(solvers: dict[str, Any]) -> None:
    """NAME_create_mesh itself, through cffi: NULL for every bad mesh (nothing leaked: valid
    handles are freed), a handle with the right sizes otherwise."""
    s = solvers["default"]
    ffi, lib = s._ffi, s._lib
    create, free = lib.pendulum2_create_mesh, lib.pendulum2_free
    assert lib.PENDULUM2_MAX_INTERVALS == s.layout["max_intervals"] == 1_000_000
    for m in (0, -1, -2**31, lib.PENDULUM2_MAX_INTERVALS + 1, 2**31 - 1):
        assert create(m, ffi.NULL) == ffi.NULL, m
    for bad in ([0.5, math.nan, 0.5], [0.5, -0.1, 0.6], [0.5, 0.0, 0.5], [0.5, math.inf, 0.5],
                [0.3, 0.3, 0.3], [0.6, 0.6, -0.2], [-math.inf, 0.5, 0.5]):
        assert create(3, ffi.new("double[]", bad)) == ffi.NULL, bad
    handle = create(3, ffi.new("double[]", [0.1, 0.7, 0.2]))  # sums to 1 - 1.1e-16
    assert handle != ffi.NULL
    try:
        assert lib.pendulum2_intervals(handle) == 3 and lib.pendulum2_nodes(handle) == 4
        out = ffi.new("double[]", 3)
        lib.pendulum2_get_mesh(handle, out)
        assert list(out) == [0.1, 0.7, 0.2]
        # boundary 4 + 4, then dynamics at nodes 1 … 3 (none at node 0: start_point)
        assert lib.pendulum2_block_offset(handle, lib.PENDULUM2_G_DEFECT_INDEX) == 4 + 4 + 3 * 2
        assert lib.pendulum2_block_count(handle, lib.PENDULUM2_G_DEFECT_INDEX) == 3
        assert lib.pendulum2_block_offset(handle, 99) == -1
    finally:
        free(handle)
    uniform = create(1, ffi.NULL)
    assert uniform != ffi.NULL and lib.pendulum2_nx(uniform) == 2 * s.layout["nz"]
    free(uniform)


@pytest.mark.slow
def test_contacts_and_time_scaling_at_a_non_uniform_mesh(tmp_path: Path) -> None:
    """hop2d (contacts, time scales s, a duration cost) at 8 intervals of random lengths:
    f, g and the Jacobian equal the hand-built NLP where interval i's defect and duration term
    (which reads interval i's last point, node i + 1) use h_i and node n's effort the interval
    ending at n; the contact blocks, which never read h, are unchanged."""
    folder = build(EXAMPLES / "hop2d.yaml", out=tmp_path).path
    from absgen.runtime import load
    m = 8
    fr = fractions_for(m, seed=8)
    s = load(folder).with_mesh(intervals=m, fractions=fr)
    reads = {b["name"] for b in (*s.layout["constraints"], *s.layout["costs"]) if b["reads_h"]}
    assert reads == {"defect", "effort", "time"}
    problem = transcribe(load_model(EXAMPLES / "hop2d.yaml"), nodes=m + 1)
    interval = {"defect": lambda i: i, "effort": lambda n: max(n - 1, 0), "time": lambda i: i}
    check_against_hand_built(s, problem, fr, interval)


def test_cli_solve_at_other_intervals(folders: dict[str, Path]) -> None:
    """``absgen solve FOLDER --intervals 19`` solves the 20-node NLP over the file's horizon
    (h = 0.04·49/19) without rebuilding; bad counts are a one-line user error, exit 1."""
    from click.testing import CliRunner

    from absgen.cli.main import main
    nz = json.loads((folders["default"] / "layout.json").read_text())["nz"]
    run = CliRunner().invoke(main, ["solve", str(folders["default"]), "--intervals", "19", "-q",
                                    "--no-audit"], catch_exceptions=False)
    assert run.exit_code == 0, run.output
    assert f"{20 * nz} / " in run.output
    for bad in ("0", "-2", "5000000"):
        run = CliRunner().invoke(main, ["solve", str(folders["default"]), "--intervals", bad, "-q"],
                                 catch_exceptions=False)
        assert run.exit_code == 1 and "--intervals: intervals: expected an integer in [1, 1000000]" in run.output
        assert "Traceback" not in run.output


def test_a_layout_whose_rules_disagree_with_its_counts_is_refused(solvers: dict[str, Any]) -> None:
    """A layout.json edited so that a block's placement rule no longer gives its count would
    place that block wrongly at every other mesh: the runtime refuses it on load."""
    import copy

    s = solvers["default"]
    layout = copy.deepcopy(s._build_layout)
    next(c for c in layout["constraints"] if c["name"] == "defect")["rule"]["count"] = [1, 1]
    with pytest.raises(Exception, match="placement rules give first and count"):
        type(s)(s._ffi, s._lib, layout, "pendulum2")


def test_a_saved_result_keeps_its_mesh_and_warm_starts_its_own(solvers: dict[str, Any],
                                                               tmp_path: Path) -> None:
    """save / load keeps the mesh (t, fractions); the loaded result warm-starts a solver at the
    same mesh (a few iterations) and is refused by one at the build's mesh."""
    m = 10
    fr = fractions_for(m, seed=21)
    s = solvers["default"].with_mesh(intervals=m, fractions=fr)
    res = s.solve(params={"h": 0.196})
    assert res.success
    res.save(tmp_path / "r.npz")
    back = type(res).load(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.t, res.t)
    np.testing.assert_array_equal(back.mesh, fr)
    again = solvers["default"].with_mesh(intervals=m, fractions=list(fr)).solve(params={"h": 0.196}, guess=back)
    assert again.success and again.iterations < res.iterations
    with pytest.raises(ValueError, match="non-uniform mesh"):
        solvers["default"].solve(guess=back)
