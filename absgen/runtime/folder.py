"""A solver folder's files: its layout.json, the SHA-256 sums its build.json recorded, and the
compiled module's sizes against its layout, so that a damaged folder raises DamagedFolderError
instead of loading broken code.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .blocks import rules_hold
from .options import checked_model_option
from .values import describe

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
    module = folder / str(record["module"])
    problem = elf_problem(module, record.get("module_size"))
    if problem is not None:
        raise DamagedFolderError(f"{module}: not a complete shared library ({problem}); loading it "
                                 f"would crash the process; {rebuild}")


_ELF_MAGIC = b"\x7fELF"


def elf_problem(path: str | Path, recorded_size: Any = None) -> str | None:
    """Why ``path`` is not a complete ELF shared object (None: it looks whole), checked before
    dlopen, because the dynamic loader maps the file and a truncated one dies with SIGBUS
    instead of an exception: the magic, a class and byte order this interpreter can load, and
    the program-header and section-header tables inside the file (a truncated file loses its
    section headers, which the linker writes last), plus the size build.json recorded, if any.
    A file that is not ELF at all (macOS, Windows) is left to the platform's loader."""
    import struct

    try:
        size = os.stat(path).st_size
        with open(path, "rb") as f:
            head = f.read(64)
    except OSError as exc:
        return f"unreadable: {exc.strerror}"
    if isinstance(recorded_size, int) and not isinstance(recorded_size, bool) and size != recorded_size:
        return f"{size} bytes, but {recorded_size} recorded at build time"
    if not head.startswith(_ELF_MAGIC):
        return None if sys.platform in ("darwin", "win32") else "no ELF header"
    wide, order = {1: False, 2: True}.get(head[4]), {1: "<", 2: ">"}.get(head[5])
    if wide is None or order is None or len(head) < (64 if wide else 52):
        return "a damaged ELF header"
    if wide != (sys.maxsize > 2**32) or order != ("<" if sys.byteorder == "little" else ">"):
        return "an ELF object for another machine (word size or byte order)"
    if wide:
        ph, sh = struct.unpack_from(order + "QQ", head, 32)
        phsize, phnum, shsize, shnum = struct.unpack_from(order + "HHHH", head, 54)
    else:
        ph, sh = struct.unpack_from(order + "II", head, 28)
        phsize, phnum, shsize, shnum = struct.unpack_from(order + "HHHH", head, 42)
    if phnum and phsize < (56 if wide else 32):
        return "a damaged ELF header (program-header entries too small)"
    for table, offset, entry, count in (("program headers", ph, phsize, phnum),
                                        ("section headers", sh, shsize, shnum)):
        if offset + entry * count > size:
            return f"its {table} end at byte {offset + entry * count}, past its end ({size} bytes)"
    return _segment_problem(path, size, ph, phsize, phnum, wide, order)


def _segment_problem(path: str | Path, size: int, offset: int, entry: int, count: int, wide: bool,
                     order: str) -> str | None:
    """Why a segment of the ELF file at ``path`` lies (partly) past its ``size`` bytes: the
    loader maps each segment, and touching a mapped page beyond the end of the file is SIGBUS."""
    import struct

    with open(path, "rb") as f:
        f.seek(offset)
        table = f.read(entry * count)
    for k in range(count):
        start = k * entry
        if wide:
            p_offset, _, _, p_filesz = struct.unpack_from(order + "QQQQ", table, start + 8)
        else:
            p_offset, _, _, p_filesz = struct.unpack_from(order + "IIII", table, start + 4)
        if p_offset + p_filesz > size:
            return f"segment {k} ends at byte {p_offset + p_filesz}, past its end ({size} bytes)"
    return None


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
    check_layout_consistency(layout, where)
    check_layout_options(layout, where)


PRESET_ROLES = ("cold_start", "warm_start", "task")
"""The preset lists of a layout's "ipopt" entry: a start without multipliers, with them, and every
solve (the task's). A layout written before 2026-12-22 has no warm_start."""


def check_layout_options(layout: Mapping[str, Any], where: str) -> None:
    """A layout's preset Ipopt options ("ipopt" → PRESET_ROLES: the ones every solve starts from) must be ones a model file may set (MODEL_FILE_OPTIONS), each a {"name", "type",
    "value"} whose value is of its type: a layout.json edited to carry ``output_file`` or
    ``hsllib`` is refused when the folder loads, whatever build.json's checksums say (they can be
    recomputed by whoever edited the file). Ranges are checked again against the linked Ipopt's
    own table when a solve starts (Solver._checked_options)."""
    presets = layout.get("ipopt", {})
    if not isinstance(presets, Mapping) or set(presets) - set(PRESET_ROLES):
        raise DamagedFolderError(f"{where}: \"ipopt\" must map cold_start, warm_start and task to option "
                                 "lists; rebuild the folder")
    for role in PRESET_ROLES:
        entries = presets.get(role, [])
        if not isinstance(entries, list):
            raise DamagedFolderError(f"{where}: ipopt.{role} must be a list of options; rebuild the folder")
        for entry in entries:
            _check_preset(entry, f"{where}: ipopt.{role}")


def _check_preset(entry: Any, where: str) -> None:
    """One preset option of a layout: {"name", "type" ("str" | "int" | "num"), "value"}, allowed
    in a model file, its value of its type; a DamagedFolderError naming it otherwise."""
    if not isinstance(entry, Mapping) or set(entry) != {"name", "type", "value"}:
        raise DamagedFolderError(f"{where}: expected {{\"name\", \"type\", \"value\"}} entries, got "
                                 f"{describe(entry)}; rebuild the folder")
    name, kind = entry["name"], entry["type"]
    if kind not in _PRESET_KINDS:
        raise DamagedFolderError(f"{where}: option {name!r} has type {kind!r}, not one of "
                                 f"{', '.join(_PRESET_KINDS)}; rebuild the folder")
    # the recorded type stands in for the linked Ipopt's table, which needs a handle to read
    recorded = {name: {"type": _PRESET_KINDS[kind], "lower": None, "upper": None, "values": None,
                       "strict_lower": False, "strict_upper": False}} if isinstance(name, str) else None
    try:
        checked_model_option(name, entry["value"], recorded)
    except (TypeError, ValueError) as exc:
        raise DamagedFolderError(f"{where}: {exc}; rebuild the folder from its model file") from None


_PRESET_KINDS = {"str": "string", "int": "integer", "num": "real"}
"""A layout preset's "type" → the Ipopt option type it records."""


def check_layout_consistency(layout: Mapping[str, Any], where: str) -> None:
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
