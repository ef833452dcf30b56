"""What ``absgen compare`` writes of the physics audit (issue 10, item 3: "written by compare").

The oracle is ``Result.audit()`` itself, run here on a solve made outside compare's code (a plain
``Solver.solve`` from the same seeded start): the worst errors and the verdict compare records
(and writes into summary.json and report.md) must be that audit's, read off its per-interval
arrays by this test. The 2-link chain at 40 nodes of implicit Euler fails the audit (issue 10),
so FAIL must be written; the same motion audited with loose tolerances passes, and PASS must
be written.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import chain
from rich.progress import Progress

from absgen.analysis import audit_report, report, timing
from absgen.analysis.comparison import Comparison
from absgen.analysis.markdown import sig
from absgen.analysis.summary import write_summary
from absgen.cli import compare as command
from absgen.analysis.audits import SWEEP_COLUMNS, AuditSummary
from absgen.runtime import load

pytestmark = [pytest.mark.compile, pytest.mark.solve]

FORMS = ("absolute", "relative")
SEEDS = [0, 1]


def worst_by_hand(audit) -> dict:
    """The audit's worst figures read off its arrays (not through AuditSummary)."""
    k = int(np.argmax(np.abs(audit.energy_error)))
    return {"position_error": float(np.max(audit.position_error)),
            "velocity_error": float(np.max(audit.velocity_error)),
            "energy_error": float(audit.energy_error[k]), "energy_interval": k,
            "position_interval": int(np.argmax(audit.position_error)),
            "failing": int(audit.failing.size), "passed": bool(audit.passed),
            "intervals": int(audit.position_error.size)}


def assert_same(got: dict, expected: dict, where: object) -> None:
    """Counts and verdicts exactly; errors to 1e-9 (two solves from one start agree to round-off)."""
    assert set(got) == set(expected), where
    for key, value in expected.items():
        if isinstance(value, float):
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (where, key)
        else:
            assert got[key] == value, (where, key)


@pytest.fixture(scope="module")
def folders(built) -> dict[str, Path]:
    return {f: built(2, f).path for f in FORMS}


@pytest.fixture(scope="module")
def records(folders) -> list[timing.SolveRecord]:
    return timing.run_solves(timing.solve_tasks(folders, SEEDS, timing.ipopt_options()), 1)


@pytest.fixture(scope="module")
def oracle(folders) -> dict[tuple[str, int], dict]:
    """(formulation, seed) → the audit of a plain solve from the same start, by hand."""
    out = {}
    for form, folder in folders.items():
        solver = load(folder)
        for seed in SEEDS:
            res = solver.solve(guess=solver.random_guess(seed), options=timing.ipopt_options())
            out[(form, seed)] = worst_by_hand(res.audit())
    return out


def comparison(records: list[timing.SolveRecord]) -> Comparison:
    options = command._run_options(len(SEEDS), 1, 40, None, 8, None, False)
    with Progress(disable=True) as bar:
        c = command.measure_symbolic(chain(2), options, bar)
    c.records = records
    c.timing = {f: timing.summarise(records, f) for f in FORMS}
    return c


@pytest.mark.slow
def test_the_recorded_audit_is_result_audit_of_the_same_solve(records, oracle) -> None:
    assert len(records) == 4
    for r in records:
        expected = oracle[(r.formulation, r.seed)]
        got = r.audit
        assert got is not None
        assert_same({k: getattr(got, k) for k in expected}, expected, (r.formulation, r.seed))
        assert got.energy_percent == pytest.approx(100 * abs(expected["energy_error"]) / got.energy_scale)


def test_summary_json_and_report_write_those_numbers_and_fail(records, oracle, tmp_path: Path) -> None:
    c = comparison(records)
    write_summary(c, tmp_path / "summary.json")
    data = json.loads((tmp_path / "summary.json").read_text())
    written = data["timing"]["records"]
    assert [(w["formulation"], w["seed"]) for w in written] == [(r.formulation, r.seed) for r in records]
    for w in written:
        expected = oracle[(w["formulation"], w["seed"])]
        assert_same({k: w["audit"][k] for k in expected}, expected, (w["formulation"], w["seed"]))
        assert w["audit"]["verdict"] == ("PASS" if expected["passed"] else "FAIL")
    assert not any(e["passed"] for e in oracle.values())  # the coarse chain fails: FAIL is written
    for f in FORMS:
        assert data["timing"][f]["audited"] == 2 and data["timing"][f]["audit_passed"] == 0
        positions = [oracle[(f, s)]["position_error"] for s in SEEDS]
        assert data["timing"][f]["audit_position_error"]["median"] == pytest.approx(np.median(positions))
    text = report.markdown(c)
    assert "### The physics audit of every solve" in text
    for r in records:
        row = (f"| {r.seed} | {r.formulation} | {r.status_name} | {r.iterations} | FAIL | "
               f"{sig(r.audit.position_error)} | {sig(r.audit.velocity_error)} | ")
        assert row in text, row
    assert "absolute 0 of 2, relative 0 of 2 pass" in text  # the answer's caveat
    assert audit_report.terminal_line(c).startswith("audit of the converged solves: absolute 0/2 PASS")


def test_a_passing_audit_is_written_pass(folders) -> None:
    """The same kind of solve audited with tolerances it meets: PASS in the row."""
    solver = load(folders["relative"])
    res = solver.solve(guess=solver.random_guess(0), options=timing.ipopt_options())
    summary = AuditSummary.of(res.audit(position_tolerance=100.0, energy_tolerance=100.0))
    assert summary.passed
    assert audit_report.audit_cells(summary)[0] == "PASS"
    assert summary.sweep_columns()["audit"] == "PASS" and set(summary.sweep_columns()) == set(SWEEP_COLUMNS)


def test_no_audit_records_none_and_writes_no_audit_section(folders) -> None:
    records = timing.run_solves(timing.solve_tasks(folders, [0], timing.ipopt_options(), audit=False), 1)
    assert [r.audit for r in records] == [None, None]
    c = comparison(records)
    assert "physics audit of every solve" not in report.markdown(c)
    assert audit_report.terminal_line(c) is None


# ----------------------------------------------------------- compare --scheme (issue 10, item 5)


@pytest.mark.slow
def test_compare_with_a_scheme_measures_and_audits_that_scheme(tmp_path: Path) -> None:
    """``--scheme hermite_simpson``: the sizes are those of the Hermite–Simpson transcription
    (2 points per interval), every solve is audited as Hermite–Simpson, and the report says so."""
    import dataclasses

    from click.testing import CliRunner

    from absgen.cli.main import main
    from absgen.model import chain_yaml, load_model
    from absgen.nlp.transcription import transcribe

    model = tmp_path / "pendulum2.yaml"
    model.write_text(chain_yaml(2, torque_limit=25.0, nodes=12))
    out = tmp_path / "r"
    result = CliRunner().invoke(main, ["compare", str(model), "--out", str(out), "--seeds", "1",
                                       "--scheme", "hermite_simpson"])
    assert result.exit_code == 0, result.output
    data = json.loads((out / "summary.json").read_text())
    loaded = load_model(model)
    hs = dataclasses.replace(loaded, task=dataclasses.replace(loaded.task, collocation="hermite_simpson"))
    for form in FORMS:
        problem = transcribe(hs, form)
        assert problem.N == 23 and data["sizes"][form]["variables"] == problem.n_x
        assert data["sizes"][form]["constraints"] == problem.n_g
    assert data["options"]["collocation"] == "hermite_simpson"
    audits = [r["audit"] for r in data["timing"]["records"]] + [m["audit"] for m in data["motion"].values()]
    assert len(audits) == 4 and {a["scheme"] for a in audits} == {"hermite_simpson"}
    assert {a["intervals"] for a in audits} == {22}  # point to point: 11 mesh intervals × 2
    text = (out / "report.md").read_text()
    assert "collocation `hermite_simpson` (23 points)" in text and "collocation `hermite_simpson`)" in text


def test_the_sweep_chains_take_the_scheme_of_the_run() -> None:
    [(n, model)] = timing.sweep_models("chain", [3], "radau3")
    assert n == 3 and model.task.collocation == "radau3"
    assert timing.sweep_models("chain", [3])[0][1].task.collocation == "implicit_euler"
