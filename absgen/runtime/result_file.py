"""Result files are data: a ``.npz`` is read only from a regular file of bounded size, never
unpickled, and every array, layout entry and meta field is checked against what it claims before a
``Result`` is made of it (``ResultFileError`` names the field).
"""

from __future__ import annotations

import json
import math
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import files
from . import mesh as _mesh
from .folder import DamagedFolderError, check_layout_consistency
from .values import check_range, describe, place_text

if TYPE_CHECKING:
    from .result import Result

SCALARS = ("status", "status_name", "iterations", "objective", "constr_viol", "dual_inf",
            "solve_time", "eval_time")
"""The scalar statistics a result file carries in its meta entry, each a field of ``Result``."""

MAX_RESULT_BYTES = 1 << 30
"""Largest result file ``Result.load`` reads, bytes, and the most its arrays may unpack to (1 GiB:
a million intervals of a quadruped is about 0.5 GiB)."""


_RESULT_ARRAYS = {"x": "n_x", "g": "n_g", "lam_g": "n_g", "lam_x": "n_x", "params": "n_p"}
"""Each saved array and the layout size it must have."""


class ResultFileError(ValueError):
    """A file that is not a result written by ``Result.save``: the message names the file and the
    field (array, metadata or layout entry) that is missing or wrong."""


def read_regular_file(path: str | Path, limit: int, what: str) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``limit`` bytes (``files``), else
    ResultFileError naming ``what``; FileNotFoundError and PermissionError pass to the caller."""
    try:
        return files.read_regular_file(path, limit)
    except files.NotARegularFile as exc:
        kind = "a folder" if stat.S_ISDIR(exc.mode) else \
            "a FIFO (named pipe)" if stat.S_ISFIFO(exc.mode) else "a device or socket"
        raise ResultFileError(f"{path}: cannot read {what}: it is {kind}, not a regular file") from None
    except files.FileTooLarge as exc:
        if exc.size is None:
            raise ResultFileError(f"{path}: cannot read {what}: more than {limit} bytes") from None
        raise ResultFileError(f"{path}: cannot read {what}: {exc.size} bytes, more than "
                              f"the {limit} allowed") from None


def read_result_entries(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of the .npz result file at ``path``, never unpickled, unpacking to at most
    MAX_RESULT_BYTES (a small compressed file could otherwise expand to fill the memory)."""
    import io
    import zipfile

    data = read_regular_file(path, MAX_RESULT_BYTES, "a result")
    not_result = f"{path}: not a result written by `absgen solve --save` / Result.save"
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            unpacked = sum(info.file_size for info in archive.infolist())
        if unpacked > MAX_RESULT_BYTES:
            raise ResultFileError(f"{not_result} (its arrays unpack to {unpacked} bytes, more than "
                                  f"the {MAX_RESULT_BYTES} allowed)")
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            return {name: npz[name] for name in npz.files}
    except ResultFileError:
        raise
    except ValueError as exc:  # an object array: numpy refuses to unpickle it
        raise ResultFileError(f"{not_result} (an entry numpy cannot read without unpickling: {exc})") from None
    except Exception as exc:  # zipfile and numpy raise BadZipFile, OSError, EOFError, ...
        raise ResultFileError(f"{not_result} (not an .npz file: {type(exc).__name__})") from None


def json_entry(entries: Mapping[str, np.ndarray], name: str) -> dict[str, Any]:
    """Entry ``name`` (a 0-d text array holding a JSON object) as a dict."""
    if name not in entries:
        raise ResultFileError(f"{name}: missing; not a result written by `absgen solve --save`")
    value = entries[name]
    if value.dtype.kind != "U" or value.ndim != 0:
        raise ResultFileError(f"{name}: expected a JSON text, got an array of dtype {value.dtype} "
                              f"and shape {value.shape}")
    try:
        parsed = json.loads(str(value))
    except ValueError as exc:
        raise ResultFileError(f"{name}: not valid JSON ({exc})") from None
    if not isinstance(parsed, dict):
        raise ResultFileError(f"{name}: expected a JSON object, got {type(parsed).__name__}")
    return parsed


def _is_int(value: Any, least: int = 0) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= least


def _is_real(value: Any) -> bool:
    """A JSON number that is a double (an integer beyond the double range is not)."""
    return isinstance(value, float) or (isinstance(value, int) and not isinstance(value, bool)
                                        and abs(value) < 2**1023)


def _is_names(value: Any, count: int | None = None) -> bool:
    return isinstance(value, list) and all(isinstance(n, str) for n in value) and \
        (count is None or len(value) == count)


def checked_result_layout(layout: dict[str, Any]) -> dict[str, Any]:
    """``layout`` if it has the types and sizes everything that reads a result slices by, else
    ResultFileError naming the first bad entry."""
    counts = {"N": 2, "nz": 1, "nq": 1, "nu": 0, "nc": 0, "nj": 1, "n_x": 1, "n_g": 0, "n_p": 1}
    for key, least in counts.items():
        if not _is_int(layout.get(key), least):
            raise ResultFileError(f"layout {key}: expected an integer >= {least}, got "
                                  f"{describe(layout.get(key))}")
    for key in ("name", "model"):
        if not isinstance(layout.get(key), str):
            raise ResultFileError(f"layout {key}: expected a text, got {describe(layout.get(key))}")
    if layout.get("formulation") not in ("absolute", "relative", "maximal"):
        raise ResultFileError(f"layout formulation: expected 'absolute', 'relative' or 'maximal', got "
                              f"{describe(layout.get('formulation'))}")
    _check_blocks(layout, "node", ("offset", "size"), layout["nz"])
    _check_blocks(layout, "params", ("offset", "size"), layout["n_p"])
    _check_blocks(layout, "constraints", ("offset", "rows", "count"), layout["n_g"])
    for key, count in (("coordinates", layout["nq"]), ("joint_coordinates", layout["nj"]),
                       ("joints", None), ("bodies", None), ("contacts", None)):
        if key in layout and not _is_names(layout[key], count):
            size = "" if count is None else f" {count}"
            raise ResultFileError(f"layout {key}: expected a list of{size} names")
    _check_robot_entries(layout)
    if layout.get("contacts") and not (_is_real(layout.get("force_scale")) and
                                       math.isfinite(layout["force_scale"]) and layout["force_scale"] > 0):
        raise ResultFileError("layout force_scale: expected a finite number > 0 (the contact forces' scale)")
    if not any(b["name"] == "h" for b in layout["params"]):
        raise ResultFileError("layout params: no time step 'h'")
    _check_result_dimension(layout)
    _check_contact_blocks(layout)
    _check_result_mesh(layout)
    try:
        check_layout_consistency(layout, "layout")
    except (DamagedFolderError, KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        text = str(exc).replace("; rebuild the folder", "")
        raise ResultFileError(text if isinstance(exc, DamagedFolderError)
                              else f"layout: a missing or malformed entry ({exc!r})") from None
    return layout


def _check_robot_entries(layout: Mapping[str, Any]) -> None:
    """``model_sha256`` (64 hex digits) and the coordinates' units ("m" or "rad", one per entry
    of q and of the joint coordinates), where the layout has them (absgen export reads them)."""
    digest = layout.get("model_sha256")
    if digest is not None and not (isinstance(digest, str) and len(digest) == 64 and
                                   all(c in "0123456789abcdef" for c in digest)):
        raise ResultFileError(f"layout model_sha256: expected 64 hex digits, got {describe(digest)}")
    for key, count in (("coordinate_units", layout["nq"]), ("joint_coordinate_units", layout["nj"])):
        units = layout.get(key)
        if units is not None and not (isinstance(units, list) and len(units) == count and
                                      all(u in ("m", "rad") for u in units)):
            raise ResultFileError(f"layout {key}: expected {count} units, each 'm' or 'rad'")


def _check_blocks(layout: Mapping[str, Any], key: str, sizes: tuple[str, ...], total: int) -> None:
    """Layout ``key`` must be a list of blocks, each a name and the non-negative ``sizes``, and
    each inside the ``total`` entries the blocks slice (offset + size, or rows x count)."""
    blocks = layout.get(key)
    if not isinstance(blocks, list):
        raise ResultFileError(f"layout {key}: expected a list of blocks, got {describe(blocks)}")
    for i, block in enumerate(blocks):
        if not isinstance(block, dict) or not isinstance(block.get("name"), str):
            raise ResultFileError(f"layout {key}[{i}]: expected a block with a name")
        for size in sizes:
            if not _is_int(block.get(size)):
                raise ResultFileError(f"layout {key}[{i}] ({block['name']}) {size}: expected an "
                                      f"integer >= 0, got {describe(block.get(size))}")
        end = block["offset"] + math.prod(block[k] for k in sizes[1:])
        if end > total:
            raise ResultFileError(f"layout {key}[{i}] ({block['name']}): ends at {end}, past the "
                                  f"{total} entries it slices")
        if "names" in block and not _is_names(block["names"], block.get("size")):
            raise ResultFileError(f"layout {key}[{i}] ({block['name']}) names: expected "
                                  f"{block.get('size')} names")


def _check_result_dimension(layout: Mapping[str, Any]) -> None:
    """``dimension`` must be 2 or 3 and agree with what the layout's contents say: a spatial
    build records ``guess_in_joint_space`` (absgen.nlp.layout), and spatial coordinate names or a
    two-direction friction basis mean 3D (``stick.layout_dimension``'s reading)."""
    dimension = layout.get("dimension", 2)
    if dimension not in (2, 3) or isinstance(dimension, bool):
        raise ResultFileError(f"layout dimension: expected 2 or 3, got {describe(dimension)}")
    if "dimension" not in layout:
        return
    spatial_guess = layout.get("guess_in_joint_space") is True
    names = [*layout.get("coordinates", ()), *layout.get("joint_coordinates", ())]
    spatial_names = any(n.endswith((".yaw", ".roll", ".y")) for n in names)
    basis = layout.get("friction_basis")
    directions = basis.get("directions") if isinstance(basis, dict) else None
    spatial_basis = bool(directions) and isinstance(directions[0], list) and len(directions[0]) == 2
    if dimension == 3 and not spatial_guess or dimension == 2 and (spatial_guess or spatial_names
                                                                   or spatial_basis):
        raise ResultFileError(f"layout dimension: says {dimension}D, but the layout's other entries "
                              f"are those of a {5 - dimension}D model")


def _check_contact_blocks(layout: Mapping[str, Any]) -> None:
    """With contacts, the normal-force block f_n and the friction basis (its directions, one
    per tangential block, and those blocks), which the plots and the audit read, must fit the
    contacts: one entry per contact in each block, directions of dimension − 1 finite numbers."""
    contacts = layout.get("contacts") or []
    if not contacts:
        return
    sizes = {b["name"]: b["size"] for b in layout["node"]}
    basis = layout.get("friction_basis")
    if basis is None:
        basis = {"directions": [[1.0], [-1.0]], "blocks": ["f_pos", "f_neg"]}  # a planar layout's default
    if not isinstance(basis, dict):
        raise ResultFileError(f"layout friction_basis: expected an object, got {describe(basis)}")
    directions, blocks = basis.get("directions"), basis.get("blocks")
    width = int(layout.get("dimension", 2)) - 1
    if not (isinstance(directions, list) and directions and all(
            isinstance(d, list) and len(d) == width and all(_is_real(v) and math.isfinite(v) for v in d)
            for d in directions)):
        raise ResultFileError(f"layout friction_basis directions: expected a list of {width}-number "
                              "directions")
    if not (_is_names(blocks, len(directions))):
        raise ResultFileError(f"layout friction_basis blocks: expected {len(directions)} block names")
    for name in ("f_n", *blocks):
        if sizes.get(name) != len(contacts):
            raise ResultFileError(f"layout node: expected a block {name!r} of {len(contacts)} entries "
                                  "(one per contact)")


def _check_result_mesh(layout: Mapping[str, Any]) -> None:
    """The collocation entry and the mesh fractions, which ``Result.t`` reads, must fit N."""
    entry = layout.get("collocation")
    stride = 1
    if entry is not None:
        if not isinstance(entry, dict) or not _is_int(entry.get("stride"), 1) or \
                not _is_int(entry.get("intervals"), 1):
            raise ResultFileError("layout collocation: expected stride and intervals (integers >= 1)")
        stride, tau = entry["stride"], entry.get("tau")
        if not (isinstance(tau, list) and len(tau) == stride + 1 and all(_is_real(v) and math.isfinite(v)
                                                                          for v in tau)):
            raise ResultFileError(f"layout collocation tau: expected {stride + 1} finite numbers")
        if layout["N"] != entry["intervals"] * stride + 1:
            raise ResultFileError(f"layout collocation intervals: {entry['intervals']} intervals of "
                                  f"{stride} points do not give N = {layout['N']}")
    if layout.get("mesh") is not None:
        try:
            _mesh.check_fractions(layout["mesh"], (layout["N"] - 1) // stride)
        except (TypeError, ValueError) as exc:
            raise ResultFileError(f"layout mesh: {exc}") from None


_META_REALS = ("objective", "constr_viol", "dual_inf", "solve_time", "eval_time")
MAX_PATH_CHARS = 4096
"""The longest ``model_file`` a result file may name (Linux's PATH_MAX)."""


def checked_meta(meta: dict[str, Any]) -> dict[str, Any]:
    """The solve's statistics as Result's fields, each of its type (ResultFileError otherwise)."""
    allowed = {*SCALARS, "evaluations", "seed", "model_file"}
    unknown = sorted(set(meta) - allowed)
    if unknown:
        raise ResultFileError(f"meta {unknown[0]}: not a field of a result")
    missing = sorted(set(SCALARS) - set(meta))
    if missing:
        raise ResultFileError(f"meta {missing[0]}: missing")
    checks = {"status": lambda v: isinstance(v, int) and not isinstance(v, bool),
              "status_name": lambda v: isinstance(v, str),
              "iterations": _is_int,
              "solve_time": lambda v: _is_real(v) and math.isfinite(v) and v >= 0,
              "eval_time": lambda v: _is_real(v) and math.isfinite(v) and v >= 0,
              "evaluations": lambda v: isinstance(v, dict) and all(
                  isinstance(k, str) and _is_int(n) for k, n in v.items()),
              "seed": lambda v: v is None or (isinstance(v, int) and not isinstance(v, bool)),
              "model_file": lambda v: v is None or (isinstance(v, str) and 0 < len(v) <= MAX_PATH_CHARS
                                                    and "\x00" not in v)}
    for key in ("objective", "constr_viol", "dual_inf"):  # NaN where Ipopt did not compute it
        checks[key] = _is_real
    for key, ok in checks.items():
        if key in meta and not ok(meta[key]):
            raise ResultFileError(f"meta {key}: not a valid value ({describe(meta[key])})")
    return {key: float(value) if key in _META_REALS else value for key, value in meta.items()}


def checked_arrays(entries: Mapping[str, np.ndarray], layout: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """x, g, lam_g, lam_x and params: real, finite, one-dimensional, of the layout's sizes."""
    arrays = {}
    for name, size_key in _RESULT_ARRAYS.items():
        if name not in entries:
            raise ResultFileError(f"{name}: missing; not a result written by `absgen solve --save`")
        value = entries[name]
        if value.dtype.kind not in "iuf":
            raise ResultFileError(f"{name}: expected real numbers, got dtype {value.dtype}")
        if value.shape != (layout[size_key],):
            raise ResultFileError(f"{name}: expected {layout[size_key]} values (layout {size_key}), "
                                  f"got shape {value.shape}")
        arr = value.astype(float)
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ResultFileError(f"{name}: expected finite numbers, got {arr[bad[0]]} at "
                                  f"{place_text(name, bad, None)}")
        arrays[name] = arr
    for block in layout["params"]:
        values = arrays["params"][block["offset"]:block["offset"] + block["size"]]
        try:
            check_range(block["name"], values, block)
        except (TypeError, ValueError) as exc:
            raise ResultFileError(str(exc)) from None
    return arrays


def check_derived(result: Result) -> None:
    """What plots and guesses compute from a result, computed once: a layout that passed the
    checks above but still cannot be read (a rule the checks do not know) is refused here."""
    try:
        t = result.t
        for block in result.layout["node"]:
            result[block["name"]]
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise ResultFileError(f"layout: cannot be read ({type(exc).__name__}: {exc})") from None
    if t.shape != (result.layout["N"],) or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ResultFileError("layout: its times (from h, the mesh and the collocation points) are "
                              "not increasing")
