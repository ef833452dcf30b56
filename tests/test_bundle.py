"""build(..., bundle=True): a generated folder that runs after the venv that built it is gone.

The proof is a real process: the bundled folder is copied to a new place and solved from a
fresh venv that has only numpy and cffi (no casadi, no absgen), with LD_LIBRARY_PATH unset; the
process reports which libipopt it mapped (from /proc/self/maps), which must be the copy's.
The static checks (dependency closure, RUNPATHs, licences) are compared against readelf's view
of the casadi wheel itself.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from absgen.build import bundle
from absgen.build.pipeline import build
from absgen.model import chain_model

pytestmark = [
    pytest.mark.compile,
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="bundling is Linux (ELF) only"),
    pytest.mark.skipif(shutil.which("readelf") is None, reason="readelf (binutils) not on PATH"),
]

NAME = "pendulum2_bundled"


@pytest.fixture(scope="module")
def bundled(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bundled")
    return build(chain_model(2, torque_limit=25.0), formulation="absolute", out=out, name=NAME,
                 bundle=True).path


def module_of(folder: Path) -> Path:
    return next(folder.glob(f"_{folder.name}_cffi*.so"))


def test_lib_holds_the_casadi_closure_of_ipopt(bundled: Path) -> None:
    """Every library libipopt.so.3 needs, directly or not, that the casadi folder has, and
    nothing else; byte-identical copies under the names the loader asks for."""
    source = bundle.casadi_dir()
    expected, pending = set(), ["libipopt.so.3"]
    while pending:  # an independent walk over readelf's NEEDED lists
        name = pending.pop()
        if name in expected or not (source / name).exists():
            continue
        expected.add(name)
        out = subprocess.run(["readelf", "-d", str(source / name)], capture_output=True, text=True).stdout
        pending += [line.split("[")[1].rstrip("]") for line in out.splitlines() if "(NEEDED)" in line]
    copied = {p.name for p in (bundled / "lib").iterdir()}
    assert copied == expected
    assert {"libipopt.so.3", "libcoinmumps.so.3", "libcoinmetis.so.2"} <= copied
    assert any(n.startswith("libgfortran") for n in copied) and any("openblas" in n for n in copied)
    for name in copied:
        assert (bundled / "lib" / name).read_bytes() == (source / name).read_bytes(), name
    assert (bundled / "include" / "coin-or" / "IpStdCInterface.h").is_file()


def test_module_runpath_is_origin_relative(bundled: Path) -> None:
    module = module_of(bundled)
    section = bundle.dynamic_section(module)
    assert "$ORIGIN/lib" in section["RUNPATH"]
    assert not any("casadi" in p for p in section["RUNPATH"] + section["RPATH"]), section
    assert bundle.verify_bundle(bundled, module) == []


def test_verify_bundle_flags_an_unbundled_module(tmp_path: Path) -> None:
    """The check can fail: an ordinary build points into the casadi folder."""
    plain = build(chain_model(2, torque_limit=25.0), formulation="absolute", out=tmp_path, name="plain").path
    problems = bundle.verify_bundle(plain, module_of(plain))
    assert any("$ORIGIN/lib" in p for p in problems) and any("not bundled" in p for p in problems)


def test_licences_name_every_copied_library(bundled: Path) -> None:
    text = (bundled / bundle.LICENSES_FILE).read_text()
    for lib in (bundled / "lib").iterdir():
        section = text.split(f"## lib/{lib.name}\n")[1].split("\n## ")[0]
        assert "- licence: " in section, (lib.name, section)
        for ref in [line.split("`")[1] for line in section.splitlines() if line.startswith("- licence text:")]:
            assert (bundled / ref).is_file(), ref
    assert "EPL-2.0" in text and "CeCILL-C" in text and "BSD-3-Clause" in text
    assert "GCC-exception-3.1" in text and "Zlib" in text
    metis = text.split("## lib/libcoinmetis.so.2\n")[1].split("\n## ")[0]
    assert "METIS 4.0" in metis and "redistribut" in metis  # not the Apache-2.0 METIS 5
    assert "research purposes" in (bundled / "licenses" / "metis-external" / "metis-4.0" / "LICENSE").read_text()


def test_build_record_covers_the_bundle(bundled: Path) -> None:
    record = json.loads((bundled / "build.json").read_text())
    if "files" not in record:
        pytest.skip("build.json without per-file hashes (contract 4 not merged here)")
    assert "lib/libipopt.so.3" in record["files"] and bundle.LICENSES_FILE in record["files"]


SOLVE = """
import json, sys
sys.path.insert(0, sys.argv[1])
try:
    import casadi  # noqa: F401
    has_casadi = True
except ImportError:
    has_casadi = False
import {name}
res = {name}.solver().solve()
maps = open("/proc/self/maps").read().split()
ipopt = sorted({{p for p in maps if p.endswith("libipopt.so.3")}})
print(json.dumps({{"status": res.status_name, "objective": res.objective, "ipopt": ipopt,
                  "casadi": has_casadi}}))
"""


@pytest.fixture(scope="module")
def bare_venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv of this Python version with only numpy and cffi, from PyPI (or pip's cache)."""
    venv = tmp_path_factory.mktemp("bare") / "venv"
    made = subprocess.run([sys.executable, "-m", "venv", str(venv)], capture_output=True, text=True, timeout=300)
    if made.returncode != 0:
        pytest.skip(f"cannot create a venv here: {made.stderr.strip()[-300:]}")
    pip = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "numpy", "cffi"],
                         capture_output=True, text=True, timeout=600)
    if pip.returncode != 0:
        pytest.skip("pip install numpy cffi failed (no PyPI access and no cache?): "
                    f"{pip.stderr.strip()[-300:]}")
    return venv


@pytest.mark.slow
def test_moved_bundle_solves_from_a_venv_without_casadi(bundled: Path, bare_venv: Path, tmp_path: Path) -> None:
    shipped = tmp_path / "elsewhere" / NAME
    shutil.copytree(bundled, shipped, symlinks=True)
    env = {k: v for k, v in os.environ.items()
           if k not in ("LD_LIBRARY_PATH", "PYTHONPATH", "VIRTUAL_ENV", "IPOPT_DIR")}
    proc = subprocess.run([str(bare_venv / "bin" / "python"), "-c", SOLVE.format(name=NAME), str(shipped.parent)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["casadi"] is False
    assert report["status"] == "Solve_Succeeded" and report["objective"] > 0
    assert report["ipopt"] == [str(shipped / "lib" / "libipopt.so.3")]


def test_moved_bundle_builds_with_cmake(bundled: Path, tmp_path: Path) -> None:
    """The C side of a shipped folder links its own copy of Ipopt, wherever it was moved."""
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("cmake not on PATH")
    shipped = tmp_path / "moved" / NAME
    shutil.copytree(bundled, shipped, symlinks=True)
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "IPOPT_DIR")}
    env["PATH"] = os.pathsep.join(p for p in env["PATH"].split(os.pathsep) if p != str(Path(sys.executable).parent))
    configure = subprocess.run([cmake, "-S", str(shipped), "-B", str(tmp_path / "b")], capture_output=True,
                               text=True, env=env, timeout=300)
    assert configure.returncode == 0, configure.stdout + configure.stderr
    assert f"(bundled): {shipped}/lib" in configure.stdout, configure.stdout
    built = subprocess.run([cmake, "--build", str(tmp_path / "b"), "-j2"], capture_output=True, text=True,
                           env=env, timeout=600)
    assert built.returncode == 0, built.stdout + built.stderr
    section = bundle.dynamic_section(tmp_path / "b" / f"lib{NAME}.so")
    assert f"{shipped}/lib" in section["RUNPATH"] + section["RPATH"]


@pytest.mark.slow
def test_bundle_request_rebuilds_an_unbundled_folder(tmp_path: Path) -> None:
    """Bundling is part of what a build is: asking for it (or dropping it) rebuilds."""
    model = chain_model(2, torque_limit=25.0)
    build(model, formulation="absolute", out=tmp_path, name="again")
    report = build(model, formulation="absolute", out=tmp_path, name="again", bundle=True)
    assert not report.reused and (report.path / "lib" / "libipopt.so.3").is_file()
    assert build(model, formulation="absolute", out=tmp_path, name="again", bundle=True).reused
    plain = build(model, formulation="absolute", out=tmp_path, name="again")
    assert not plain.reused and not (plain.path / "lib").exists()


def test_cli_build_bundle_flag(tmp_path: Path) -> None:
    """`absgen build --bundle` makes the same self-contained folder as build(bundle=True)."""
    from click.testing import CliRunner

    from absgen.cli.main import main

    model = Path(__file__).resolve().parent.parent / "examples" / "pendulum2.yaml"
    result = CliRunner().invoke(main, ["build", str(model), "--out", str(tmp_path), "--bundle"])
    assert result.exit_code == 0, result.output
    folder = tmp_path / "pendulum2"
    assert (folder / "lib" / "libipopt.so.3").is_file() and (folder / "LICENSES.md").is_file()
    assert json.loads((folder / "build.json").read_text())["bundled"] is True
    assert bundle.verify_bundle(folder, module_of(folder)) == []
