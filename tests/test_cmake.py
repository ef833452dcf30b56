"""The top-level CMake project: generated C builds, links and passes its C tests without Python.

Builds examples/pendulum4.yaml the way the README's command does (pendulum4_absolute and
pendulum4_relative in one generated/ folder), then runs the README's C command as written,
`cmake -S . -B build && cmake --build build && ctest --test-dir build`, with no virtual
environment on PATH and no hint about Python: the Ipopt comes from the ipopt.cmake that
absgen build recorded in each folder.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import pytest

from absgen.build.pipeline import BuildReport, build

REPO = Path(__file__).resolve().parents[1]
CMAKE = shutil.which("cmake")
CTEST = shutil.which("ctest")

pytestmark = [
    pytest.mark.compile,
    pytest.mark.skipif(CMAKE is None or CTEST is None,
                       reason="cmake/ctest not on PATH: the top-level CMake project cannot be tested"),
]


def no_venv_env() -> dict[str, str]:
    """The environment of a shell without an activated venv: this Python's bin folder and
    VIRTUAL_ENV removed, so CMake cannot find the casadi of the test's own interpreter."""
    venv_bin = str(Path(sys.executable).parent)
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH", "IPOPT_DIR")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if p and p != venv_bin)
    return env


def run(*args: str, cwd: Path | None = None, timeout: float = 300, env: dict[str, str] | None = None,
        ok: bool = True) -> subprocess.CompletedProcess[str]:
    """Run a command; unless ok=False, fail the test with its full output when it fails."""
    proc = subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    if ok and proc.returncode != 0:
        pytest.fail(f"{' '.join(args)} exited with {proc.returncode}\n"
                    f"--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}")
    return proc


def python_without_casadi(env: dict[str, str]) -> str | None:
    """A python3 on the venv-free PATH that cannot import casadi (the machine's system Python)."""
    exe = shutil.which("python3", path=env["PATH"])
    if exe is None:
        return None
    probe = subprocess.run([exe, "-c", "import casadi"], capture_output=True, env=env)
    return exe if probe.returncode != 0 else None


@pytest.fixture(scope="module")
def readme_generated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """generated/ as `absgen solve examples/pendulum4.yaml --formulation both` leaves it."""
    generated = tmp_path_factory.mktemp("readme") / "generated"
    for formulation in ("absolute", "relative"):
        build(REPO / "examples" / "pendulum4.yaml", formulation=formulation, out=generated,
              name=f"pendulum4_{formulation}")
    return generated


@pytest.mark.slow
def test_readme_c_command_works_without_a_venv(readme_generated: Path, tmp_path: Path) -> None:
    env = no_venv_env()
    bdir = tmp_path / "build"
    configure = run(CMAKE, "-S", str(REPO), "-B", str(bdir), f"-DABSGEN_GENERATED_DIR={readme_generated}",
                    env=env)
    assert "absgen: models in" in configure.stdout
    assert "pendulum4_absolute, pendulum4_relative" in configure.stdout
    assert "Ipopt recorded by absgen build in ipopt.cmake" in configure.stdout, configure.stdout
    run(CMAKE, "--build", str(bdir), "-j2", env=env, timeout=600)

    start = time.perf_counter()
    tests = run(CTEST, "--test-dir", str(bdir), "--output-on-failure", env=env, timeout=300)
    print(f"ctest took {time.perf_counter() - start:.2f} s\n{tests.stdout}")
    for name in ("solve_pendulum4", "solve_pendulum4_static", "absgen_smoke_pendulum4_absolute",
                 "absgen_smoke_pendulum4_relative"):
        assert f"{name} " in tests.stdout, f"ctest did not run {name}:\n{tests.stdout}"
    assert "100% tests passed" in tests.stdout

    for model in ("pendulum4_absolute", "pendulum4_relative"):
        libdir = bdir / "generated" / model
        shared = [p for p in libdir.glob(f"*{model}.*") if p.suffix in (".so", ".dylib", ".dll")]
        static = [p for p in libdir.glob(f"*{model}_static.*") if p.suffix in (".a", ".lib")]
        assert shared and static, f"libraries missing in {libdir}: {sorted(p.name for p in libdir.iterdir())}"


def test_ipopt_cmake_is_deterministic_and_escaped(readme_generated: Path) -> None:
    """Both folders of one machine record the same bytes, as CMake bracket arguments that name
    an existing IpStdCInterface.h."""
    texts = {(readme_generated / m / "ipopt.cmake").read_text() for m in ("pendulum4_absolute", "pendulum4_relative")}
    assert len(texts) == 1
    text = texts.pop()
    include = text.split("set(ABSGEN_RECORDED_IPOPT_INCLUDE_DIR [")[1].split("])")[0].strip("=[]")
    assert (Path(include) / "IpStdCInterface.h").is_file(), text


def test_repository_venv_is_the_python_fallback(readme_generated: Path, tmp_path: Path) -> None:
    """Without ipopt.cmake, a checkout's own .venv/bin/python provides casadi's Ipopt even
    though a Python without casadi comes first on PATH."""
    checkout = tmp_path / "checkout"
    (checkout / "examples").mkdir(parents=True)
    shutil.copy(REPO / "CMakeLists.txt", checkout)
    shutil.copytree(REPO / "examples" / "c", checkout / "examples" / "c")
    shutil.copytree(REPO / "tests" / "c", checkout / "tests" / "c")
    shutil.copytree(readme_generated / "pendulum4_absolute", checkout / "generated" / "pendulum4_absolute")
    (checkout / "generated" / "pendulum4_absolute" / "ipopt.cmake").unlink()
    venv_python = checkout / ".venv" / "bin" / "python"
    venv_python.parent.mkdir(parents=True)
    venv_python.write_text(f"#!/bin/sh\nexec '{sys.executable}' \"$@\"\n")
    venv_python.chmod(0o755)
    configure = run(CMAKE, "-S", str(checkout), "-B", str(tmp_path / "build"), env=no_venv_env())
    assert f"Ipopt from the casadi wheel of {venv_python}" in configure.stdout, configure.stdout


@pytest.mark.parametrize("weird", ["/opt/a b/${HOME}/x;y", "/opt/]]/]=]/\\back\"quote", "/opt/$ENV{PATH}\nnext"])
def test_ipopt_cmake_paths_reach_cmake_verbatim(readme_generated: Path, tmp_path: Path, weird: str) -> None:
    """Whatever characters a path holds, CMake reads back exactly that path."""
    script_path = readme_generated / "pendulum4_absolute" / "build_cffi.py"
    spec = importlib.util.spec_from_file_location("_cmake_build_cffi", script_path)
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    record = tmp_path / "ipopt.cmake"
    record.write_text(script.ipopt_cmake_text(Path(weird + "/include"), Path(weird), "origin ]] $x"))
    probe = tmp_path / "probe.cmake"
    probe.write_text(f'include("{record.as_posix()}")\n'
                     'file(WRITE "${OUT}" "${ABSGEN_RECORDED_IPOPT_INCLUDE_DIR}|${ABSGEN_RECORDED_IPOPT_LIBRARY_DIR}|'
                     '${ABSGEN_RECORDED_IPOPT_ORIGIN}")\n')
    out = tmp_path / "out.txt"
    run(CMAKE, f"-DOUT={out}", "-P", str(probe))
    assert out.read_text() == f"{weird}/include|{weird}|origin ]] $x"


def test_missing_ipopt_says_what_to_do(readme_generated: Path, tmp_path: Path) -> None:
    """No ipopt.cmake, no pkg-config Ipopt, a Python without casadi: configure fails with the
    fixes spelled out and no Python traceback."""
    env = no_venv_env()
    python = python_without_casadi(env)
    if python is None:
        pytest.skip("no python3 without casadi on the venv-free PATH to stand for the system Python")
    generated = tmp_path / "generated"
    shutil.copytree(readme_generated / "pendulum4_absolute", generated / "pendulum4_absolute")
    (generated / "pendulum4_absolute" / "ipopt.cmake").unlink()
    env["PKG_CONFIG_PATH"] = str(tmp_path)  # no ipopt.pc there
    env["PKG_CONFIG_LIBDIR"] = str(tmp_path)
    configure = run(CMAKE, "-S", str(REPO), "-B", str(tmp_path / "build"), f"-DABSGEN_GENERATED_DIR={generated}",
                    f"-DPython3_EXECUTABLE={python}", env=env, ok=False)
    text = " ".join((configure.stdout + configure.stderr).split())
    assert configure.returncode != 0
    assert "pendulum4_absolute: no Ipopt found" in text
    assert "no ipopt.cmake in" in text and "has no casadi package" in text
    assert ".venv/bin/absgen build" in text and "-DPython3_EXECUTABLE=$PWD/.venv/bin/python" in text
    assert "-DIPOPT_DIR=" in text
    assert "Traceback" not in text


def test_no_models_fails_configure_with_a_hint(tmp_path: Path) -> None:
    empty = tmp_path / "generated"
    empty.mkdir()
    configure = run(CMAKE, "-S", str(REPO), "-B", str(tmp_path / "build"), f"-DABSGEN_GENERATED_DIR={empty}",
                    env=no_venv_env(), ok=False)
    text = " ".join(configure.stderr.split())  # CMake re-wraps message text
    assert configure.returncode != 0
    assert "no generated models found" in text and "Build a model first" in text
    assert ".venv/bin/absgen solve examples/pendulum4.yaml --formulation both" in text


# --------------------------------------------------------------------------------------------
# Installing a generated folder for C users: find_package and pkg-config

CONSUMER = REPO / "tests" / "c" / "consumer"


def needed_libraries(binary: Path) -> list[str]:
    """The DT_NEEDED entries of an ELF file, from readelf."""
    out = run("readelf", "-d", str(binary)).stdout
    return [line.split("[")[1].split("]")[0] for line in out.splitlines() if "(NEEDED)" in line]


@pytest.fixture(scope="module")
def installed(built: Callable[..., BuildReport], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A generated pendulum2_absolute folder configured, built and installed into a new prefix."""
    folder = built(2, "absolute").path
    work = tmp_path_factory.mktemp("install")
    env = no_venv_env()
    run(CMAKE, "-S", str(folder), "-B", str(work / "build"), env=env)
    run(CMAKE, "--build", str(work / "build"), "-j2", env=env, timeout=600)
    run(CMAKE, "--install", str(work / "build"), "--prefix", str(work / "prefix"), env=env)
    return work / "prefix"


def test_install_lays_out_headers_libraries_and_metadata(installed: Path) -> None:
    name = "pendulum2_absolute"
    libdirs = [d for d in ("lib", "lib64") if (installed / d / f"lib{name}.so").exists()]
    assert libdirs, sorted(str(p.relative_to(installed)) for p in installed.rglob("*"))
    lib = installed / libdirs[0]
    for path in (installed / "include" / f"{name}.h", lib / f"lib{name}_static.a",
                 lib / "pkgconfig" / f"{name}.pc", lib / "cmake" / name / f"{name}Config.cmake",
                 lib / "cmake" / name / f"{name}Targets.cmake", installed / "share" / name / "layout.json"):
        assert path.is_file(), path
    assert not (installed / "include" / f"{name}_kernels.h").exists()  # an implementation detail
    assert "@" not in (lib / "pkgconfig" / f"{name}.pc").read_text()


def test_find_package_consumer_builds_and_solves(installed: Path, tmp_path: Path) -> None:
    env = no_venv_env()
    configure = run(CMAKE, "-S", str(CONSUMER), "-B", str(tmp_path / "b"), f"-DCMAKE_PREFIX_PATH={installed}",
                    env=env)
    assert f"layout {installed}" in configure.stdout and '"name": "pendulum2_absolute"' in configure.stdout
    run(CMAKE, "--build", str(tmp_path / "b"), env=env)
    for exe, links_shared in (("use_pendulum2_absolute", True), ("use_pendulum2_absolute_static", False)):
        binary = tmp_path / "b" / exe
        assert ("libpendulum2_absolute.so" in needed_libraries(binary)) == links_shared, needed_libraries(binary)
        proc = run(str(binary), env=env)
        assert "status 0 (Solve_Succeeded)" in proc.stdout


@pytest.mark.skipif(shutil.which("pkg-config") is None, reason="pkg-config not on PATH")
def test_pkg_config_consumer_builds_and_solves_after_moving_the_prefix(installed: Path, tmp_path: Path) -> None:
    moved = tmp_path / "moved"  # the .pc must not depend on where it was installed
    shutil.copytree(installed, moved, symlinks=True)
    env = no_venv_env()
    pc_dirs = [str(p.parent) for p in moved.rglob("pendulum2_absolute.pc")]
    env["PKG_CONFIG_PATH"] = os.pathsep.join(pc_dirs)
    libdir = run("pkg-config", "--variable=libdir", "pendulum2_absolute", env=env).stdout.strip()
    assert Path(libdir).resolve() == Path(pc_dirs[0]).parent.resolve()
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    cmd = f"{cc} -std=c99 -Wall -Wextra -Werror {CONSUMER / 'consumer.c'} $(pkg-config --cflags --libs " \
          f"pendulum2_absolute) -Wl,-rpath,'{libdir}' -lm -o '{tmp_path / 'use'}'"
    proc = subprocess.run(["sh", "-c", cmd], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, cmd + "\n" + proc.stderr
    assert "status 0 (Solve_Succeeded)" in run(str(tmp_path / "use"), env=env).stdout
