"""Hostile input to the runtime: every number handed to C is checked in Python first.

Each case here used to reach C: a NaN, a complex or a None silently converted, a negative time
step reported Solve_Succeeded, h = 1e308 hung MUMPS, NaN multipliers crashed Ipopt, an option key
was cut at a NUL, an unknown option was printed twice. Now each is a TypeError or ValueError
that names the argument, what is allowed and what was given, raised before any C call.

Also here: parameter ranges in layout.json (contract 6); damaged folders (edited layout.json,
another model's layout, a truncated module, a missing build.json), each loaded in a subprocess so
that a crash fails the test instead of killing pytest; results that report only what was computed
(a model that fails before iterating); the progress callback (contract 7); absgen.analysis.consistency.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from absgen.nlp.layout import layout_of
from absgen.model import load_model
from absgen.nlp.transcription import PARAM_RANGES, transcribe
from absgen.runtime import load
from conftest import EXAMPLES, REPO, chain


def _layout(model, formulation="absolute"):
    from absgen.codegen.generate import kernel_functions

    problem = transcribe(model, formulation, nodes=3)
    return layout_of(problem, kernel_functions(problem))


@pytest.mark.parametrize("model", [lambda: chain(2), lambda: load_model(EXAMPLES / "monoped2d.yaml")],
                         ids=["pendulum2", "monoped2d"])
def test_every_parameter_has_a_range_holding_its_default(model):
    layout = _layout(model())
    assert layout["params"], "no parameters"
    for entry in layout["params"]:
        lo, hi = PARAM_RANGES[entry["name"]]
        assert entry["lower"] == [lo] * entry["size"] and entry["upper"] == [hi] * entry["size"]
        for value, a, b in zip(entry["default"], entry["lower"], entry["upper"]):
            assert (a is None or a <= value) and (b is None or value <= b)
            assert all(math.isfinite(v) for v in (a, b) if v is not None)
    names = {e["name"] for e in layout["params"]}
    assert {"h", "effort_weight"} <= names


def test_ranges_are_the_documented_ones():
    """Hand-written from docs/architecture.md: a step is positive, weights are never negative."""
    assert PARAM_RANGES["h"] == (1e-6, 10.0)
    for weight in ("effort_weight", "time_weight", "penalty_weight", "contact_penalties"):
        assert PARAM_RANGES[weight][0] == 0.0


# ------------------------------------------------------------------ arrays handed to C (item 2)


@pytest.fixture(scope="module")
def pendulum(built):
    return load(built(2, "relative").path)


@pytest.fixture(scope="module")
def monoped(build_root):
    from absgen.build.pipeline import build

    report = build(load_model(EXAMPLES / "monoped2d.yaml"), out=build_root, nodes=12, name="monoped_hostile")
    return load(report.path)


@pytest.mark.parametrize(("params", "error", "pattern"), [
    ({"h": None}, TypeError, r"params\['h'\]: expected real numbers, got None"),
    ({"h": "0.05"}, TypeError, r"params\['h'\].*real numbers"),
    ({"h": True}, TypeError, r"params\['h'\]"),
    ({"h": 0.05 + 0.01j}, TypeError, r"params\['h'\].*complex"),
    ({"h": -0.04}, ValueError, r"params\['h'\]: expected a value in \[1e-6, 10\], got -0.04"),
    ({"h": 1e308}, ValueError, r"params\['h'\]: expected a value in \[1e-6, 10\], got 1e\+308"),
    ({"h": float("nan")}, ValueError, r"params\['h'\]: expected finite numbers, got nan"),
    ({"effort_weight": -1}, ValueError, r"params\['effort_weight'\]: expected a value in \[0, 1e8\], got -1"),
    ({"q_final": [0.0, float("inf")]}, ValueError, r"params\['q_final'\].*finite.*\[1\]"),
    ({"q_final": [0.0, 1e4]}, ValueError, r"params\['q_final'\]\[1\]: expected a value in \[-1000, 1000\]"),
    ({"q_final": [[0.0, None]]}, TypeError, r"params\['q_final'\].*None"),
], ids=["None", "str", "bool", "complex", "negative-h", "huge-h", "nan-h", "negative-weight", "inf-entry",
        "out-of-range-entry", "None-entry"])
def test_bad_parameters_are_refused_naming_them(pendulum, params, error, pattern):
    with pytest.raises(error, match=pattern):
        pendulum.solve(params=params)


def test_parameters_must_be_a_mapping_of_names(pendulum):
    with pytest.raises(TypeError, match=r"params: expected a mapping .*got list"):
        pendulum.solve(params=[1, 2])
    with pytest.raises(TypeError, match=r"params: keys must be parameter names"):
        pendulum.solve(params={1: 2})


def test_range_ends_are_accepted(pendulum):
    """Inclusive ranges: the ends themselves solve (a long, slow swing at h = 10 s is still a task)."""
    res = pendulum.solve(params={"effort_weight": 0.0}, options={"max_iter": 5})
    assert res.params[pendulum.layout["params"][-1]["offset"]] == 0.0
    assert pendulum.param_vector({"h": 1e-6})[0] == 1e-6 and pendulum.param_vector({"h": 10})[0] == 10


def test_complex_and_non_finite_guesses_are_refused(pendulum):
    x = pendulum.initial_guess()
    with pytest.raises(TypeError, match=r"guess: expected real numbers, got complex"):
        pendulum.solve(guess=x + 1e-3j)
    bad = x.copy()
    bad[pendulum.layout["nz"] * 3 + 1] = np.nan
    with pytest.raises(ValueError, match=r"guess\[25\] \(node 3, q\[1\] 'joint2'\)|guess\[\d+\] \(node 3, q\[1\]"):
        pendulum.solve(guess=bad)
    with pytest.raises(TypeError, match=r"guess\['u'\].*None"):
        pendulum.solve(guess={"u": [[None, 0.0]] * pendulum.layout["N"]})
    with pytest.raises(TypeError, match=r"guess: keys must be variable block names"):
        pendulum.solve(guess={0: x})


def test_nan_multipliers_in_a_warm_start_are_refused(monoped):
    """Used to segfault inside Ipopt (monoped2d, lam_g set to NaN, solve(guess=r))."""
    res = monoped.solve(options={"max_iter": 3})
    for name in ("lam_g", "lam_x"):
        damaged = monoped.solve(options={"max_iter": 3})
        getattr(damaged, name)[:] = np.nan
        with pytest.raises(ValueError, match=rf"guess\.{name}: expected finite numbers, got nan"):
            monoped.solve(guess=damaged)
    assert monoped.solve(guess=res, options={"max_iter": 3}).x.shape == res.x.shape  # handle still fine


def test_bad_bounds_are_refused(pendulum):
    n_x = pendulum.layout["n_x"]
    before = pendulum.bounds()
    with pytest.raises(ValueError, match=r"lbx: expected no NaN, got nan at lbx\[0\] \(node 0"):
        pendulum.set_bounds(lbx=np.full(n_x, np.nan))
    lbx, ubx = np.full(n_x, -1.0), np.full(n_x, 1.0)
    lbx[9] = 2.0
    with pytest.raises(ValueError, match=r"expected lbx <= ubx, got lbx = 2.0, ubx = 1.0 at lbx\[9\]"):
        pendulum.set_bounds(lbx, ubx)
    with pytest.raises(ValueError, match=r"lbx < inf"):
        pendulum.set_bounds(lbx=np.full(n_x, np.inf), ubx=np.full(n_x, np.inf))
    with pytest.raises(TypeError, match=r"ubx: expected real numbers, got complex"):
        pendulum.set_bounds(ubx=np.ones(n_x) * 1j)
    # a side left out is checked against the handle's current other side
    with pytest.raises(ValueError, match=r"lbx <= ubx"):
        pendulum.set_bounds(lbx=np.full(n_x, 1e3))
    after = pendulum.bounds()
    assert all(np.array_equal(a, b) for a, b in zip(before, after)), "a refused set_bounds changed the handle"


def test_evaluation_inputs_are_checked(pendulum):
    x = pendulum.initial_guess()
    with pytest.raises(ValueError, match=r"x: expected finite numbers, got inf"):
        pendulum.evaluate(np.where(np.arange(x.size) == 4, np.inf, x))
    with pytest.raises(ValueError, match=r"lam_g: expected finite"):
        pendulum.hessian(x, np.full(pendulum.layout["n_g"], np.nan))
    with pytest.raises(TypeError, match=r"sigma"):
        pendulum.hessian(x, np.zeros(pendulum.layout["n_g"]), sigma=None)
    with pytest.raises(ValueError, match=r"q: expected shape"):
        pendulum.kinematics(np.zeros((3, 5)))
    with pytest.raises(TypeError, match=r"warm_start"):
        pendulum.solve(warm_start="yes")


# -------------------------------------------------------------------------- options (item 3)


def test_option_names_and_values_are_checked_before_ipopt(pendulum, capfd):
    cases = [
        ({"tol": float("nan")}, ValueError, r"option 'tol': expected a finite number, got nan"),
        ({"max_iter\0junk": 2}, ValueError, r"not an Ipopt option name .*NUL"),
        ({"mu_strategy": "adaptive\0junk"}, ValueError, r"'mu_strategy'.*NUL"),
        ({1: 2}, TypeError, r"options: keys must be Ipopt option names \(str\), got int 1"),
        ({"max_itr": 3}, ValueError, r"'max_itr': not an option of the linked Ipopt; did you mean max_iter"),
        ({"max_iter": 3.5}, ValueError, r"'max_iter': expected an integer"),
        ({"max_iter": -1}, ValueError, r"'max_iter': expected 0 <= max_iter, got -1"),
        ({"tol": -1.0}, ValueError, r"'tol': expected 0 < tol, got -1"),
        ({"mu_strategy": "fast"}, ValueError, r"'mu_strategy': expected one of monotone, adaptive"),
        ({"tol": True}, TypeError, r"'tol': True/False stand for 'yes'/'no'"),
        ({"tol": [1e-8]}, TypeError, r"'tol': expected a str, int, float or bool"),
        ({"mehrotra_algorithm": "maybe"}, ValueError, r"'mehrotra_algorithm': expected one of yes, no"),
        ({"max_iter": 2**31}, ValueError, r"'max_iter': expected an integer \(32-bit\)"),
    ]
    for options, error, pattern in cases:
        with pytest.raises(error, match=pattern):
            pendulum.solve(options=options)
    with pytest.raises(TypeError, match=r"options: expected a mapping .*got list"):
        pendulum.solve(options=[("tol", 1e-8)])
    out = capfd.readouterr()
    assert out.out == "" and out.err == "", "Ipopt printed something for an option Python refused"


def test_unknown_option_is_reported_once_and_ipopt_prints_nothing(pendulum, capfd):
    """Old code: Ipopt's 'not a valid option' was printed twice (as a number, then an integer)."""
    with pytest.raises(ValueError) as err:
        pendulum.solve(options={"bogus_opt": 3})
    assert str(err.value).count("bogus_opt") == 1
    assert "not a valid option" not in capfd.readouterr().out


def test_integer_for_a_real_option_is_quiet_and_applied(pendulum, capfd):
    """Old code: 'tol': 1 printed Ipopt's type-mismatch message before falling back."""
    loose = pendulum.solve(options={"tol": 1, "acceptable_tol": 1})
    tight = pendulum.solve(options={"tol": 1e-10})
    assert capfd.readouterr().out == ""
    assert loose.success and tight.success and loose.iterations < tight.iterations


def test_bool_values_mean_yes_and_no(pendulum):
    as_bool = pendulum.solve(options={"mehrotra_algorithm": True, "max_iter": 8})
    as_text = pendulum.solve(options={"mehrotra_algorithm": "yes", "max_iter": 8})
    default = pendulum.solve(options={"mehrotra_algorithm": False, "max_iter": 8})
    assert np.array_equal(as_bool.x, as_text.x)
    assert not np.array_equal(as_bool.x, default.x)
    assert np.array_equal(default.x, pendulum.solve(options={"max_iter": 8}).x)


def test_options_without_a_table_are_still_checked():
    """If the linked Ipopt's option list cannot be read, types follow the Python value."""
    from absgen.runtime import checked_option

    assert checked_option("sb", True, None) == ("sb", "str", "yes")
    assert checked_option("max_iter", 3, None) == ("max_iter", "int", 3)
    assert checked_option("tol", 1e-8, None) == ("tol", "num", 1e-8)
    for value, error in ((float("nan"), ValueError), ("a\0b", ValueError), (None, TypeError)):
        with pytest.raises(error):
            checked_option("tol", value, None)


def test_option_table_is_read_from_the_linked_ipopt(pendulum):
    """Facts from Ipopt's documented option list (coin-or.github.io/Ipopt/OPTIONS.html)."""
    from absgen.runtime.options import ipopt_options as _ipopt_options

    table = _ipopt_options(pendulum)
    assert table is not None and len(table) > 200
    assert table["tol"]["type"] == "real" and table["tol"]["lower"] == 0 and table["tol"]["strict_lower"]
    assert table["max_iter"]["type"] == "integer" and table["max_iter"]["lower"] == 0
    assert table["print_level"]["type"] == "integer" and table["print_level"]["upper"] == 12
    assert table["mu_strategy"]["values"] == ["monotone", "adaptive"]
    assert table["output_file"]["type"] == "string" and table["output_file"]["values"] is None
    assert table["sb"]["values"] == ["yes", "no"]
    assert table["mehrotra_algorithm"]["values"] == ["yes", "no"]
    assert "mumps" in table["linear_solver"]["values"]


# ------------------------------------------------------------------- damaged folders (item 4)

LOAD_SCRIPT = """
import sys
import absgen
try:
    solver = absgen.load(sys.argv[1]) if sys.argv[2] == "load" else None
    if sys.argv[2] == "import":
        sys.path.insert(0, sys.argv[3])
        import importlib
        solver = importlib.import_module(sys.argv[4]).solver()
    solver.solve(options={"max_iter": 2})
except Exception as exc:
    print(f"{type(exc).__name__}: {exc}")
    sys.exit(3)
print("loaded and solved")
"""


def _load_in_subprocess(folder: Path, how: str = "load") -> tuple[int, str]:
    """(return code, output) of loading ``folder`` in a fresh interpreter: a crash there is a
    negative return code here, not a dead test session. 3 means a Python exception."""
    args = [sys.executable, "-c", LOAD_SCRIPT, str(folder), how, str(folder.parent), folder.name]
    env = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120, env=env)
    return proc.returncode, proc.stdout + proc.stderr


@pytest.fixture()
def copy_of(built, tmp_path):
    """``copy_of(n, formulation)``: a private copy of a built chain folder to damage."""
    def make(n: int = 2, formulation: str = "relative") -> Path:
        source = built(n, formulation).path
        target = tmp_path / source.name
        shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__"))
        return target
    return make


def _edit_layout(folder: Path, **changes) -> None:
    layout = json.loads((folder / "layout.json").read_text())
    layout.update(changes)
    (folder / "layout.json").write_text(json.dumps(layout))


def _rehash(folder: Path, name: str) -> None:
    """Make build.json agree with an edited file, as a careless hand (or tool) might."""
    import hashlib

    record = json.loads((folder / "build.json").read_text())
    record["files"][name] = hashlib.sha256((folder / name).read_bytes()).hexdigest()
    (folder / "build.json").write_text(json.dumps(record))


def test_an_intact_copy_loads(copy_of):
    folder = copy_of()
    for how in ("load", "import"):
        code, out = _load_in_subprocess(folder, how)
        assert code == 0 and "loaded and solved" in out, out


@pytest.mark.parametrize("field", ["N", "n_g", "nnz_jac"])
def test_edited_layout_is_refused(copy_of, field):
    folder = copy_of()
    layout = json.loads((folder / "layout.json").read_text())
    _edit_layout(folder, **{field: layout[field] + 7})
    for how in ("load", "import"):
        code, out = _load_in_subprocess(folder, how)
        assert code == 3, f"expected a Python exception, got return code {code}: {out}"
        assert "DamagedFolderError" in out and "layout.json (changed)" in out and "rebuild" in out, out


@pytest.mark.parametrize("field", ["N", "n_g", "nnz_jac"])
def test_edited_layout_with_matching_checksum_is_refused_by_the_compiled_sizes(copy_of, field):
    """Second line of defence: the #defines compiled into the module."""
    folder = copy_of()
    layout = json.loads((folder / "layout.json").read_text())
    _edit_layout(folder, **{field: layout[field] + 7})
    _rehash(folder, "layout.json")
    code, out = _load_in_subprocess(folder)
    assert code == 3, f"expected a Python exception, got return code {code}: {out}"
    compiled = {"N": "N", "n_g": "NG", "nnz_jac": "NNZ_JAC"}[field]
    assert f"{compiled} is {layout[field] + 7} but the compiled module has {layout[field]}" in out, out


@pytest.mark.slow
def test_another_models_layout_is_refused(copy_of):
    folder, other = copy_of(2, "relative"), copy_of(4, "relative")
    shutil.copy(other / "layout.json", folder / "layout.json")
    code, out = _load_in_subprocess(folder)
    assert code == 3 and "layout.json (changed)" in out, out
    _rehash(folder, "layout.json")
    code, out = _load_in_subprocess(folder)
    assert code == 3 and "DamagedFolderError" in out and "compiled module" in out, out


def test_other_formulations_layout_is_refused(copy_of):
    """Same sizes, other meaning: only the name and the compiled formulation flag tell them apart."""
    folder, other = copy_of(2, "relative"), copy_of(2, "absolute")
    layout = json.loads((other / "layout.json").read_text())
    layout["name"] = json.loads((folder / "layout.json").read_text())["name"]
    (folder / "layout.json").write_text(json.dumps(layout))
    _rehash(folder, "layout.json")
    code, out = _load_in_subprocess(folder)
    assert code == 3 and "ABSOLUTE is 1 but the compiled module has 0" in out, out


def test_truncated_module_is_refused_before_loading(copy_of):
    folder = copy_of()
    module = json.loads((folder / "build.json").read_text())["module"]
    data = (folder / module).read_bytes()
    (folder / module).write_bytes(data[: len(data) // 3])
    for how in ("load", "import"):
        code, out = _load_in_subprocess(folder, how)
        assert code == 3, f"expected a Python exception, got return code {code}: {out}"
        assert f"{module} (changed)" in out and "rebuild" in out, out


@pytest.mark.parametrize("keep", [1 / 3, 0.99])
def test_truncated_module_with_a_matching_checksum_is_refused_not_a_crash(copy_of, keep):
    """An attacker (or a tool) that re-hashes build.json to match a truncated .so: the ELF
    check refuses it before dlopen, whose mapping would otherwise die with SIGBUS."""
    folder = copy_of()
    record = json.loads((folder / "build.json").read_text())
    module = record["module"]
    data = (folder / module).read_bytes()
    (folder / module).write_bytes(data[: int(len(data) * keep)])
    _rehash(folder, module)
    record = json.loads((folder / "build.json").read_text())
    record.pop("module_size", None)  # as from an absgen that did not record it
    (folder / "build.json").write_text(json.dumps(record))
    for how in ("load", "import"):
        code, out = _load_in_subprocess(folder, how)
        assert code == 3, f"expected a Python exception, got return code {code}: {out}"
        assert "DamagedFolderError" in out and "not a complete shared library" in out, out


def test_module_of_another_size_than_recorded_is_refused(copy_of):
    folder = copy_of()
    module = json.loads((folder / "build.json").read_text())["module"]
    with open(folder / module, "ab") as f:
        f.write(b"\0" * 16)
    _rehash(folder, module)
    code, out = _load_in_subprocess(folder)
    assert code == 3 and "DamagedFolderError" in out and "recorded at build time" in out, out


def test_missing_build_record_or_file_is_refused(copy_of):
    folder = copy_of()
    (folder / "p2abs.txt").write_text("an extra file does not matter")
    (folder / "pendulum2_relative_kernels.c").unlink()
    code, out = _load_in_subprocess(folder)
    assert code == 3 and "pendulum2_relative_kernels.c (missing)" in out, out
    (folder / "build.json").unlink()
    code, out = _load_in_subprocess(folder)
    assert code == 3 and "build.json is missing" in out, out


def test_unreadable_layout_is_a_clear_error(copy_of):
    folder = copy_of()
    (folder / "layout.json").write_text("{not json")
    code, out = _load_in_subprocess(folder)
    assert code == 3 and "DamagedFolderError" in out and "layout.json" in out, out


def test_layout_with_a_missing_entry_is_a_clear_error(copy_of):
    folder = copy_of()
    layout = json.loads((folder / "layout.json").read_text())
    del layout["bounds"]
    (folder / "layout.json").write_text(json.dumps(layout))
    _rehash(folder, "layout.json")
    code, out = _load_in_subprocess(folder)
    assert code == 3 and "DamagedFolderError" in out and "'bounds'" in out, out


# ------------------------------------------------- results report only what was computed (item 6)

FLOATER = """\
name: floater
dimension: 2
formulation: absolute
gravity: 9.81
bodies:
  box: {mass: 1.5, length: 0.2}
joints:
  base: {type: floating, parent: world, child: box}
task:
  nodes: 5
  time_step: 0.05
  initial: {q: [0, 1, 0]}
  final: {q: [0, 1, 0]}
"""
"""One floating box and no actuator: nothing can hold it up, and with every state fixed at both
ends Ipopt gives up before its first iteration (Not_Enough_Degrees_Of_Freedom)."""


@pytest.fixture(scope="module")
def floater(build_root, tmp_path_factory):
    from absgen.build.pipeline import build

    path = tmp_path_factory.mktemp("floater") / "floater.yaml"
    path.write_text(FLOATER)
    return load(build(load_model(path), out=build_root, name="floater").path)


def test_a_solve_that_never_iterates_reports_the_true_violation(floater):
    import absgen

    res = floater.solve()
    assert not res.success and res.iterations == 0
    # at rest and unsupported, the vertical dynamics row is short by the weight m·g = 1.5 · 9.81
    weight = 1.5 * 9.81
    assert res.constr_viol == pytest.approx(weight, rel=1e-12)
    assert np.abs(res.constraint("dynamics")).max() == pytest.approx(weight, rel=1e-12)
    assert absgen.consistency.consistency(res)["max_dynamics_residual"] == pytest.approx(weight, rel=1e-12)
    assert math.isnan(res.dual_inf), "Ipopt never computed a dual infeasibility"
    assert "max violation 1.5e+01" in res.summary()
    f, g = floater.evaluate(res.x)
    assert np.array_equal(g, res.g) and res.objective == f


def test_violation_of_a_failed_solve_is_recomputed(pendulum):
    res = pendulum.solve(options={"max_iter": 2})
    assert res.status_name == "Maximum_Iterations_Exceeded"
    _, g = pendulum.evaluate(res.x)
    lay = pendulum.layout
    lbg = np.concatenate([np.tile([-np.inf if v is None else v for v in c["lower"]], c["count"])
                          for c in lay["constraints"]])
    ubg = np.concatenate([np.tile([np.inf if v is None else v for v in c["upper"]], c["count"])
                          for c in lay["constraints"]])
    lbx, ubx = pendulum.default_bounds()
    expected = max(np.max(lbg - g), np.max(g - ubg), np.max(lbx - res.x), np.max(res.x - ubx), 0.0)
    assert res.constr_viol == expected > 1e-3


# ---------------------------------------------------------------- progress callback (item 7)


def test_progress_sees_every_iteration_in_order(pendulum):
    seen = []
    res = pendulum.solve(progress=seen.append)
    numbers = [it.iteration for it in seen]
    assert numbers == list(range(res.iterations + 1))  # iteration 0 (the start) included
    assert all(b.elapsed >= a.elapsed >= 0 for a, b in zip(seen, seen[1:]))
    assert seen[-1].objective == pytest.approx(res.objective, rel=1e-9)
    assert all(math.isfinite(it.inf_pr) and it.mu > 0 for it in seen)


def test_progress_returning_false_stops_the_solve(pendulum):
    stops_at = 4
    res = pendulum.solve(progress=lambda it: it.iteration < stops_at)
    assert res.status_name == "User_Requested_Stop" and res.iterations == stops_at
    assert not res.success
    # None (a function that returns nothing) goes on
    assert pendulum.solve(progress=lambda it: None).success


def test_exception_in_progress_stops_and_is_reraised(pendulum):
    class Enough(Exception):
        pass

    calls = []

    def stop(it):
        calls.append(it.iteration)
        if it.iteration == 2:
            raise Enough("seen enough")

    with pytest.raises(Enough, match="seen enough"):
        pendulum.solve(progress=stop)
    assert calls == [0, 1, 2]
    assert pendulum.solve().success  # the handle is fine and the callback is gone
    with pytest.raises(TypeError, match="progress: expected a callable"):
        pendulum.solve(progress=3)


def test_solve_many_passes_progress_through(pendulum):
    seen = []
    results = pendulum.solve_many([0, 1], options={"max_iter": 3}, progress=seen.append)
    assert len(seen) == sum(r.iterations + 1 for r in results)


# ---------------------------------------------------------------------------- package (item 8)


def test_consistency_is_reachable_from_the_package():
    """A fresh interpreter: in this one some test may already have imported absgen.analysis.consistency."""
    code = "import absgen; print(absgen.consistency.consistency.__module__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert out.stdout.strip() == "absgen.analysis.consistency"


def test_build_record_without_the_module_checksum_is_refused(copy_of):
    """Dropping the module's entry from build.json must not let a truncated module through."""
    folder = copy_of()
    record = json.loads((folder / "build.json").read_text())
    module = record["module"]
    del record["files"][module]
    (folder / "build.json").write_text(json.dumps(record))
    data = (folder / module).read_bytes()
    (folder / module).write_bytes(data[: len(data) // 2])
    code, out = _load_in_subprocess(folder)
    assert code == 3 and f"records no checksum for {module}" in out, out


# ---------------------------------------------------- result files are data (issue 17, item 2)


@pytest.fixture(scope="module")
def saved(pendulum, tmp_path_factory):
    """The entries of a genuine saved result of the 2-link pendulum (a dict of arrays)."""
    path = tmp_path_factory.mktemp("result") / "r.npz"
    pendulum.solve(options={"max_iter": 5}).save(path)
    with np.load(path) as data:
        return {k: np.array(data[k]) for k in data.files}


def _forged(saved, tmp_path, layout=None, meta=None, **arrays) -> Path:
    """A copy of ``saved`` with entries replaced: ``layout`` / ``meta`` edit the JSON entries
    (a callable gets the dict and returns the new value), ``arrays`` replace arrays."""
    entries = dict(saved)
    for name, edit in (("layout", layout), ("meta", meta)):
        if edit is not None:
            entries[name] = np.array(json.dumps(edit(json.loads(str(entries[name])))))
    entries.update(arrays)
    path = tmp_path / "forged.npz"
    with open(path, "wb") as f:
        np.savez(f, **entries)
    return path


def _set(key, value):
    return lambda d: {**d, key: value}


FORGERIES = {
    "layout-list": ({"layout": lambda d: [d]}, r"layout: expected a JSON object, got list"),
    "N-string": ({"layout": _set("N", "40")}, r"layout N: expected an integer"),
    "nz-float": ({"layout": _set("nz", 8.0)}, r"layout nz: expected an integer"),
    "params-layout-empty": ({"layout": _set("params", [])}, r"layout"),
    "params-empty": ({"params": np.zeros(0)}, r"params: expected 10 values"),
    "x-strings": ({"x": np.array(["1.0"] * 320)}, r"x: expected real numbers, got dtype <U3"),
    "x-complex": ({"x": np.zeros(320, complex)}, r"x: expected real numbers, got dtype complex128"),
    "x-nan": ({"x": np.full(320, np.nan)}, r"x: expected finite numbers, got nan at x\[0\]"),
    "x-2d": ({"x": np.zeros((40, 8))}, r"x: expected 320 values \(layout n_x\), got shape \(40, 8\)"),
    "lam_g-short": ({"lam_g": np.zeros(3)}, r"lam_g: expected 246 values"),
    "x-missing": ({"x": None}, r"x: missing"),
    "labelled-3d": ({"layout": _set("dimension", 3)}, r"layout dimension: says 3D"),
    "dimension-7": ({"layout": _set("dimension", 7)}, r"layout dimension: expected 2 or 3"),
    "status-text": ({"meta": _set("status", "Solve_Succeeded")}, r"meta status: not a valid value"),
    "iterations-negative": ({"meta": _set("iterations", -1)}, r"meta iterations"),
    "meta-unknown": ({"meta": _set("solver", "evil")}, r"meta solver: not a field"),
    "model-file-number": ({"meta": _set("model_file", 7)}, r"meta model_file: not a valid value"),
    "model-file-nul": ({"meta": _set("model_file", "/tmp/a\x00b")}, r"meta model_file: not a valid value"),
    "model-file-huge": ({"meta": _set("model_file", "/" + "a" * 5000)}, r"meta model_file: not a valid value"),
    "h-negative": ({"params": np.r_[-0.05, np.zeros(9)]}, r"params\['h'\]: expected a value in"),
    "block-outside": ({"layout": lambda d: {**d, "node": [{**d["node"][0], "offset": 7}, *d["node"][1:]]}},
                      r"layout node\[0\] \(q\): ends at 9, past the 8 entries"),
    "meta-number": ({"meta": lambda d: 3}, r"meta: expected a JSON object"),
    "layout-not-json": ({"layout_text": "{"}, r"layout: not valid JSON"),
    "model-hash-text": ({"layout": _set("model_sha256", "<script>")}, r"layout model_sha256: expected 64 hex"),
    "units-short": ({"layout": _set("coordinate_units", ["rad"])}, r"layout coordinate_units: expected 2 units"),
    "units-unknown": ({"layout": _set("joint_coordinate_units", ["rad", "furlong"])},
                      r"layout joint_coordinate_units: expected 2 units, each 'm' or 'rad'"),
}


@pytest.mark.parametrize("case", FORGERIES, ids=list(FORGERIES))
def test_forged_result_content_is_refused_naming_the_field(saved, tmp_path, case):
    from absgen.runtime import Result, ResultFileError

    edits, pattern = FORGERIES[case]
    entries = {k: v for k, v in saved.items() if edits.get(k, 0) is not None}
    arrays = {k: v for k, v in edits.items() if k not in ("layout", "meta", "layout_text") and v is not None}
    if "layout_text" in edits:
        entries["layout"] = np.array(edits["layout_text"])
    path = _forged(entries, tmp_path, edits.get("layout"), edits.get("meta"), **arrays)
    with pytest.raises(ResultFileError, match=pattern) as caught:
        Result.load(path)
    assert str(path) in str(caught.value) and "\n" not in str(caught.value)


def test_a_genuine_result_still_loads(saved, tmp_path):
    from absgen.runtime import Result

    res = Result.load(_forged(saved, tmp_path))
    assert res.x.shape == (320,) and res.t[-1] > 0


def test_pickled_entries_are_never_unpickled(saved, tmp_path):
    from absgen.runtime import Result, ResultFileError

    marker = tmp_path / "ran"
    path = _forged(saved, tmp_path, x=np.array([_Boom(marker)], dtype=object))
    with pytest.raises(ResultFileError, match="unpickling"):
        Result.load(path)
    assert not marker.exists()


class _Boom:
    """Unpickling it would create ``marker``: proof the loader ran code from a result file."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def test_result_files_that_are_not_regular_files_are_refused_without_blocking(tmp_path):
    """A FIFO with no writer: reading it would block forever; run in a subprocess with a
    timeout so a regression fails instead of hanging the suite."""
    import os

    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    script = ("import sys\nfrom absgen.runtime import Result, ResultFileError\n"
              "try:\n    Result.load(sys.argv[1])\nexcept ResultFileError as exc:\n"
              "    print(exc)\n    sys.exit(3)\n")
    proc = subprocess.run([sys.executable, "-c", script, str(fifo)], capture_output=True, text=True,
                          timeout=60, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "a FIFO (named pipe), not a regular file" in proc.stdout


def test_result_files_beyond_the_size_limit_are_refused_unread(saved, tmp_path, monkeypatch):
    from absgen.runtime import Result, ResultFileError, result_file

    path = _forged(saved, tmp_path)
    monkeypatch.setattr(result_file, "MAX_RESULT_BYTES", path.stat().st_size - 1)
    with pytest.raises(ResultFileError, match="more than the .* allowed"):
        Result.load(path)


def test_a_small_compressed_result_that_unpacks_beyond_the_limit_is_refused(saved, tmp_path, monkeypatch):
    from absgen.runtime import Result, ResultFileError, result_file

    path = tmp_path / "bomb.npz"
    with open(path, "wb") as f:
        np.savez_compressed(f, **{**saved, "pad": np.zeros(10**6)})
    monkeypatch.setattr(result_file, "MAX_RESULT_BYTES", 10**6)
    assert path.stat().st_size < 10**6
    with pytest.raises(ResultFileError, match="unpack to"):
        Result.load(path)


MEMORY_SCRIPT = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, resource.RLIM_INFINITY))
if sys.argv[2] == "python":
    import absgen
    try:
        absgen.load(sys.argv[1]).with_mesh(intervals=1_000_000)
    except Exception as exc:
        print(f"{type(exc).__name__}: {exc}")
        sys.exit(3)
    print("created")
else:
    from absgen.cli import main
    main(["solve", sys.argv[1], "--intervals", "1000000", "--quiet", "--no-audit"])
"""


@pytest.mark.parametrize("how", ["python", "cli"])
def test_a_mesh_too_large_for_the_memory_is_refused_with_the_estimate(built, how):
    """Under a 2 GiB address-space limit a million intervals cannot be solved: refused at once
    with the estimate and the limit (not a bare MemoryError, nor minutes of work first); in a
    subprocess with a timeout, so a regression fails instead of stalling the suite."""
    proc = subprocess.run([sys.executable, "-c", MEMORY_SCRIPT, str(built(2, "relative").path), how],
                          capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    text = proc.stdout + proc.stderr
    assert proc.returncode == (3 if how == "python" else 1), text
    assert "Traceback" not in text and "need about" in text and "GiB" in text, text
    assert "address-space limit" in text, text
    if how == "python":
        assert text.startswith("MeshTooLargeError: intervals: 1000000 intervals"), text
