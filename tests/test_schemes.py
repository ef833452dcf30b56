"""Collocation schemes (absgen.nlp.schemes) against oracles nobody on this project wrote.

- The coefficient tables against the textbook order conditions (B(p): Σ b_j c_j^(k−1) = 1/k,
  C(q): Σ_j A_ij c_j^(k−1) = c_i^k / k), not against themselves.
- Convergence order MEASURED on two optimal-control problems with independent optima:
  the minimum-energy double integrator (a point mass from rest at 0 to rest at 1 in 1 s,
  ∫u² minimal: u* = 6 − 12t, x* = 3t² − 2t³, J* = 12, by hand) and a nonlinear pendulum
  swing (no closed form), whose optimum comes from Pontryagin's conditions integrated by
  CVODES (tolerance 1e-14) and a Newton shooting on the initial costates. Every NLP here is
  solved by CasADi's own nlpsol on Problem.flat_nlp(), so no generated code is involved.
- The generated C solver with each scheme against nlpsol on a 2D model with contacts (hop2d),
  the kernel C independent of the number of intervals, strict compilation, and the model-file /
  build plumbing (task.collocation, --scheme, build.json).
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from click.testing import CliRunner

from absgen.codegen import generate as codegen
from absgen.nlp import schemes
from absgen.build.pipeline import build
from absgen.build.bundle import casadi_dir
from absgen.model import ModelError, load_model, parse_model
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe
from absgen.runtime import load
from helpers import rel_close

REPO = Path(__file__).resolve().parent.parent
NAMES = ("implicit_euler", "trapezoidal", "hermite_simpson", "radau3")
THEORY = {"implicit_euler": 1, "trapezoidal": 2, "hermite_simpson": 4, "radau3": 5}
"""Orders the issue expects (Hermite–Simpson: 3–4; measured 4 here, see the pendulum test)."""
CASADI_OPTIONS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}

MASS = """
name: mass
dimension: 2
formulation: relative
bodies:
  cart: {mass: 1.0, length: 0.1, com: [0, 0], inertia: 0.001}
joints:
  rail: {type: prismatic, parent: world, child: cart, parent_point: [0, 0]}
task:
  nodes: 5
  time_step: 0.25
  initial: {q: [0], v: [0]}
  final: {q: [1], v: [0]}
"""
"""examples/cartpole.yaml's cart alone: m ẍ = u on a horizontal rail (gravity does no work)."""

PENDULUM = """
name: pend
dimension: 2
formulation: relative
gravity: 9.81
bodies:
  link: {mass: 1.0, length: 1.0, com: [0, -0.5], inertia: 0.08333333333333333}
joints:
  hinge: {parent: world, child: link, parent_point: [0, 0]}
task:
  nodes: 5
  time_step: 0.25
  initial: {q: [0], v: [0]}
  final: {q: [2.0], v: [0]}
"""
"""A uniform 1 kg, 1 m rod on a hinge: I θ̈ + c sin θ = u, I = 1/3 kg m², c = m g l/2."""


# ------------------------------------------------------------------------------- the tables


@pytest.mark.parametrize("name", NAMES)
def test_tables_satisfy_the_order_conditions_of_their_order(name: str) -> None:
    """Rows of A sum to the points (C(1)); the quadrature integrates t^(k−1) exactly up to the
    degree the scheme's order needs (B(p)); the collocation schemes integrate polynomials
    of their stage order exactly (C(q)); every scheme here is stiffly accurate (b = A's last row)."""
    s = schemes.scheme(name)
    c, A, b = np.array(s.tau), np.array(s.A), np.array(s.b)
    assert c[0] == 0.0 and c[-1] == 1.0 and A.shape == (s.stride, s.arity)
    np.testing.assert_allclose(A.sum(axis=1), c[1:], atol=1e-15)
    np.testing.assert_allclose(b, A[-1], atol=1e-15)
    quadrature_degree = {"implicit_euler": 1, "trapezoidal": 2, "hermite_simpson": 4, "radau3": 5}[name]
    for k in range(1, quadrature_degree + 1):
        assert abs(b @ c ** (k - 1) - 1.0 / k) < 1e-14, k
    assert abs(b @ c ** quadrature_degree - 1.0 / (quadrature_degree + 1)) > 1e-6  # not one more
    stage_order = {"implicit_euler": 0, "trapezoidal": 2, "hermite_simpson": 3, "radau3": 3}[name]
    for k in range(1, stage_order + 1):
        np.testing.assert_allclose(A @ c ** (k - 1), c[1:] ** k / k, atol=1e-14)


def test_radau_points_are_the_roots_of_the_radau_polynomial() -> None:
    """Radau IIA points: roots of P_3(2x − 1) − P_2(2x − 1) (Legendre), computed by numpy."""
    legendre = np.polynomial.legendre.Legendre
    poly = legendre([0, 0, 0, 1]) - legendre([0, 0, 1])
    roots = np.sort((poly.roots().real + 1) / 2)
    np.testing.assert_allclose(roots, schemes.scheme("radau3").tau[1:], atol=1e-14)


def test_control_interpolation_reproduces_its_polynomials() -> None:
    """Weights at a fraction reproduce constants, lines and (Lagrange schemes) quadratics."""
    for name in NAMES:
        s = schemes.scheme(name)
        for x in (0.0, 0.3, 1.0):
            w = np.array(schemes.control_weights(s, x))
            assert abs(w.sum() - 1.0) < 1e-14
            if s.control_interpolation != "zero_order_hold_end":
                assert abs(w @ np.array(s.tau) - x) < 1e-14
            if s.control_interpolation == "lagrange":
                assert abs(w @ np.array(s.tau) ** 2 - x * x) < 1e-14


def test_unknown_scheme_names_the_allowed_ones() -> None:
    with pytest.raises(ValueError, match="expected one of implicit_euler, trapezoidal, hermite_simpson, radau3"):
        schemes.scheme("rk4")


# ------------------------------------------------------------------ convergence, measured


def _solve(text: str, name: str, nodes: int) -> tuple[Problem, np.ndarray, float]:
    """nlpsol on the flat NLP of ``text`` with ``nodes`` mesh nodes over T = 1 s."""
    problem = transcribe(parse_model(text), nodes=nodes, scheme=name)
    x, p, f, g = problem.flat_nlp()
    params = problem.param_defaults()
    params[problem.params[0].offset] = 1.0 / (nodes - 1)
    lbx, ubx, lbg, ubg = problem.bounds()
    nlp = ca.nlpsol("s", "ipopt", {"x": x, "p": p, "f": f, "g": g}, {**CASADI_OPTIONS, "ipopt.tol": 1e-14})
    sol = nlp(x0=np.zeros(problem.n_x), p=params, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    assert nlp.stats()["return_status"] == "Solve_Succeeded"
    return problem, np.array(sol["x"]).reshape(problem.N, problem.nz), float(sol["f"])


def _slope(nodes: list[int], errors: list[float]) -> float:
    """Least-squares slope of log error against log h, h = 1/(nodes − 1)."""
    h = 1.0 / (np.array(nodes) - 1.0)
    return float(np.polyfit(np.log(h), np.log(errors), 1)[0])


MESHES = [9, 17, 33]


@pytest.mark.parametrize("name", NAMES)
def test_double_integrator_converges_at_the_order_or_is_exact(name: str) -> None:
    """x at the mesh nodes against 3t² − 2t³. Hermite–Simpson and Radau IIA reproduce the
    cubic optimum to round-off (their collocation polynomials contain it); implicit Euler and
    trapezoidal converge at slopes 1 and 2 (measured 1.01 and 1.78; trapezoidal's pre-asymptotic
    slope rises towards 2 with N), objective slope 2 for both."""
    errors, objective = [], []
    for n in MESHES:
        problem, X, f = _solve(MASS, name, n)
        t = np.linspace(0.0, 1.0, n)
        errors.append(np.max(np.abs(X[::problem.scheme.stride, 0] - (3 * t ** 2 - 2 * t ** 3))))
        objective.append(abs(f - 12.0))
    if name in ("hermite_simpson", "radau3"):
        assert max(errors) < 1e-12 and max(objective) < 1e-11
    else:
        assert abs(_slope(MESHES, errors) - THEORY[name]) <= 0.3, errors
        assert abs(_slope(MESHES, objective) - 2) <= 0.3, objective


def _hamiltonian_flow() -> dict[str, ca.SX]:
    """Pontryagin's conditions of min ∫u² s.t. I θ̈ = u − c sin θ: u = −λ_ω / (2I),
    λ̇_θ = λ_ω c cos θ / I, λ̇_ω = −λ_θ, plus the running cost as a fifth state."""
    inertia, c = 1.0 / 3.0, 9.81 * 0.5
    z = ca.SX.sym("z", 5)
    theta, omega, l_theta, l_omega = z[0], z[1], z[2], z[3]
    u = -l_omega / (2 * inertia)
    ode = ca.vertcat(omega, (u - c * ca.sin(theta)) / inertia, l_omega * c * ca.cos(theta) / inertia,
                     -l_theta, u ** 2)
    return {"x": z, "ode": ode}


def _pendulum_reference(t: np.ndarray) -> np.ndarray:
    """(θ, ω, λ_θ, λ_ω, ∫u²) at times ``t`` of the true optimum (θ: 0 → 2 rad in 1 s, rest to rest)."""
    opts = {"abstol": 1e-14, "reltol": 1e-14}
    flow = ca.integrator("flow", "cvodes", _hamiltonian_flow(), 0.0, 1.0, opts)
    lam = ca.MX.sym("lam", 2)
    end = flow(x0=ca.vertcat(0, 0, lam, 0))["xf"]
    shoot = ca.rootfinder("shoot", "newton", ca.Function("g", [lam], [ca.vertcat(end[0] - 2.0, end[1])]),
                          {"abstol": 1e-14})
    lam0 = np.array(shoot(np.array([12.0, 0.0]))).ravel()
    start = np.r_[0.0, 0.0, lam0, 0.0]
    grid = ca.integrator("grid", "cvodes", _hamiltonian_flow(), 0.0, list(t[1:]), opts)
    return np.vstack([start, np.array(grid(x0=start)["xf"]).T])


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_pendulum_swing_converges_at_the_scheme_order(name: str) -> None:
    """Max error of θ at the mesh nodes and of the objective against the Pontryagin optimum,
    fitted over N = 9, 17, 33: slopes within ±0.3 of 1, 2, 4, 5 (measured θ: 0.87, 1.84, 3.98,
    5.17; objective: 1.01, 1.82, 4.00, 5.07). Hermite–Simpson's 4 is inside the issue's 3–4."""
    errors, objective = [], []
    for n in MESHES:
        t = np.linspace(0.0, 1.0, n)
        ref = _pendulum_reference(t)
        problem, X, f = _solve(PENDULUM, name, n)
        errors.append(np.max(np.abs(X[::problem.scheme.stride, 0] - ref[:, 0])))
        objective.append(abs(f - ref[-1, 4]))
    assert abs(_slope(MESHES, errors) - THEORY[name]) <= 0.3, errors
    assert abs(_slope(MESHES, objective) - THEORY[name]) <= 0.3, objective


# ------------------------------------------------------------------------------- the NLP


def test_default_scheme_is_implicit_euler_and_leaves_the_layout_as_it_was() -> None:
    """No ``collocation`` in the file: implicit Euler; its generated files equal those of an
    explicit ``scheme='implicit_euler'`` and its layout has neither ``collocation`` nor strides."""
    model = load_model(REPO / "examples" / "pendulum2.yaml")
    assert model.task.collocation == "implicit_euler"
    default = codegen.generated_files(transcribe(model, nodes=6))
    explicit = codegen.generated_files(transcribe(model, nodes=6, scheme="implicit_euler"))
    assert default == explicit
    layout = json.loads(default["layout.json"])
    assert "collocation" not in layout
    assert all("stride" not in c for c in layout["constraints"] + layout["costs"])
    assert schemes.scheme_of_layout(layout).name == "implicit_euler"


@pytest.mark.parametrize("name,stride", [("trapezoidal", 1), ("hermite_simpson", 2), ("radau3", 3)])
def test_points_and_blocks_by_hand(name: str, stride: int) -> None:
    """pendulum2 (nq = 2, nu = 2), 6 mesh nodes = 5 intervals: 5·stride + 1 points; dynamics at
    every point (Radau: every point but the first, whose a is held at 0 by start_point); one
    defect instance per interval with 2·nq rows per point after the start, read every
    ``stride`` points; Radau adds the start_control rows (nu)."""
    problem = transcribe(load_model(REPO / "examples" / "pendulum2.yaml"), nodes=6, scheme=name)
    blocks = {c.name: c for c in problem.constraints}
    assert problem.N == 5 * stride + 1 and problem.intervals == 5
    first = 1 if name == "radau3" else 0
    assert (blocks["dynamics"].first, blocks["dynamics"].count) == (first, problem.N - first)
    assert blocks["dynamics"].stride == 1
    assert ("start_point" in blocks) == (name == "radau3")
    if name == "radau3":
        assert blocks["start_point"].row_names == ("a.shoulder", "a.elbow")
    defect = blocks["defect"]
    assert (defect.arity, defect.count, defect.stride, defect.rows) == (stride + 1, 5, stride, 4 * stride)
    assert blocks["final"].first == problem.N - 1
    assert ("start_control" in blocks) == (name == "radau3")
    effort = next(c for c in problem.costs if c.name == "effort")
    assert (effort.arity, effort.count, effort.stride) == (stride + 1, 5, stride)
    layout = json.loads(codegen.generated_files(problem)["layout.json"])
    assert layout["collocation"]["scheme"] == name and layout["collocation"]["intervals"] == 5
    assert next(c for c in layout["constraints"] if c["name"] == "defect")["stride"] == stride


def test_hermite_simpson_defect_by_hand() -> None:
    """The defect kernel against the textbook separated Hermite–Simpson form, written here:
    Simpson x₁ = x₀ + h/6 (f₀ + 4 f_m + f₁) and Hermite x_m = (x₀ + x₁)/2 + h/8 (f₀ − f₁),
    on random values (the kernel's Lobatto IIIA row is the same equation up to a combination)."""
    problem = transcribe(parse_model(MASS), nodes=3, scheme="hermite_simpson")
    defect = next(c for c in problem.constraints if c.name == "defect")
    rng = np.random.default_rng(3)
    w = rng.normal(size=3 * problem.nz)
    p = problem.param_defaults()
    h = p[0]
    node = w.reshape(3, problem.nz)
    q, v, a = node[:, 0], node[:, 1], node[:, 2]
    res = np.array(defect.kernel(w, p)).ravel()  # rows: p1.q, p1.v, p2.q, p2.v
    simpson_q = q[2] - q[0] - h / 6 * (v[0] + 4 * v[1] + v[2])
    simpson_v = v[2] - v[0] - h / 6 * (a[0] + 4 * a[1] + a[2])
    assert abs(res[2] - simpson_q) < 1e-12 and abs(res[3] - simpson_v) < 1e-12
    # with the Simpson rows satisfied, the midpoint rows vanish exactly when Hermite's do
    hermite_q = q[1] - (q[0] + q[2]) / 2 - h / 8 * (v[0] - v[2])
    assert abs(res[0] - (hermite_q + simpson_q / 2)) < 1e-12


@pytest.mark.parametrize("name", NAMES)
def test_kernel_c_does_not_grow_with_the_intervals(name: str) -> None:
    """The kernels C of hop2d (contacts, time scaling) at 6 and 15 mesh nodes: the same bytes."""
    model = load_model(REPO / "examples" / "hop2d.yaml")
    small = codegen.generated_files(transcribe(model, nodes=6, scheme=name, name="hop"))
    large = codegen.generated_files(transcribe(model, nodes=15, scheme=name, name="hop"))
    assert small["hop_kernels.c"] == large["hop_kernels.c"]
    assert small["layout.json"] != large["layout.json"]


STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]


@pytest.mark.compile
@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
@pytest.mark.parametrize("name", ["hermite_simpson", "radau3"])
def test_generated_c_of_a_strided_scheme_compiles_without_warnings(tmp_path: Path, name: str) -> None:
    """gcc -std=c99 -Wall -Wextra -Werror -pedantic on the driver of a scheme with stride > 1."""
    problem = transcribe(load_model(REPO / "examples" / "hop2d.yaml"), nodes=6, scheme=name, name="hop")
    codegen.write_files(tmp_path, codegen.generated_files(problem))
    include = casadi_dir() / "include" / "coin-or"
    for stem in ("solver", "kernels"):
        cmd = ["gcc", *STRICT, "-I", str(tmp_path), "-I", str(include), "-c", str(tmp_path / f"hop_{stem}.c"),
               "-o", str(tmp_path / f"{stem}.o")]
        run = subprocess.run(cmd, capture_output=True, text=True)
        assert run.returncode == 0 and run.stderr == "", run.stderr


# ------------------------------------------------------------------- the model file and CLI


def _with_collocation(value: str) -> str:
    return MASS.replace("  nodes: 5\n", f"  nodes: 5\n  collocation: {value}\n")


def test_task_collocation_is_read_and_checked() -> None:
    assert parse_model(_with_collocation("radau3")).task.collocation == "radau3"
    assert transcribe(parse_model(_with_collocation("radau3"))).N == 13
    with pytest.raises(ModelError) as info:
        parse_model(_with_collocation("rk4"), "m.yaml")
    text = str(info.value)
    assert "m.yaml:" in text and "collocation" in text and "radau3" in text


def test_cli_refuses_an_unknown_scheme() -> None:
    from absgen.cli.main import main

    result = CliRunner().invoke(main, ["build", str(REPO / "examples" / "pendulum2.yaml"), "--scheme", "rk4"])
    assert result.exit_code == 1 and "radau3" in result.output and "Traceback" not in result.output


# --------------------------------------------------------- the generated solver against nlpsol

SHORT = 20
RESTART = {"mu_init": 1e-9, "bound_push": 1e-9, "bound_frac": 1e-9, "slack_bound_push": 1e-9,
           "slack_bound_frac": 1e-9}
HOP_NODES = 8


@pytest.fixture(scope="module")
def hop_builds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("schemes")
    model = load_model(REPO / "examples" / "hop2d.yaml")
    return {name: build(model, "relative", out, HOP_NODES, f"hop_{name}", scheme=name).path for name in NAMES}


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("name", NAMES)
def test_generated_solver_equals_nlpsol_with_each_scheme(hop_builds: dict[str, Path], name: str) -> None:
    """hop2d (contacts: forces, penalties, complementarity at every point), 8 mesh nodes:
    (1) SHORT iterations from the same straight-line start reach the same iterate and objective
    (1e-8) in the generated solver and in nlpsol on Problem.flat_nlp(); (2) standing still
    (distance 0) solved to optimality by the generated solver, then both restarted from that
    optimum accept it with the same objective (cold full solves of a contact problem may end in
    different local optima from round-off alone, see test_legged)."""
    solver = load(hop_builds[name])
    problem = transcribe(load_model(REPO / "examples" / "hop2d.yaml"), "relative", HOP_NODES, scheme=name)
    assert solver.layout["N"] == problem.N and solver.layout["n_g"] == problem.n_g
    x, p, f, g = problem.flat_nlp()
    lbx, ubx, lbg, ubg = problem.bounds()

    def oracle(x0: np.ndarray, params: np.ndarray, options: dict) -> tuple[float, np.ndarray, str]:
        opts = {**CASADI_OPTIONS, **{f"ipopt.{k}": v for k, v in options.items()}}
        nlp = ca.nlpsol("oracle", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
        sol = nlp(x0=x0, p=params, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        return float(sol["f"]), np.array(sol["x"]).ravel(), nlp.stats()["return_status"]

    x0 = solver.initial_guess()
    short = solver.solve(guess=x0, options={"max_iter": SHORT, "tol": 1e-10})
    f_ref, x_ref, _ = oracle(x0, problem.param_defaults(), {"max_iter": SHORT, "tol": 1e-10})
    assert short.iterations == SHORT
    assert rel_close(short.objective, f_ref, 1e-8)
    assert np.max(np.abs(short.x - x_ref)) <= 1e-5 * max(1.0, np.max(np.abs(x_ref)))

    params = {"distance": [0.0]}
    res = solver.solve(params=params, options={"tol": 1e-10, "max_iter": 3000})
    assert res.success, res.status_name
    again = solver.solve(params=params, guess=res.x, options={"tol": 1e-10, **RESTART})
    f_again, _, status = oracle(res.x, solver.param_vector(params), {"tol": 1e-10, **RESTART})
    assert again.success and status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert rel_close(again.objective, res.objective, 1e-8)
    assert rel_close(f_again, res.objective, 1e-8)


@pytest.mark.compile
def test_times_and_guesses_cover_every_point(hop_builds: dict[str, Path]) -> None:
    """Result.t of Radau IIA: interval ends at multiples of h·s, interior points at the Radau
    fractions (computed here from numpy's Legendre roots); both guesses put finite values at
    every point, rates of the random guess are differences over each point's own spacing."""
    solver = load(hop_builds["radau3"])
    res = solver.solve(guess=solver.initial_guess(), options={"max_iter": 0})
    h = solver.default_params()["h"][0]
    s = res["s"][:, 0]
    legendre = np.polynomial.legendre.Legendre
    fractions = np.sort(((legendre([0, 0, 0, 1]) - legendre([0, 0, 1])).roots().real + 1) / 2)
    expected = [0.0]
    for k in range(HOP_NODES - 1):
        step = h * s[3 * k + 3]
        expected += [expected[3 * k] + step * c for c in fractions]
    np.testing.assert_allclose(res.t, expected, rtol=1e-12)
    guess = solver.random_guess(4).reshape(solver.layout["N"], -1)
    lay = solver.layout
    q, v = (guess[:, next(b["offset"] for b in lay["node"] if b["name"] == n)] for n in ("q", "v"))
    assert np.all(np.isfinite(guess))
    dt = np.diff(np.r_[0.0, fractions])
    assert math.isclose(v[2], (q[2] - q[1]) / (h * dt[1]), rel_tol=1e-12)
    line = solver.initial_guess().reshape(lay["N"], -1)
    # the straight line's constant rate covers the whole duration h · intervals
    assert math.isclose(line[0, lay["node"][1]["offset"]] * h * (HOP_NODES - 1),
                        line[-1, 0] - line[0, 0], rel_tol=1e-12, abs_tol=1e-15)


@pytest.mark.slow
@pytest.mark.compile
def test_build_records_the_scheme_and_rebuilds_for_another(tmp_path: Path) -> None:
    """build.json names the scheme; a build of the same model and folder with another scheme is
    not reused, with the same scheme it is."""
    model = parse_model(MASS)
    first = build(model, out=tmp_path, scheme="trapezoidal")
    assert json.loads((first.path / "build.json").read_text())["collocation"] == "trapezoidal"
    assert build(model, out=tmp_path, scheme="trapezoidal").reused
    second = build(model, out=tmp_path, scheme="radau3")
    assert not second.reused
    assert json.loads((second.path / "build.json").read_text())["collocation"] == "radau3"
    assert load(second.path).layout["N"] == 13


def test_compare_passes_the_scheme_through(tmp_path: Path) -> None:
    """``absgen compare --scheme hermite_simpson --nodes 8``: both formulations transcribed with
    15 points (8 mesh nodes, one midpoint per interval, counted here by hand), the scheme in
    summary.json's options."""
    from absgen.cli.main import main

    out = tmp_path / "r"
    result = CliRunner().invoke(main, ["compare", str(REPO / "examples" / "pendulum2.yaml"), "--out", str(out),
                                       "--skip-solve", "--nodes", "8", "--scheme", "hermite_simpson"])
    assert result.exit_code == 0, result.output
    data = json.loads((out / "summary.json").read_text())
    assert data["options"]["collocation"] == "hermite_simpson"
    assert data["sizes"]["absolute"]["N"] == data["sizes"]["relative"]["N"] == 15


@pytest.mark.compile
@pytest.mark.parametrize("name", ["hermite_simpson", "radau3"])
def test_c_initial_guess_equals_the_python_one(hop_builds: dict[str, Path], name: str) -> None:
    """NAME_initial_guess (C, called through the folder's cffi module) writes the same x as
    Solver.initial_guess for a scheme with interior points (rate over h · intervals)."""
    import sys

    folder = hop_builds[name]
    solver = load(folder)
    ext = next(m for m in list(sys.modules.values())
               if Path(getattr(m, "__file__", None) or "/").parent == folder.resolve()
               and Path(m.__file__).name.startswith(f"_{folder.name}_cffi"))
    prefix = folder.name
    handle = ext.ffi.gc(getattr(ext.lib, f"{prefix}_create")(), getattr(ext.lib, f"{prefix}_free"))
    x = np.full(solver.layout["n_x"], np.nan)
    assert getattr(ext.lib, f"{prefix}_initial_guess")(handle, ext.ffi.from_buffer("double[]", x)) == 0
    np.testing.assert_allclose(x, solver.initial_guess(), rtol=1e-15, atol=1e-15)


@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("name", NAMES)
def test_export_follows_each_schemes_polynomials(hop_builds: dict[str, Path], name: str) -> None:
    """``Result.samples`` (absgen export) of a solved hop (contacts, time scaling) at 1 kHz: at the
    points the solution's own values; between them the scheme's polynomials, fitted here with
    numpy through the stored values, not with the export's code: u and the forces
    through the control points (implicit Euler: the end value held; trapezoidal: numpy's straight
    line; Hermite–Simpson: numpy's quadratic through the interval's three points; Radau IIA:
    through its three collocation points, CasADi's Radau roots), q and v as the cubic Hermite
    interpolant of the mesh nodes' values and derivatives (the textbook basis h00 … h11;
    trapezoidal, Hermite–Simpson), numpy's cubic through Radau's four points, numpy's straight
    line (implicit Euler)."""
    model = load_model(REPO / "examples" / "hop2d.yaml")
    res = load(hop_builds[name]).solve(params={"distance": [0.05]}, options={"tol": 1e-10, "max_iter": 3000})
    assert res.success, res.status_name
    table = res.samples(1000.0, model=model)
    stride = 1 if name in ("implicit_euler", "trapezoidal") else 3 if name == "radau3" else 2
    t, ts = res.t, table.columns["t"]
    ends = t[::stride]
    k = np.searchsorted(ends, ts, side="right") - 1
    inside = (k < len(ends) - 1) & ~np.isclose(ts[:, None], t[None, :], rtol=0, atol=1e-12).any(axis=1)
    k = k[inside]
    tol = 1e-8  # the defects hold to Ipopt's tolerance (measured: q to 1e-12, v to 3e-10 for Radau)
    if name == "radau3":
        assert np.allclose(np.array(res.layout["collocation"]["tau"][1:]),
                           ca.collocation_points(3, "radau"), atol=1e-15)

    def control(values: np.ndarray) -> np.ndarray:
        """``values`` (N,) at the inside samples, through the scheme's control points."""
        if name == "implicit_euler":
            return values[(k + 1)]
        if name == "trapezoidal":
            return np.interp(ts[inside], t, values)
        first = 0 if name == "hermite_simpson" else 1
        out = np.empty(k.size)
        for interval in np.unique(k):
            rows = interval * stride + np.arange(first, stride + 1)
            fit = np.polyfit(t[rows], values[rows], 2)
            out[k == interval] = np.polyval(fit, ts[inside][k == interval])
        return out

    def state(x: np.ndarray, f: np.ndarray) -> np.ndarray:
        if name == "implicit_euler":
            return np.interp(ts[inside], t, x)
        if name == "radau3":
            out = np.empty(k.size)
            for interval in np.unique(k):
                rows = interval * stride + np.arange(stride + 1)
                fit = np.polyfit(t[rows], x[rows], 3)
                out[k == interval] = np.polyval(fit, ts[inside][k == interval])
            return out
        x0, x1, f0, f1 = x[::stride][k], x[::stride][k + 1], f[::stride][k], f[::stride][k + 1]
        h = ends[k + 1] - ends[k]
        r = (ts[inside] - ends[k]) / h
        return ((2 * r**3 - 3 * r**2 + 1) * x0 + (r**3 - 2 * r**2 + r) * h * f0
                + (-2 * r**3 + 3 * r**2) * x1 + (r**3 - r**2) * h * f1)

    scale = res.layout["force_scale"]
    u_names = next(b["names"] for b in res.layout["node"] if b["name"] == "u")
    for i, coordinate in enumerate(u_names):
        np.testing.assert_allclose(table.columns[f"u.{coordinate}"][inside], control(res["u"][:, i]),
                                   rtol=0, atol=1e-9)
    np.testing.assert_allclose(table.columns["force.foot.z"][inside], control(scale * res["f_n"][:, 0]),
                               rtol=0, atol=1e-9 * scale)
    curved = 0.0
    for i, coordinate in enumerate(res.layout["coordinates"]):
        q = table.columns[f"q.{coordinate}"][inside]
        np.testing.assert_allclose(q, state(res["q"][:, i], res["v"][:, i]), rtol=0, atol=tol)
        np.testing.assert_allclose(table.columns[f"v.{coordinate}"][inside],
                                   state(res["v"][:, i], res["a"][:, i]), rtol=0, atol=tol * 100)
        curved = max(curved, float(np.max(np.abs(q - np.interp(ts[inside], t, res["q"][:, i])))))
    assert (curved < tol) == (name == "implicit_euler"), curved  # not straight lines but for Euler
    # at the points (no rate): the solution itself; the foot's height is the contact block's row
    points = res.samples(model=model)
    assert np.array_equal(points.columns["t"], t)
    for i, coordinate in enumerate(u_names):
        assert np.array_equal(points.columns[f"u.{coordinate}"], res["u"][:, i])
    for i, coordinate in enumerate(res.layout["coordinates"]):
        assert np.array_equal(points.columns[f"q.{coordinate}"], res["q"][:, i])
        assert np.array_equal(points.columns[f"v.{coordinate}"], res["v"][:, i])
    rows = next(c["row_names"] for c in res.layout["constraints"] if c["name"] == "contact")
    height = res.constraint("contact")[:, rows.index("foot.height")]
    np.testing.assert_allclose(points.columns["position.foot.z"] - res.param("ground_height")[0],
                               height, rtol=0, atol=1e-12)
    np.testing.assert_allclose(points.columns["force.foot.z"], scale * res["f_n"][:, 0], rtol=1e-15)
