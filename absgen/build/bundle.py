"""Make a generated folder ship on its own: a private copy of Ipopt and everything it links.

Without a bundle, the compiled module's RUNPATH names the casadi package of the venv that built
it; move or delete that venv and ``solver()`` fails with ``libipopt.so.3: cannot open shared
object file``. ``bundle_libraries(folder)`` (called by ``build(..., bundle=True)`` before the
module is compiled) copies into the folder

- ``lib/``: ``libipopt.so.3`` and the dependency closure of it that lives in the casadi folder
  (MUMPS, METIS, OpenBLAS, libgfortran, libquadmath, zlib), found from each library's DT_NEEDED
  entries (``readelf -d``); system libraries (libc, libm, libstdc++, libgcc_s) stay the
  system's. The copies find each other through their own ``$ORIGIN`` RPATH, checked here.
- ``include/coin-or/``: the Ipopt C interface headers, so the folder is an Ipopt prefix for
  ``build_cffi.py`` and CMake too;
- ``LICENSES.md`` and ``licenses/``: every copied library, its version and licence, with the
  licence texts the casadi wheel ships.

The folder's ``build_cffi.py`` sees ``lib/libipopt.so.3`` and links against it with the RUNPATH
``$ORIGIN/lib``; ``verify_bundle`` checks the result. Linux (ELF) only.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from absgen.build.errors import BuildError

LIB_DIR = "lib"
INCLUDE_DIR = Path("include") / "coin-or"
LICENSES_FILE = "LICENSES.md"
LICENSE_TEXTS = "licenses"
ROOT_LIBRARY = "libipopt.so.3"
ROOT_HEADER = "IpStdCInterface.h"


class BundleError(BuildError):
    """The Ipopt libraries cannot be bundled; the message says why and what to do."""


@dataclass(frozen=True)
class Licence:
    """What the casadi wheel says about one bundled library (checked against casadi 3.8.2)."""

    prefix: str          # file names starting with this
    component: str
    licence: str         # SPDX-style name, or a description where there is none
    texts: tuple[str, ...]  # licence files under casadi/include/licenses
    note: str = ""


LICENCES: tuple[Licence, ...] = (
    Licence("libipopt.", "Ipopt (COIN-OR interior-point optimizer)", "EPL-2.0",
            ("ipopt-external/LICENSE",)),
    Licence("libcoinmumps.", "MUMPS sparse direct solver, built by COIN-OR ThirdParty-Mumps",
            "CeCILL-C (MUMPS); EPL-2.0 (COIN-OR build files)",
            ("mumps-external/MUMPS/LICENSE", "mumps-external/LICENSE")),
    Licence("libcoinmetis.", "METIS 4.0 graph partitioning, built by COIN-OR ThirdParty-Metis",
            "METIS 4.0 licence (University of Minnesota); EPL-1.0 (COIN-OR build files)",
            ("metis-external/metis-4.0/LICENSE", "metis-external/LICENSE"),
            "This is METIS 4.0, not the Apache-2.0 METIS 5: its licence allows free use for "
            "education and research by non-profit institutions, copies for your own use, and "
            "forbids selling or redistributing it without prior approval from the University "
            "of Minnesota. Move this folder between your own machines; do not hand it on."),
    Licence("libcasadi-tp-openblas.", "OpenBLAS (BLAS and LAPACK), as built by CasADi", "BSD-3-Clause",
            ("openblas-external/LICENSE", "openblas-external/lapack-netlib/LICENSE")),
    Licence("libz.", "zlib compression library (needed by libgfortran)", "Zlib", ("libz-external/LICENSE",)),
    Licence("libgfortran", "GNU Fortran runtime library (GCC)",
            "GPL-3.0-or-later WITH GCC-exception-3.1", (),
            "The casadi wheel ships no licence text for it; see "
            "https://www.gnu.org/licenses/gcc-exception-3.1.html."),
    Licence("libquadmath", "GCC quad-precision math library", "LGPL-2.0-or-later", (),
            "Its sources say 'GNU Library General Public License, version 2 or later'; the casadi "
            "wheel ships no licence text for it."),
)


def casadi_dir() -> Path:
    """The installed casadi package folder, whose Ipopt is the one bundled."""
    spec = importlib.util.find_spec("casadi")
    if spec is None or not spec.submodule_search_locations:
        raise BundleError("bundling copies the Ipopt of the casadi package, which is not installed "
                          "in this Python: pip install casadi")
    return Path(list(spec.submodule_search_locations)[0])


def dynamic_section(path: Path) -> dict[str, list[str]]:
    """DT_NEEDED, DT_RPATH and DT_RUNPATH of an ELF file, from ``readelf -d``."""
    readelf = shutil.which("readelf")
    if readelf is None:
        raise BundleError("bundling needs readelf (GNU binutils, installed with gcc) to list "
                          "shared-library dependencies; install binutils")
    proc = subprocess.run([readelf, "-d", str(path)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise BundleError(f"readelf -d {path} failed: {proc.stderr.strip()}")
    out: dict[str, list[str]] = {"NEEDED": [], "RPATH": [], "RUNPATH": []}
    for tag, value in re.findall(r"\((NEEDED|RPATH|RUNPATH)\)\s+[^\[]*\[([^\]]*)\]", proc.stdout):
        out[tag].extend([value] if tag == "NEEDED" else value.split(":"))
    return out


def library_closure(root: str, source: Path) -> dict[str, Path]:
    """``root`` and every library it needs, directly or not, that exists in ``source``:
    needed name → file. Names not in ``source`` are the system's and are left out."""
    found: dict[str, Path] = {}
    pending = [root]
    while pending:
        name = pending.pop()
        path = source / name
        if name in found or not path.is_file():
            continue
        found[name] = path
        pending.extend(dynamic_section(path)["NEEDED"])
    if root not in found:
        raise BundleError(f"no {root} in {source}: this casadi package carries no Ipopt")
    return dict(sorted(found.items()))


def header_closure(root: str, include: Path) -> list[str]:
    """``root`` and the headers it includes with quotes from the same folder, recursively."""
    seen: list[str] = []
    pending = [root]
    while pending:
        name = pending.pop()
        if name in seen or not (include / name).is_file():
            continue
        seen.append(name)
        pending.extend(re.findall(r'^\s*#\s*include\s+"([^"]+)"', (include / name).read_text(), re.MULTILINE))
    if root not in seen:
        raise BundleError(f"no {root} in {include}: the casadi package has no Ipopt C headers")
    return sorted(seen)


def _has_origin(paths: list[str]) -> bool:
    return any(p.rstrip("/.").rstrip("/") == "$ORIGIN" for p in paths)


def check_origin_paths(libraries: dict[str, Path], root: str = ROOT_LIBRARY) -> None:
    """Every copied library that needs another copied one must find it in its own folder.

    The dynamic loader (glibc) looks for a library's dependencies in its DT_RUNPATH if it has
    one; if not, in its own DT_RPATH and then in the DT_RPATH of each object that loaded it.
    All copies are loaded below ``root`` (the module needs only Ipopt), so a copy finds its
    siblings if it names $ORIGIN itself, or has no DT_RUNPATH while ``root``'s DT_RPATH names
    $ORIGIN (the casadi wheel's libgfortran relies on the latter).
    """
    root_section = dynamic_section(libraries[root])
    root_rpath_origin = not root_section["RUNPATH"] and _has_origin(root_section["RPATH"])
    for name, path in libraries.items():
        section = dynamic_section(path)
        if not any(n in libraries for n in section["NEEDED"]):
            continue
        own = _has_origin(section["RUNPATH"] or section["RPATH"])
        inherited = not section["RUNPATH"] and root_rpath_origin
        if not (own or inherited):
            raise BundleError(f"{path} needs other bundled libraries but neither its own search path "
                              f"({section['RUNPATH'] or section['RPATH']}) nor the DT_RPATH of {root} "
                              "names $ORIGIN, so the copies would not find each other")


def licence_of(name: str) -> Licence | None:
    return next((lic for lic in LICENCES if name.startswith(lic.prefix)), None)


def licences_text(libraries: dict[str, Path], source: Path, version: str) -> str:
    """LICENSES.md: one section per copied library."""
    lines = ["# Bundled libraries and their licences", "",
             f"`{LIB_DIR}/` holds copies of these shared libraries from the casadi {version} Python "
             f"wheel ({source.name}/), so that this folder runs without casadi installed. Each is the "
             "work of its authors and under its own licence; the texts the wheel ships are in "
             f"`{LICENSE_TEXTS}/`. `{INCLUDE_DIR.as_posix()}/` holds Ipopt's C interface headers "
             "(EPL-2.0).", ""]
    for name in libraries:
        lic = licence_of(name)
        lines.append(f"## {LIB_DIR}/{name}")
        lines.append("")
        if lic is None:
            lines += ["Licence unknown to absgen: check where this library comes from before "
                      "passing this folder on.", ""]
            continue
        lines.append(f"- component: {lic.component}")
        lines.append(f"- licence: {lic.licence}")
        for text in lic.texts:
            if (source / "include" / "licenses" / text).is_file():
                lines.append(f"- licence text: `{LICENSE_TEXTS}/{text}`")
        if lic.note:
            lines.append(f"- note: {lic.note}")
        lines.append("")
    return "\n".join(lines)


def casadi_version(source: Path) -> str:
    """casadi's version from its dist-info folder name (without importing casadi)."""
    found = sorted(source.parent.glob("casadi-*.dist-info"))
    return found[-1].name[len("casadi-"):-len(".dist-info")] if found else "(unknown version)"


def bundle_libraries(folder: Path, source: Path | None = None) -> list[Path]:
    """Copy Ipopt and its dependency closure from ``source`` (default: the casadi package) into
    ``folder``, with headers and licences; return the copied library paths.

    Called before the folder's module is compiled: its build_cffi.py then links the copies.
    """
    if not sys.platform.startswith("linux"):
        raise BundleError(f"bundling is implemented for Linux (ELF) only, not {sys.platform}")
    source = source or casadi_dir()
    libraries = library_closure(ROOT_LIBRARY, source)
    check_origin_paths(libraries)
    include = source / "include" / "coin-or"
    headers = header_closure(ROOT_HEADER, include)
    (folder / LIB_DIR).mkdir(exist_ok=True)
    copied = []
    for name, path in libraries.items():
        target = folder / LIB_DIR / name
        shutil.copyfile(path, target)  # under the name the loader asks for, not a symlink
        copied.append(target)
    (folder / INCLUDE_DIR).mkdir(parents=True, exist_ok=True)
    for name in headers:
        shutil.copyfile(include / name, folder / INCLUDE_DIR / name)
    for name in libraries:
        lic = licence_of(name)
        for text in lic.texts if lic else ():
            src = source / "include" / "licenses" / text
            if src.is_file():
                (folder / LICENSE_TEXTS / text).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(src, folder / LICENSE_TEXTS / text)
    (folder / LICENSES_FILE).write_text(licences_text(libraries, source, casadi_version(source)))
    return copied


def verify_bundle(folder: Path, module: Path) -> list[str]:
    """Problems that would make the bundled ``folder`` depend on the machine that built it:
    the module must search ``$ORIGIN/lib``, and every library it needs must resolve inside the
    folder or be a system library (not in the casadi folder). Empty when all is well."""
    problems = []
    lib = folder / LIB_DIR
    search = dynamic_section(module)["RUNPATH"] or dynamic_section(module)["RPATH"]
    if f"$ORIGIN/{LIB_DIR}" not in search:
        problems.append(f"{module.name}: RUNPATH {search} lacks $ORIGIN/{LIB_DIR}")
    bundled = {p.name for p in lib.iterdir()} if lib.is_dir() else set()
    try:
        source: Path | None = casadi_dir()
    except BundleError:
        source = None
    for path in [module, *sorted(lib.iterdir() if lib.is_dir() else [])]:
        for needed in dynamic_section(path)["NEEDED"]:
            if needed not in bundled and source is not None and (source / needed).exists():
                problems.append(f"{path.name} needs {needed}, which is in {source} but not bundled")
    return problems
