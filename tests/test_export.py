"""``absgen export`` and ``Result.samples`` / ``to_frame``: a result as a table at a fixed rate.

Against things the export does not compute itself: the result's own arrays at the nodes, straight
lines drawn by numpy (implicit Euler's states), the collocation tables of absgen.nlp.schemes
(the runtime reads the layout, not that module), the compiled joint maps, and the files read
back by the csv module, pyarrow and pandas. The scheme polynomials of the other schemes,
checked against independent fits on solved hop2d results, are in tests/test_schemes.py.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from absgen.cli.main import main
from absgen.nlp import schemes
from absgen.runtime import Result, load
from absgen.runtime import samples as samples_module

pytestmark = [pytest.mark.compile, pytest.mark.solve]

RATE = 100.0
"""Samples per second: the pendulum's step 0.05 s is every fifth sample."""


@pytest.fixture(scope="module")
def swing(built, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Result]:
    """The 2-link pendulum's swing-up (absolute coordinates, implicit Euler), solved and saved."""
    folder = built(2, "absolute").path
    res = load(folder).solve()
    assert res.success, res.status_name
    path = tmp_path_factory.mktemp("export") / "swing.npz"
    res.save(path)
    return folder, path, res


def test_samples_at_the_nodes_are_the_result_and_between_them_straight_lines(swing) -> None:
    _, _, res = swing
    table = res.samples(RATE)
    t = res.t
    assert table.rows == round(t[-1] * RATE) + 1
    np.testing.assert_allclose(table.columns["t"], np.arange(table.rows) / RATE, rtol=0, atol=0)
    coordinates = res.layout["coordinates"]
    joints = res.layout["joint_coordinates"]
    nodes = np.arange(0, table.rows, 5)
    assert np.allclose(table.columns["t"][nodes], t, rtol=0, atol=1e-12)
    for i, name in enumerate(coordinates):
        assert np.array_equal(table.columns[f"q.{name}"][nodes], res["q"][:, i])
        assert np.array_equal(table.columns[f"v.{name}"][nodes], res["v"][:, i])
        # implicit Euler: q_{k+1} = q_k + h v_{k+1}, so its polynomial is the straight line
        np.testing.assert_allclose(table.columns[f"q.{name}"], np.interp(table.columns["t"], t, res["q"][:, i]),
                                   rtol=0, atol=1e-8)
    for i, name in enumerate(joints):
        np.testing.assert_allclose(table.columns[f"joint.{name}"][nodes], res.joint_angles[:, i], atol=1e-12)
        np.testing.assert_allclose(table.columns[f"joint_rate.{name}"][nodes], res.joint_rates[:, i], atol=1e-12)
    u = res["u"]
    for i, name in enumerate(res.layout["node"][3]["names"]):
        column = table.columns[f"u.{name}"]
        assert np.array_equal(column[nodes], u[:, i])
        # between nodes: the END node's u, held (the backward Euler step's own control)
        inside = np.setdiff1d(np.arange(table.rows), nodes)
        assert np.array_equal(column[inside], u[inside // 5 + 1, i])
    assert table.units["q.link1"] == "rad" and table.units["v.link1"] == "rad/s"
    assert table.units["u.j1"] == "N*m" and table.units["t"] == "s"


def test_without_a_rate_the_rows_are_the_points(swing) -> None:
    _, _, res = swing
    table = res.samples()
    assert np.array_equal(table.columns["t"], res.t)
    assert np.array_equal(table.columns["a.link2"], res["a"][:, 1])


def test_the_runtime_polynomials_integrate_to_each_schemes_table() -> None:
    """The runtime reads a scheme from the layout entry alone (tau, control interpolation and
    points); ∫_0^τ_i of its Lagrange basis must be the nlp table's integration matrix A, row by
    row, and ℓ_j at 1 the control weights of absgen.nlp.schemes.control_weights."""
    for name, scheme in schemes.SCHEMES.items():
        entry = scheme.entry() if name != "implicit_euler" else None
        reading = samples_module.interpolation_of({"collocation": entry} if entry else {})
        nodes = np.array([reading.tau[i] for i in reading.points])
        _, integral = samples_module._basis(nodes, np.array(scheme.tau[1:]))
        A = np.zeros((scheme.stride, scheme.arity))
        A[:, list(reading.points)] = integral
        np.testing.assert_allclose(A, np.array(scheme.A), atol=1e-14, err_msg=name)
        for fraction in (0.0, 0.3, 1.0):
            v, _ = samples_module._basis(nodes, np.array([fraction]))
            weights = np.zeros(scheme.arity)
            weights[list(reading.points)] = v[0]
            np.testing.assert_allclose(weights, schemes.control_weights(scheme, fraction), atol=1e-14)


def test_to_frame_is_the_same_table(swing) -> None:
    pandas = pytest.importorskip("pandas")
    _, _, res = swing
    frame = res.to_frame(50)
    table = res.samples(50)
    assert isinstance(frame, pandas.DataFrame)
    assert list(frame.columns) == list(table.columns)
    for name, values in table.columns.items():
        assert np.array_equal(frame[name].to_numpy(), values)
    assert frame.attrs["units"]["u.j2"] == "N*m"


def test_a_loaded_absolute_result_needs_its_solver_or_model(swing) -> None:
    _, path, _ = swing
    with pytest.raises(ValueError, match="--solver DIR"):
        Result.load(path).samples(RATE)


def _run(*args: str) -> object:
    return CliRunner().invoke(main, ["export", *args])


def test_export_writes_csv_and_sidecar(swing, tmp_path: Path) -> None:
    folder, path, res = swing
    out = tmp_path / "swing.csv"
    result = _run(str(path), "--rate", "100", "--solver", str(folder), "--out", str(out))
    assert result.exit_code == 0, result.output
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    table = res.samples(RATE)
    assert rows[0] == list(table.columns)
    assert len(rows) == table.rows + 1
    for j, name in enumerate(rows[0]):
        assert np.array_equal([float(r[j]) for r in rows[1:]], table.columns[name]), name  # exact
    meta = json.loads((tmp_path / "swing.csv.json").read_text())
    assert meta["model"] == res.layout["model"] == "pendulum2"
    assert meta["model_sha256"] == res.layout["model_sha256"] and len(meta["model_sha256"]) == 64
    assert meta["scheme"]["name"] == "implicit_euler" and meta["rate_hz"] == 100.0
    assert [c["name"] for c in meta["columns"]] == rows[0]
    assert {c["name"]: c["unit"] for c in meta["columns"]}["v.link1"] == "rad/s"


def test_export_never_replaces_a_file_without_force(swing, tmp_path: Path) -> None:
    folder, path, _ = swing
    out = tmp_path / "swing.csv"
    out.write_text("keep me")
    result = _run(str(path), "--solver", str(folder), "--out", str(out))
    assert result.exit_code == 1 and "--force" in result.output
    assert out.read_text() == "keep me" and not (tmp_path / "swing.csv.json").exists()
    result = _run(str(path), "--solver", str(folder), "--out", str(out), "--force")
    assert result.exit_code == 0, result.output
    assert out.read_text().startswith("t,q.link1")


def test_export_parquet_reads_back_with_pyarrow(swing, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    folder, path, res = swing
    out = tmp_path / "swing.parquet"
    assert _run(str(path), "--rate", "40", "--solver", str(folder), "--out", str(out)).exit_code == 0
    read = pq.read_table(out)
    table = res.samples(40)
    assert read.column_names == list(table.columns)
    assert np.array_equal(read.column("u.j1").to_numpy(), table.columns["u.j1"])
    assert read.schema.field("q.link1").metadata == {b"unit": b"rad"}


@pytest.mark.parametrize("args, words", [
    (("--out", "x.txt"), ("--out x.txt", ".csv or .parquet")),
    (("--out", "x.csv", "--rate", "0"), ("--rate", "> 0")),
    (("--out", "x.csv", "--rate", "nan"), ("--rate",)),
    (("--out", "x.csv"), ("joint angles", "--solver DIR", "--model MODEL.yaml")),
    (("--out", "x.csv", "--model", "examples/cartpole.yaml"), ("--model examples/cartpole.yaml",
                                                                 "'cartpole'", "give that model's file")),
])
def test_export_errors_name_the_input_and_the_fix(swing, tmp_path: Path, monkeypatch, args, words) -> None:
    _, path, _ = swing
    monkeypatch.chdir(Path(__file__).resolve().parent.parent)
    args = tuple(str(tmp_path / a) if a.startswith("x.") else a for a in args)
    result = _run(str(path), *args)
    assert result.exit_code == 1
    text = " ".join(result.output.split())
    for word in words:
        assert word.replace(str(tmp_path) + "/", "") in text.replace(str(tmp_path) + "/", ""), text
    assert not list(tmp_path.glob("x.*"))


def test_export_help_teaches() -> None:
    result = CliRunner().invoke(main, ["export", "--help"])
    assert result.exit_code == 0
    for word in ("--rate", "--model", "--solver", "--force", "position.<contact>", "sidecar",
                 "Radau", "Examples"):
        assert word in result.output
