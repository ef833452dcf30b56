"""The top-level CMake project: generated C builds, links and passes its C tests without Python.

Builds examples/pendulum4.yaml into a temporary generated/ folder, configures the repository's
CMakeLists.txt on it, builds everything (shared and static libraries, examples/c) and runs
ctest. Python is only used to find the Ipopt inside the casadi wheel.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from absgen.build import build

REPO = Path(__file__).resolve().parents[1]
CMAKE = shutil.which("cmake")
CTEST = shutil.which("ctest")

pytestmark = [
    pytest.mark.compile,
    pytest.mark.skipif(CMAKE is None or CTEST is None,
                       reason="cmake/ctest not on PATH: the top-level CMake project cannot be tested"),
]


def run(*args: str, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """Run a command; on failure, fail the test with its full output."""
    proc = subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        pytest.fail(f"{' '.join(args)} exited with {proc.returncode}\n"
                    f"--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}")
    return proc


def test_top_level_cmake_builds_and_ctest_passes(tmp_path: Path) -> None:
    generated = tmp_path / "generated"
    build(REPO / "examples" / "pendulum4.yaml", out=generated)
    bdir = tmp_path / "build"

    configure = run(CMAKE, "-S", str(REPO), "-B", str(bdir), f"-DABSGEN_GENERATED_DIR={generated}",
                    f"-DPython3_EXECUTABLE={sys.executable}", "-DCMAKE_BUILD_TYPE=Release")
    assert "absgen: models in" in configure.stdout and "pendulum4" in configure.stdout
    run(CMAKE, "--build", str(bdir), "-j2")

    start = time.perf_counter()
    tests = run(CTEST, "--output-on-failure", "--no-tests=error", "--timeout", "120", cwd=bdir)
    elapsed = time.perf_counter() - start
    print(f"ctest took {elapsed:.2f} s\n{tests.stdout}")
    for name in ("solve_pendulum4", "solve_pendulum4_static"):
        assert f"{name} " in tests.stdout, f"ctest did not run {name}:\n{tests.stdout}"
    assert "100% tests passed" in tests.stdout

    libdir = bdir / "generated" / "pendulum4"
    shared = [p for p in libdir.glob("*pendulum4.*") if p.suffix in (".so", ".dylib", ".dll")]
    static = [p for p in libdir.glob("*pendulum4_static.*") if p.suffix in (".a", ".lib")]
    assert shared, f"no shared library in {libdir}: {sorted(p.name for p in libdir.iterdir())}"
    assert static, f"no static library in {libdir}: {sorted(p.name for p in libdir.iterdir())}"


def test_no_models_configures_with_a_hint(tmp_path: Path) -> None:
    empty = tmp_path / "generated"
    empty.mkdir()
    configure = run(CMAKE, "-S", str(REPO), "-B", str(tmp_path / "build"), f"-DABSGEN_GENERATED_DIR={empty}",
                    f"-DPython3_EXECUTABLE={sys.executable}")
    warning = " ".join(configure.stderr.split())  # CMake re-wraps warning text
    assert "no generated models found" in warning and "absgen build examples/pendulum4.yaml" in warning
