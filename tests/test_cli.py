"""The command line as a user meets it: exit codes, messages, and what lands on disk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from absgen.cli.main import main
from absgen.model import chain_yaml
from absgen.runtime import Iteration, Result

from conftest import EXAMPLES

BAD = Path(__file__).parent / "models" / "bad"


def run(*args: str) -> "CliRunner.invoke":
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_every_command_has_help() -> None:
    for command in ([], ["check"], ["build"], ["solve"], ["plot"], ["schema"], ["sweep"]):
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
    assert res.model_file == str(model.resolve())   # what view / export / plot read without --model
    again = run("build", str(model), "--out", str(out))
    assert "up to date" in again.output
    from_folder = run("solve", str(out / "pendulum1"), "--quiet", "--save", str(saved))
    assert from_folder.exit_code == 0 and Result.load(saved).model_file is None   # a folder knows no file


@pytest.mark.compile
def test_solve_builds_with_the_scheme_asked_for(tmp_path: Path) -> None:
    """--scheme reaches the build (layout.json records it, 2 points per interval for
    Hermite–Simpson) and is refused, before any work, on a folder built already."""
    import json

    model = tmp_path / "pendulum1.yaml"
    model.write_text(chain_yaml(1, nodes=8, torque_limit=10.0))
    out = tmp_path / "gen"
    result = run("solve", str(model), "--out", str(out), "--param", "q_final=3.0", "--scheme", "hermite_simpson",
                 "--no-audit")
    assert result.exit_code == 0, result.output
    folder = next(out.iterdir())
    layout = json.loads((folder / "layout.json").read_text())
    assert (layout["collocation"]["scheme"], layout["N"]) == ("hermite_simpson", 2 * 7 + 1)
    again = run("solve", str(folder), "--scheme", "radau3")
    assert again.exit_code == 1 and "--scheme applies to a model file" in again.output


@pytest.mark.compile
def test_solve_reports_a_bad_parameter_without_traceback(tmp_path: Path) -> None:
    model = tmp_path / "pendulum1.yaml"
    model.write_text(chain_yaml(1, nodes=10))
    result = run("solve", str(model), "--out", str(tmp_path / "gen"), "--param", "q_final=1,2")
    assert result.exit_code == 1
    assert "q_final" in result.output and "expected 1 values, got 2" in result.output
    result = run("solve", str(model), "--out", str(tmp_path / "gen"), "--param", "nope=1")
    assert result.exit_code == 1 and "unknown parameter 'nope'" in result.output


# --- user mistakes: a message and exit status 1, never a traceback ---------------------------

def test_solve_on_a_parent_folder_names_the_generated_folders_in_it(built) -> None:
    folder = built(1, "relative").path
    result = run("solve", str(folder.parent))
    assert result.exit_code == 1, result.output
    assert "holds generated folders" in result.output and folder.name in result.output
    assert "Traceback" not in result.output


def test_solve_on_a_folder_that_is_not_generated(tmp_path: Path) -> None:
    result = run("solve", str(tmp_path))
    assert result.exit_code == 1
    assert "not a generated absgen folder" in result.output


@pytest.mark.compile
def test_solve_on_a_damaged_folder_says_rebuild(built, tmp_path: Path) -> None:
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(built(1, "relative").path, broken)
    (broken / "layout.json").write_text("{not json")
    result = run("solve", str(broken))
    assert result.exit_code == 1 and "cannot load this generated folder" in result.output
    assert "--force" in result.output
    nomodule = tmp_path / "nomodule"
    shutil.copytree(built(1, "relative").path, nomodule)
    for lib in nomodule.glob("*.so"):
        lib.unlink()
    result = run("solve", str(nomodule))
    assert result.exit_code == 1 and "cannot load this generated folder" in result.output


@pytest.mark.compile
def test_save_destination_is_checked_before_solving(built, tmp_path: Path) -> None:
    folder = str(built(1, "relative").path)
    result = run("solve", folder, "--save", "/proc/nope/x.npz")
    assert result.exit_code == 1
    assert "--save /proc/nope/x.npz: folder /proc/nope does not exist" in result.output
    assert "solve results" not in result.output and "solving" not in result.output
    result = run("solve", folder, "--save", str(tmp_path))
    assert result.exit_code == 1 and "Traceback" not in result.output


@pytest.mark.compile
@pytest.mark.parametrize("args, message", [
    (["--param", "h=nan"], "--param h: expected finite numbers, got 'nan'"),
    (["--param", "h=fast"], "--param h: expected comma-separated numbers, got 'fast'"),
    (["--param", "=3"], "expected NAME=VALUE"),
    (["--option", "tol"], "--option 'tol': expected NAME=VALUE"),
    (["--option", "tol=abc"], "option 'tol': expected a number"),
    (["--nodes", "many"], "'many' is not a valid integer"),
    (["--guess", "/etc/hostname"], "not a result written by `absgen solve --save`"),
    (["--guess", "/no/such.npz"], "--guess /no/such.npz: no such file"),
    (["--guess", "x.npz", "--seeds", "2"], "--guess and --seeds"),
])
def test_solve_rejects_bad_values_with_status_1(built, args: list[str], message: str) -> None:
    result = run("solve", str(built(1, "relative").path), *args)
    assert result.exit_code == 1, result.output
    assert message in result.output
    assert "solve results" not in result.output


def test_unknown_command_and_bad_integer_are_user_errors_not_build_failures() -> None:
    assert run("nosuchcommand").exit_code == 1
    assert run("build", str(EXAMPLES / "pendulum2.yaml"), "--nodes", "x").exit_code == 1


def test_bad_name_is_rejected_with_the_rule_and_nothing_is_written(tmp_path: Path) -> None:
    from absgen.model.names import NAME_RULE

    out = tmp_path / "gen"
    result = run("build", str(EXAMPLES / "pendulum2.yaml"), "--out", str(out), "--name", "two__links")
    assert result.exit_code == 1
    assert "--name" in result.output and NAME_RULE in result.output.replace("\n", " ")
    assert not out.exists()


def test_size_limit_model_error_from_build_is_printed_like_check(tmp_path: Path, monkeypatch) -> None:
    from absgen.build import pipeline as build_module
    from absgen.model import ModelError, ModelProblem

    def too_big(*args, **kwargs):
        raise ModelError([ModelProblem("m.yaml", 3, "--nodes", "about 9e9 bytes [est.], limit 8e9")])

    monkeypatch.setattr(build_module, "build", too_big)
    result = run("build", str(EXAMPLES / "pendulum2.yaml"), "--out", str(tmp_path / "gen"))
    assert result.exit_code == 1
    assert "m.yaml:3: --nodes: about 9e9 bytes [est.], limit 8e9" in result.output
    assert "cannot build this model here" in result.output


def test_failed_compilation_exits_2_and_keeps_brackets(tmp_path: Path, monkeypatch) -> None:
    from absgen.build import pipeline as build_module

    def fails(*args, **kwargs):
        raise build_module.BuildError("gcc said [-Werror] in x.c")

    monkeypatch.setattr(build_module, "build", fails)
    result = run("build", str(EXAMPLES / "pendulum2.yaml"), "--out", str(tmp_path / "gen"))
    assert result.exit_code == 2
    assert "[-Werror]" in result.output


@pytest.mark.slow
@pytest.mark.compile
def test_build_says_which_formulation_it_replaced(tmp_path: Path) -> None:
    model = tmp_path / "pendulum1.yaml"
    model.write_text(chain_yaml(1, nodes=10))
    out = tmp_path / "gen"
    first = run("build", str(model), "--out", str(out), "-f", "absolute")
    assert first.exit_code == 0 and "replaced" not in first.output
    second = run("build", str(model), "--out", str(out), "-f", "relative")
    assert second.exit_code == 0
    assert "replaced the absolute build in" in second.output and "with the relative one" in second.output


def test_every_command_lists_its_exit_statuses() -> None:
    for command, statuses in ((["build"], "2 the C compilation failed"), (["solve"], "3 a solve"),
                              (["check"], "1 otherwise"), (["compare"], "2 build failed"),
                              (["plot"], "1 user error")):
        text = run(*command, "--help").output.replace("\n", " ")
        assert "Exit status" in text and statuses in text, command


def test_missing_matplotlib_message_keeps_the_brackets(monkeypatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    result = run("compare", str(EXAMPLES / "pendulum2.yaml"), "--out", "/tmp/absgen-never-written")
    assert result.exit_code == 1
    assert "pip install '.[plot]'" in result.output and "absgen[plot]" in result.output


# --- progress of long solves ------------------------------------------------------------------


def iterations(times: list[float]) -> list[Iteration]:
    return [Iteration(k, 10.0 / (k + 1), 1e-2 / (k + 1), 1e-3, 0.1, t) for k, t in enumerate(times)]


def test_plain_progress_prints_about_once_per_second_and_the_last_iteration() -> None:
    import io

    from rich.console import Console

    from absgen.cli.progress import solve_display

    buf = io.StringIO()
    console = Console(file=buf, force_terminal=False, width=200)
    with solve_display(console, "chain (absolute)", quiet=False) as show:
        for it in iterations([0.0, 0.3, 0.6, 1.1, 1.5, 2.4, 2.6]):
            assert show(it) is True
    lines = buf.getvalue().splitlines()
    assert lines[0] == "solving chain (absolute)"
    printed = [int(line.split("iteration")[1].split()[0]) for line in lines[1:]]
    assert printed == [0, 3, 5, 6]  # first, each ≥ 1 s after the previous print, the last
    assert "objective 2.5 " in lines[2] and "inf_pr 2.5e-03" in lines[2] and "1.1 s" in lines[2]


def test_live_progress_rewrites_the_status_line() -> None:
    import io

    from rich.console import Console

    from absgen.cli.progress import solve_display

    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=200)
    with solve_display(console, "chain (relative)", quiet=False) as show:
        assert show.live
        show(iterations([0.0, 0.4])[1])
        line = str(show.status.status)
        assert line.startswith("chain (relative)  it 1  obj 5 ") and line.endswith("0.4 s")
        assert len(line) <= 80


def test_quiet_gives_no_callback_and_prints_nothing() -> None:
    import io

    from rich.console import Console

    from absgen.cli.progress import solve_display

    buf = io.StringIO()
    with solve_display(Console(file=buf), "x", quiet=True) as show:
        assert show is None
    assert buf.getvalue() == ""


class ProgressSolver:
    """A real compiled solver whose solve() first reports fake iterations (contract 7's
    ``progress=`` argument), so the CLI's wiring is tested even before the runtime has it."""

    def __init__(self, solver) -> None:
        self._solver = solver
        self.calls = 0

    def __getattr__(self, name: str):
        return getattr(self._solver, name)

    def solve(self, params=None, guess=None, options=None, warm_start=None, progress=None):
        if progress is not None:
            for it in iterations([0.0, 1.0, 2.0]):
                self.calls += 1
                progress(it)
        return self._solver.solve(params=params, guess=guess, options=options)


@pytest.mark.compile
@pytest.mark.solve
def test_solve_shows_progress_when_piped_and_quiet_silences_it(built, monkeypatch) -> None:
    from absgen.cli import solve as cli_solve
    from absgen.runtime import load

    folder = built(1, "relative").path
    fake = ProgressSolver(load(folder))
    monkeypatch.setattr(cli_solve, "load_solver_folder", lambda _: fake)
    result = run("solve", str(folder))
    assert result.exit_code == 0, result.output
    assert fake.calls == 3
    assert result.output.count("): iteration ") == 3 and "2.0 s" in result.output
    fake.calls = 0
    quiet = run("solve", str(folder), "--quiet")
    assert quiet.exit_code == 0 and fake.calls == 0 and "): iteration" not in quiet.output


@pytest.mark.compile
@pytest.mark.solve
def test_real_solve_reports_its_iterations_when_piped(built) -> None:
    result = run("solve", str(built(2, "relative").path))
    assert result.exit_code == 0, result.output
    lines = [line for line in result.output.splitlines() if "): iteration" in line]
    assert lines and lines[0].split("iteration")[1].split()[0] == "0"
    final = int(lines[-1].split("iteration")[1].split()[0])
    table_iterations = next(line for line in result.output.splitlines() if "│ iterations" in line)
    assert str(final) in table_iterations  # the last line shown is the last iteration


# --- warm start from a saved result, and Ipopt's own messages ---------------------------------

@pytest.mark.compile
@pytest.mark.solve
def test_guess_warm_starts_from_a_saved_result(built, tmp_path: Path) -> None:
    folder = str(built(2, "relative").path)
    saved = tmp_path / "cold.npz"
    cold = run("solve", folder, "--quiet", "--save", str(saved))
    assert cold.exit_code == 0, cold.output
    warm_file = tmp_path / "warm.npz"
    warm = run("solve", folder, "--quiet", "--guess", str(saved), "--save", str(warm_file))
    assert warm.exit_code == 0, warm.output
    before, after = Result.load(saved), Result.load(warm_file)
    assert after.iterations < before.iterations / 3  # started at the optimum, primal and dual
    np.testing.assert_allclose(after.objective, before.objective, rtol=1e-6)


@pytest.mark.compile
@pytest.mark.solve
def test_guess_from_another_problem_is_refused(built, tmp_path: Path) -> None:
    saved = tmp_path / "abs.npz"
    assert run("solve", str(built(2, "absolute").path), "-q", "--save", str(saved)).exit_code == 0
    result = run("solve", str(built(2, "relative").path), "--guess", str(saved))
    assert result.exit_code == 1
    assert "--guess" in result.output and "absolute" in result.output and "relative" in result.output


@pytest.mark.compile
def test_an_unknown_ipopt_option_is_reported_once(built) -> None:
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "absgen.cli.main", "solve", str(built(1, "relative").path),
                           "--option", "no_such_option=1"], capture_output=True, text=True, timeout=120)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 1, text
    assert "Traceback" not in text
    assert text.count("no_such_option") == 1, text


@pytest.mark.compile
def test_a_notebook_cell_gets_plain_progress_not_spinner_frames(built) -> None:
    """A Jupyter kernel runs `!absgen solve` with FORCE_COLOR=1 and stderr a pipe (ipykernel
    sets it, measured): rich takes that for a terminal, so the status line would be printed
    frame by frame. The progress must be the plain lines of a non-terminal instead."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "FORCE_COLOR": "1", "CLICOLOR_FORCE": "1", "TERM": "xterm-color"}
    proc = subprocess.run([sys.executable, "-m", "absgen.cli", "solve", str(built(1, "relative").path)],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "\x1b[2K" not in proc.stderr and "\r" not in proc.stderr, proc.stderr[:400]
    assert "solving " in proc.stderr and "): iteration    0 " in proc.stderr


def test_save_with_both_formulations_names_two_files_checked_up_front(tmp_path: Path) -> None:
    from absgen.cli.common import UsageProblem
    from absgen.cli.solve import save_paths

    paths = save_paths(str(tmp_path / "swing.npz"), True, ["absolute", "relative"])
    assert paths == {"absolute": tmp_path / "swing_absolute.npz", "relative": tmp_path / "swing_relative.npz"}
    with pytest.raises(UsageProblem, match="does not exist"):
        save_paths(str(tmp_path / "missing" / "swing.npz"), True, ["absolute", "relative"])


# ------------------------------------- result files are data, outputs never overwrite inputs (issue 17)


def _cli_in_subprocess(*args: str, timeout: float = 60) -> tuple[int, str]:
    """(exit status, output) of the CLI in a fresh interpreter, with a timeout: a command that
    would block (reading a FIFO) fails the test instead of hanging the suite."""
    import subprocess
    import sys

    from conftest import REPO

    proc = subprocess.run([sys.executable, "-m", "absgen.cli", *args], capture_output=True, text=True,
                          timeout=timeout, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    return proc.returncode, proc.stdout + proc.stderr


@pytest.mark.compile
def test_a_fifo_as_result_is_refused_without_blocking(built, tmp_path: Path) -> None:
    import os

    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    for args in (["plot", str(fifo)], ["solve", str(built(1, "relative").path), "--guess", str(fifo)]):
        code, text = _cli_in_subprocess(*args)
        assert code == 1, text
        assert "a FIFO (named pipe), not a regular file" in text and "Traceback" not in text, text
        assert len(text.strip().splitlines()) == 1, text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe.npz"]


@pytest.fixture()
def saved_result(built, tmp_path: Path) -> Path:
    path = tmp_path / "r.npz"
    built(2, "relative")  # the folder solves it
    from absgen.runtime import load

    load(built(2, "relative").path).solve(options={"max_iter": 3}).save(path)
    return path


def _forge(saved: Path, **changes) -> Path:
    """``saved`` with entries replaced (``layout`` / ``meta`` as functions of their dict)."""
    import json

    with np.load(saved) as data:
        entries = {k: np.array(data[k]) for k in data.files}
    for key in ("layout", "meta"):
        if key in changes:
            entries[key] = np.array(json.dumps(changes.pop(key)(json.loads(str(entries[key])))))
    entries.update(changes)
    forged = saved.with_name("forged.npz")
    with open(forged, "wb") as f:
        np.savez(f, **entries)
    return forged


@pytest.mark.compile
@pytest.mark.parametrize("change, message", [
    ({"layout": lambda d: [d]}, "layout: expected a JSON object, got list"),
    ({"layout": lambda d: {**d, "N": "40"}}, "layout N: expected an integer"),
    ({"params": np.zeros(0)}, "params: expected 10 values"),
    ({"x": np.zeros(320, complex)}, "x: expected real numbers, got dtype complex128"),
    ({"lam_g": np.zeros(5)}, "lam_g: expected 246 values"),
    ({"layout": lambda d: {**d, "dimension": 3}}, "layout dimension: says 3D"),
    ({"meta": lambda d: {**d, "status": "Solve_Succeeded"}}, "meta status: not a valid value"),
], ids=["layout-list", "N-string", "params-empty", "x-complex", "lam_g-short", "2d-labelled-3d", "status-text"])
def test_forged_results_are_refused_by_plot_and_guess(built, saved_result: Path, change: dict,
                                                       message: str) -> None:
    pytest.importorskip("matplotlib")
    forged = _forge(saved_result, **change)
    for args in (["plot", str(forged)], ["solve", str(built(2, "relative").path), "--guess", str(forged)]):
        result = run(*args)
        assert result.exit_code == 1, result.output
        assert message in result.output and str(forged) in result.output, result.output
        assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    assert not forged.with_suffix(".png").exists()


@pytest.mark.compile
def test_solve_refuses_to_save_over_its_inputs(built, saved_result: Path, tmp_path: Path) -> None:
    folder = built(2, "relative").path
    layout = (folder / "layout.json").read_bytes()
    before = saved_result.read_bytes()
    for args, message in [(["--guess", str(saved_result), "--save", str(saved_result)], "--save"),
                          (["--save", str(folder / "layout.json")], "would replace a file inside TARGET")]:
        result = run("solve", str(folder), "--quiet", *args)
        assert result.exit_code == 1, result.output
        assert message in result.output and "which this command reads" in result.output
        assert "solve results" not in result.output
    assert saved_result.read_bytes() == before and (folder / "layout.json").read_bytes() == layout
    model = tmp_path / "chain.yaml"
    model.write_text(chain_yaml(1))
    result = run("solve", str(model), "--out", str(tmp_path / "gen"), "--save", str(model))
    assert result.exit_code == 1 and "is TARGET" in result.output, result.output
    assert model.read_text() == chain_yaml(1) and not (tmp_path / "gen").exists()


def test_build_and_compare_refuse_a_folder_that_holds_the_model(tmp_path: Path) -> None:
    inside = tmp_path / "pendulum1"
    inside.mkdir()
    model = inside / "m.yaml"
    model.write_text(chain_yaml(1))
    result = run("build", str(model), "--out", str(tmp_path), "--name", inside.name)
    assert result.exit_code == 1 and "holds MODEL" in result.output, result.output
    pytest.importorskip("matplotlib")
    result = run("compare", str(model), "--out", str(inside), "--skip-solve")
    assert result.exit_code == 1 and "holds MODEL" in result.output, result.output
    assert model.read_text() == chain_yaml(1) and sorted(p.name for p in inside.iterdir()) == ["m.yaml"]

