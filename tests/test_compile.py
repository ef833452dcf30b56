"""Compiling the generated C: translation units, optimisation levels, parallel builds.

- the size rule of codegen.optimisation_flags at its boundaries (hand-checkable), and -O0 for the
  cold kernels (those a solve does not evaluate at every node), which never share a file with hot ones;
- a model split into many kernels files (codegen.SPLIT_BYTES lowered) gives the same bytes twice,
  every file compiles warning-free under the strict flags, and they link together (no clashing
  CasADi helpers) exporting only prefixed symbols;
- that split build, with its files at -O2, -O1 and -O0, solves to the same optimum (1e-12) as
  the one-file build, and `absgen build` reports "compile k/m" as files finish;
- the generated CMakeLists.txt builds the split folder in parallel, each file with its flags.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np
import pytest

from absgen.codegen import generate as codegen
from absgen.build.pipeline import BuildReport, build
from absgen.model import chain_model, load_model
from absgen.nlp.transcription import transcribe
from absgen.runtime import load

REPO = Path(__file__).resolve().parent.parent
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("nm") is None,
                               reason="needs gcc and binutils")


def test_optimisation_level_follows_the_file_size() -> None:
    assert codegen.optimisation_flags(0) == ["-O2"]
    assert codegen.optimisation_flags(codegen.O2_MAX_BYTES) == ["-O2"]
    assert codegen.optimisation_flags(codegen.O2_MAX_BYTES + 1) == ["-O1"]
    assert codegen.optimisation_flags(codegen.O1_MAX_BYTES) == ["-O1"]
    assert codegen.optimisation_flags(codegen.O1_MAX_BYTES + 1) == ["-O0"]
    assert codegen.optimisation_flags(0, hot=False) == ["-O0"]
    assert codegen.optimisation_flags(codegen.O2_MAX_BYTES + 1, hot=False) == ["-O0"]


def test_hot_kernels_are_the_per_node_blocks_and_cold_ones_compile_apart_at_O0() -> None:
    """hot_kernels: the value, Jacobian and Hessian of every block with a count that grows with
    the mesh (dynamics, defects, contact, effort, ...), none of the single-node blocks (initial,
    final) and none of the kinematics, joint maps and dynamics terms. No unit mixes the two
    kinds, and compile_units gives -O0 exactly to the units without a hot kernel."""
    problem = transcribe(load_model(REPO / "examples" / "monoped3d.yaml"), "absolute", nodes=5)
    functions = codegen.kernel_functions(problem)
    hot = codegen.hot_kernels(problem, functions)
    per_node = [b.name for b in (*problem.constraints, *problem.costs) if b.count_m > 0]
    once = [b.name for b in (*problem.constraints, *problem.costs) if b.count_m == 0]
    assert {"dynamics", "defect", "contact", "effort"} <= set(per_node)
    assert {"initial", "final_bounds"} <= set(once)
    assert hot == {functions[b][r].name() for b in per_node for r in ("value", "jac", "hess")}
    everything = {f.name() for f in codegen.kernel_list(problem, functions)}
    assert {"monoped3d_body_points", "monoped3d_dynamics_terms_kernel"} <= everything - hot
    units = codegen.kernel_units(problem, functions)
    for stem, fs, _ in units:
        kinds = {f.name() in hot for f in fs}
        assert len(kinds) == 1, stem
    sources = codegen.casadi_sources(problem, functions)
    flags = {u["source"]: u["flags"] for u in codegen.compile_units(problem.name, sources, hot)}
    for stem, fs, _ in units:
        assert (flags[f"{stem}.c"] == ["-O0"]) == (fs[0].name() not in hot) or \
            codegen.optimisation_flags(len(sources[f"{stem}.c"])) == ["-O0"], stem
    assert flags["monoped3d_kernels_cold.c"] == ["-O0"]
    assert flags["monoped3d_kernels_dynamics_hess.c"] == ["-O1"]


def test_units_are_listed_longest_to_compile_first_with_their_flags(monkeypatch: pytest.MonkeyPatch) -> None:
    """compile_units: every kernels .c file once, by decreasing size × per-level cost (an -O2
    file before an -O1 one up to twice its size), flags from its own size (all hot here)."""
    monkeypatch.setattr(codegen, "SPLIT_BYTES", 2000)
    problem = transcribe(load_model(REPO / "examples" / "hop2d.yaml"), "absolute", nodes=4)
    functions = codegen.kernel_functions(problem)
    sources = codegen.casadi_sources(problem, functions)
    everything = {f.name() for f in codegen.kernel_list(problem, functions)}
    units = codegen.compile_units(problem.name, sources, everything)
    assert sorted(u["source"] for u in units) == sorted(n for n in sources if n.endswith(".c"))
    per_byte = {"-O2": 2.0, "-O1": 1.0, "-O0": 0.25}
    costs = [u["bytes"] * per_byte[u["flags"][0]] for u in units]
    assert costs == sorted(costs, reverse=True)
    assert all(u["flags"] == codegen.optimisation_flags(u["bytes"]) for u in units)
    assert codegen.expected_compile_cost(codegen.O2_MAX_BYTES, ["-O2"]) > \
        codegen.expected_compile_cost(codegen.O2_MAX_BYTES + 1, ["-O1"])


def test_small_kernels_are_spread_over_shared_units_of_at_least_the_unit_size(monkeypatch: pytest.MonkeyPatch) -> None:
    """shared_units: the small hot kernels over ⌊total / SHARED_UNIT_BYTES⌋ units (one when they
    total less than twice it), every one in exactly one of them, in kernel_list order inside each,
    no unit below SHARED_UNIT_BYTES, and the first keeps the name <name>_kernels; the small cold
    kernels likewise in <name>_kernels_cold (and _cold_shared_<i>)."""
    problem = transcribe(load_model(REPO / "examples" / "hop2d.yaml"), "absolute", nodes=4)
    functions = codegen.kernel_functions(problem)
    hot = codegen.hot_kernels(problem, functions)
    order = [f.name() for f in codegen.kernel_list(problem, functions)]
    alone = {n: len(codegen._dump("x", [f])) for n, f in zip(order, codegen.kernel_list(problem, functions))}
    small = [n for n in order if alone[n] <= codegen.SPLIT_BYTES and n in hot]
    small_cold = [n for n in order if alone[n] <= codegen.SPLIT_BYTES and n not in hot]
    assert small and small_cold
    total = sum(alone[n] for n in small)

    def units(prefix: str) -> list[tuple[str, list[str]]]:
        return [(stem, [f.name() for f in fs]) for stem, fs, _ in codegen.kernel_units(problem, functions)
                if stem == prefix or stem.startswith(prefix + "_shared_")]

    assert [stem for stem, _, _ in codegen.kernel_units(problem, functions)][:1] == ["hop2d_kernels"]
    assert len(units("hop2d_kernels")) == max(1, total // codegen.SHARED_UNIT_BYTES)
    assert sorted(n for _, names in units("hop2d_kernels_cold") for n in names) == sorted(small_cold)
    monkeypatch.setattr(codegen, "SHARED_UNIT_BYTES", total // 3)
    shared = units("hop2d_kernels")
    assert [stem for stem, _ in shared] == ["hop2d_kernels", "hop2d_kernels_shared_2", "hop2d_kernels_shared_3"]
    members = [n for _, names in shared for n in names]
    assert sorted(members) == sorted(small)
    for _, names in shared:
        assert names == [n for n in order if n in names]
        assert sum(alone[n] for n in names) >= total // 3 - max(alone[n] for n in small)


def split_files(monkeypatch: pytest.MonkeyPatch) -> dict[str, bytes]:
    """hop2d (contacts, 4 nodes) with every kernel over 6000 bytes in a file of its own and the
    smaller ones spread over shared units of at least 20000 bytes."""
    monkeypatch.setattr(codegen, "SPLIT_BYTES", 6000)
    monkeypatch.setattr(codegen, "SHARED_UNIT_BYTES", 20000)
    return codegen.generated_files(transcribe(load_model(REPO / "examples" / "hop2d.yaml"), "absolute", nodes=4))


@pytest.mark.compile
@needs_gcc
def test_split_kernels_are_deterministic_self_contained_and_warning_free(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    files = split_files(monkeypatch)
    assert split_files(monkeypatch) == files
    sources = sorted(n for n in files if n.endswith(".c"))
    assert len([n for n in sources if n.startswith("hop2d_kernels_")]) >= 5, sources
    assert len([n for n in sources if n.startswith("hop2d_kernels_shared_")]) >= 1, sources
    codegen.write_files(tmp_path, files)
    include = Path(ca.__file__).parent / "include" / "coin-or"
    objects = []
    for name in sources:
        obj = tmp_path / (Path(name).stem + ".o")
        proc = subprocess.run(["gcc", *STRICT, "-fPIC", "-O1", "-I", str(tmp_path), "-I", str(include),
                               "-c", str(tmp_path / name), "-o", str(obj)], capture_output=True, text=True)
        assert proc.returncode == 0 and proc.stderr == "", (name, proc.stderr)
        objects.append(obj)
    kernels = [o for o in objects if "_kernels" in o.name]
    lib = tmp_path / "libkernels.so"
    proc = subprocess.run(["gcc", "-shared", "-Wl,--no-undefined", *map(str, kernels), "-lm", "-o", str(lib)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr  # no symbol defined twice, nothing missing
    exported = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True,
                              check=True).stdout.split()[2::3]
    assert exported and [n for n in exported if not n.startswith("hop2d_")] == []
    # every function the header declares is defined in exactly one unit
    header = files["hop2d_kernels.h"].decode()
    declared = {line.split("(")[0].split()[-1].lstrip("*") for line in header.splitlines()
                if line.endswith(");") and not line.startswith("#")}
    assert declared and declared <= set(exported)


def _solve(path: Path) -> tuple[np.ndarray, float, int]:
    res = load(path).solve(options={"tol": 1e-10})
    assert res.success, res.status_name
    return res.x, res.objective, res.iterations


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_split_build_at_every_level_solves_like_the_one_file_build(
        built: Callable[..., BuildReport], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """pendulum2 (relative) split into one file per kernel, the larger ones at -O1 and -O0:
    the same optimum, objective and iteration count as the one-file -O2 build, to 1e-12; and
    the build reported each of its files as it compiled."""
    reference = built(2, "relative")
    assert [n for n in reference.sizes if n.endswith(".c")] == \
        ["pendulum2_relative_kernels.c", "pendulum2_relative_kernels_cold.c", "pendulum2_relative_solver.c"]
    monkeypatch.setattr(codegen, "SPLIT_BYTES", 1000)
    monkeypatch.setattr(codegen, "O2_MAX_BYTES", 4700)
    monkeypatch.setattr(codegen, "O1_MAX_BYTES", 8000)
    stages: list[str] = []
    split = build(chain_model(2, torque_limit=25.0), "relative", out=tmp_path, name="pendulum2_relative",
                  progress=stages.append)
    units = [n for n in split.sizes if n.endswith(".c")]
    script = (split.path / "build_cffi.py").read_text()
    assert len(units) >= 6 and all(f'"{n}"' in script for n in units)
    assert all(f'["{flag}"]' in script for flag in ("-O0", "-O1", "-O2")), script[:2000]
    m = len(units) + 1  # and cffi's wrapper
    assert stages[:3] == ["derive", "generate", "compile"]
    assert stages[3:] == [f"compile {k}/{m}" for k in range(1, m + 1)]

    x_ref, f_ref, it_ref = _solve(reference.path)
    x, f, it = _solve(split.path)
    assert it == it_ref
    assert abs(f - f_ref) <= 1e-12 * max(1.0, abs(f_ref))
    assert np.max(np.abs(x - x_ref)) <= 1e-12


def _load_script(folder: Path):  # noqa: ANN202
    spec = importlib.util.spec_from_file_location("_compile_build_cffi", folder / "build_cffi.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_jobs_follow_absgen_jobs_or_the_usable_cpus(built: Callable[..., BuildReport],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    script = _load_script(built(2, "absolute").path)
    monkeypatch.setenv("ABSGEN_JOBS", "3")
    assert script.jobs() == 3
    for bad in ("0", "x", ""):
        monkeypatch.setenv("ABSGEN_JOBS", bad)
        assert script.jobs() == len(__import__("os").sched_getaffinity(0))


@pytest.mark.compile
@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs cmake")
def test_cmake_builds_the_split_folder_in_parallel_with_per_file_flags(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Configure (Release) and `cmake --build --parallel` the generated folder of a split
    model; every kernels file's compile command ends its optimisation flags with its own level
    (after CMake's -O3), the driver keeps the build type's; both libraries are built."""
    monkeypatch.setattr(codegen, "SPLIT_BYTES", 1000)
    monkeypatch.setattr(codegen, "O2_MAX_BYTES", 4700)
    monkeypatch.setattr(codegen, "O1_MAX_BYTES", 8000)
    files = codegen.generated_files(transcribe(chain_model(2, nodes=4), "relative", name="p2"))
    folder = tmp_path / "p2"
    folder.mkdir()
    codegen.write_files(folder, files)
    (folder / "ipopt.cmake").write_text(_load_script(folder).ipopt_cmake_text(*_load_script(folder).find_ipopt()))
    bdir = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(folder), "-B", str(bdir), "-DCMAKE_BUILD_TYPE=Release",
                    "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON"], check=True, capture_output=True, timeout=300)
    proc = subprocess.run(["cmake", "--build", str(bdir), "--parallel", "2"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (bdir / "libp2.so").exists() and (bdir / "libp2_static.a").exists()
    commands = {Path(c["file"]).name: c["command"] for c in json.loads((bdir / "compile_commands.json").read_text())}
    problem = transcribe(chain_model(2, nodes=4), "relative", name="p2")
    hot = codegen.hot_kernels(problem, codegen.kernel_functions(problem))
    units = {u["source"]: u["flags"] for u in codegen.compile_units("p2", files_text(files), hot)}
    assert set(commands) == set(units) | {"p2_solver.c"}  # each file compiled once, for both libraries
    assert {tuple(f) for f in units.values()} == {("-O0",), ("-O1",), ("-O2",)}
    for source, flags in units.items():
        levels = [w for w in commands[source].split() if w.startswith("-O")]
        assert levels[-1] == flags[-1], (source, commands[source])
    assert [w for w in commands["p2_solver.c"].split() if w.startswith("-O")][-1] == "-O3"


def files_text(files: dict[str, bytes]) -> dict[str, str]:
    return {n: b.decode() for n, b in files.items() if "_kernels" in n}


@pytest.mark.slow
def test_object_cache_recompiles_only_what_changed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A rebuild at other nodes (a new driver and layout, the same per-node kernels) takes the
    kernels' objects from the content-keyed cache: nothing new is stored but the driver, which
    is never cached (it includes the folder's headers), and the rebuilt folder solves."""
    cache = tmp_path / "objects"
    monkeypatch.setenv("ABSGEN_OBJECT_CACHE", str(cache))
    first = build(chain_model(2, torque_limit=25.0), formulation="absolute", out=tmp_path / "a", nodes=20,
                  name="cached2")
    stored = sorted(p.name for p in cache.glob("*.o"))
    kernels = sorted(first.path.glob("cached2_kernels*.c"))
    assert len(stored) == len(kernels) >= 1
    second = build(chain_model(2, torque_limit=25.0), formulation="absolute", out=tmp_path / "b", nodes=30,
                   name="cached2")
    assert sorted(p.name for p in cache.glob("*.o")) == stored
    assert load(second.path).solve().success
