"""Generated code: derivative kernels, determinism, size, warnings, symbols, golden files.

- every Jacobian / gradient / Hessian kernel the C driver calls equals finite differences of
  that block's value kernel, and Hessian kernels are lower triangular;
- ``generated_files`` is the same in fresh processes with different hash seeds;
- the C does not grow with the number of nodes;
- the generated C compiles warning-free under ``-std=c99 -Wall -Wextra -Werror -pedantic``,
  exports only prefixed symbols and has no mutable global state;
- the template-rendered files of ``pendulum2`` match ``tests/golden/pendulum2/``.
"""

from __future__ import annotations

import difflib
import hashlib
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np
import pytest

from absgen.codegen import generate as codegen
from absgen.nlp import kernels
from absgen.build.pipeline import BuildReport
from absgen.model import chain_model, parse_model
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe

GOLDEN = Path(__file__).resolve().parent / "golden" / "pendulum2"
GOLDEN_FILES = ("pendulum2.h", "pendulum2_solver.c", "CMakeLists.txt", "build_cffi.py",
                "__init__.py", "README.md", "layout.json", "pendulum2.pc.in", "pendulum2Config.cmake.in")

RANGED = """\
name: ranged
dimension: 2
formulation: absolute
bodies:
  a: {mass: 1.3, length: 0.5}
  b: {mass: 0.8, length: 0.4, com: [0.02, -0.15], inertia: 0.02}
  c: {mass: 0.5, length: 0.3}
joints:
  j1: {parent: world, child: a}
  j2: {parent: a, child: b, range: [-2.0, 1.5], child_point: [0.01, 0.02]}
  j3: {parent: b, child: c, actuated: false, range: [-1.0, 2.5]}
task:
  nodes: 4
  time_step: 0.04
  initial: {q: [0, 0, 0]}
  final: {q: [3.0, 0.5, -0.5]}
"""

PROBLEMS: dict[str, Callable[[], Problem]] = {
    "chain2_absolute": lambda: transcribe(chain_model(2, nodes=4), "absolute"),
    "chain2_relative": lambda: transcribe(chain_model(2, nodes=4), "relative"),
    "ranged_absolute": lambda: transcribe(parse_model(RANGED), "absolute"),
    "ranged_relative": lambda: transcribe(parse_model(RANGED), "relative"),
}


def full(x: ca.DM) -> np.ndarray:
    return np.array(ca.DM(x).full())


def casadi_dir() -> Path:
    spec = importlib.util.find_spec("casadi")
    assert spec is not None and spec.submodule_search_locations
    return Path(list(spec.submodule_search_locations)[0])


# --------------------------------------------------------------------------------------------
# Derivative kernels against finite differences of the value kernels


def fd_jacobian(value: ca.Function, w: np.ndarray, p: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of value(w, p) (rows × nw)."""
    n = w.size
    W = np.concatenate([w[:, None] + h * np.eye(n), w[:, None] - h * np.eye(n)], axis=1)
    out = full(value.map(2 * n)(W, np.repeat(p[:, None], 2 * n, axis=1)))
    return (out[:, :n] - out[:, n:]) / (2 * h)


def fd_hessian(scalar: Callable[[np.ndarray], np.ndarray], w: np.ndarray, h: float = 1e-4) -> np.ndarray:
    """Full symmetric Hessian of a batched scalar function (columns in, one value per column)
    from central second differences of its values only."""
    n = w.size
    pairs = [(j, k) for j in range(n) for k in range(j, n)]
    cols = []
    for j, k in pairs:
        for sj, sk in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            z = w.copy()
            z[j] += sj * h
            z[k] += sk * h
            cols.append(z)
    values = scalar(np.array(cols).T).reshape(len(pairs), 4)
    H = np.zeros((n, n))
    for (j, k), f in zip(pairs, values):
        H[j, k] = H[k, j] = (f[0] - f[1] - f[2] + f[3]) / (4 * h * h)
    return H


def symmetric_from_tril(H: np.ndarray) -> np.ndarray:
    return np.tril(H) + np.tril(H, -1).T


def assert_close(actual: np.ndarray, expected: np.ndarray, what: str, rtol: float = 1e-5) -> None:
    """|actual − expected| ≤ rtol · max(1, max|expected|) entry-wise."""
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    err = float(np.abs(actual - expected).max(initial=0.0))
    assert err <= rtol * scale, f"{what}: max error {err:.3g} > {rtol:g} · {scale:.3g}"


@pytest.mark.parametrize("case", sorted(PROBLEMS))
def test_derivative_kernels_match_finite_differences(case: str) -> None:
    problem = PROBLEMS[case]()
    functions = kernels.kernel_functions(problem)
    blocks = {b.name: b for b in (*problem.constraints, *problem.costs)}
    assert set(functions) == set(blocks)
    rng = np.random.default_rng(8)
    p = np.concatenate([[0.07], rng.normal(size=problem.n_p - 2), [1.3]])
    for name, fs in functions.items():
        nw = blocks[name].arity * problem.nz
        w = rng.normal(size=nw)
        value = fs["value"]
        g = full(value(w, p)).ravel()
        rows = g.size
        # constraint jac is rows × nw; the cost's gradient is nw × 1 (dense)
        J = full(fs["jac"](w, p)).reshape(-1, nw)
        assert_close(J, fd_jacobian(value, w, p), f"{name} jac")

        weight = rng.normal(size=rows)  # λ for a constraint block, σ for the cost

        def scalar(W: np.ndarray, weight: np.ndarray = weight) -> np.ndarray:
            """weight · value(w, p) for every column w of W."""
            return weight @ full(value.map(W.shape[1])(W, np.repeat(p[:, None], W.shape[1], axis=1)))

        H = full(fs["hess"](w, p, weight))
        assert_close(symmetric_from_tril(H), fd_hessian(scalar, w), f"{name} hess")


@pytest.mark.parametrize("case", sorted(PROBLEMS))
def test_hessian_kernels_are_lower_triangular(case: str) -> None:
    functions = kernels.kernel_functions(PROBLEMS[case]())
    for name, fs in functions.items():
        sp = fs["hess"].sparsity_out(0)
        assert sp.is_square()
        rows, cols = sp.get_triplet()
        assert all(r >= c for r, c in zip(rows, cols)), name


# --------------------------------------------------------------------------------------------
# Determinism and size

HASH_SCRIPT = """\
import hashlib, json
from absgen.codegen import generate as codegen
from absgen.model import chain_model
from absgen.nlp.transcription import transcribe
files = codegen.generated_files(transcribe(chain_model(3), "absolute"))
print(json.dumps({"hash": codegen.content_hash(files),
                  "files": {n: hashlib.sha256(b).hexdigest() for n, b in files.items()}}))
"""


def test_generated_files_do_not_depend_on_the_hash_seed(tmp_path: Path) -> None:
    """Two fresh interpreters with different PYTHONHASHSEED (run side by side) and this one give
    byte-identical files; the per-file digests say which file differs if one does."""
    runs = []
    for seed in ("1", "31337"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        runs.append(subprocess.Popen([sys.executable, "-c", HASH_SCRIPT], cwd=tmp_path, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    outputs = []
    for run in runs:
        out, err = run.communicate(timeout=300)
        assert run.returncode == 0, err
        outputs.append(json.loads(out))
    files = codegen.generated_files(transcribe(chain_model(3), "absolute"))
    here = {"hash": codegen.content_hash(files),
            "files": {n: hashlib.sha256(b).hexdigest() for n, b in files.items()}}
    assert outputs[0] == outputs[1]
    assert outputs[0] == here


def _casadi_generate(problem: Problem, folder: Path) -> dict[str, str]:
    """The kernels as CasADi's own CodeGenerator.generate() writes each translation unit to
    ``folder`` (the units' grouping taken from codegen.kernel_units), and the header of each."""
    functions = kernels.kernel_functions(problem)
    out = {}
    for stem, fs, _ in codegen.kernel_units(problem, functions):
        cg = ca.CodeGenerator(f"{stem}.c", {"with_header": True, "casadi_int": "int", "casadi_real": "double"})
        for f in fs:
            cg.add(f)
        cg.generate(str(folder) + "/")
        out[f"{stem}.c"] = codegen.mark_unused_parameters((folder / f"{stem}.c").read_text())
        out[f"{stem}.h"] = (folder / f"{stem}.h").read_text()
    return out


HEADER_HEAD_END = "#ifndef casadi_int\n#define casadi_int int\n#endif\n\n"
HEADER_TAIL = '#ifdef __cplusplus\n} /* extern "C" */\n#endif\n'


def _one_header(headers: list[str]) -> str:
    """CasADi's per-unit headers as one: the first's banner and type definitions, every unit's
    declarations in order, the closing ``extern "C"``."""
    head = headers[0][:headers[0].index(HEADER_HEAD_END) + len(HEADER_HEAD_END)]
    bodies = []
    for header in headers:
        assert header.startswith(head) and header.endswith(HEADER_TAIL)
        bodies.append(header[len(head):-len(HEADER_TAIL)])
    return head + "".join(bodies) + HEADER_TAIL


@pytest.mark.parametrize("case", sorted(PROBLEMS) + ["hop2d_absolute", "hop2d_split"])
def test_in_memory_kernels_equal_casadi_generate(case: str, tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """casadi_sources (dump() plus the reproduced banner and header) is byte for byte what
    CodeGenerator.generate() writes, for chains, ranged joints and a contact model, and for the
    contact model split into one translation unit per kernel over 2000 bytes."""
    if case == "hop2d_split":
        monkeypatch.setattr(codegen, "SPLIT_BYTES", 2000)
    if case.startswith("hop2d"):
        from absgen.model import load_model
        problem = transcribe(load_model(Path(__file__).resolve().parent.parent / "examples" / "hop2d.yaml"),
                             "absolute", nodes=4)
    else:
        problem = PROBLEMS[case]()
    functions = kernels.kernel_functions(problem)
    ours = codegen.casadi_sources(problem, functions)
    theirs = _casadi_generate(problem, tmp_path)
    stems = [stem for stem, _, _ in codegen.kernel_units(problem, functions)]
    assert (len(stems) > 5) == (case == "hop2d_split"), stems
    assert {n: t for n, t in ours.items() if n.endswith(".c")} == {f"{s}.c": theirs[f"{s}.c"] for s in stems}
    assert ours[f"{problem.name}_kernels.h"] == _one_header([theirs[f"{s}.h"] for s in stems])


def test_kernels_are_generated_without_temporary_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With no usable temporary folder (here TMPDIR names a file, as good as a full disk for
    tempfile) the kernels are still generated: nothing is written anywhere."""
    import tempfile

    not_a_folder = tmp_path / "tmpdir_is_a_file"
    not_a_folder.write_text("")
    monkeypatch.setattr(tempfile, "tempdir", str(not_a_folder))
    problem = PROBLEMS["chain2_absolute"]()
    files = codegen.casadi_sources(problem, kernels.kernel_functions(problem))
    assert files["pendulum2_kernels.c"].rstrip().endswith("#endif")
    assert list(tmp_path.iterdir()) == [not_a_folder]


def _numbers_masked(text: bytes) -> str:
    return re.sub(r"\b\d+\b", "<n>", text.decode())


def test_generated_c_does_not_grow_with_the_number_of_nodes() -> None:
    """nodes = 20 vs 200, same name: the CasADi kernels (.c, .h) and the driver are byte-identical
    (the driver places its blocks at run time, from the mesh a handle is created with); the
    header differs only in the #defines of the build's default mesh (N, NX, NG, offsets)."""
    small = codegen.generated_files(transcribe(chain_model(2), "absolute", nodes=20, name="p"))
    large = codegen.generated_files(transcribe(chain_model(2), "absolute", nodes=200, name="p"))
    assert small["p_kernels.c"] == large["p_kernels.c"]
    assert small["p_kernels.h"] == large["p_kernels.h"]
    assert [n for n in small if "kernels" in n] == [n for n in large if "kernels" in n]
    assert small["p_solver.c"] == large["p_solver.c"]
    assert _numbers_masked(small["p.h"]) == _numbers_masked(large["p.h"])
    changed = [b for a, b in zip(small["p.h"].decode().splitlines(),
                                 large["p.h"].decode().splitlines()) if a != b]
    assert changed and all(line.startswith("#define P_") for line in changed)


# --------------------------------------------------------------------------------------------
# The C itself: warnings, symbols, global state

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def _sources(report: BuildReport) -> list[Path]:
    """Every C file of a build: the driver and each kernels translation unit."""
    return sorted(report.path.glob("*.c"))


def _compile(source: Path, out: Path, extra: list[str] = ()) -> Path:
    include = casadi_dir() / "include" / "coin-or"
    assert (include / "IpStdCInterface.h").exists(), include
    obj = out / (source.stem + ".o")
    cmd = ["gcc", *STRICT, *extra, "-I", str(source.parent), "-I", str(include), "-c", str(source), "-o", str(obj)]
    run = subprocess.run(cmd, capture_output=True, text=True)
    assert run.returncode == 0, f"{' '.join(cmd)}\n{run.stderr}"
    assert run.stderr == "", run.stderr
    return obj


needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("nm") is None,
                               reason="needs gcc and binutils")


@pytest.fixture(scope="module")
def objects(built: Callable[..., BuildReport], tmp_path_factory: pytest.TempPathFactory
            ) -> dict[str, tuple[BuildReport, list[Path], list[Path]]]:
    """formulation -> (build, objects compiled with the strict flags and the compiler's default
    code model (PIE on most distributions), the same compiled -fno-pic -fno-pie)."""
    out = {}
    for formulation in ("absolute", "relative"):
        report = built(2, formulation)
        default_dir = tmp_path_factory.mktemp(f"obj_{formulation}")
        static_dir = tmp_path_factory.mktemp(f"obj_{formulation}_nopic")
        out[formulation] = (
            report,
            [_compile(s, default_dir) for s in _sources(report)],
            [_compile(s, static_dir, ["-fno-pic", "-fno-pie"]) for s in _sources(report)],
        )
    return out


def _nm(args: list[str], obj: Path) -> list[tuple[str, str]]:
    """(type letter, name) of every symbol nm lists."""
    run = subprocess.run(["nm", *args, str(obj)], capture_output=True, text=True, check=True)
    rows = [line.split() for line in run.stdout.splitlines() if line.strip()]
    return [(r[-2], r[-1]) for r in rows if len(r) >= 2]


@pytest.mark.compile
@needs_gcc
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_generated_c_compiles_without_warnings(built: Callable[..., BuildReport], tmp_path: Path,
                                               formulation: str) -> None:
    """gcc -std=c99 -Wall -Wextra -Werror -pedantic -c on both files: exit 0, empty stderr."""
    report = built(2, formulation)
    objs = [_compile(source, tmp_path) for source in _sources(report)]
    defined = {name for o in objs for _, name in _nm(["-g", "--defined-only"], o)}
    assert f"{report.name}_solve" in defined and f"{report.name}_dynamics_hess" in defined


@pytest.mark.compile
@needs_gcc
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_generated_c_of_a_ranged_partly_unactuated_model_compiles_without_warnings(
        tmp_path: Path, formulation: str) -> None:
    """Same flags on a model with range_of_motion rows (absolute) or q bounds (relative) and an
    unactuated joint; generated into a folder here, no Python extension built."""
    problem = transcribe(parse_model(RANGED), formulation)
    codegen.write_files(tmp_path, codegen.generated_files(problem))
    for source in sorted(tmp_path.glob("*.c")):
        _compile(source, tmp_path)


@pytest.mark.compile
@needs_gcc
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_exported_symbols_carry_the_model_prefix(objects, formulation: str) -> None:
    report, default, _ = objects[formulation]
    prefix = f"{report.name}_"
    exported = [name for o in default for _, name in _nm(["-g", "--defined-only"], o)]
    assert exported
    assert [n for n in exported if not n.startswith(prefix)] == []


@pytest.mark.compile
@needs_gcc
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_no_mutable_global_state(objects, formulation: str) -> None:
    """Compiled without PIC, every defined symbol is code (t, T) or read-only data (r, R): no
    .data or .bss (d, D, b, B). In the default PIE build the constant tables holding function
    pointers land in .data.rel.ro (nm shows 'd'), which the loader makes read-only after
    relocation; nothing may live in any other writable section."""
    _, default, no_pic = objects[formulation]
    for obj in no_pic:
        kinds = {kind for kind, _ in _nm(["--defined-only"], obj)}
        assert kinds <= {"r", "R", "t", "T"}, (obj.name, kinds)
    for obj in default:
        run = subprocess.run(["objdump", "-t", str(obj)], capture_output=True, text=True, check=True)
        writable = []
        for line in run.stdout.splitlines():
            fields = line.split()
            if len(fields) >= 5 and fields[-3].startswith((".data", ".bss", "COMMON", ".tbss", ".tdata")):
                if " O " in line and not fields[-3].startswith(".data.rel.ro"):
                    writable.append(line)
        assert writable == [], (obj.name, writable)


# --------------------------------------------------------------------------------------------
# Golden files of the template-rendered output


@pytest.fixture(scope="module")
def pendulum2_files() -> dict[str, bytes]:
    return codegen.generated_files(transcribe(chain_model(2, torque_limit=25.0), "absolute"))


def test_golden_set_is_the_rendered_set(pendulum2_files: dict[str, bytes]) -> None:
    """Every rendered template (and layout.json) has a golden file, and nothing else does."""
    rendered = {out.format(name="pendulum2") for out in codegen.TEMPLATES.values()} | {"layout.json"}
    assert rendered == set(GOLDEN_FILES)
    assert rendered <= set(pendulum2_files)


@pytest.mark.parametrize("name", GOLDEN_FILES)
def test_golden_file(name: str, pendulum2_files: dict[str, bytes], update_golden: bool) -> None:
    path = GOLDEN / name
    actual = pendulum2_files[name]
    if update_golden:
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.exists() or path.read_bytes() != actual:
            path.write_bytes(actual)
        return
    assert path.exists(), f"missing golden file {path}: run pytest --update-golden to accept"
    expected = path.read_bytes()
    if actual != expected:
        diff = "".join(difflib.unified_diff(
            expected.decode().splitlines(keepends=True), actual.decode().splitlines(keepends=True),
            fromfile=f"golden/pendulum2/{name}", tofile=f"generated/{name}"))
        pytest.fail(f"{name} differs from its golden file (run pytest --update-golden to accept):\n{diff}",
                    pytrace=False)
