"""A solver folder's files: its layout.json, the SHA-256 sums its build.json recorded, and the
compiled module's sizes against its layout, so that a damaged folder raises DamagedFolderError
instead of loading broken code.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .blocks import rules_hold

BUILD_RECORD = "build.json"

RUNTIME_COPY = "_absgen_runtime"
"""The folder's copy of this runtime package (absgen.codegen.generate writes it)."""


class DamagedFolderError(RuntimeError):
    """A generated folder whose files differ from what its build recorded: rebuild it."""


def load_layout(path: str | Path) -> dict[str, Any]:
    """Read a generated folder's ``layout.json``."""
    path = Path(path)
    try:
        layout = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise DamagedFolderError(f"{path}: cannot read the layout ({exc}); rebuild the folder "
                                 "with `absgen build MODEL.yaml`") from exc
    if not isinstance(layout, dict):
        raise DamagedFolderError(f"{path}: expected a JSON object; rebuild the folder")
    return layout


def verify_folder(folder: str | Path) -> None:
    """Check every file of a generated folder against the SHA-256 sums its build.json records
    (the compiled module included) before anything of it is imported or loaded, so a truncated
    or edited file is an exception, not a crash. Files build.json does not list are ignored."""
    folder = Path(folder)
    rebuild = f"rebuild it with `absgen build MODEL.yaml --out {folder.parent}`"
    try:
        record = json.loads((folder / BUILD_RECORD).read_text())
    except FileNotFoundError:
        raise DamagedFolderError(f"{folder}: {BUILD_RECORD} is missing, so the folder cannot be "
                                 f"checked before loading; {rebuild}") from None
    except (OSError, ValueError) as exc:
        raise DamagedFolderError(f"{folder / BUILD_RECORD}: unreadable ({exc}); {rebuild}") from exc
    files = record.get("files") if isinstance(record, dict) else None
    if not isinstance(files, dict) or not files:
        raise DamagedFolderError(f"{folder / BUILD_RECORD}: no file checksums (built by an older "
                                 f"absgen or edited); {rebuild}")
    needed = {"layout.json", "__init__.py", f"{RUNTIME_COPY}/__init__.py", record.get("module")}
    unlisted = sorted(str(n) for n in needed if n not in files)
    if unlisted:
        raise DamagedFolderError(f"{folder / BUILD_RECORD}: records no checksum for "
                                 f"{', '.join(unlisted)}; {rebuild}")
    damaged = [f"{name} ({why})" for name, digest in sorted(files.items())
               if (why := _file_problem(folder, name, digest)) is not None]
    if damaged:
        raise DamagedFolderError(f"{folder}: {', '.join(damaged)} differ{'s' if len(damaged) == 1 else ''} "
                                 f"from what {BUILD_RECORD} recorded at build time; {rebuild}")


def _file_problem(folder: Path, name: str, digest: Any) -> str | None:
    """Why file ``name`` does not match its recorded digest (None: it matches)."""
    if not isinstance(name, str) or ".." in Path(name).parts or Path(name).is_absolute():
        return "not a file name inside the folder"
    try:
        actual = hashlib.sha256((folder / name).read_bytes()).hexdigest()
    except FileNotFoundError:
        return "missing"
    except OSError as exc:
        return f"unreadable: {exc.strerror}"
    return None if actual == digest else "changed"


def check_compiled_layout(lib: Any, layout: Mapping[str, Any], prefix: str) -> None:
    """Compare a layout with the sizes compiled into the module (the #defines of its cdef):
    a layout that does not belong to the module would make C read or write out of bounds."""
    try:
        _check_compiled_layout(lib, layout, prefix)
    except (KeyError, TypeError, AttributeError, ValueError) as exc:
        if isinstance(exc, DamagedFolderError):
            raise
        raise DamagedFolderError(f"layout.json of {prefix}: a missing or malformed entry ({exc!r}); "
                                 "rebuild the folder") from exc


def _check_compiled_layout(lib: Any, layout: Mapping[str, Any], prefix: str) -> None:
    where = f"layout.json of {prefix}"
    if layout.get("name") != prefix:
        raise DamagedFolderError(f"{where}: names the problem {layout.get('name')!r}, but the compiled "
                                 f"module is {prefix!r}; rebuild the folder")
    P = prefix.upper()
    expected = {"ABSOLUTE": int(layout.get("formulation") == "absolute"), "N": layout.get("N"),
                "NZ": layout.get("nz"), "NQ": layout.get("nq"), "NJ": layout.get("nj"), "NU": layout.get("nu"),
                "NX": layout.get("n_x"), "NG": layout.get("n_g"), "NP": layout.get("n_p"),
                "NC": layout.get("nc"), "NL": len(layout.get("contacts", ())) * int(layout.get("dimension", 2)),
                "NNZ_JAC": layout.get("nnz_jac"), "NNZ_HESS": layout.get("nnz_hess"),
                "N_POINTS": 2 * len(layout.get("bodies", ()))}
    for b in layout.get("node", ()):
        expected[f"{b['name'].upper()}_OFFSET"], expected[f"{b['name'].upper()}_SIZE"] = b["offset"], b["size"]
    for b in layout.get("params", ()):
        expected[f"P_{b['name'].upper()}_OFFSET"], expected[f"P_{b['name'].upper()}_SIZE"] = b["offset"], b["size"]
    for c in layout.get("constraints", ()):
        key = f"G_{c['name'].upper()}"
        expected[f"{key}_OFFSET"], expected[f"{key}_ROWS"], expected[f"{key}_COUNT"] = c["offset"], c["rows"], c["count"]
    for key, value in expected.items():
        compiled = getattr(lib, f"{P}_{key}", None)
        if compiled is None or compiled != value:
            raise DamagedFolderError(f"{where}: {key} is {value!r} but the compiled module has "
                                     f"{compiled!r}; the layout does not belong to this module, "
                                     "rebuild the folder")
    _check_layout_consistency(layout, where)


def _check_layout_consistency(layout: Mapping[str, Any], where: str) -> None:
    """The parts of a layout the runtime slices by must add up to the compiled sizes."""
    N, nz = layout["N"], layout["nz"]
    checks = [
        ("n_x = N * nz", layout["n_x"] == N * nz),
        ("node blocks tile nz", sum(b["size"] for b in layout["node"]) == nz),
        ("params tile n_p", sum(b["size"] for b in layout["params"]) == layout["n_p"]),
        ("constraints tile n_g", sum(c["count"] * c["rows"] for c in layout["constraints"]) == layout["n_g"]),
        ("bounds have nz entries", len(layout["bounds"]["lower"]) == len(layout["bounds"]["upper"]) == nz),
        ("nj is a joint-coordinate count", isinstance(layout.get("nj"), int) and layout["nj"] >= 1),
        ("defaults have their sizes", all(len(b["default"]) == b["size"] for b in layout["params"])),
        ("constraint bounds have their rows",
         all(len(c["lower"]) == len(c["upper"]) == c["rows"] for c in layout["constraints"])),
        ("placement rules give first and count", rules_hold(layout)),
    ]
    for text, ok in checks:
        if not ok:
            raise DamagedFolderError(f"{where}: inconsistent ({text} fails); rebuild the folder")
