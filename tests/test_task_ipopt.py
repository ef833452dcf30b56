"""A task's default Ipopt options (task.ipopt) and the spatial cold-start default reach Ipopt from
the generated C driver itself, not only from the Python module.

The oracle is Ipopt: its iteration count under ``max_iter``, and its own list of the options a
solve was given (``print_user_options``, written to a file), read back after solves made directly
through the C functions with no option set from Python.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import LEG3D as SPATIAL_LEG

from absgen import load
from absgen.codegen import generate as codegen
from absgen.build.pipeline import build
from absgen.model import parse_model
from absgen.nlp.transcription import transcribe

ROOT = Path(__file__).resolve().parents[1]
PENDULUM2 = (ROOT / "examples" / "pendulum2.yaml").read_text(encoding="utf-8")

LEG3D = SPATIAL_LEG.replace("nodes: 10", "nodes: 4")
"""helpers.LEG3D at 4 nodes: the smallest spatial build with a floating base and a contact."""

WARM_PRESETS = [{"name": "warm_start_init_point", "type": "str", "value": "yes"},
                *({"name": n, "type": "num", "value": 1e-9} for n in
                  ("warm_start_bound_push", "warm_start_slack_bound_push", "warm_start_mult_bound_push"))]
"""The warm-start presets of a model without a barrier of its own (runtime WARM_START_OPTIONS)."""


def _with_task_options(text: str, block: str) -> str:
    """``text`` with ``task: ipopt:`` set to the YAML lines of ``block``."""
    return text.replace("\ntask:\n", "\ntask:\n  ipopt:\n" + block, 1)


def _raw_solve(solver, options: dict[str, int | str] | None = None, warm: bool = False) -> tuple[int, int]:
    """(status, iterations) of a solve through the C functions on a fresh handle: no option but
    ``options`` is set on it, so every other option Ipopt sees comes from the driver itself."""
    fn, ffi = solver._fn, solver._ffi
    handle = ffi.gc(fn["create"](), fn["free"])
    for key, value in (options or {}).items():
        setter = fn["set_option_str"] if isinstance(value, str) else fn["set_option_int"]
        assert setter(handle, key.encode(), value.encode() if isinstance(value, str) else value) == 0
    lay = solver.layout
    x0 = ffi.new("double[]", list(solver.initial_guess()))
    lam_g0 = ffi.new("double[]", lay["n_g"]) if warm else ffi.NULL
    status = fn["solve"](handle, x0, lam_g0, ffi.NULL)
    stats = ffi.new(solver._stats_type)
    fn["get_stats"](handle, stats)
    return status, stats.iterations


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_the_task_options_are_applied_by_the_c_driver_under_the_callers(tmp_path: Path) -> None:
    model = parse_model(_with_task_options(PENDULUM2, "    max_iter: 3\n"))
    folder = build(model, out=tmp_path).path
    layout = json.loads((folder / "layout.json").read_text())
    assert layout["ipopt"] == {"cold_start": [], "warm_start": WARM_PRESETS,
                               "task": [{"name": "max_iter", "type": "int", "value": 3}]}
    solver = load(folder)
    assert _raw_solve(solver, {"print_level": 0}) == (-1, 3)  # Maximum_Iterations_Exceeded after 3
    assert _raw_solve(solver, {"print_level": 0, "max_iter": 5}) == (-1, 5)  # the handle's own wins
    assert solver.solve().iterations == 3
    assert solver.solve(options={"max_iter": 4}).iterations == 4
    assert json.loads((build(parse_model(PENDULUM2), out=tmp_path / "plain").path / "layout.json").read_text())[
        "ipopt"] == {"cold_start": [], "warm_start": WARM_PRESETS, "task": []}


def _user_options(solver, tmp_path: Path, warm: bool) -> str:
    """The "List of user-set options" Ipopt writes for one raw solve (at most 1 iteration)."""
    out = tmp_path / ("warm.txt" if warm else "cold.txt")
    _raw_solve(solver, {"print_level": 0, "print_user_options": "yes", "file_print_level": 5,
                        "output_file": str(out), "max_iter": 1}, warm=warm)
    text = out.read_text()
    return text[text.index("List of user-set options"):text.index("List of user-set options") + 2000]


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_a_spatial_cold_start_gets_the_adaptive_barrier_in_c_unless_its_task_says_otherwise(tmp_path: Path) -> None:
    adaptive = load(build(parse_model(LEG3D), out=tmp_path / "a").path)
    cold, warm = _user_options(adaptive, tmp_path, False), _user_options(adaptive, tmp_path, True)
    assert "mu_strategy = adaptive" in " ".join(cold.split())
    assert "warm_start_init_point" not in cold
    # a warm start keeps the barrier and starts where the multipliers are (WARM_START_OPTIONS)
    assert "mu_strategy = adaptive" in " ".join(warm.split())
    assert "warm_start_init_point = yes" in " ".join(warm.split())
    assert "warm_start_bound_push = 1e-09" in " ".join(warm.split())
    # the task's own choice replaces the cold-start default (and the driver lists it first)
    files = codegen.generated_files(transcribe(parse_model(_with_task_options(LEG3D, "    mu_strategy: monotone\n"))))
    assert json.loads(files["layout.json"])["ipopt"] == {
        "cold_start": [], "warm_start": WARM_PRESETS, "task": [{"name": "mu_strategy", "type": "str", "value": "monotone"}]}
    driver = files["leg3d_solver.c"].decode()
    assert 'TASK_OPTIONS[1] = {\n    {"mu_strategy", OPTION_STR, "monotone", 0.0, 0}\n};' in driver
    assert "COLD_START_OPTIONS" not in driver


def test_compare_times_solves_with_the_tasks_options_over_the_spatial_default() -> None:
    """absgen compare hands every timing solve its options explicitly; the task's own must be
    among them (a sprint's monotone barrier over the spatial adaptive default), under --option."""
    from absgen.analysis import timing
    from absgen.cli import compare as command

    options = command._run_options(2, 1, 4, None, 8, None, True, 3, {"mu_strategy": "monotone", "max_iter": 50})
    assert options["ipopt"]["mu_strategy"] == "monotone" and options["ipopt"]["max_iter"] == 50
    assert command._run_options(2, 1, 4, None, 8, None, True, 3)["ipopt"]["mu_strategy"] == "adaptive"
    assert timing.ipopt_options({"max_iter": 7}, 3, {"max_iter": 50})["max_iter"] == 7


def test_compare_option_is_checked_before_anything_and_reaches_every_solve(tmp_path: Path) -> None:
    """absgen compare --option: a misspelt name or a bad value is exit 1 with nothing written;
    a good one is in the run's recorded options, over the model's own."""
    from click.testing import CliRunner

    from absgen.cli import compare as command
    from absgen.cli.main import main

    for bad, expected in (("max_wall_tme=300", "did you mean max_wall_time"), ("max_iter=-3", "max_iter"),
                          ("max_iter", "expected NAME=VALUE")):
        result = CliRunner().invoke(main, ["compare", str(ROOT / "examples" / "pendulum2.yaml"),
                                           "--out", str(tmp_path / "r"), "--option", bad])
        assert result.exit_code == 1 and expected in result.output, (bad, result.output)
        assert "Traceback" not in result.output and not (tmp_path / "r").exists()
    extra = command.checked_ipopt_options(("max_wall_time=300", "tol=1"))
    assert extra == {"max_wall_time": 300.0, "tol": 1.0}
    options = command._run_options(2, 1, 4, None, 8, None, True, 3, {"max_iter": 50}, {"max_iter": 7})
    assert options["ipopt"]["max_iter"] == 7 and options["ipopt"]["mu_strategy"] == "adaptive"


@pytest.mark.compile
def test_a_preset_table_of_every_value_type_compiles_strictly_and_holds_the_values(tmp_path: Path) -> None:
    """Text, integer and real presets reach the driver as one C table that compiles with
    -Werror -pedantic; a tiny C program prints the table back. (A free-text value such as
    output_file's can no longer come from a model file, tests/test_model_ipopt_allowlist.py; the
    text values left are Ipopt's own words, still written through the c_str filter.)"""
    import shutil
    import subprocess

    import casadi as ca

    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    model = parse_model(_with_task_options(LEG3D, "    mu_strategy: monotone\n    max_iter: 77\n    tol: 2.5e-7\n"))
    assert model.task.ipopt_options == (("mu_strategy", "monotone"), ("max_iter", 77), ("tol", 2.5e-7))
    files = codegen.generated_files(transcribe(model))
    codegen.write_files(tmp_path, files)
    driver = files["leg3d_solver.c"].decode()
    probe = tmp_path / "probe.c"
    include = Path(ca.__file__).parent / "include" / "coin-or"
    exe = tmp_path / "probe"
    compiled = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only",
                               "-I", str(tmp_path), "-I", str(include), str(tmp_path / "leg3d_solver.c")],
                              capture_output=True, text=True)
    assert compiled.returncode == 0, compiled.stderr
    # only the table is needed to read it back: compile the probe without linking Ipopt
    table = driver[driver.index("typedef struct {\n    char* key;"):]
    table = table[:table.index("} option;") + len("} option;")] + "\n" + \
        driver[driver.index("static const option TASK_OPTIONS"):].split("};", 1)[0] + "};\n"
    probe.write_text("#include <stdio.h>\n#include <stddef.h>\nenum option_type { OPTION_STR, OPTION_NUM, OPTION_INT };\n"
                     + table + "int main(void) { printf(\"%s %s %d %s %.9g\", TASK_OPTIONS[0].key, TASK_OPTIONS[0].str, "
                     "TASK_OPTIONS[1].integer, TASK_OPTIONS[2].key, TASK_OPTIONS[2].num); return 0; }\n")
    built = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", str(probe), "-o", str(exe)],
                           capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    assert subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout == "mu_strategy monotone 77 tol 2.5e-07"


def test_a_spatial_task_of_penalties_alone_gets_the_hessian_floor_on_both_starts() -> None:
    """PENALTY_ONLY_OPTIONS (min_hessian_perturbation 1e-4) joins the adaptive barrier for the
    drop tests (effort and time weights 0: a degenerate optimum), on the cold and the warm start;
    a spatial task with an effort term (the ball pendulum) and a planar one keep their defaults."""
    from absgen.model import load_model
    from absgen.nlp.layout import ipopt_entry

    floor = {"name": "min_hessian_perturbation", "type": "num", "value": 1e-4}
    adaptive = {"name": "mu_strategy", "type": "str", "value": "adaptive"}
    for name in ("monoped3d", "quadruped3d"):
        for form in ("absolute", "relative"):
            entry = ipopt_entry(transcribe(load_model(ROOT / "examples" / f"{name}.yaml"), form))["ipopt"]
            assert entry["cold_start"] == [adaptive, floor] and entry["warm_start"] == [adaptive, floor, *WARM_PRESETS]
    ball = ipopt_entry(transcribe(load_model(ROOT / "examples" / "pendulum_ball3d.yaml")))["ipopt"]
    assert ball["cold_start"] == [adaptive]
    assert ipopt_entry(transcribe(parse_model(PENDULUM2)))["ipopt"]["cold_start"] == []
    # the task's own value wins, as for any preset
    text = (ROOT / "examples" / "monoped3d.yaml").read_text(encoding="utf-8")
    own = parse_model(_with_task_options(text, "    min_hessian_perturbation: 1.0e-8\n"))
    entry = ipopt_entry(transcribe(own))["ipopt"]
    assert entry["cold_start"] == [adaptive] and {"name": "min_hessian_perturbation", "type": "num",
                                                   "value": 1e-8} in entry["task"]
