"""absgen.build.pipeline: atomic builds, reuse, and a generated folder that stands on its own.

- A failed or interrupted build leaves nothing behind: no new entries in the output folder (no
  hidden staging folders either), nothing in the working directory, and a previous good build
  byte-for-byte as it was, still importable and solving.
- An unchanged model reuses its folder without compiling; a changed one rebuilds.
- The generated folder imports and solves in a fresh interpreter in which casadi, sympy, absgen
  (and the other build-time dependencies) cannot be imported; its ``build_cffi.py`` rebuilds
  the extension without absgen.
- A model file path builds into a folder named after the model.

Standalone checks run in subprocesses so the import blocks are real.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import absgen.build.pipeline
from absgen.codegen import generate as codegen
from absgen.build.pipeline import BuildError, BuildReport, build
from absgen.model import load_model
from absgen.runtime import load
from conftest import EXAMPLES, chain

pytestmark = pytest.mark.compile

EXAMPLE = EXAMPLES / "pendulum2.yaml"

BLOCKED = ("casadi", "sympy", "absgen", "jinja2", "ruamel", "jsonschema", "click", "rich", "setuptools")
"""Top-level packages a generated folder must not need at run time (only numpy and cffi)."""

STANDALONE = r"""
import importlib.abc, json, sys

BLOCKED = set(sys.argv[3].split(","))

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ImportError(f"{name} is blocked by the test")
        return None

sys.meta_path.insert(0, Block())
for name in ("casadi", "sympy", "absgen"):
    sys.modules[name] = None
sys.path.insert(0, sys.argv[1])

module = __import__(sys.argv[2])
res = module.solver().solve()
try:
    import casadi
    casadi_importable = True
except ImportError:
    casadi_importable = False
print(json.dumps({
    "file": module.__file__,
    "status_name": res.status_name,
    "success": res.success,
    "objective": res.objective,
    "x": res.x.tolist(),
    "q_shape": list(res["q"].shape),
    "casadi_importable": casadi_importable,
    "loaded": sorted(m for m, v in sys.modules.items() if v is not None and m.partition(".")[0] in BLOCKED),
}))
"""


def run_standalone(folder: Path, cwd: Path) -> dict[str, Any]:
    """Import ``folder`` by its own name in a fresh interpreter that cannot import casadi,
    sympy, absgen, ...; solve with defaults; return what it reports."""
    proc = subprocess.run(
        [sys.executable, "-I", "-c", STANDALONE, str(folder.parent), folder.name, ",".join(BLOCKED)],
        capture_output=True, text=True, timeout=300, cwd=cwd,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def folder_files(folder: Path) -> set[str]:
    """Every file under ``folder`` (the runtime copy's subfolder too), relative, but the bytecode
    caches Python writes beside a module it imports."""
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts}


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file and folder under ``folder`` (hidden ones too): relative path → (bytes, mtime)."""
    out: dict[str, tuple[bytes, int]] = {}
    for path in sorted(folder.rglob("*")):
        rel = str(path.relative_to(folder))
        out[rel] = (path.read_bytes() if path.is_file() else b"<dir>", path.stat().st_mtime_ns)
    return out


def broken_generated_files(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make codegen emit a kernels file the C compiler rejects (the real compile-failure path)."""
    original = codegen.generated_files

    def broken(problem):  # noqa: ANN001, ANN202
        files = dict(original(problem))
        name = f"{problem.name}_kernels.c"
        files[name] = files[name] + b"\n#error deliberately broken by absgen's tests\n"
        return files

    monkeypatch.setattr(codegen, "generated_files", broken)


def interrupting_compile(monkeypatch: pytest.MonkeyPatch) -> list[Path]:
    """Make compile_module write partial output into its folder, then raise KeyboardInterrupt."""
    seen: list[Path] = []

    def interrupted(folder: Path) -> Path:
        seen.append(folder)
        (folder / "half_written.o").write_bytes(b"\0" * 64)
        (folder / "tmp_build").mkdir()
        raise KeyboardInterrupt

    monkeypatch.setattr(absgen.build.pipeline, "compile_module", interrupted)
    return seen


@pytest.fixture(scope="module")
def example(tmp_path_factory: pytest.TempPathFactory) -> BuildReport:
    """examples/pendulum2.yaml built from its path into a folder of its own."""
    return build(EXAMPLE, out=tmp_path_factory.mktemp("example_out"))


@pytest.fixture(scope="module")
def example_run(example: BuildReport, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The standalone solve of the example build (run once; compared against later)."""
    return run_standalone(example.path, tmp_path_factory.mktemp("cwd"))


@pytest.fixture
def empty_cwd(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    return cwd


# ------------------------------------------------------------------------------ model file


def test_build_from_model_file_path(example):
    model = load_model(EXAMPLE)
    assert example.name == model.name == "pendulum2"
    assert example.path == example.path.parent / "pendulum2"
    assert sorted(os.listdir(example.path.parent)) == ["pendulum2"]  # no staging leftovers
    assert not example.reused and {"derive", "generate", "compile"} <= set(example.timings)
    assert example.formulation == model.formulation == "relative"  # the file's default
    layout = json.loads((example.path / "layout.json").read_text())
    assert layout["name"] == "pendulum2" and layout["N"] == model.task.nodes
    record = json.loads((example.path / absgen.build.pipeline.BUILD_RECORD).read_text())
    files = folder_files(example.path)
    # besides the generated files: the record, the module and where build_cffi.py found Ipopt
    assert files == set(example.sizes) | {absgen.build.pipeline.BUILD_RECORD, record["module"], "ipopt.cmake"}
    assert all((example.path / n).stat().st_size == size for n, size in example.sizes.items())
    assert load(example.path).solve().success


def test_build_record_hashes_every_file_including_the_module(example):
    record = json.loads((example.path / absgen.build.pipeline.BUILD_RECORD).read_text())
    on_disk = folder_files(example.path) - {absgen.build.pipeline.BUILD_RECORD}
    assert set(record["files"]) == on_disk and record["module"] in record["files"]
    for name, digest in record["files"].items():
        assert digest == hashlib.sha256((example.path / name).read_bytes()).hexdigest(), name


def test_build_folder_permissions_follow_umask(example):
    """The generated folder is an ordinary folder (mode from the umask), readable by whoever
    may read its parent, like the files inside it, not a private 0700 temporary folder."""
    umask = os.umask(0)
    os.umask(umask)
    assert example.path.stat().st_mode & 0o777 == 0o777 & ~umask


# ------------------------------------------------------------------- failed builds leave nothing


def test_failed_compile_leaves_nothing_behind(tmp_path, monkeypatch, empty_cwd):
    out = tmp_path / "out"
    out.mkdir()
    broken_generated_files(monkeypatch)
    with pytest.raises(BuildError, match="compiling the generated C failed"):
        build(chain(1), out=out, name="broken")
    assert list(out.iterdir()) == []
    assert list(empty_cwd.iterdir()) == []


def test_failed_compile_keeps_previous_build(example, example_run, monkeypatch, empty_cwd):
    out = example.path.parent
    before = snapshot(out)
    broken_generated_files(monkeypatch)
    with pytest.raises(BuildError, match="compiling the generated C failed"):
        build(EXAMPLE, out=out)
    assert snapshot(out) == before
    assert list(empty_cwd.iterdir()) == []
    again = run_standalone(example.path, empty_cwd)  # a fresh interpreter: really still loads
    assert again["success"] and again["x"] == example_run["x"]


def test_interrupted_compile_leaves_nothing_behind(tmp_path, monkeypatch, empty_cwd):
    out = tmp_path / "out"
    out.mkdir()
    seen = interrupting_compile(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        build(chain(1), out=out, name="interrupted")
    assert len(seen) == 1 and seen[0].parent == out  # it was interrupted while staging in out
    assert list(out.iterdir()) == []
    assert list(empty_cwd.iterdir()) == []


def test_interrupted_rebuild_keeps_previous_build(example, example_run, monkeypatch, empty_cwd):
    out = example.path.parent
    before = snapshot(out)
    seen = interrupting_compile(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        build(EXAMPLE, out=out, force=True)
    assert len(seen) == 1
    assert snapshot(out) == before
    again = run_standalone(example.path, empty_cwd)
    assert again["success"] and again["x"] == example_run["x"]


# ------------------------------------------------------------------------------ reuse / rebuild


@pytest.mark.slow
def test_unchanged_model_reuses_changed_model_rebuilds(example, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(example.path, out / "pendulum2")
    before = snapshot(out)

    same = build(EXAMPLE, out=out)
    assert same.reused and same.path == out / "pendulum2"
    assert "compile" not in same.timings
    assert snapshot(out) == before  # not a byte, not a timestamp touched

    changed = build(EXAMPLE, out=out, nodes=20)
    assert not changed.reused and "compile" in changed.timings
    assert changed.path == out / "pendulum2"
    assert sorted(os.listdir(out)) == ["pendulum2"]  # the old folder is gone, nothing hidden left
    assert json.loads((changed.path / "layout.json").read_text())["N"] == 20
    run = run_standalone(changed.path, tmp_path)
    assert run["success"] and run["q_shape"] == [20, 2]

    assert build(EXAMPLE, out=out, nodes=20).reused  # and that one is reused in turn


def test_absgen_build_is_callable_every_time(example, tmp_path):
    """``absgen.build(...)`` is the package API. Python's import system binds the package
    attribute ``absgen.build.pipeline`` to the submodule of that name when it is imported, which once
    made every call after the first (and any call after ``from absgen.build.pipeline import …``) fail
    with "'module' object is not callable". A fresh interpreter, as a user's script has."""
    out = tmp_path / "out"
    shutil.copytree(example.path, out / "pendulum2")
    script = "\n".join([
        "import absgen",
        f"first = absgen.build({str(EXAMPLE)!r}, out={str(out)!r})",
        f"second = absgen.build({str(EXAMPLE)!r}, out={str(out)!r})",
        "from absgen.build.pipeline import BuildReport",
        f"third = absgen.build({str(EXAMPLE)!r}, out={str(out)!r})",
        "print(all(isinstance(r, BuildReport) and r.reused for r in (first, second, third)))",
    ])
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "True"
    imported_first = "from absgen.build.pipeline import BuildReport\nimport absgen\n" \
                     f"print(absgen.build({str(EXAMPLE)!r}, out={str(out)!r}).reused)"
    run = subprocess.run([sys.executable, "-c", imported_first], capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "True"


def test_altered_module_is_rebuilt_not_reused(example, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(example.path, out / "pendulum2")
    module = out / "pendulum2" / json.loads((out / "pendulum2" / "build.json").read_text())["module"]
    module.write_bytes(module.read_bytes()[:1000])  # truncated, as by a full disk or a bad copy
    again = build(EXAMPLE, out=out)
    assert not again.reused
    assert module.read_bytes() == (example.path / module.name).read_bytes()


@pytest.mark.slow
def test_report_names_the_formulation_a_build_replaced(tmp_path):
    model = chain(1)
    first = build(model, "relative", out=tmp_path, name="swap", nodes=10)
    assert first.replaced is None  # nothing was there
    other = build(model, "absolute", out=tmp_path, name="swap", nodes=10)
    assert other.replaced == "relative" and not other.reused
    same_form = build(model, "absolute", out=tmp_path, name="swap", nodes=12)
    assert same_form.replaced is None and not same_form.reused
    assert build(model, "absolute", out=tmp_path, name="swap", nodes=12).replaced is None  # reused


# ---------------------------------------------------------------------------- standalone folder


def test_generated_folder_imports_with_only_numpy_and_cffi(example, example_run):
    run = example_run
    assert Path(run["file"]).resolve() == (example.path / "__init__.py").resolve()
    assert run["casadi_importable"] is False  # the block was real
    assert run["loaded"] == []
    assert run["status_name"] == "Solve_Succeeded" and run["success"]
    res = load(example.path).solve()  # the same folder solved in this process, with absgen around
    assert run["objective"] == res.objective
    assert np.array_equal(np.array(run["x"]), res.x)


def test_build_cffi_rebuilds_the_module_standalone(example, example_run, tmp_path):
    copy = tmp_path / "copy" / "pendulum2"
    shutil.copytree(example.path, copy)
    module = json.loads((copy / absgen.build.pipeline.BUILD_RECORD).read_text())["module"]
    (copy / module).unlink()
    files = sorted(os.listdir(copy))

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "build_cffi.py"], cwd=copy, capture_output=True,
                          text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    assert (copy / module).is_file()
    assert Path(proc.stdout.strip().splitlines()[-1]).resolve() == (copy / module).resolve()
    assert set(os.listdir(copy)) - set(files) - {"__pycache__"} == {module}  # no temp folders left

    run = run_standalone(copy, tmp_path)
    assert Path(run["file"]).resolve() == (copy / "__init__.py").resolve()
    assert run["success"] and run["x"] == example_run["x"]


def test_load_checks_the_folder_once(example, monkeypatch):
    """``absgen.load`` hashes every file of the folder once, before importing it: the folder's own
    ``solver()`` is told so, instead of hashing the whole folder (megabytes of compiled code for a
    spatial model) a second time."""
    module = example.path / json.loads((example.path / absgen.build.pipeline.BUILD_RECORD).read_text())["module"]
    reads = []
    read_bytes = Path.read_bytes

    def counting(self: Path) -> bytes:
        if self.resolve() == module.resolve():
            reads.append(self)
        return read_bytes(self)

    monkeypatch.setattr(Path, "read_bytes", counting)
    load(example.path)
    load(example.path)
    assert len(reads) == 2  # one check per load


@pytest.mark.slow
@pytest.mark.compile
def test_loading_a_rebuilt_folder_in_the_same_process_is_refused(tmp_path):
    """The dynamic loader returns the already-mapped library for a path it has seen, so the new
    build's layout would meet the old build's code; absgen refuses instead of corrupting memory."""
    from absgen.model import chain_model
    from absgen.runtime import load

    model = chain_model(1, torque_limit=10.0)
    first = load(build(model, out=tmp_path, name="again", nodes=10).path)
    assert first.solve().success
    rebuilt = build(model, out=tmp_path, name="again", nodes=12)
    with pytest.raises(RuntimeError, match="rebuilt after this process loaded it"):
        load(rebuilt.path)
    assert first.solve().success  # the handle already loaded keeps working
