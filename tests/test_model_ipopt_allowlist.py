"""A model file is data: its ``task.ipopt`` may carry only algorithmic Ipopt options.

``absgen.runtime.MODEL_FILE_OPTIONS`` is the allow-list. Everything else the linked Ipopt takes
(``output_file`` truncates a file, ``hsllib`` loads a library, ``option_file_name`` reads one,
``derivative_test`` makes a solve run for minutes, ...) is refused wherever a model-supplied option
can arrive: ``absgen check`` and the loader (with file:line, field and reason), ``layout_of`` (the
C driver's preset table, for a Model built in Python), and the reader of a folder's layout.json
(even with build.json re-hashed). The person at the keyboard keeps every option: ``--option``,
``Solver.solve(options=...)``, ``NAME_set_option`` and ``absgen compare --option``.

The corpus is generated from the linked Ipopt's own option table (cached once per process): every
option, with a value its table entry admits, is tried in a model file, and exactly the allow-list
passes. Numbers are size-checked before any conversion: 10**400 is a ValueError, never an
OverflowError.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from helpers import valid_option_value

from absgen.cli import main
from absgen.model import ModelError, parse_model
from absgen.model.ipopt_options import casadi_ipopt_options
from absgen.runtime import MODEL_FILE_OPTIONS, DamagedFolderError, checked_option
from absgen.runtime.folder import check_layout_options

ROOT = Path(__file__).resolve().parents[1]
PENDULUM2 = (ROOT / "examples" / "pendulum2.yaml").read_text(encoding="utf-8")
TABLE = casadi_ipopt_options()
HUGE = 10**400

REFUSED = {
    "writes a file": ("output_file", "/tmp/absgen-must-not-exist.txt", "it writes or reads a file"),
    "appends to a file": ("file_append", "yes", "it writes or reads a file"),
    "file print level": ("file_print_level", 12, "it writes or reads a file"),
    "reads a file": ("option_file_name", "/etc/hostname", "it writes or reads a file"),
    "loads HSL": ("hsllib", "/tmp/evil.so", "it loads a shared library"),
    "loads Pardiso": ("pardisolib", "/tmp/evil.so", "it loads a shared library"),
    "HSL solver": ("linear_solver", "ma27", "may set it only to mumps, spral"),
    "Pardiso solver": ("linear_solver", "pardiso", "may set it only to mumps, spral"),
    "derivative test": ("derivative_test", "second-order", "it turns on a debugging mode"),
    "option documentation": ("print_options_documentation", "yes", "it turns on a debugging mode"),
    "debug print level": ("print_level", 12, "may set it only to 0, 1, 2, 3, 4, 5"),
    "finite differences": ("jacobian_approximation", "finite-difference-values", "it turns on a debugging mode"),
    "driver interface": ("skip_finalize_solution_call", "yes", "which absgen decides"),
    "huge integer": ("max_iter", HUGE, "expected an integer (32-bit), got an integer of 1329 bits"),
    "huge negative for a real": ("tol", -HUGE, "expected a finite number, got an integer of 1329 bits"),
}
"""One option of each refused class: (name, value, text the reason contains)."""

needs_table = pytest.mark.skipif(TABLE is None, reason="the casadi wheel's Ipopt option table is unreadable")


def _with_options(options: dict[str, object]) -> str:
    """pendulum2.yaml with ``task: ipopt:`` holding ``options`` (one per line, in order)."""
    lines = "".join(f"    {name}: {json.dumps(value) if isinstance(value, str) else value}\n"
                    for name, value in options.items())
    return PENDULUM2.replace("\ntask:\n", "\ntask:\n  ipopt:\n" + lines, 1)


def _refused_fields(options: dict[str, object]) -> dict[str, str]:
    """field name → message of every task.ipopt option the loader refuses in one model file."""
    try:
        parse_model(_with_options(options), source="m.yaml")
    except ModelError as exc:
        found = {}
        for problem in exc.problems:
            assert problem.path.startswith("task.ipopt."), problem
            found[problem.path.removeprefix("task.ipopt.")] = problem.message
        return found
    return {}


# ------------------------------------------------------------------ generated from the option table


@needs_table
def test_every_option_of_the_linked_ipopt_passes_in_a_model_file_only_if_allow_listed() -> None:
    names = sorted(TABLE)
    assert len(names) > 250
    refused: dict[str, str] = {}
    for start in range(0, len(names), 32):  # a model file holds at most 32 options
        batch = {name: valid_option_value(name, TABLE[name]) for name in names[start:start + 32]}
        refused.update(_refused_fields(batch))
    assert sorted(set(names) - set(refused)) == sorted(MODEL_FILE_OPTIONS)
    for name, message in refused.items():
        assert message.startswith("a model file may not set this option: it "), (name, message)
        assert message.endswith("set it at solve time instead (absgen solve --option, "
                                "Solver.solve(options=...) or NAME_set_option)"), (name, message)


@needs_table
def test_every_value_of_a_value_restricted_option_passes_only_if_allowed() -> None:
    restricted = {name: allowed for name, allowed in MODEL_FILE_OPTIONS.items() if allowed is not None}
    assert {"linear_solver", "print_level", "nlp_scaling_method", "linear_system_scaling"} <= set(restricted)
    for name, allowed in restricted.items():
        entry = TABLE[name]
        values = entry["values"] if entry["type"] == "string" else range(int(entry["lower"]), int(entry["upper"]) + 1)
        for value in values:
            refused = _refused_fields({name: value})
            assert (name in refused) == (value not in allowed), (name, value, refused)
            if name in refused:
                assert f"a model file may set it only to {', '.join(map(str, allowed))}" in refused[name]


def test_the_allow_list_names_options_of_the_linked_ipopt_and_nothing_that_touches_files() -> None:
    if TABLE is not None:
        assert set(MODEL_FILE_OPTIONS) <= set(TABLE)
    for name in MODEL_FILE_OPTIONS:
        assert not any(word in name for word in ("file", "lib", "derivative_test", "documentation")), name
    assert MODEL_FILE_OPTIONS["linear_solver"] == ("mumps", "spral")


# ------------------------------------------------------------------ absgen check and the loader


@needs_table
@pytest.mark.parametrize("case", list(REFUSED))
def test_absgen_check_refuses_each_class_with_line_field_and_reason(case: str, tmp_path: Path) -> None:
    name, value, reason = REFUSED[case]
    path = tmp_path / "model.yaml"
    path.write_text(_with_options({"mu_strategy": "monotone", name: value}), encoding="utf-8")
    result = CliRunner().invoke(main, ["check", str(path)])
    assert result.exit_code == 1, result.output
    line = _with_options({"mu_strategy": "monotone", name: value}).splitlines().index(
        next(t for t in _with_options({"mu_strategy": "monotone", name: value}).splitlines()
             if t.startswith(f"    {name}:"))) + 1
    first = result.output.splitlines()[0]
    assert first.startswith(f"{path}:{line}: task.ipopt.{name}: ") and reason in first, result.output
    assert "Traceback" not in result.output and "mu_strategy" not in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.yaml"]
    assert not Path("/tmp/absgen-must-not-exist.txt").exists()


def test_the_examples_task_options_still_load() -> None:
    from absgen.model import load_model

    for example in ("monoped3d_sprint.yaml", "quadruped3d_sprint.yaml"):
        assert load_model(ROOT / "examples" / example).task.ipopt_options == (("mu_strategy", "monotone"),)


# ------------------------------------------------------------------ codegen: the C preset table


def _pendulum_with(options: tuple[tuple[str, object], ...]):
    """pendulum2 as a Model built in Python with ``options``, bypassing the loader's check."""
    model = parse_model(PENDULUM2)
    return dataclasses.replace(model, task=dataclasses.replace(model.task, ipopt_options=options))


@pytest.mark.parametrize("case", list(REFUSED))
def test_a_model_built_in_python_cannot_put_a_refused_option_into_the_preset_table(case: str) -> None:
    from absgen.nlp.layout import ipopt_entry
    from absgen.nlp.transcription import transcribe

    name, value, reason = REFUSED[case]
    problem = transcribe(_pendulum_with((("max_iter", 7), (name, value))), nodes=3)
    with pytest.raises(ValueError, match=r"^pendulum2: task\.ipopt\.") as refused:
        ipopt_entry(problem)
    assert f"task.ipopt.{name}: " in str(refused.value) and reason in str(refused.value)
    assert ipopt_entry(transcribe(_pendulum_with((("max_iter", 7),)), nodes=3))["ipopt"]["task"] == [
        {"name": "max_iter", "type": "int", "value": 7}]


def test_generated_files_of_such_a_model_are_refused_before_any_driver_is_written() -> None:
    from absgen.codegen import generate as codegen
    from absgen.nlp.transcription import transcribe

    problem = transcribe(_pendulum_with((("output_file", "/tmp/absgen-must-not-exist.txt"),)), nodes=3)
    with pytest.raises(ValueError, match=r"task\.ipopt\.output_file: a model file may not set"):
        codegen.generated_files(problem)


# ------------------------------------------------------------------ layout.json's reader


def _layout_with(role: str, name: str, kind: str, value: object) -> dict:
    return {"ipopt": {"cold_start": [], "task": [], role: [{"name": name, "type": kind, "value": value}]}}


@pytest.mark.parametrize("case", list(REFUSED))
@pytest.mark.parametrize("role", ["task", "cold_start", "warm_start"])
def test_the_layout_reader_refuses_each_class(case: str, role: str) -> None:
    name, value, reason = REFUSED[case]
    kind = "str" if isinstance(value, str) else "num" if name == "tol" else "int"
    with pytest.raises(DamagedFolderError, match=rf"^layout\.json of p: ipopt\.{role}: option '{name}': ") as refused:
        check_layout_options(_layout_with(role, name, kind, value), "layout.json of p")
    assert reason.split(",")[0] in str(refused.value) and "rebuild" in str(refused.value)


@pytest.mark.parametrize("ipopt, expected", [
    ([], "must map cold_start, warm_start and task"),
    ({"task": {"output_file": "x"}}, "ipopt.task must be a list"),
    ({"task": [["output_file", "x"]]}, 'expected {"name", "type", "value"} entries'),
    ({"task": [{"name": "max_iter", "type": "str", "value": 3}]}, "'max_iter': expected a string"),
    ({"task": [{"name": "max_iter", "type": "int", "value": "3"}]}, "'max_iter': expected a number (integer)"),
    ({"task": [{"name": "max_iter", "type": "bool", "value": 3}]}, "has type 'bool'"),
    ({"task": [{"name": 7, "type": "int", "value": 3}]}, "keys must be Ipopt option names"),
    ({"task": [{"name": "tol", "type": "num", "value": float("inf")}]}, "expected a finite number"),
    ({"extra": []}, "must map cold_start, warm_start and task"),
])
def test_the_layout_reader_refuses_malformed_presets(ipopt: object, expected: str) -> None:
    with pytest.raises(DamagedFolderError, match="rebuild") as refused:
        check_layout_options({"ipopt": ipopt}, "layout.json of p")
    assert expected in str(refused.value)
    check_layout_options({"ipopt": {"cold_start": [{"name": "mu_strategy", "type": "str", "value": "adaptive"}],
                                    "task": [{"name": "tol", "type": "num", "value": 1e-6}]}}, "here")
    check_layout_options({}, "here")


LOAD_SCRIPT = """
import sys
import absgen
try:
    absgen.load(sys.argv[1]).solve(options={"max_iter": 1})
except Exception as exc:
    print(f"{type(exc).__name__}: {exc}")
    sys.exit(3)
print("loaded and solved")
"""


@pytest.mark.compile
def test_a_tampered_layout_with_rehashed_checksums_cannot_smuggle_output_file_in(built, tmp_path: Path) -> None:
    folder = tmp_path / "copy"
    shutil.copytree(built(2, "relative").path, folder, ignore=shutil.ignore_patterns("__pycache__"))
    written = tmp_path / "truncated.txt"
    layout = json.loads((folder / "layout.json").read_text())
    layout["ipopt"] = {"cold_start": [], "task": [{"name": "output_file", "type": "str", "value": str(written)}]}
    (folder / "layout.json").write_text(json.dumps(layout))
    record = json.loads((folder / "build.json").read_text())
    record["files"]["layout.json"] = hashlib.sha256((folder / "layout.json").read_bytes()).hexdigest()
    (folder / "build.json").write_text(json.dumps(record))
    proc = subprocess.run([sys.executable, "-c", LOAD_SCRIPT, str(folder)], capture_output=True, text=True,
                          timeout=120, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert ("DamagedFolderError" in proc.stdout and "ipopt.task: option 'output_file': a model file may not set"
            in proc.stdout), proc.stdout
    assert not written.exists()


# ------------------------------------------------------------------ the person at the keyboard


@pytest.fixture(scope="module")
def pendulum(built):
    from absgen import load

    return load(built(2, "relative").path)


@pytest.mark.compile
@pytest.mark.solve
def test_solve_options_set_any_option_and_numbers_are_size_checked(pendulum, tmp_path: Path) -> None:
    log = tmp_path / "run.log"
    res = pendulum.solve(options={"output_file": str(log), "file_print_level": 3, "max_iter": 2})
    assert res.iterations == 2 and "Number of Iterations" in log.read_text()
    for options, pattern in (({"max_iter": HUGE}, r"'max_iter': expected an integer \(32-bit\), got an integer of"),
                             ({"max_iter": -HUGE}, r"'max_iter': expected an integer \(32-bit\)"),
                             ({"tol": HUGE}, r"'tol': expected a finite number, got an integer of 1329 bits"),
                             ({"tol": 1e400}, r"'tol': expected a finite number, got inf")):
        with pytest.raises(ValueError, match=pattern):
            pendulum.solve(options=options)


@pytest.mark.compile
@pytest.mark.solve
def test_the_c_setter_takes_a_file_option(pendulum, tmp_path: Path) -> None:
    fn, ffi = pendulum._fn, pendulum._ffi
    handle = ffi.gc(fn["create"](), fn["free"])
    log = tmp_path / "c.log"
    assert fn["set_option_str"](handle, b"output_file", str(log).encode()) == 0
    assert fn["set_option_int"](handle, b"file_print_level", 3) == 0
    assert fn["set_option_int"](handle, b"max_iter", 1) == 0
    assert fn["set_option_str"](handle, b"sb", b"yes") == 0
    assert fn["set_option_int"](handle, b"print_level", 0) == 0
    fn["solve"](handle, ffi.new("double[]", list(pendulum.initial_guess())), ffi.NULL, ffi.NULL)
    del handle  # Ipopt closes (and flushes) its output file when the handle is freed
    assert "Number of Iterations" in log.read_text()


@pytest.mark.compile
@pytest.mark.solve
def test_absgen_solve_option_writes_the_log_and_refuses_a_huge_number(built, tmp_path: Path) -> None:
    folder = str(built(2, "relative").path)
    log = tmp_path / "run.log"
    result = CliRunner().invoke(main, ["solve", folder, "--option", f"output_file={log}", "--option", "file_print_level=5",
                                       "--no-audit", "--quiet"])
    assert result.exit_code == 0 and "Traceback" not in result.output, result.output
    assert "Number of Iterations" in log.read_text()
    result = CliRunner().invoke(main, ["solve", folder, "--option", "max_iter=1" + "0" * 400])
    assert result.exit_code == 1 and "max_iter" in result.output and "32-bit" in result.output, result.output
    assert "Traceback" not in result.output and "OverflowError" not in result.output


def test_compare_option_takes_a_file_option_and_refuses_a_huge_number() -> None:
    from absgen.cli import compare as command
    from absgen.cli.common import UsageProblem

    assert command.checked_ipopt_options(("output_file=run.log",)) == {"output_file": "run.log"}
    with pytest.raises(UsageProblem, match=r"--option tol: option 'tol': expected a finite number"):
        command.checked_ipopt_options(("tol=-1" + "0" * 400,))


def test_checked_option_never_overflows() -> None:
    for value in (HUGE, -HUGE, 2**1024, -(2**1024)):
        for table in (TABLE, None):
            for name in ("max_iter", "tol", "mu_init"):
                with pytest.raises(ValueError, match=rf"option '{name}': expected "):
                    checked_option(name, value, table)
