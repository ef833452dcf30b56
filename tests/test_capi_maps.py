"""The compiled joint-space maps: NAME_q_of_joints, NAME_joints_of_q, NAME_joint_jacobian.

Checked on a fixed-base chain and on the floating-base monoped, in both formulations: the two
maps invert each other at random points (rates too), the Jacobian kernel equals central finite
differences of q_of_joints, the C functions (called raw through cffi) equal CasADi's own
evaluation of the kernels they were generated from, and the Python Solver methods equal the C.
Then what uses them: Result.joint_angles of a solved and of a loaded result, and guess_from.
"""

from __future__ import annotations

import sys
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

import numpy as np
import pytest
from conftest import chain

from absgen.build.pipeline import BuildReport, build
from absgen.nlp.kernels import joint_map_functions
from absgen.model import load_model
from absgen.nlp.transcription import transcribe
from absgen.runtime import Result, Solver, load

REPO = Path(__file__).resolve().parents[1]
MONOPED = REPO / "examples" / "monoped2d.yaml"

pytestmark = pytest.mark.compile


@pytest.fixture(scope="module")
def monoped(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The floating-base monoped, 5 nodes, both formulations."""
    out = tmp_path_factory.mktemp("monoped_maps")
    return {f: build(MONOPED, formulation=f, out=out / f, nodes=5).path for f in ("absolute", "relative")}


@pytest.fixture(scope="module", params=["chain_absolute", "chain_relative", "monoped_absolute", "monoped_relative"])
def case(request: pytest.FixtureRequest, built: Callable[..., BuildReport]) -> tuple[Solver, Any, Path]:
    """(solver, CasADi maps of the same model and formulation, folder)."""
    model_name, formulation = request.param.split("_")
    if model_name == "chain":
        folder, model = built(3, formulation).path, chain(3)
    else:
        folder, model = request.getfixturevalue("monoped")[formulation], load_model(MONOPED)
    return load(folder), joint_map_functions(transcribe(model, formulation)), folder


def raw_library(folder: Path) -> ModuleType:
    """The cffi extension module of a loaded folder."""
    for module in list(sys.modules.values()):
        file = getattr(module, "__file__", None) or ""
        if file and Path(file).parent == folder.resolve() and Path(file).name.startswith(f"_{folder.name}_cffi"):
            return module
    raise LookupError(f"the cffi module of {folder} is not loaded")


def random_joints(solver: Solver, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-2.0, 2.0, solver.layout["nj"])


@pytest.mark.slow
def test_maps_invert_each_other(case: tuple[Solver, Any]) -> None:
    solver = case[0]
    rng = np.random.default_rng(1)
    joints, rates = rng.uniform(-2, 2, (6, solver.layout["nj"])), rng.uniform(-5, 5, (6, solver.layout["nj"]))
    q, v = solver.q_of_joints(joints, rates)
    assert q.shape == v.shape == (6, solver.layout["nq"])
    back, back_rates = solver.joints_of_q(q, v)
    np.testing.assert_allclose(back, joints, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back_rates, rates, rtol=0, atol=1e-12)
    # and the other way round, from random q
    q2 = rng.uniform(-2, 2, (6, solver.layout["nq"]))
    np.testing.assert_allclose(solver.q_of_joints(solver.joints_of_q(q2)), q2, rtol=0, atol=1e-12)


def test_jacobian_kernel_is_the_finite_difference_of_q_of_joints(case: tuple[Solver, Any]) -> None:
    solver = case[0]
    rng = np.random.default_rng(2)
    nj, step = solver.layout["nj"], 1e-6
    for _ in range(3):
        joints = random_joints(solver, rng)
        J = solver.joint_jacobian(joints)
        fd = np.column_stack([(solver.q_of_joints(joints + step * e) - solver.q_of_joints(joints - step * e))
                              / (2 * step) for e in np.eye(nj)])
        np.testing.assert_allclose(J, fd, rtol=0, atol=1e-8)
        rates = rng.uniform(-3, 3, nj)
        np.testing.assert_allclose(solver.q_of_joints(joints, rates)[1], J @ rates, rtol=0, atol=1e-12)


def test_c_maps_equal_casadi_and_python(case: tuple[Solver, Any]) -> None:
    """Raw C calls (NULL rates too) against CasADi's evaluation of the generating kernels."""
    solver, maps, folder = case
    ext = raw_library(folder)
    ffi, lib, name = ext.ffi, ext.lib, solver.name
    handle = ffi.gc(getattr(lib, f"{name}_create")(), getattr(lib, f"{name}_free"))
    nq, nj = solver.layout["nq"], solver.layout["nj"]
    rng = np.random.default_rng(3)

    def buf(a: np.ndarray) -> Any:
        return ffi.from_buffer("double[]", a)

    for _ in range(4):
        joints, rates = random_joints(solver, rng), rng.uniform(-4, 4, nj)
        q, v = np.full(nq, np.nan), np.full(nq, np.nan)
        assert getattr(lib, f"{name}_q_of_joints")(handle, buf(joints), buf(rates), buf(q), buf(v)) == 0
        q_ref, v_ref = (np.array(a).ravel() for a in maps["q_of_joints"](joints, rates))
        np.testing.assert_allclose(q, q_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-12)
        q_only = np.full(nq, np.nan)
        assert getattr(lib, f"{name}_q_of_joints")(handle, buf(joints), ffi.NULL, buf(q_only), ffi.NULL) == 0
        np.testing.assert_allclose(q_only, q_ref, rtol=0, atol=1e-12)

        j_out, r_out = np.full(nj, np.nan), np.full(nj, np.nan)
        assert getattr(lib, f"{name}_joints_of_q")(handle, buf(q), buf(v), buf(j_out), buf(r_out)) == 0
        j_ref, r_ref = (np.array(a).ravel() for a in maps["joints_of_q"](q, v))
        np.testing.assert_allclose(j_out, j_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r_out, r_ref, rtol=0, atol=1e-12)

        jac = np.full(nq * nj, np.nan)
        assert getattr(lib, f"{name}_joint_jacobian")(handle, buf(joints), buf(jac)) == 0
        J_ref = np.array(maps["joint_jacobian"](joints))
        np.testing.assert_allclose(jac.reshape(nj, nq).T, J_ref, rtol=0, atol=1e-12)  # column-major

        py_q, py_v = solver.q_of_joints(joints, rates)
        np.testing.assert_allclose(py_q, q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(py_v, v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(solver.joint_jacobian(joints), J_ref, rtol=0, atol=1e-12)


def test_maps_refuse_bad_shapes_and_numbers(case: tuple[Solver, Any]) -> None:
    solver = case[0]
    nj = solver.layout["nj"]
    with pytest.raises(ValueError, match=rf"joints: expected shape \(rows, {nj}\)"):
        solver.q_of_joints(np.zeros(nj + 1))
    with pytest.raises(ValueError, match="joints"):
        solver.q_of_joints(np.full(nj, np.nan))
    with pytest.raises(ValueError, match="joint_rates: expected the shape"):
        solver.q_of_joints(np.zeros((2, nj)), np.zeros((3, nj)))


# ------------------------------------------------------------------ what uses the maps


@pytest.mark.solve
def test_joint_angles_of_solved_and_loaded_results(monoped: dict[str, Path], tmp_path: Path) -> None:
    """A solved result maps through its solver; a loaded absolute one needs its solver given
    (clear error otherwise, and for the wrong solver); a relative one's joints are its q."""
    absolute, relative = load(monoped["absolute"]), load(monoped["relative"])
    res = absolute.solve(options={"max_iter": 3})
    joints = res.joint_angles
    np.testing.assert_allclose(absolute.q_of_joints(joints), res["q"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.joint_rates, absolute.joints_of_q(res["q"], res["v"])[1], rtol=0, atol=0)
    path = tmp_path / "r.npz"
    res.save(path)
    bare = Result.load(path)
    with pytest.raises(ValueError, match=r"no solver to map q to joint coordinates.*Result.load\(path, solver="):
        _ = bare.joint_angles
    with pytest.raises(ValueError, match="attach that problem's solver"):
        Result.load(path, solver=relative)
    np.testing.assert_array_equal(Result.load(path, solver=absolute).joint_angles, joints)
    rel = relative.solve(options={"max_iter": 3})
    rel.save(path)
    np.testing.assert_array_equal(Result.load(path).joint_angles, rel["q"])


@pytest.mark.solve
def test_guess_from_a_loaded_result_needs_its_solver(monoped: dict[str, Path], tmp_path: Path) -> None:
    absolute, relative = load(monoped["absolute"]), load(monoped["relative"])
    res = absolute.solve(options={"max_iter": 3})
    path = tmp_path / "r.npz"
    res.save(path)
    with pytest.raises(ValueError, match="guess_from: this result has no solver"):
        relative.guess_from(Result.load(path))
    start = relative.guess_from(Result.load(path, solver=absolute))
    assert start.x.tolist() == relative.guess_from(res).x.tolist()
    nodes = start.x.reshape(relative.layout["N"], -1)
    q = nodes[:, :relative.layout["nq"]]
    np.testing.assert_allclose(q, res.joint_angles, rtol=0, atol=1e-12)  # relative q are the joints
    # a Start carries its solver, so it carries over again: back to absolute, the same q
    again = absolute.guess_from(start)
    np.testing.assert_allclose(again.x.reshape(absolute.layout["N"], -1)[:, :absolute.layout["nq"]],
                               res["q"], rtol=0, atol=1e-12)


@pytest.mark.solve
def test_plot_of_a_loaded_result_says_which_angles_it_shows(monoped: dict[str, Path], tmp_path: Path) -> None:
    """Without its solver a loaded absolute result is plotted in its own (world) angles, and
    the axis says so; with the solver given, in joint angles."""
    pytest.importorskip("matplotlib")
    from absgen.view.plot import plot_result

    absolute = load(monoped["absolute"])
    res = absolute.solve(options={"max_iter": 3})
    res.save(tmp_path / "r.npz")
    bare_axis = plot_result(Result.load(tmp_path / "r.npz")).axes[0]
    assert bare_axis.get_ylabel().startswith("world angle [rad]")
    np.testing.assert_array_equal(bare_axis.lines[0].get_ydata(), res["q"][:, 2])
    axis = plot_result(Result.load(tmp_path / "r.npz", solver=absolute)).axes[0]
    assert axis.get_ylabel() == "joint angle [rad]"
    np.testing.assert_array_equal(axis.lines[-1].get_ydata(), res.joint_angles[:, -1])


def test_per_node_maps_apply_row_by_row() -> None:
    """The carry-over's per-node maps (constant in the plane, varying in 3D): a varying stack is
    applied row by row, a constant one by one product; the multiplier transforms keep λᵀg."""
    from absgen.runtime import carry

    rng = np.random.default_rng(5)
    M = rng.normal(size=(4, 3, 3)) + 3 * np.eye(3)
    rows = rng.normal(size=(4, 3))
    np.testing.assert_allclose(carry.apply_maps(M, rows), [M[k] @ rows[k] for k in range(4)], rtol=1e-14)
    same = np.broadcast_to(M[0], M.shape)
    np.testing.assert_array_equal(carry.apply_maps(same, rows), rows @ M[0].T)
    # defect rows are coordinate differences: g_dst = M g_src; λ_dst · g_dst = λ_src · g_src
    lam = rng.normal(size=(4, 6))
    g = rng.normal(size=(4, 6))
    lam_dst = carry._map_multipliers("defect", lam, M)
    g_dst = np.hstack([carry.apply_maps(M, g[:, :3]), carry.apply_maps(M, g[:, 3:])])
    np.testing.assert_allclose(np.sum(lam_dst * g_dst, axis=1), np.sum(lam * g, axis=1), rtol=1e-12)
    # dynamics rows are generalised forces: g_dst = M⁻ᵀ g_src
    lam_dyn = carry._map_multipliers("dynamics", lam[:, :3], M)
    g_dyn = np.einsum("kji,kj->ki", np.linalg.inv(M), g[:, :3])
    np.testing.assert_allclose(np.sum(lam_dyn * g_dyn, axis=1), np.sum(lam[:, :3] * g[:, :3], axis=1), rtol=1e-12)


@pytest.mark.solve
def test_cli_plot_with_its_solver_shows_joint_angles(monoped: dict[str, Path], tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """`absgen plot RESULT --solver DIR` attaches the solver (joint angles on the axis); the
    solver of another problem is refused with exit 1 and no traceback."""
    pytest.importorskip("matplotlib")
    from click.testing import CliRunner

    from absgen.view import plot as plots
    from absgen.cli.main import main

    res = load(monoped["absolute"]).solve(options={"max_iter": 3})
    res.save(tmp_path / "r.npz")
    labels: list[str] = []
    original = plots.plot_result
    monkeypatch.setattr(plots, "plot_result",
                        lambda r, path=None: labels.append(original(r, path).axes[0].get_ylabel()))
    ok = CliRunner().invoke(main, ["plot", str(tmp_path / "r.npz"), "--solver", str(monoped["absolute"])])
    assert ok.exit_code == 0, ok.output
    assert labels == ["joint angle [rad]"]
    wrong = CliRunner().invoke(main, ["plot", str(tmp_path / "r.npz"), "--solver", str(monoped["relative"]),
                                      "--out", str(tmp_path / "w.png")])  # r.png exists: the default is refused
    assert wrong.exit_code == 1 and "attach that problem's solver" in wrong.output
    assert "Traceback" not in wrong.output
