"""The command line as a user meets it: exit codes, messages, and what lands on disk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from absgen.cli import main
from absgen.model import chain_yaml
from absgen.runtime import Result

from conftest import EXAMPLES

BAD = Path(__file__).parent / "models" / "bad"


def run(*args: str) -> "CliRunner.invoke":
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_every_command_has_help() -> None:
    for command in ([], ["check"], ["build"], ["solve"], ["schema"]):
        result = run(*command, "--help")
        assert result.exit_code == 0, result.output
        assert "Usage:" in result.output


def test_check_accepts_the_examples() -> None:
    result = run("check", str(EXAMPLES / "pendulum2.yaml"), str(EXAMPLES / "pendulum4.yaml"))
    assert result.exit_code == 0
    assert result.output.count(": ok (") == 2


def test_check_reports_file_line_and_field_and_exits_1() -> None:
    result = run("check", str(EXAMPLES / "bad.yaml"))
    assert result.exit_code == 1
    lines = [line for line in result.output.splitlines() if line.startswith(str(EXAMPLES / "bad.yaml"))]
    assert any(":8: bodies.link1.mass: expected a number > 0, got -1.0" in line for line in lines)
    assert any(":12: joints.j2.parent: unknown body 'lnk1'" in line for line in lines)
    assert "Traceback" not in result.output


def test_schema_is_json() -> None:
    import json

    result = run("schema")
    assert result.exit_code == 0
    assert json.loads(result.output)["type"] == "object"


def test_build_rejects_a_bad_model_and_writes_nothing(tmp_path: Path) -> None:
    result = run("build", str(BAD / "negative_mass.yaml"), "--out", str(tmp_path / "out"))
    assert result.exit_code == 1
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.compile
@pytest.mark.solve
def test_solve_builds_solves_and_saves(tmp_path: Path) -> None:
    model = tmp_path / "pendulum1.yaml"
    model.write_text(chain_yaml(1, nodes=20, torque_limit=10.0))
    out, saved = tmp_path / "gen", tmp_path / "res.npz"
    result = run("solve", str(model), "--out", str(out), "--param", "q_final=3.0",
                 "--option", "tol=1e-9", "--save", str(saved))
    assert result.exit_code == 0, result.output
    assert "Solve_Succeeded" in result.output
    res = Result.load(saved)
    assert res.success
    np.testing.assert_allclose(res.joint_angles[-1], [3.0], atol=1e-8)
    again = run("build", str(model), "--out", str(out))
    assert "up to date" in again.output


@pytest.mark.compile
def test_solve_reports_a_bad_parameter_without_traceback(tmp_path: Path) -> None:
    model = tmp_path / "pendulum1.yaml"
    model.write_text(chain_yaml(1, nodes=10))
    result = run("solve", str(model), "--out", str(tmp_path / "gen"), "--param", "q_final=1,2")
    assert result.exit_code == 1
    assert "q_final" in result.output and "expected 1 values, got 2" in result.output
    result = run("solve", str(model), "--out", str(tmp_path / "gen"), "--param", "nope=1")
    assert result.exit_code == 1 and "unknown parameter 'nope'" in result.output
