"""absgen.sweep on one machine: grids refused before any solve, the same table from every local
backend as from a plain loop over Solver.solve, continuation against a hand-made warm-start
chain, and the sweep folder's commit protocol (rows, solutions, resume, recovery)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from sweep_tasks import refusing_task

import absgen
from absgen.cli.main import main
from absgen.runtime import Result, load
from absgen.sweep.grid import GridError, check_grid, parse_axis, seeds_list
from absgen.sweep.run import SweepStoreError, SweepTable
from absgen.sweep.store import SweepStore, read_table
from absgen.sweep.table import iterations_saved

pytestmark = [pytest.mark.compile, pytest.mark.solve]

GRID = {"q_final[0]": [2.9, 3.1, 3.3]}
SEEDS = [0, 1]


@pytest.fixture(scope="module")
def folder(built) -> Path:
    return built(2, "relative").path


def serial_loop(folder: Path, grid_values: list[float], seeds: list[int]) -> dict[tuple[int, int], tuple[float, int]]:
    """The oracle: a plain loop over Solver.solve from random_guess, written without the sweep code."""
    solver = load(folder)
    out = {}
    for point, value in enumerate(grid_values):
        params = {"q_final": [value, 0.0]}
        for seed in seeds:
            res = solver.solve(params=params, guess=solver.random_guess(seed, params))
            out[(point, seed)] = (res.objective, res.iterations)
    return out


def assert_same_as(table: SweepTable, oracle: dict) -> None:
    assert len(table) == len(oracle)
    for row in table.rows:
        objective, iterations = oracle[(row["point"], row["seed"])]
        assert row["objective"] == pytest.approx(objective, rel=1e-9, abs=1e-9)
        assert row["iterations"] == iterations


# --------------------------------------------------------------------------- bad grids


@pytest.mark.parametrize("grid, message", [
    ({"distanse": [1, 2]}, "unknown parameter 'distanse'"),
    ({"effort_weigth": [1, 2]}, "did you mean effort_weight"),
    ({"q_final": [3.0, 3.1, 3.2]}, "expected one row of 2 values per grid value"),
    ({"q_final": [[3.0, 0.0, 1.0]]}, "got shape (1, 3)"),
    ({"h": []}, "no values (an empty range?)"),
    ({"h": [0.05, 0.0]}, "h must lie in [1e-06, 10] (layout.json), got 0"),
    ({"q_final[0]": [1e4]}, "q_final[0] must lie in [-1000, 1000]"),
    ({"h": [0.05, math.nan]}, "expected finite numbers, got nan"),
    ({"q_final[2]": [1.0]}, "q_final has 2 elements (indices 0..1), got index 2"),
    ({"q_final": [[3.0, 0.0]], "q_final[1]": [0.0]}, "already sweeps"),
    ({"h": "0.05"}, "expected numbers, got str"),
])
def test_a_bad_grid_is_refused_before_any_solve(folder: Path, tmp_path: Path, grid: dict, message: str) -> None:
    with pytest.raises(GridError) as caught:
        absgen.sweep(folder, grid, out=tmp_path / "out", task_function=refusing_task)
    assert message in str(caught.value)
    assert not (tmp_path / "out").exists()  # nothing written either


def test_every_problem_of_a_grid_is_reported_at_once(folder: Path) -> None:
    layout = load(folder).layout
    with pytest.raises(GridError) as caught:
        check_grid({"nope": [1], "h": [-1.0]}, layout)
    text = str(caught.value)
    assert "unknown parameter 'nope'" in text and "h must lie in" in text


def test_bad_seeds_options_and_fixed_params_are_refused_before_any_solve(folder: Path, tmp_path: Path) -> None:
    for kwargs, message in [({"seeds": 0}, "at least 1 seed"), ({"seeds": [1, 1]}, "each seed once"),
                            ({"seeds": [-1]}, "non-negative integers"),
                            ({"options": {"max_itr": 5}}, "not an option of the linked Ipopt"),
                            ({"params": {"h": 20.0}}, "params['h']: h must lie in"),
                            ({"params": {"q_final": [3.0, 0.0]}}, "also fixed in params")]:
        with pytest.raises(GridError) as caught:
            absgen.sweep(folder, GRID, out=tmp_path / "o", task_function=refusing_task, **kwargs)
        assert message in str(caught.value), kwargs


def test_command_line_ranges_and_lists() -> None:
    assert parse_axis("distance=1:5:0.5")[1] == pytest.approx(np.arange(1, 5.5, 0.5))
    assert parse_axis("h=0.03:0.05:0.01")[1] == pytest.approx([0.03, 0.04, 0.05])  # STOP kept despite rounding
    assert parse_axis("x=5:1:-2")[1] == pytest.approx([5, 3, 1])
    assert parse_axis("h=0.04,0.05") == ("h", [0.04, 0.05])
    assert parse_axis("q_final=3,0;3.1,0") == ("q_final", [[3.0, 0.0], [3.1, 0.0]])
    for text, message in [("distance=1:0:0.5", "this range is empty"), ("distance=1:5:0", "non-zero"),
                          ("distance=1:5", "START:STOP:STEP"), ("distance", "expected NAME="),
                          ("h=a,b", "must be numbers")]:
        with pytest.raises(GridError, match=message):
            parse_axis(text)
    assert seeds_list(None) == [None] and seeds_list(3) == [0, 1, 2]


def test_the_command_line_refuses_a_bad_grid_with_a_message(folder: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    for args, message in [(["-p", "distanse=1:2:1"], "unknown parameter 'distanse'"),
                          (["-p", "h=1:0:0.5"], "this range is empty"),
                          (["-p", "h=0:0.05:0.05"], "h must lie in [1e-06, 10]")]:
        result = runner.invoke(main, ["sweep", str(folder), *args, "--out", str(tmp_path / "o")])
        assert result.exit_code == 1, result.output
        assert message in result.output and "Traceback" not in result.output
        assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------- same table everywhere


@pytest.mark.slow
def test_serial_threads_and_processes_give_the_table_of_a_plain_loop(folder: Path, tmp_path: Path) -> None:
    oracle = serial_loop(folder, GRID["q_final[0]"], SEEDS)
    for backend, jobs in [("serial", 1), ("threads", 2), ("processes", 2)]:
        table = absgen.sweep(folder, GRID, SEEDS, out=tmp_path / backend, jobs=jobs, backend=backend)
        assert_same_as(table, oracle)
        assert [r["task"] for r in table.rows] == list(range(6))
        assert {r["start"] for r in table.rows} == {"random"}
        if backend != "serial":  # both workers took part (each worker: own handle)
            assert len({r["worker"] for r in table.rows}) == 2, backend


def test_table_file_rows_and_solutions_agree(folder: Path, tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    table = absgen.sweep(folder, GRID, SEEDS, out=tmp_path / "s")
    disk = pq.read_table(tmp_path / "s" / "results.parquet").to_pylist()
    assert [r["task"] for r in disk] == list(range(6))
    assert [r["objective"] for r in disk] == [r["objective"] for r in table.rows]
    assert disk[0]["q_final[0]"] == 2.9 and disk[-1]["q_final[0]"] == 3.3
    solver = load(folder)
    for row in table.rows:
        res = Result.load(tmp_path / "s" / row["solution"], solver=solver)
        assert res.objective == row["objective"] and res.seed == row["seed"]
        assert res.param("q_final")[0] == row["q_final[0]"]
        f, _ = solver.evaluate(res.x, params={"q_final": res.param("q_final")})  # the saved x is the optimum
        assert f == pytest.approx(row["objective"], rel=1e-9)


@pytest.mark.slow
def test_best_per_point_is_the_lowest_converged_objective(folder: Path, tmp_path: Path) -> None:
    table = absgen.sweep(folder, GRID, [0, 1, 2], out=tmp_path / "b")
    best = table.best()
    assert [r["point"] for r in best] == [0, 1, 2]
    for row in best:
        rows = [r for r in table.rows if r["point"] == row["point"] and r["success"]]
        assert row["objective"] == min(r["objective"] for r in rows)


# --------------------------------------------------------------------------- continuation


@pytest.mark.slow
def test_continuation_is_the_chain_of_warm_starts_a_user_would_write(folder: Path, tmp_path: Path) -> None:
    values = [2.9, 3.0, 3.1, 3.2]
    warm = absgen.sweep(folder, {"q_final[0]": values}, [0], out=tmp_path / "w", continuation=True)
    solver = load(folder)
    previous = None
    for point, value in enumerate(values):
        params = {"q_final": [value, 0.0]}
        guess = previous if previous is not None else solver.random_guess(0, params)
        previous = solver.solve(params=params, guess=guess)
        row = warm.rows[point]
        assert row["objective"] == pytest.approx(previous.objective, rel=1e-9)
        assert row["iterations"] == previous.iterations
        assert row["start"] == ("random" if point == 0 else "warm")
        assert row["warm_from"] == (None if point == 0 else point - 1)
    cold = absgen.sweep(folder, {"q_final[0]": values}, [0], out=tmp_path / "c")
    saved = iterations_saved(cold, warm)
    assert saved["tasks"] == 4 and saved["warm_converged"] == 4
    assert saved["saved"] > 0, saved  # on this sweep a neighbour's solution is a better start


def test_a_2d_grid_warm_starts_from_one_step_back() -> None:
    layout = {"params": [{"name": "a", "size": 1, "default": [0.0]}, {"name": "b", "size": 1, "default": [0.0]}]}
    grid = check_grid({"a": [0, 1, 2], "b": [0, 1]}, layout)
    # point = 2·i + j; parent: (i, j-1) if j > 0 else (i-1, 0)
    assert [grid.parent(p) for p in range(6)] == [None, 0, 0, 2, 2, 4]


# ---------------------------------------------------------------------- folder and resume


def test_running_a_finished_sweep_again_solves_nothing(folder: Path, tmp_path: Path) -> None:
    first = absgen.sweep(folder, GRID, SEEDS, out=tmp_path / "r")
    again = absgen.sweep(folder, GRID, SEEDS, out=tmp_path / "r", task_function=refusing_task)
    assert again.rows == first.rows


def test_another_sweep_in_the_same_folder_is_refused(folder: Path, tmp_path: Path) -> None:
    absgen.sweep(folder, GRID, [0], out=tmp_path / "r")
    with pytest.raises(SweepStoreError, match="holds another sweep .*differs in: seeds"):
        absgen.sweep(folder, GRID, [0, 1], out=tmp_path / "r", task_function=refusing_task)


def test_a_solution_without_its_row_gets_its_row_back_and_temporaries_go(folder: Path, tmp_path: Path) -> None:
    """A kill between the two renames of a commit, and a kill in the middle of writing a file."""
    out = tmp_path / "k"
    table = absgen.sweep(folder, GRID, SEEDS, out=out)
    (out / "rows" / "t000003.json").unlink()
    (out / "rows" / ".t000004.json.123.tmp").write_text('{"task": 4, "trunc')
    (out / "solutions" / ".t000005.npz.123.tmp").write_bytes(b"PK\x03")
    again = absgen.sweep(folder, GRID, SEEDS, out=out, task_function=refusing_task)
    assert again.rows == table.rows
    assert not list(out.rglob("*.tmp"))


def test_store_rows_are_whole_json_files(folder: Path, tmp_path: Path) -> None:
    absgen.sweep(folder, GRID, SEEDS, out=tmp_path / "j")
    for path in (tmp_path / "j" / "rows").iterdir():
        json.loads(path.read_text())
    assert [r["task"] for r in read_table(tmp_path / "j")] == list(range(6))


def test_csv_table_without_pyarrow(folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import csv

    import absgen.sweep.store as store

    monkeypatch.setattr(store, "has_pyarrow", lambda: False)
    table = absgen.sweep(folder, GRID, [0], out=tmp_path / "csv")
    with open(tmp_path / "csv" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["objective"]) for r in rows] == [r["objective"] for r in table.rows]
    assert not (tmp_path / "csv" / "results.parquet").exists()


def test_store_refuses_an_unwritable_folder(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(SweepStoreError, match="cannot create the sweep folder"):
        SweepStore(tmp_path / "file" / "out", {"version": 1}, [])


# ---------------------------------------------------------------------------- command line


def test_the_command_sweeps_resumes_and_plots(folder: Path, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    runner = CliRunner()
    args = ["sweep", str(folder), "-p", "q_final[0]=2.9:3.3:0.2", "--seeds", "2", "--out", str(tmp_path / "o"),
            "--continuation", "--plot", str(tmp_path / "sweep.png")]
    result = runner.invoke(main, args)
    assert result.exit_code == 0, result.output
    assert "6 solves" in result.output and "continuation: 4 warm starts" in result.output
    assert (tmp_path / "sweep.png").stat().st_size > 1000
    again = runner.invoke(main, args)
    assert again.exit_code == 0 and "6 solves" in again.output
    assert len(read_table(tmp_path / "o")) == 6


@pytest.mark.slow
def test_rows_and_solutions_cut_short_by_a_crash_are_solved_again(folder: Path, tmp_path: Path) -> None:
    """An OS crash can leave a renamed but empty or truncated file (they are not fsync'ed)."""
    out = tmp_path / "crash"
    table = absgen.sweep(folder, GRID, SEEDS, out=out)
    (out / "rows" / "t000001.json").write_text('{"task": 1, "obj')
    npz = out / "solutions" / "t000004.npz"
    npz.write_bytes(npz.read_bytes()[:100])
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "rows").iterdir() if p.name not in ("t000001.json", "t000004.json")}
    again = absgen.sweep(folder, GRID, SEEDS, out=out)
    assert [r["objective"] for r in again.rows] == pytest.approx([r["objective"] for r in table.rows], rel=1e-12)
    assert {p.name: p.stat().st_mtime_ns for p in (out / "rows").iterdir() if p.name in kept} == kept
    assert (out / "rows" / "t000001.json").stat().st_mtime_ns > max(kept.values())
    Result.load(npz)  # whole again


def test_sweep_has_help_and_refuses_a_dask_backend_without_a_cluster(folder: Path, tmp_path: Path) -> None:
    result = CliRunner().invoke(main, ["sweep", "--help"])
    assert result.exit_code == 0 and "START:STOP:STEP" in result.output and "Exit status" in result.output
    with pytest.raises(ValueError, match="needs a client"):
        absgen.sweep(folder, GRID, out=tmp_path / "d", backend="dask", task_function=refusing_task)
    assert not (tmp_path / "d").exists()


# --------------------------------------------------------------------------- the audit columns


def test_every_row_carries_the_audit_of_its_saved_solution(folder: Path, tmp_path: Path) -> None:
    """The oracle: Result.audit() of each saved solution, run here on the loaded .npz (not in the
    worker), its worst figures read off the per-interval arrays."""
    import pyarrow.parquet as pq

    from absgen.analysis.audits import SWEEP_COLUMNS

    table = absgen.sweep(folder, GRID, [0], out=tmp_path / "a")
    solver = load(folder)
    for row in table.rows:
        audit = Result.load(tmp_path / "a" / row["solution"], solver=solver).audit()
        k = int(np.argmax(np.abs(audit.energy_error)))
        assert row["audit"] == ("PASS" if audit.passed else "FAIL")
        assert row["audit_failing"] == audit.failing.size
        assert row["audit_position_error"] == pytest.approx(np.max(audit.position_error), rel=1e-12)
        assert row["audit_velocity_error"] == pytest.approx(np.max(audit.velocity_error), rel=1e-12)
        assert row["audit_energy_error"] == pytest.approx(audit.energy_error[k], rel=1e-12)
        assert row["audit_energy_percent"] == pytest.approx(100 * abs(audit.energy_error[k]) / audit.energy_scale)
    assert {r["audit"] for r in table.rows} == {"FAIL"}  # 40 nodes of implicit Euler: not physical
    disk = pq.read_table(tmp_path / "a" / "results.parquet").to_pylist()
    assert [[r[c] for c in SWEEP_COLUMNS] for r in disk] == [[r[c] for c in SWEEP_COLUMNS] for r in table.rows]
    assert "audit of the converged solves: 0/3 PASS" in table.summary()


def test_no_audit_leaves_the_columns_empty_and_is_another_sweep(folder: Path, tmp_path: Path) -> None:
    from absgen.analysis.audits import SWEEP_COLUMNS

    table = absgen.sweep(folder, {"q_final[0]": [3.1]}, out=tmp_path / "n", audit=False)
    assert all(table.rows[0][c] is None for c in SWEEP_COLUMNS)
    with pytest.raises(SweepStoreError, match="differs in: audit"):
        absgen.sweep(folder, {"q_final[0]": [3.1]}, out=tmp_path / "n", task_function=refusing_task)


# ----------------------------------------------- outputs checked before the first solve (issue 17)


def test_seeds_count_towards_the_solve_limit(folder: Path, tmp_path: Path) -> None:
    for seeds, message in [(2_000_000, "2000000 starts per point; at most 1000000 solves"),
                           (400_000, "3 points × 400000 starts = 1200000 solves; at most 1000000")]:
        with pytest.raises(GridError, match=message):
            absgen.sweep(folder, GRID, seeds=seeds, out=tmp_path / "o", task_function=refusing_task)
        assert not (tmp_path / "o").exists()
    result = CliRunner().invoke(main, ["sweep", str(folder), "-p", "h=0.04,0.05", "--seeds", "2000000",
                                       "--out", str(tmp_path / "o")])
    assert result.exit_code == 1 and "at most 1000000 solves" in result.output, result.output
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("extra, message", [
    (["--plot", "/proc/self/sweep.png"], "--plot /proc/self/sweep.png: not writable"),
    (["--plot", "/proc/nope/sweep.png"], "--plot /proc/nope/sweep.png: folder /proc/nope does not exist"),
    (["--plot", "{folder}/layout.json"], "which this command reads"),
    (["--plot", "{out}/results.csv"], "the same file as --out (its CSV table)"),
    (["--out", "{folder}"], "holds FOLDER"),
    (["--out", "{parent}"], "holds FOLDER"),
])
def test_sweep_outputs_are_checked_before_any_solve(folder: Path, tmp_path: Path, extra: list[str],
                                                    message: str) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "o"
    extra = [e.format(folder=folder, out=out, parent=folder.parent) for e in extra]
    args = ["sweep", str(folder), "-p", "h=0.04,0.05", *(["--out", str(out)] if "--out" not in extra else []), *extra]
    before = sorted(p.name for p in folder.iterdir())
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 1, result.output
    assert message.format(folder=folder) in result.output and "Traceback" not in result.output
    assert "solves" not in result.output and not out.exists()
    assert sorted(p.name for p in folder.iterdir()) == before


def test_a_table_path_that_is_a_folder_is_refused_before_any_solve(folder: Path, tmp_path: Path) -> None:
    from absgen.sweep.store import CSV, PARQUET, has_pyarrow

    out = tmp_path / "o"
    (out / (PARQUET if has_pyarrow() else CSV)).mkdir(parents=True)
    with pytest.raises(SweepStoreError, match="is a folder, but the sweep writes its table there"):
        absgen.sweep(folder, GRID, out=out, task_function=refusing_task)
    assert not list(out.rglob("*.tmp"))


def test_a_failed_atomic_write_leaves_no_temporary(tmp_path: Path) -> None:
    from absgen.sweep.store import atomic_write

    (tmp_path / "table.csv").mkdir()
    with pytest.raises(OSError):
        atomic_write(tmp_path / "table.csv", b"a,b\n")
    assert [p.name for p in tmp_path.iterdir()] == ["table.csv"]
