"""The physics audit (absgen.runtime.audit, Result.audit) and the compiled dynamics terms it runs on.

Oracles: CasADi's own Dynamics functions (the kernel, to 1e-12), CasADi's CVODES integrator (a
variable-order BDF/Adams code, not the audit's Dormand–Prince) on CasADi's forward dynamics for
every re-simulation compared here, and hand-made trajectories whose dynamics hold exactly by
construction (CVODES sampled at the nodes) or fail at one known interval.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import EXAMPLES

from absgen.runtime import audit as audit_module
from absgen.build.pipeline import build
from absgen.cli.main import main
from absgen.physics.dynamics import Dynamics, derive
from absgen.model import WORLD, Body, Contact, Joint, Model, State, Task, load_model
from absgen.runtime import Result, load

pytestmark = [pytest.mark.compile, pytest.mark.solve]

G0 = 9.81
CVODES = {"abstol": 1e-12, "reltol": 1e-12}


def leg3d() -> Model:
    """A fixed-base spatial leg (Hooke's hip on the world, revolute knee, 1 kg × 0.5 m rods) with
    a foot contact at the shank's tip: absolute coordinates have 3 joint-constraint rows."""
    def rod(name: str) -> Body:
        transverse, axial = (3 * 0.02 ** 2 + 0.5 ** 2) / 12, 0.5 * 0.02 ** 2
        return Body(name, 1.0, 0.5, (0.0, 0.0, -0.25), (transverse, transverse, axial))

    joints = (Joint("hip", "hooke", WORLD, "thigh", (0, 0, 0), (0, 0, 0), True, 25.0, None, dimension=3),
              Joint("knee", "revolute", "thigh", "shank", (0, 0, -0.5), (0, 0, 0), True, 25.0, None, dimension=3))
    # one given coordinate at each end: a block of zero rows would print an empty C initialiser
    start, end = State((0.3, None, None), (None,) * 3), State((None, None, 0.5), (None,) * 3)
    return Model("leg3d", 3, "absolute", G0, (rod("thigh"), rod("shank")), joints, Task(6, 0.05, start, end),
                 (Contact("foot", "shank", (0.0, 0.0, -0.5), 1.0),))


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Compiled solvers, each with its model's Dynamics: pendulum2 relative at N = 40 (the
    issue's case), the cart-pole absolute (one joint constraint) and the 3D leg absolute."""
    out = tmp_path_factory.mktemp("audit")
    cases = {"pendulum2": (load_model(EXAMPLES / "pendulum2.yaml"), "relative", 40),
             "cartpole": (load_model(EXAMPLES / "cartpole.yaml"), "absolute", None),
             "cartpole_relative": (load_model(EXAMPLES / "cartpole.yaml"), "relative", None),
             "leg3d": (leg3d(), "absolute", None)}
    made = {}
    for key, (model, formulation, nodes) in cases.items():
        path = build(model, formulation=formulation, out=out, nodes=nodes, name=f"{key}_audit").path
        made[key] = SimpleNamespace(path=path, solver=load(path), dyn=derive(model, formulation))
    return made


# --------------------------------------------------------------------------- dynamics terms


def casadi_terms(dyn: Dynamics, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
    """The same terms from CasADi: Dynamics.functions() and the Dynamics' own J_L, J_c, φ."""
    fs = dyn.functions()
    extra = ca.Function("extra", [dyn.q, dyn.v], [dyn.JL, dyn.Jc, ca.jtimes(dyn.Jc @ dyn.v, dyn.q, dyn.v), dyn.phi])
    JL, Jc, Jcdv, phi = (np.array(ca.densify(x).full()) for x in extra(q, v))
    T, V = (float(x) for x in fs["energy"](q, v))
    return {"M": np.array(fs["mass_matrix"](q).full()), "h": np.array(fs["bias"](q, v).full()).ravel(),
            "B": np.array(ca.densify(fs["actuation"](q)).full()).reshape(dyn.nq, dyn.nu), "JL": JL, "Jc": Jc,
            "Jc_dot_v": Jcdv.ravel(), "phi": phi.ravel(), "kinetic": T, "potential": V}


@pytest.mark.slow
@pytest.mark.parametrize("key", ["pendulum2", "cartpole", "leg3d"])
def test_dynamics_terms_equal_casadis_dynamics_at_random_states(folders: dict[str, Any], key: str) -> None:
    case = folders[key]
    rng = np.random.default_rng(3)
    nq = case.dyn.nq
    for _ in range(5):
        q, v = rng.normal(0, 1, nq), rng.normal(0, 2, nq)
        got, want = case.solver.dynamics_terms(q, v), casadi_terms(case.dyn, q, v)
        assert set(got) == set(want)
        for name, value in want.items():
            assert np.shape(got[name]) == np.shape(value), name
            assert np.allclose(got[name], value, rtol=1e-12, atol=1e-12), name
    # rows of states give a leading axis
    q, v = rng.normal(0, 1, (3, nq)), rng.normal(0, 1, (3, nq))
    stacked = case.solver.dynamics_terms(q, v)
    assert stacked["M"].shape == (3, nq, nq) and stacked["kinetic"].shape == (3,)
    assert np.allclose(stacked["M"][2], case.solver.dynamics_terms(q[2], v[2])["M"], rtol=0, atol=0)


@pytest.mark.parametrize("key", ["cartpole", "leg3d"])
def test_audit_forward_dynamics_is_casadis_index_reduced_kkt_solve(folders: dict[str, Any], key: str) -> None:
    """The audit's q̈ from the compiled terms equals Dynamics.functions()['forward'] (KKT, φ̈ = 0)."""
    case = folders[key]
    rng = np.random.default_rng(5)
    forward = case.dyn.functions()["forward"]
    nl = len(case.solver.layout["contacts"]) * case.solver.layout["dimension"]
    for _ in range(5):
        q, v, u = rng.normal(0, 1, case.dyn.nq), rng.normal(0, 1, case.dyn.nq), rng.normal(0, 3, case.dyn.nu)
        a = audit_module._acceleration(case.solver.dynamics_terms(q, v), u, np.zeros(nl))
        assert np.allclose(a, np.array(forward(q, v, u).full()).ravel(), rtol=1e-10, atol=1e-10)


def test_dynamics_terms_refuse_bad_input(folders: dict[str, Any]) -> None:
    solver = folders["pendulum2"].solver
    with pytest.raises(ValueError, match="expected shape"):
        solver.dynamics_terms(np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        solver.dynamics_terms([0.0, math.nan], [0.0, 0.0])
    with pytest.raises(ValueError, match="shape of q"):
        solver.dynamics_terms(np.zeros((2, 2)), np.zeros((3, 2)))


# -------------------------------------------------------------------------- an independent re-simulation


def cvodes_interval(dyn: Dynamics, q0: np.ndarray, v0: np.ndarray, u: np.ndarray, lam: np.ndarray,
                    duration: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(q, v) after ``duration`` with u, λ constant, and the work of u and λ, by CVODES on the
    Dynamics' own expressions: M⁻¹(B u + J_Lᵀ λ − C q̇ − G), or its KKT solve with J_c."""
    rhs = dyn.B @ dyn.u + dyn.JL.T @ dyn.lam - dyn.Cv - dyn.G
    if dyn.nc:
        K = ca.vertcat(ca.horzcat(dyn.M, dyn.Jc.T), ca.horzcat(dyn.Jc, ca.SX(dyn.nc, dyn.nc)))
        acc = ca.solve(K, ca.vertcat(rhs, -ca.jtimes(dyn.Jc @ dyn.v, dyn.q, dyn.v)))[:dyn.nq]
    else:
        acc = ca.solve(dyn.M, rhs)
    acc = ca.Function("acc", [dyn.q, dyn.v, dyn.u, dyn.lam], [acc])
    us, ls = ca.SX.sym("u", dyn.nu), ca.SX.sym("l", dyn.lam.numel())
    x, p = ca.SX.sym("x", 2 * dyn.nq), ca.vertcat(us, ls)
    qx, vx = x[:dyn.nq], x[dyn.nq:]
    power = ca.Function("power", [dyn.q, dyn.v, dyn.u, dyn.lam],
                        [ca.dot(dyn.u, dyn.B.T @ dyn.v) + ca.dot(dyn.lam, dyn.JL @ dyn.v)])
    ode = {"x": x, "p": p, "ode": ca.vertcat(vx, acc(qx, vx, us, ls)), "quad": power(qx, vx, us, ls)}
    F = ca.integrator("F", "cvodes", ode, 0.0, float(duration), CVODES)
    out = F(x0=np.concatenate([q0, v0]), p=np.concatenate([u, lam]))
    xf = np.array(out["xf"].full()).ravel()
    return xf[:dyn.nq], xf[dyn.nq:], float(out["qf"])


def energy(dyn: Dynamics, q: np.ndarray, v: np.ndarray) -> float:
    T, V = dyn.functions()["energy"](q, v)
    return float(T) + float(V)


@pytest.fixture(scope="module")
def pendulum_solved(folders: dict[str, Any]) -> Any:
    res = folders["pendulum2"].solver.solve()
    assert res.success
    return res


def test_pendulum2_at_40_nodes_fails_with_the_energy_error_an_independent_simulation_finds(
        folders: dict[str, Any], pendulum_solved: Any) -> None:
    """The issue's observation: the optimised swing gains energy from nowhere in one interval."""
    dyn, res = folders["pendulum2"].dyn, pendulum_solved
    report = res.audit()
    assert not report.passed and "audit FAIL" in res.summary()
    h = res.param("h")[0]
    q, v, u = res["q"], res["v"], res["u"]
    oracle = np.array([energy(dyn, q[i + 1], v[i + 1]) - energy(dyn, q[i], v[i])
                       - cvodes_interval(dyn, q[i], v[i], u[i + 1], np.zeros(0), h)[2]
                       for i in range(len(q) - 1)])
    worst = int(np.argmax(np.abs(oracle)))
    assert abs(oracle[worst]) > 5.0, "the swing gains several joules from nowhere in one interval"
    assert int(np.argmax(np.abs(report.energy_error))) == worst
    assert abs(report.energy_error[worst] - oracle[worst]) <= 0.1 * abs(oracle[worst])
    assert np.allclose(report.energy_error, oracle, rtol=1e-5, atol=1e-6)
    q_end, v_end, _ = cvodes_interval(dyn, q[worst], v[worst], u[worst + 1], np.zeros(0), h)
    assert report.position_error[worst] == pytest.approx(np.max(np.abs(q_end - q[worst + 1])), rel=1e-5)
    assert report.velocity_error[worst] == pytest.approx(np.max(np.abs(v_end - v[worst + 1])), rel=1e-5)
    assert np.all(np.abs(report.simulation_residual) <= 1e-6 * report.energy_scale)
    assert f"nodes {worst}->{worst + 1}" in report.summary()


# -------------------------------------------------------------------------- hand-made trajectories


def hand_made(solver: Any, dyn: Dynamics, controls: np.ndarray, q0: np.ndarray, v0: np.ndarray,
              forces: np.ndarray | None = None, blocks: dict[str, np.ndarray] | None = None) -> Result:
    """A Result of ``solver`` whose nodes sample the true motion under ``controls`` (N × nu,
    row k acting over (k − 1, k], implicit Euler's rule) and contact ``forces`` (N × nl), found
    by CVODES interval by interval; extra node ``blocks`` are written as given."""
    lay = solver.layout
    N, h = lay["N"], float(solver.default_params()["h"][0])
    nl = dyn.lam.numel()
    forces = np.zeros((N, nl)) if forces is None else forces
    q, v = [np.asarray(q0, float)], [np.asarray(v0, float)]
    for k in range(1, N):
        qk, vk, _ = cvodes_interval(dyn, q[-1], v[-1], controls[k], forces[k], h)
        q.append(qk)
        v.append(vk)
    nodes = np.zeros((N, lay["nz"]))
    for name, value in {"q": np.array(q), "v": np.array(v), "u": controls, **(blocks or {})}.items():
        block = next(b for b in lay["node"] if b["name"] == name)
        nodes[:, block["offset"]:block["offset"] + block["size"]] = value
    zeros_g, zeros_x = np.zeros(lay["n_g"]), np.zeros(lay["n_x"])
    return Result(layout=lay, x=nodes.ravel(), g=zeros_g, lam_g=zeros_g, lam_x=zeros_x,
                  params=solver.param_vector(), status=0, status_name="Hand_Made", iterations=0,
                  objective=0.0, constr_viol=0.0, dual_inf=0.0, solve_time=0.0, eval_time=0.0, solver=solver)


def swing_controls(N: int, h: float) -> np.ndarray:
    t = h * np.arange(N)
    return np.column_stack([4.0 * np.sin(3.0 * t), 2.0 * np.cos(5.0 * t)])


def test_a_trajectory_that_satisfies_the_dynamics_passes(folders: dict[str, Any]) -> None:
    case = folders["pendulum2"]
    N, h = case.solver.layout["N"], float(case.solver.default_params()["h"][0])
    res = hand_made(case.solver, case.dyn, swing_controls(N, h), np.array([0.2, -0.1]), np.array([1.0, 0.0]))
    report = res.audit()
    assert report.passed, report.summary()
    assert np.max(report.position_error) < 1e-7 and np.max(report.velocity_error) < 1e-6
    assert np.max(np.abs(report.energy_error)) < 1e-6 * report.energy_scale
    assert abs(report.total_energy_error) < 1e-6 * report.energy_scale
    assert "audit PASS" in res.summary()


def test_an_error_at_one_interval_fails_there_and_is_named(folders: dict[str, Any]) -> None:
    """The torque of node 17 changed after the motion was made: only interval 16 → 17, whose
    force it is under implicit Euler, breaks the dynamics."""
    case = folders["pendulum2"]
    N, h = case.solver.layout["N"], float(case.solver.default_params()["h"][0])
    controls = swing_controls(N, h)
    res = hand_made(case.solver, case.dyn, controls, np.array([0.2, -0.1]), np.array([1.0, 0.0]))
    u = next(b for b in res.layout["node"] if b["name"] == "u")
    res.x[17 * res.layout["nz"] + u["offset"]] += 3.0
    report = res.audit()
    assert not report.passed
    assert list(report.failing) == [16] and report.worst(1) == [16]
    assert report.position_error[16] > 1e-3
    # the same step, re-simulated independently, moves the end state by what the audit reports
    q, v = res["q"], res["v"]
    q_end, _, work = cvodes_interval(case.dyn, q[16], v[16], res["u"][17], np.zeros(0), h)
    assert report.position_error[16] == pytest.approx(np.max(np.abs(q_end - q[17])), rel=1e-6)
    assert report.work_actuators[16] == pytest.approx(work, rel=1e-6)
    assert "nodes 16->17" in report.summary() and "1/39 intervals fail" in report.summary()
    assert "audit FAIL" in res.summary()


def test_a_spatial_absolute_leg_with_contact_forces_passes_and_keeps_phi_zero(folders: dict[str, Any]) -> None:
    """Constant foot forces on a 3D leg in absolute coordinates (3 constraint rows): the exact
    motion passes, the contact work is CVODES's, and φ stays 0 along the re-simulation."""
    case = folders["leg3d"]
    lay, dyn = case.solver.layout, case.dyn
    N, h = lay["N"], float(case.solver.default_params()["h"][0])
    joints0 = np.array([0.3, -0.2, 0.5])
    q0, v0 = case.solver.q_of_joints(joints0, np.array([0.5, 1.0, -1.0]))
    t = h * np.arange(N)
    controls = np.column_stack([3.0 + np.sin(9 * t), -2.0 * np.cos(7 * t), 1.0 + t])
    weight = lay["force_scale"]
    fn = np.full((N, 1), 0.4)                                       # body weights, normal
    friction = np.zeros((N, 1, len(lay["friction_basis"]["blocks"])))
    friction[:, 0, 0] = 0.1                                         # along the first direction, +x
    forces = np.tile([0.1 * weight, 0.0, 0.4 * weight], (N, 1))
    blocks = {"f_n": fn, **{b: friction[:, :, j] for j, b in enumerate(lay["friction_basis"]["blocks"])}}
    res = hand_made(case.solver, dyn, controls, q0, v0, forces, blocks)
    assert np.allclose(audit_module.contact_forces(res), forces, rtol=1e-14, atol=1e-12)
    report = res.audit()
    assert report.passed, report.summary()
    assert np.max(report.position_error) < 1e-7
    assert np.max(report.constraint_drift) < 1e-9 and np.max(report.start_constraint_rate) < 1e-9
    works = [cvodes_interval(dyn, res["q"][i], res["v"][i], controls[i + 1], forces[i + 1], h)[2] for i in range(N - 1)]
    contact = np.array(works) - report.work_actuators
    assert np.allclose(report.work_contacts, contact, rtol=1e-6, atol=1e-9)
    assert np.max(np.abs(report.work_contacts)) > 1e-3, "the foot forces do work"


def test_cartpole_absolute_re_simulation_keeps_its_joint_constraint(folders: dict[str, Any]) -> None:
    """The solved cart-pole in absolute coordinates (the cart's world angle held to 0 by φ): φ
    checked independently (CasADi's φ) at every re-simulated end state, and the re-simulation's
    own energy balance holds, so the constraint torque did no work."""
    case = folders["cartpole"]
    res = case.solver.solve()
    assert res.success
    report = res.audit()
    phi = ca.Function("phi", [case.dyn.q], [case.dyn.phi])
    assert max(abs(float(phi(q))) for q in report.q_end) < 1e-9
    assert np.max(report.constraint_drift) < 1e-9
    assert np.all(np.abs(report.simulation_residual) <= 1e-7 * report.energy_scale)
    assert report.start_constraint_rate.shape == (res.layout["N"] - 1,)
    assert np.isfinite(report.position_error).all() and report.resolved.all()
    # the same motion in relative coordinates (no constraint, no KKT) audits the same, in joint space
    relative = folders["cartpole_relative"].solver
    same = relative.solve(guess=relative.guess_from(res)).audit()
    assert np.allclose(same.joint_position_error, report.joint_position_error, rtol=1e-4, atol=1e-7)
    assert np.allclose(same.energy_error, report.energy_error, rtol=1e-4, atol=1e-7)


# ------------------------------------------------------------------------------- surfaces


def test_a_loaded_result_audits_once_attached_to_its_solver(folders: dict[str, Any], pendulum_solved: Any,
                                                          tmp_path: Path) -> None:
    pendulum_solved.save(tmp_path / "r.npz")
    loaded = Result.load(tmp_path / "r.npz")
    assert "audit not run" in loaded.summary()
    with pytest.raises(ValueError, match="no solver"):
        loaded.audit()
    loaded.attach(folders["pendulum2"].solver)
    again = loaded.audit()
    assert np.array_equal(again.energy_error, pendulum_solved.audit().energy_error)
    assert loaded.last_audit is again


def test_the_scheme_comes_from_the_layout(folders: dict[str, Any], pendulum_solved: Any) -> None:
    assert audit_module.scheme_of({}) == "implicit_euler"
    assert audit_module.scheme_of({"collocation": {"scheme": "trapezoidal"}}) == "trapezoidal"
    other = Result(**{**pendulum_solved.__dict__, "layout": {**pendulum_solved.layout,
                                                             "collocation": {"scheme": "radau_9"}}})
    with pytest.raises(ValueError, match="radau_9.*known: implicit_euler, trapezoidal"):
        audit_module.audit(other)
    with pytest.raises(ValueError, match="position_tolerance"):
        pendulum_solved.audit(position_tolerance=-1.0)


def test_trapezoidal_inputs_are_linear_and_implicit_euler_takes_the_end_node() -> None:
    u = np.array([[0.0, 1.0], [2.0, 3.0]])
    lam = np.zeros((2, 0))
    euler = audit_module.implicit_euler_inputs(u, lam, 0)
    trapezoid = audit_module.trapezoidal_inputs(u, lam, 0)
    assert np.array_equal(euler.u(0.0), [2.0, 3.0]) and np.array_equal(euler.u(1.0), [2.0, 3.0])
    assert np.array_equal(trapezoid.u(0.25), [0.5, 1.5])


def test_dormand_prince_reaches_its_tolerance_on_a_known_solution() -> None:
    """y'' = −y from (1, 0): cos and −sin at t = 3."""
    y, steps = audit_module.dormand_prince(lambda t, y: np.array([y[1], -y[0]]), np.array([1.0, 0.0]),
                                           3.0, 1e-10, 10000)
    assert np.allclose(y, [math.cos(3.0), -math.sin(3.0)], atol=1e-8) and steps < 1000
    assert audit_module.dormand_prince(lambda t, y: np.array([y[1], -y[0]]), np.array([1.0, 0.0]),
                                       3.0, 1e-10, 3)[0] is None


def test_solve_prints_the_audit_and_no_audit_skips_it(folders: dict[str, Any]) -> None:
    folder = str(folders["pendulum2"].path)
    shown = CliRunner().invoke(main, ["solve", folder, "-q"], catch_exceptions=False)
    assert shown.exit_code == 0
    lines = [line for line in shown.output.splitlines() if "audit of pendulum2_audit: FAIL" in line]
    assert len(lines) == 1 and "intervals fail" in lines[0]
    assert "worst position error" in shown.output and "worst energy error" in shown.output
    skipped = CliRunner().invoke(main, ["solve", folder, "-q", "--no-audit"], catch_exceptions=False)
    assert skipped.exit_code == 0 and "audit of" not in skipped.output


@pytest.mark.slow
def test_c_dynamics_terms_from_a_c_program_equal_python(folders: dict[str, Any], tmp_path: Path) -> None:
    """tests/c/check_dynamics_terms.c, compiled with -std=c99 -Wall -Wextra -Werror -pedantic
    against the 3D leg's folder: the C API's argument order and column-major matrices are the
    ones Solver.dynamics_terms reads, and NULL outputs are allowed."""
    from test_capi import CC, HERE, compile_c_program

    if CC is None:
        pytest.skip("no C compiler")
    case = folders["leg3d"]
    exe = compile_c_program(HERE / "c" / "check_dynamics_terms.c", case.path, tmp_path / "terms")
    rng = np.random.default_rng(11)
    q, v = rng.normal(0, 1, case.dyn.nq), rng.normal(0, 1, case.dyn.nq)
    proc = subprocess.run([str(exe), *(repr(float(x)) for x in np.concatenate([q, v]))],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    printed = {line.split()[0]: np.array(line.split()[1:], dtype=float) for line in proc.stdout.splitlines()}
    want = case.solver.dynamics_terms(q, v)
    for name in ("M", "B", "JL", "Jc"):
        assert np.array_equal(printed[name], want[name].T.ravel()), name  # column by column
    for name in ("h", "Jc_dot_v", "phi"):
        assert np.array_equal(printed[name], want[name]), name
    assert np.array_equal(printed["energy"], [want["kinetic"], want["potential"]])


def test_a_generated_folder_audits_without_casadi_or_absgen(folders: dict[str, Any]) -> None:
    """The folder's own runtime copy and its audit module: a process where importing casadi
    or absgen fails solves and audits, with the numbers of the in-process audit."""
    path = folders["pendulum2"].path
    script = (
        "import sys, json\n"
        "sys.modules['casadi'] = None; sys.modules['absgen'] = None; sys.modules['scipy'] = None\n"
        f"sys.path.insert(0, {str(path.parent)!r})\n"
        f"import {path.name} as pkg\n"
        "res = pkg.solver().solve()\n"
        "report = res.audit()\n"
        "print(json.dumps({'module': type(report).__module__, 'passed': report.passed,\n"
        "                  'energy': report.energy_error.tolist(), 'summary': res.summary()}))\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.splitlines()[-1])
    assert out["module"] == f"{path.name}._absgen_runtime.audit" and out["passed"] is False
    here = folders["pendulum2"].solver.solve().audit()
    assert np.allclose(out["energy"], here.energy_error, rtol=1e-6, atol=1e-9)
    assert "audit FAIL" in out["summary"]


def test_starting_rates_off_the_constraints_are_projected_by_an_ideal_impulse(folders: dict[str, Any]) -> None:
    """q̇ with J_c q̇ ≠ 0 becomes the M-nearest q̇ with J_c q̇ = 0: what it loses is M⁻¹J_cᵀ·impulse,
    so it keeps every M-weighted component along the constraint manifold and loses kinetic energy."""
    case = folders["leg3d"]
    rng = np.random.default_rng(8)
    q = case.solver.q_of_joints(np.array([0.4, 0.1, -0.6]))
    v = rng.normal(0, 1, case.dyn.nq)
    projected, rate = audit_module._project_rates(case.solver, q, v)
    terms = case.solver.dynamics_terms(q, v)
    assert rate == pytest.approx(np.max(np.abs(terms["Jc"] @ v)), rel=1e-12) and rate > 0.1
    assert np.max(np.abs(terms["Jc"] @ projected)) < 1e-12
    null = np.linalg.svd(terms["Jc"])[2][terms["Jc"].shape[0]:].T          # basis of J_c w = 0
    assert np.max(np.abs(null.T @ terms["M"] @ (v - projected))) < 1e-12
    assert projected @ terms["M"] @ projected < v @ terms["M"] @ v


def test_terms_and_contact_forces_reproduce_the_nlps_dynamics_rows(folders: dict[str, Any]) -> None:
    """At a random x the compiled NLP's own ``dynamics`` rows (collocation kernels, another code
    path) equal M a + h − B u − J_Lᵀ λ − J_cᵀ T_c from the dynamics terms and the audit's λ."""
    case = folders["leg3d"]
    solver, lay = case.solver, case.solver.layout
    x = np.random.default_rng(4).uniform(-1, 1, lay["n_x"])
    _, g = solver.evaluate(x)
    res = Result(layout=lay, x=x, g=g, lam_g=np.zeros(lay["n_g"]), lam_x=np.zeros(lay["n_x"]),
                 params=solver.param_vector(), status=0, status_name="Random", iterations=0, objective=0.0,
                 constr_viol=0.0, dual_inf=0.0, solve_time=0.0, eval_time=0.0, solver=solver)
    lam = audit_module.contact_forces(res)
    block = next(c for c in lay["constraints"] if c["name"] == "dynamics")
    assert (block["first"], block["count"]) == (1, lay["N"] - 1)  # backward Euler: none at node 0
    for i, k in enumerate(range(block["first"], lay["N"])):
        t = solver.dynamics_terms(res["q"][k], res["v"][k])
        mine = t["M"] @ res["a"][k] + t["h"] - t["B"] @ res["u"][k] - t["JL"].T @ lam[k] - t["Jc"].T @ res["Tc"][k]
        assert np.allclose(mine, res.constraint("dynamics")[i], rtol=1e-12, atol=1e-11)


def test_an_interval_that_cannot_be_re_simulated_fails_and_is_named(folders: dict[str, Any]) -> None:
    """A non-finite state (a failed solve's last iterate) leaves the intervals next to it
    unresolved: they fail, the others are still judged."""
    case = folders["pendulum2"]
    N, h = case.solver.layout["N"], float(case.solver.default_params()["h"][0])
    res = hand_made(case.solver, case.dyn, swing_controls(N, h), np.array([0.2, -0.1]), np.array([1.0, 0.0]))
    q = next(b for b in res.layout["node"] if b["name"] == "q")
    res.x[5 * res.layout["nz"] + q["offset"]] = math.nan
    report = res.audit()
    assert list(np.flatnonzero(~report.resolved)) == [4, 5]
    assert list(report.failing) == [4, 5] and report.worst(2) == [4, 5]
    assert "2 interval(s) could not be re-simulated, first nodes 4->5" in report.summary()
    assert np.max(report.position_error[report.resolved]) < 1e-7


def test_an_interval_the_integrator_gives_up_on_fails_and_is_named(folders: dict[str, Any], pendulum_solved: Any,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """When Dormand–Prince reaches its step limit (it returns no state: on the quadruped sprint's
    absolute optimum, whose tail rolls to its Euler singularity, this once raised a TypeError
    out of ``Result.audit``), the interval is unresolved and fails, like a non-finite state."""
    runtime = sys.modules[type(pendulum_solved).__module__]  # the folder's runtime copy
    monkeypatch.setattr(runtime._audit_module(), "MAX_STEPS", 1)
    report = pendulum_solved.audit()
    assert not report.resolved.any() and not report.passed
    assert f"{report.resolved.size} interval(s) could not be re-simulated" in report.summary()


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_multi_point_schemes_are_audited_through_their_layout_table(tmp_path: Path) -> None:
    """Hermite–Simpson and Radau results audit every point-to-point interval under the layout's
    own control interpolation (Lagrange through the interval's points); on pendulum2 (relative,
    20 mesh nodes) their worst re-simulation errors are over 10 times below implicit Euler's,
    as fourth- and fifth-order schemes should be against a first-order one."""
    model = load_model(EXAMPLES / "pendulum2.yaml")
    worst = {}
    for scheme in ("implicit_euler", "hermite_simpson", "radau3"):
        folder = build(model, formulation="relative", out=tmp_path, name=f"p2_{scheme}", nodes=20, scheme=scheme).path
        res = load(folder).solve()
        assert res.success
        report = res.audit()
        assert report.position_error.shape == (res.layout["N"] - 1,)
        worst[scheme] = float(report.position_error.max())
    assert worst["hermite_simpson"] < 0.1 * worst["implicit_euler"]
    assert worst["radau3"] < 0.1 * worst["implicit_euler"]


@pytest.mark.compile
@pytest.mark.solve
def test_export_of_the_spatial_leg_reads_its_model_as_its_compiled_solver_does(folders, tmp_path: Path) -> None:
    """``Result.samples`` (absgen export) of the 3D leg in absolute coordinates (nonlinear joint
    maps, joint constraints): joint angles and rates from the model's own expressions
    (absgen.physics.evaluate, for a result loaded without its solver) equal the compiled C
    maps at every sample; the foot's world z is the compiled contact row's height at every
    point; the force's world z is f_n in newtons; x, y, z columns in 3D."""
    case = folders["leg3d"]
    res = case.solver.solve()
    path = tmp_path / "leg.npz"
    res.save(path)
    loaded = Result.load(path)
    compiled, from_model = res.samples(120.0, model=leg3d()), loaded.samples(120.0, model=leg3d())
    assert list(compiled.columns) == list(from_model.columns)
    names = [n for n in compiled.columns if n.startswith("joint")]
    assert len(names) == 2 * res.layout["nj"]
    for name in names:
        np.testing.assert_allclose(from_model.columns[name], compiled.columns[name], rtol=0, atol=1e-12)
    assert [n for n in compiled.columns if n.startswith(("force.", "position."))] == [
        "force.foot.x", "force.foot.y", "force.foot.z", "position.foot.x", "position.foot.y", "position.foot.z"]
    points = loaded.samples(model=leg3d())
    rows = next(c["row_names"] for c in res.layout["constraints"] if c["name"] == "contact")
    height = res.constraint("contact")[:, rows.index("foot.height")]
    np.testing.assert_allclose(points.columns["position.foot.z"] - res.param("ground_height")[0], height,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(points.columns["force.foot.z"], res.layout["force_scale"] * res["f_n"][:, 0],
                               rtol=1e-15)
    with pytest.raises(ValueError, match="give the model file the result was built from"):
        loaded.samples(model=dataclasses.replace(leg3d(), gravity=1.0))
