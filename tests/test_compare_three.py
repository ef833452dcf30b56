"""``absgen compare --formulation all``: maximal coordinates beside the chapter's two.

Cheap: the symbolic run (``--skip-solve``, no compiler) of the small spatial pendulum, and the
report's and figures' solve parts from hand-made solve records (what ``timing.run_solves``
returns), so nothing is compiled or solved here. The two-formulation run is the default and its
output is the one the other compare tests check."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from absgen.analysis import figures, report, timing
from absgen.analysis.timing import SolveRecord
from absgen.cli.main import main

REPO = Path(__file__).resolve().parent.parent
THREE = ["absolute", "relative", "maximal"]


@pytest.fixture(scope="module")
def three_way(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("compare") / "ball"
    result = CliRunner().invoke(main, ["compare", str(REPO / "examples" / "pendulum_ball3d.yaml"),
                                       "--out", str(out), "--skip-solve", "--nodes", "6",
                                       "--formulation", "all"])
    assert result.exit_code == 0, result.output
    return out


def test_all_three_are_measured_side_by_side(three_way: Path) -> None:
    summary = json.loads((three_way / "summary.json").read_text())
    assert summary["options"]["formulations"] == THREE
    assert [k for k in summary["sizes"] if k in THREE] == THREE
    assert set(THREE) <= set(summary["operation_counts"]) and set(THREE) <= set(summary["coriolis_hessians"])
    # hand counts, a ball shoulder and a revolute elbow: absolute 2 bodies × 3 angles, relative
    # 3 + 1 joint angles, maximal 2 bodies × 7 (z = (q, q̇) labels twice that)
    assert len(summary["coriolis_hessians"]["variables"]["maximal"]) == 2 * 14
    text = (three_way / "report.md").read_text()
    section = text[text.index("## 3b."):text.index("## 4.")]
    header = next(line for line in section.splitlines() if line.startswith("|"))
    assert [cell.strip() for cell in header.strip("|").split("|")] == ["", *THREE]
    nq = next(line for line in section.splitlines() if line.startswith("| coordinates nq"))
    assert [cell.strip() for cell in nq.strip("|").split("|")][1:] == ["6", "4", "14"]
    assert summary["answer"]["verdict"] == "not measured"  # the chapter's question: absolute vs relative


def test_a_planar_model_compares_the_two(tmp_path: Path) -> None:
    out = tmp_path / "p2"
    result = CliRunner().invoke(main, ["compare", str(REPO / "examples" / "pendulum2.yaml"), "--out",
                                       str(out), "--skip-solve", "--nodes", "6", "--formulation", "all"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert "formulations" not in summary["options"] and "maximal" not in summary["sizes"]
    assert "## 3b." not in (out / "report.md").read_text()


def test_solve_statistics_of_three(three_way: Path, tmp_path: Path) -> None:
    """Section 3b's and section 4's rows and the solve-time figure from records of all three."""
    from absgen.cli.compare import measure_symbolic
    from absgen.model import load_model

    class Bar:
        def add_task(self, *args: object, **kwargs: object) -> int:
            return 0

        def advance(self, *args: object) -> None:
            pass

    options = {"nodes": 6, "formulations": THREE, "seeds_count": 2, "seeds": [0, 1], "jobs": 1}
    c = measure_symbolic(load_model(REPO / "examples" / "pendulum_ball3d.yaml"), options, Bar())
    c.records = [SolveRecord(f"ball_{f}", f, seed, "Solve_Succeeded", seed == 0 or f != "maximal",
                             10 * (k + 1) + seed, 1.0, 0.1 * (k + 1), 0.01) for seed in (0, 1)
                 for k, f in enumerate(THREE)]
    c.timing = {f: timing.summarise(c.records, f) for f in THREE}
    section = report.section_formulations(c)
    assert "| converged from the random starts | 2/2 | 2/2 | 1/2 |" in section
    assert "| iterations, median | 10.5 | 20.5 | 30 |" in section
    rows = report.section_timing(c)
    assert "| maximal | 1/2 |" in rows
    path = figures.solve_times(c.timing, c.records, tmp_path / "times.png")
    assert path.stat().st_size > 0
