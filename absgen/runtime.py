"""Solve a compiled absgen problem from Python: named numpy arrays in, named arrays out.

This module needs only numpy and cffi, never casadi or sympy: codegen copies it verbatim into
every generated folder (as ``_absgen_runtime.py``) so that folder imports on its own.

Sizes, from ``layout.json``: N nodes, nz variables per node, n_x = N·nz, n_g constraints,
n_p parameters. ``res["q"]`` is an (N × nq) array, one row per node.

Everything handed to the compiled C is checked here first, with a message naming the argument,
what is allowed and what was given: arrays must be real, finite (bounds may be ±inf, never NaN)
and of the right size, parameters inside their ranges (layout.json), Ipopt options known to the
linked Ipopt with a value of its type and range. A folder is checked against the SHA-256 sums in
its build.json before its compiled module is imported, and the module's compiled sizes against
its layout.json, so a damaged folder raises ``DamagedFolderError`` instead of corrupting memory;
the compiled module must also be a complete ELF object (``elf_problem``), since dlopen of a
truncated one dies with SIGBUS. A solver folder is code, trusted like any compiled library; a
result file is data: ``Result.load`` reads only a bounded regular file, never unpickles, and
checks every entry against the layout it carries (``ResultFileError``). A mesh whose solve would
not fit in memory is refused before anything is allocated (``MeshTooLargeError``).
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import os
import re
import sys
import tempfile
import threading
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

if __name__.endswith("._absgen_runtime") and __package__:  # a generated folder's copy
    import importlib as _importlib

    _mesh = _importlib.import_module(f"{__package__}._absgen_mesh")
    _tuning = _importlib.import_module(f"{__package__}._absgen_tuning")
else:
    from absgen import mesh as _mesh
    from absgen import tuning as _tuning

DEFAULT_OPTIONS: dict[str, Any] = {"print_level": 0, "sb": "yes"}
"""Ipopt options applied unless the caller overrides them: quiet by default."""

WARM_START_OPTIONS: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
}
"""Ipopt options for a start from a previous result's primal and dual solution."""

SPATIAL_OPTIONS: dict[str, Any] = {"mu_strategy": "adaptive"}
"""Ipopt options of a cold start of a spatial model (layout dimension 3), under the task's and the
caller's. absgen.layout records them in layout.json "ipopt" "cold_start", which the C driver and
this module apply; this constant is read directly only for a layout without that entry. Ipopt's
default monotone barrier took 1331 iterations (absolute) or failed in restoration (relative) on
the spatial monoped's drop test from the straight-line guess; the adaptive barrier update takes
about 100 in either (docs/benchmarks.md, "Spatial monoped"). 2D models keep the monotone
default, on which their recorded results rest."""

ERROR_INPUT = -1003
"""NAME_ERROR_INPUT: the C driver refused a non-finite or out-of-range number."""

BUILD_RECORD = "build.json"


class DamagedFolderError(RuntimeError):
    """A generated folder whose files differ from what its build recorded: rebuild it."""


@dataclass(frozen=True)
class Iteration:
    """One Ipopt iteration as a ``progress`` callback sees it (elapsed: s since the solve began)."""

    iteration: int
    objective: float
    inf_pr: float
    inf_du: float
    mu: float
    elapsed: float


# ----------------------------------------------------------------------------- input checks


def _describe(value: Any) -> str:
    """A short, safe description of a user value for an error message."""
    text = repr(value)
    return f"{type(value).__name__} {text[:60] + '...' if len(text) > 60 else text}"


def _real_array(value: Any, what: str) -> np.ndarray:
    """``value`` as a float array, refusing what would silently change on its way to C:
    None, strings and other non-numbers, booleans, and complex numbers (TypeError)."""
    if value is None:
        raise TypeError(f"{what}: expected real numbers, got None")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise TypeError(f"{what}: expected an array of real numbers, got {_describe(value)}") from exc
    if arr.dtype.kind == "O":
        for item in arr.ravel():
            if isinstance(item, (bool, np.bool_)) or not isinstance(item, (int, float, np.integer, np.floating)):
                raise TypeError(f"{what}: expected real numbers, got {_describe(item)}")
        try:
            return arr.astype(float)
        except OverflowError:  # a Python int beyond the double range
            raise ValueError(f"{what}: expected finite numbers, got an integer too large for a double") from None
    if arr.dtype.kind == "c":
        raise TypeError(f"{what}: expected real numbers, got complex values (dtype {arr.dtype}); "
                        "pass np.real(...) if the imaginary part is meant to be dropped")
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{what}: expected real numbers, got dtype {arr.dtype} ({_describe(value)})")
    return arr.astype(float)


def _where(what: str, indices: np.ndarray, locate: Callable[[int], str] | None) -> str:
    """``what[i] (where)`` for the first offending index, and how many more there are."""
    i = int(indices[0])
    place = f"{what}[{i}]" + (f" ({locate(i)})" if locate else "")
    return place + (f" and {indices.size - 1} more" if indices.size > 1 else "")


def _vector(value: Any, size: int, what: str, allow_inf: bool = False,
            locate: Callable[[int], str] | None = None) -> np.ndarray:
    """A real vector of ``size`` finite numbers (±inf too when ``allow_inf``; never NaN)."""
    arr = _real_array(value, what)
    if arr.size != size:
        raise ValueError(f"{what}: expected {size} values, got {arr.size} (shape {arr.shape})")
    arr = np.ascontiguousarray(arr.ravel())
    bad = np.flatnonzero(np.isnan(arr) if allow_inf else ~np.isfinite(arr))
    if bad.size:
        kind = "no NaN" if allow_inf else "finite numbers"
        raise ValueError(f"{what}: expected {kind}, got {arr[bad[0]]} at {_where(what, bad, locate)}")
    return arr


def _short(value: float) -> str:
    """A range end as people write it: 1e-06 → 1e-6, 1e+08 → 1e8."""
    return f"{value:g}".replace("e+0", "e").replace("e-0", "e-").replace("e+", "e")


def _range_text(lower: float | None, upper: float | None) -> str:
    return f"[{'-inf' if lower is None else _short(lower)}, {'inf' if upper is None else _short(upper)}]"


def _check_range(name: str, values: np.ndarray, block: Mapping[str, Any]) -> None:
    """Refuse parameter values outside the inclusive range layout.json gives each element."""
    lowers = block.get("lower") or [None] * values.size
    uppers = block.get("upper") or [None] * values.size
    for i, (v, lo, hi) in enumerate(zip(values, lowers, uppers)):
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            where = f"params[{name!r}]" + (f"[{i}]" if values.size > 1 else "")
            raise ValueError(f"{where}: expected a value in {_range_text(lo, hi)}, got {float(v)!r}")


def _check_order(lbx: np.ndarray, ubx: np.ndarray, locate: Callable[[int], str]) -> None:
    """Variable bounds must satisfy lbx <= ubx, lbx < inf and ubx > -inf everywhere."""
    for test, text in ((lbx > ubx, "lbx <= ubx"), (lbx == math.inf, "lbx < inf"),
                       (ubx == -math.inf, "ubx > -inf")):
        bad = np.flatnonzero(test)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"bounds: expected {text}, got lbx = {lbx[i]}, ubx = {ubx[i]} at "
                             f"{_where('lbx', bad, locate)}")


# -------------------------------------------------------------------------------- results


@dataclass
class Result:
    """One solve: status, statistics, and the primal and dual solution, sliceable by name.

    x (n_x), g (n_g), lam_g (n_g) and lam_x (n_x, as z_L − z_U) are the raw vectors; ``res[name]``
    gives a per-node block ("q", "v", "a", "u", ...) as an (N × size) array. g and constr_viol
    (largest violation of the variable and constraint bounds) are computed by the runtime from the
    generated functions at the returned x, whatever Ipopt did; dual_inf is NaN when Ipopt stopped
    before computing it, objective is f(x) when Ipopt stopped before evaluating it.
    """

    layout: dict[str, Any]
    x: np.ndarray
    g: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    params: np.ndarray
    status: int
    status_name: str
    iterations: int
    objective: float
    constr_viol: float
    dual_inf: float
    solve_time: float
    eval_time: float
    evaluations: dict[str, int] = field(default_factory=dict)
    seed: int | None = None
    solver: Any = field(default=None, repr=False, compare=False)
    """The Solver whose joint-space maps (``joints_of_q``) give ``joint_angles``: set by
    ``Solver.solve``; for a loaded result pass it to ``Result.load`` or assign it."""
    last_audit: Any = field(default=None, repr=False, compare=False)
    """The ``Audit`` of the last ``audit()`` call (None before one; not saved), which
    ``summary`` reports."""

    @property
    def success(self) -> bool:
        """True when Ipopt converged (to tolerance or to its acceptable level)."""
        return self.status in (0, 1)

    @property
    def t(self) -> np.ndarray:
        """Times of every point (N,), s: t_0 = 0 and t_k = t_{k−1} + h_j·s_k·Δτ_k, h_j the
        step of point k's interval (h on a uniform mesh, h·m·f_j on the layout's "mesh"; s ≡ 1
        without time scaling; Δτ_k ≡ 1 for implicit Euler and trapezoidal, else the spacing of
        point k in its interval, layout ``collocation.tau``)."""
        h = self.param("h")[0]
        spacing = _point_spacing(self.layout)
        uniform = self.layout.get("mesh") is None
        if uniform and not _has_block(self.layout, "s"):
            if spacing is None:
                return h * np.arange(self.layout["N"])
            return np.concatenate([[0.0], np.cumsum(h * spacing)])
        stride = _mesh.stride_of(self.layout)
        steps = np.repeat(_mesh.layout_steps(self.layout, h), stride)
        if _has_block(self.layout, "s"):
            steps = steps * self["s"][1:, 0]
        if spacing is not None:
            steps = steps * spacing
        return np.concatenate([[0.0], np.cumsum(steps)])

    @property
    def mesh(self) -> np.ndarray:
        """The fractions of the mesh this result was solved on (uniform 1/m when uniform)."""
        return _mesh.fractions_of(self.layout)

    def param(self, name: str) -> np.ndarray:
        """The value of parameter block ``name`` used in this solve."""
        block = _find(self.layout["params"], name, "parameter")
        return self.params[block["offset"]:block["offset"] + block["size"]]

    def __getitem__(self, name: str) -> np.ndarray:
        block = _find(self.layout["node"], name, "variable block")
        nodes = self.x.reshape(self.layout["N"], self.layout["nz"])
        return nodes[:, block["offset"]:block["offset"] + block["size"]]

    @property
    def joint_angles(self) -> np.ndarray:
        """Joint coordinates (N × nj), whatever the formulation: q mapped through the solver's
        compiled ``joints_of_q`` (see ``Result.solver``), or q itself where the layout says the
        joint coordinates are q (``joints_are_q``: a relative formulation)."""
        if self.solver is None and self.layout.get("joints_are_q"):
            return self["q"].copy()
        return self._maps().joints_of_q(self["q"])

    @property
    def joint_rates(self) -> np.ndarray:
        """Joint rates (N × nj), whatever the formulation: v mapped like ``joint_angles``."""
        if self.solver is None and self.layout.get("joints_are_q"):
            return self["v"].copy()
        return self._maps().joints_of_q(self["q"], self["v"])[1]

    def attach(self, solver: Solver) -> Result:
        """Give this result its problem's solver, whose joint-space maps ``joint_angles``,
        ``joint_rates`` and ``Solver.guess_from`` use; ValueError for another problem's solver."""
        if _signature(solver.layout) != _signature(self.layout):
            raise ValueError(f"that solver solves {_problem_text(solver.layout)}, but this result "
                             f"belongs to {_problem_text(self.layout)}; attach that problem's solver")
        self.solver = solver
        return self

    def _maps(self) -> Solver:
        """The solver that maps this result's q to joint coordinates, checked to be its problem's."""
        if self.solver is None:
            raise ValueError("this Result has no solver to map q to joint coordinates (a loaded "
                             "result does not carry one): pass it, Result.load(path, "
                             "solver=absgen.load(FOLDER)), or set result.solver = solver")
        if _signature(self.solver.layout) != _signature(self.layout):
            raise ValueError(f"result.solver solves {_problem_text(self.solver.layout)}, but this "
                             f"result belongs to {_problem_text(self.layout)}; attach that problem's solver")
        return self.solver

    def constraint(self, name: str) -> np.ndarray:
        """Values of constraint block ``name``, one row per instance (count × rows)."""
        block = _find(self.layout["constraints"], name, "constraint block")
        rows = self.g[block["offset"]:block["offset"] + block["count"] * block["rows"]]
        return rows.reshape(block["count"], block["rows"])

    def to(self, solver: Solver) -> Start:
        """This solution carried over to ``solver`` (another formulation of the same model and
        task): see ``Solver.guess_from``."""
        return solver.guess_from(self)

    def summary(self) -> str:
        """One line for people: status, objective, iterations, time, and the verdict of the
        physics audit once ``audit()`` has run (``audit not run`` before)."""
        verdict = "audit not run" if self.last_audit is None else self.last_audit.summary()
        return (f"{self.status_name}: objective {self.objective:.6g}, {self.iterations} iterations, "
                f"{1e3 * self.solve_time:.1f} ms, max violation {self.constr_viol:.1e}; {verdict}")

    def audit(self, position_tolerance: float | None = None, energy_tolerance: float | None = None) -> Any:
        """Re-simulate every interval with an accurate integrator of the true dynamics and compare
        (``absgen.audit``: per-interval joint-space position and velocity errors, energy balance
        against the work of the actuators and contact forces, the worst intervals, PASS/FAIL
        against POSITION_TOLERANCE, 1e-3 m or rad, and ENERGY_TOLERANCE, 1 % of the motion's
        energy scale). Needs the result's solver (its compiled dynamics terms): attached by
        ``Solver.solve``, or ``Result.load(path, solver=...)``. Stored as ``last_audit``."""
        module = _audit_module()
        given = {k: v for k, v in (("position_tolerance", position_tolerance),
                                   ("energy_tolerance", energy_tolerance)) if v is not None}
        self.last_audit = module.audit(self, **given)
        return self.last_audit

    def plot(self, path: str | Path | None = None) -> Any:
        """The trajectories as a matplotlib Figure, also written as PNG to ``path`` if given
        (``absgen.plot.plot_result``; needs absgen's ``plot`` extra, i.e. matplotlib)."""
        from absgen.plot import plot_result

        return plot_result(self, path)

    def animate(self, source: Any, path: str | Path) -> Path:
        """Write an animated GIF of this motion to ``path``; ``source`` places the bodies: the
        Solver that produced this result, the Model, or body points (``absgen.plot.animate_result``)."""
        from absgen.plot import animate_result

        return animate_result(self, source, path)

    def save(self, path: str | Path) -> None:
        """Write this result to ``path`` (numpy .npz format, whatever the suffix) for ``Result.load``."""
        meta = {k: getattr(self, k) for k in _SCALARS}
        meta["evaluations"] = self.evaluations
        meta["seed"] = self.seed
        with open(path, "wb") as f:  # a file object: numpy would append ".npz" to a bare name
            np.savez(f, x=self.x, g=self.g, lam_g=self.lam_g, lam_x=self.lam_x, params=self.params,
                     meta=json.dumps(meta), layout=json.dumps(self.layout))

    @classmethod
    def load(cls, path: str | Path, solver: Solver | None = None) -> Result:
        """Read a result written by ``save``; ``solver`` (its problem's, optional) gives it the
        joint-space maps that ``joint_angles`` and ``Solver.guess_from`` need.

        A result file is data from anywhere, read as carefully as a model file: only a regular
        file of at most MAX_RESULT_BYTES, never unpickled, every array checked for dtype, shape
        and finiteness against the layout it carries, and that layout for the types and sizes the
        runtime slices by. ResultFileError (a ValueError) names the file and the bad field;
        FileNotFoundError for a missing file."""
        entries = _read_result_entries(path)
        try:
            layout = _checked_result_layout(_json_entry(entries, "layout"))
            meta = _checked_meta(_json_entry(entries, "meta"))
            arrays = _checked_arrays(entries, layout)
            result = cls(layout=layout, **arrays, **meta)
            _check_derived(result)
        except ResultFileError as exc:
            raise ResultFileError(f"{path}: {exc}") from None
        return result.attach(solver) if solver is not None else result


MAX_RESULT_BYTES = 1 << 30
"""Largest result file ``Result.load`` reads, bytes, and the most its arrays may unpack to (1 GiB:
a million intervals of a quadruped is about 0.5 GiB)."""

_RESULT_ARRAYS = {"x": "n_x", "g": "n_g", "lam_g": "n_g", "lam_x": "n_x", "params": "n_p"}
"""Each saved array and the layout size it must have."""


class ResultFileError(ValueError):
    """A file that is not a result written by ``Result.save``: the message names the file and the
    field (array, metadata or layout entry) that is missing or wrong."""


def read_regular_file(path: str | Path, limit: int, what: str) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``limit`` bytes, else
    ResultFileError naming ``what``: opened non-blocking and checked with fstat on that
    descriptor (no window between check and read), so a FIFO or a device never blocks."""
    import stat

    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    fd = os.open(path, flags)  # FileNotFoundError and PermissionError pass to the caller
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = "a folder" if stat.S_ISDIR(info.st_mode) else \
                "a FIFO (named pipe)" if stat.S_ISFIFO(info.st_mode) else "a device or socket"
            raise ResultFileError(f"{path}: cannot read {what}: it is {kind}, not a regular file")
        if info.st_size > limit:
            raise ResultFileError(f"{path}: cannot read {what}: {info.st_size} bytes, more than "
                                  f"the {limit} allowed")
        chunks, left = [], limit + 1
        while left > 0 and (chunk := os.read(fd, min(left, 1 << 20))):
            chunks.append(chunk)
            left -= len(chunk)
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > limit:
        raise ResultFileError(f"{path}: cannot read {what}: more than {limit} bytes")
    return data


def _read_result_entries(path: str | Path) -> dict[str, np.ndarray]:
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


def _json_entry(entries: Mapping[str, np.ndarray], name: str) -> dict[str, Any]:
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


def _checked_result_layout(layout: dict[str, Any]) -> dict[str, Any]:
    """``layout`` if it has the types and sizes everything that reads a result slices by, else
    ResultFileError naming the first bad entry."""
    counts = {"N": 2, "nz": 1, "nq": 1, "nu": 0, "nc": 0, "nj": 1, "n_x": 1, "n_g": 0, "n_p": 1}
    for key, least in counts.items():
        if not _is_int(layout.get(key), least):
            raise ResultFileError(f"layout {key}: expected an integer >= {least}, got "
                                  f"{_describe(layout.get(key))}")
    for key in ("name", "model"):
        if not isinstance(layout.get(key), str):
            raise ResultFileError(f"layout {key}: expected a text, got {_describe(layout.get(key))}")
    if layout.get("formulation") not in ("absolute", "relative"):
        raise ResultFileError(f"layout formulation: expected 'absolute' or 'relative', got "
                              f"{_describe(layout.get('formulation'))}")
    _check_blocks(layout, "node", ("offset", "size"), layout["nz"])
    _check_blocks(layout, "params", ("offset", "size"), layout["n_p"])
    _check_blocks(layout, "constraints", ("offset", "rows", "count"), layout["n_g"])
    for key, count in (("coordinates", layout["nq"]), ("joint_coordinates", layout["nj"]),
                       ("joints", None), ("bodies", None), ("contacts", None)):
        if key in layout and not _is_names(layout[key], count):
            size = "" if count is None else f" {count}"
            raise ResultFileError(f"layout {key}: expected a list of{size} names")
    if layout.get("contacts") and not (_is_real(layout.get("force_scale")) and
                                       math.isfinite(layout["force_scale"]) and layout["force_scale"] > 0):
        raise ResultFileError("layout force_scale: expected a finite number > 0 (the contact forces' scale)")
    if not any(b["name"] == "h" for b in layout["params"]):
        raise ResultFileError("layout params: no time step 'h'")
    _check_result_dimension(layout)
    _check_contact_blocks(layout)
    _check_result_mesh(layout)
    try:
        _check_layout_consistency(layout, "layout")
    except (DamagedFolderError, KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        text = str(exc).replace("; rebuild the folder", "")
        raise ResultFileError(text if isinstance(exc, DamagedFolderError)
                              else f"layout: a missing or malformed entry ({exc!r})") from None
    return layout


def _check_blocks(layout: Mapping[str, Any], key: str, sizes: tuple[str, ...], total: int) -> None:
    """Layout ``key`` must be a list of blocks, each a name and the non-negative ``sizes``, and
    each inside the ``total`` entries the blocks slice (offset + size, or rows x count)."""
    blocks = layout.get(key)
    if not isinstance(blocks, list):
        raise ResultFileError(f"layout {key}: expected a list of blocks, got {_describe(blocks)}")
    for i, block in enumerate(blocks):
        if not isinstance(block, dict) or not isinstance(block.get("name"), str):
            raise ResultFileError(f"layout {key}[{i}]: expected a block with a name")
        for size in sizes:
            if not _is_int(block.get(size)):
                raise ResultFileError(f"layout {key}[{i}] ({block['name']}) {size}: expected an "
                                      f"integer >= 0, got {_describe(block.get(size))}")
        end = block["offset"] + math.prod(block[k] for k in sizes[1:])
        if end > total:
            raise ResultFileError(f"layout {key}[{i}] ({block['name']}): ends at {end}, past the "
                                  f"{total} entries it slices")
        if "names" in block and not _is_names(block["names"], block.get("size")):
            raise ResultFileError(f"layout {key}[{i}] ({block['name']}) names: expected "
                                  f"{block.get('size')} names")


def _check_result_dimension(layout: Mapping[str, Any]) -> None:
    """``dimension`` must be 2 or 3 and agree with what the layout's contents say: a spatial
    build records ``guess_in_joint_space`` (absgen.layout), and spatial coordinate names or a
    two-direction friction basis mean 3D (``stick.layout_dimension``'s reading)."""
    dimension = layout.get("dimension", 2)
    if dimension not in (2, 3) or isinstance(dimension, bool):
        raise ResultFileError(f"layout dimension: expected 2 or 3, got {_describe(dimension)}")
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
        raise ResultFileError(f"layout friction_basis: expected an object, got {_describe(basis)}")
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


def _checked_meta(meta: dict[str, Any]) -> dict[str, Any]:
    """The solve's statistics as Result's fields, each of its type (ResultFileError otherwise)."""
    allowed = {*_SCALARS, "evaluations", "seed"}
    unknown = sorted(set(meta) - allowed)
    if unknown:
        raise ResultFileError(f"meta {unknown[0]}: not a field of a result")
    missing = sorted(set(_SCALARS) - set(meta))
    if missing:
        raise ResultFileError(f"meta {missing[0]}: missing")
    checks = {"status": lambda v: isinstance(v, int) and not isinstance(v, bool),
              "status_name": lambda v: isinstance(v, str),
              "iterations": _is_int,
              "solve_time": lambda v: _is_real(v) and math.isfinite(v) and v >= 0,
              "eval_time": lambda v: _is_real(v) and math.isfinite(v) and v >= 0,
              "evaluations": lambda v: isinstance(v, dict) and all(
                  isinstance(k, str) and _is_int(n) for k, n in v.items()),
              "seed": lambda v: v is None or (isinstance(v, int) and not isinstance(v, bool))}
    for key in ("objective", "constr_viol", "dual_inf"):  # NaN where Ipopt did not compute it
        checks[key] = _is_real
    for key, ok in checks.items():
        if key in meta and not ok(meta[key]):
            raise ResultFileError(f"meta {key}: not a valid value ({_describe(meta[key])})")
    return {key: float(value) if key in _META_REALS else value for key, value in meta.items()}


def _checked_arrays(entries: Mapping[str, np.ndarray], layout: Mapping[str, Any]) -> dict[str, np.ndarray]:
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
                                  f"{_where(name, bad, None)}")
        arrays[name] = arr
    for block in layout["params"]:
        values = arrays["params"][block["offset"]:block["offset"] + block["size"]]
        try:
            _check_range(block["name"], values, block)
        except (TypeError, ValueError) as exc:
            raise ResultFileError(str(exc)) from None
    return arrays


def _check_derived(result: Result) -> None:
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


def _audit_module() -> Any:
    """The audit module beside this runtime: a generated folder's ``_absgen_audit`` copy, or
    ``absgen.audit`` for absgen's own runtime (both need only numpy)."""
    import importlib

    if __name__.endswith("._absgen_runtime") and __package__:
        return importlib.import_module(f"{__package__}._absgen_audit")
    return importlib.import_module("absgen.audit")


_SCALARS = ("status", "status_name", "iterations", "objective", "constr_viol", "dual_inf",
            "solve_time", "eval_time")


@dataclass(frozen=True)
class Start:
    """A starting point for ``Solver.solve(guess=...)`` carried over from another formulation's
    result by ``Solver.guess_from``: x, and multipliers lam_g, lam_x (warm start), plus which
    blocks were carried over and which were reset to zero (``carried`` / ``reset``: names)."""

    layout: dict[str, Any]
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    carried: tuple[str, ...]
    reset: tuple[str, ...]
    solver: Any = field(default=None, repr=False, compare=False)
    """The Solver of ``layout`` (its joint-space maps), so a Start can be carried over again."""


def _is_result(obj: Any) -> bool:
    """True for a Result of any absgen runtime copy (each generated folder carries its own)."""
    return all(hasattr(obj, attr) for attr in ("x", "lam_g", "lam_x", "layout", "status_name"))


def _is_start(obj: Any) -> bool:
    return all(hasattr(obj, attr) for attr in ("x", "lam_g", "lam_x", "layout", "carried", "reset"))


def _find(blocks: list[dict[str, Any]], name: str, what: str) -> dict[str, Any]:
    for block in blocks:
        if block["name"] == name:
            return block
    allowed = ", ".join(b["name"] for b in blocks)
    raise KeyError(f"no {what} named {name!r} (allowed: {allowed})")


def _signature(layout: Mapping[str, Any]) -> tuple[Any, ...]:
    """What must agree for one problem's x, lam_g and lam_x to mean the same in another."""
    return (layout.get("model"), layout.get("formulation"), layout.get("N"), layout.get("n_x"),
            layout.get("n_g"),
            tuple((b["name"], b["size"], tuple(b.get("names", ()))) for b in layout.get("node", ())),
            tuple((c["name"], c["count"], c["rows"]) for c in layout.get("constraints", ())),
            (layout.get("collocation") or {}).get("scheme"),
            None if layout.get("mesh") is None else tuple(layout["mesh"]))


def _problem_text(layout: Mapping[str, Any]) -> str:
    mesh = "" if layout.get("mesh") is None else ", a non-uniform mesh"
    return (f"model {layout.get('model')!r}, {layout.get('formulation')} formulation, "
            f"N = {layout.get('N')}, n_x = {layout.get('n_x')}, n_g = {layout.get('n_g')}"
            f"{_scheme_text(layout)}{mesh}")


def _scheme_text(layout: Mapping[str, Any]) -> str:
    """``, radau3 collocation`` for a layout of a scheme other than implicit Euler, else ''."""
    entry = layout.get("collocation")
    return f", {entry['scheme']} collocation" if entry else ""


# --------------------------------------------------------------------------------- solver


class Solver:
    """A compiled solver handle. Handles are independent: one per thread is safe.

    ``solve(params=..., guess=..., options=...)`` never rebuilds anything: parameters, bounds
    and Ipopt options are runtime inputs of the generated C, and so is the mesh
    (``with_mesh``): ``layout`` is the effective layout at this solver's mesh (absgen.mesh).
    """

    def __init__(self, ffi: Any, lib: Any, layout: dict[str, Any], prefix: str,
                 intervals: int | None = None, fractions: Any = None) -> None:
        """A handle at the build's mesh (``layout`` is the folder's layout.json), or at
        ``intervals`` / ``fractions`` (absgen.mesh rules; None: the build's m, uniform)."""
        check_compiled_layout(lib, layout, prefix)
        self._build_layout = layout
        self._ffi = ffi
        self._lib = lib
        self._prefix = prefix
        self._fn = {name: getattr(lib, f"{prefix}_{name}") for name in _C_FUNCTIONS}
        if intervals is None and fractions is None:
            self.layout = {**layout, "intervals": _mesh.build_intervals(layout)}
            handle = self._fn["create"]()
        else:
            self.layout = _mesh.layout_at_mesh(layout, intervals, fractions)
            mesh = self.layout.get("mesh")
            buffer = ffi.NULL if mesh is None else ffi.new("double[]", mesh)
            handle = self._fn["create_mesh"](self.layout["intervals"], buffer)
        if handle == ffi.NULL:
            raise MemoryError(f"{prefix}_create failed: out of memory")
        self._handle = ffi.gc(handle, self._fn["free"])
        self._check_mesh_sizes()
        self._stats_type = f"{prefix}_stats *"
        self._g_bounds = _constraint_bounds(self.layout)
        self._terms_buffers: _TermsBuffers | None = None

    @property
    def name(self) -> str:
        return self.layout["name"]

    @property
    def tuning(self) -> Any:
        """The process tuning in effect (absgen.tuning.Tuning: BLAS threads, malloc settings and
        what the environment set instead), or None before the process's first solve."""
        return _tuning.process_tuning()

    def with_mesh(self, intervals: int | None = None, fractions: Any = None) -> Solver:
        """A new Solver on the same compiled library at ``intervals`` mesh intervals (None: this
        solver's) with per-interval duration ``fractions`` (None: uniform; else m numbers > 0
        summing to 1, interval k lasting h·m·f_k). No rebuild; this solver is untouched. A
        uniform mesh of m intervals is exactly the NLP of a build with m intervals."""
        m = self.intervals if intervals is None else _mesh.check_intervals(intervals, self._build_layout)
        if fractions is None and m == _mesh.build_intervals(self._build_layout):
            return Solver(self._ffi, self._lib, self._build_layout, self._prefix)
        check_solve_memory(_mesh.layout_at_mesh(self._build_layout, m, fractions))  # checks fractions too
        return Solver(self._ffi, self._lib, self._build_layout, self._prefix, m, fractions)

    @property
    def intervals(self) -> int:
        """Mesh intervals m (N = m·stride + 1 points)."""
        return int(self._fn["intervals"](self._handle))

    @property
    def mesh(self) -> np.ndarray:
        """Duration fractions of the intervals (m; uniform 1/m when the mesh is uniform)."""
        return _mesh.fractions_of(self.layout)

    def _check_mesh_sizes(self) -> None:
        """The compiled handle's sizes must equal the effective layout's (both follow the same
        placement rules), and nnz_hess_distinct is filled from the compiled structure when the
        mesh is not the build's."""
        lay = self.layout
        compiled = {"N": self._fn["nodes"](self._handle), "n_x": self._fn["nx"](self._handle),
                    "n_g": self._fn["ng"](self._handle), "nnz_jac": self._fn["nnz_jac"](self._handle),
                    "nnz_hess": self._fn["nnz_hess"](self._handle)}
        for key, value in compiled.items():
            if lay[key] != value:
                raise DamagedFolderError(f"{self._prefix}: {key} at {lay.get('intervals')} intervals is "
                                         f"{value} in the compiled module but {lay[key]} by layout.json's "
                                         "placement rules; rebuild the folder")
        if lay.get("nnz_hess_distinct") is None:
            rows, cols = self._structure("hessian_structure", lay["nnz_hess"])
            keys = np.sort(rows.astype(np.int64) * lay["n_x"] + cols)  # a sort: 30x faster than numpy.unique at 10^6
            lay["nnz_hess_distinct"] = int(keys.size and 1 + np.count_nonzero(np.diff(keys)))

    @property
    def formulation(self) -> str:
        return self.layout["formulation"]

    def default_params(self) -> dict[str, np.ndarray]:
        """Parameter values from the model file, by name."""
        return {b["name"]: np.array(b["default"], dtype=float) for b in self.layout["params"]}

    def param_vector(self, params: Mapping[str, Any] | None = None) -> np.ndarray:
        """The full parameter vector: defaults overridden by ``params`` (name → value), each value
        real, finite, of the parameter's size and inside its range (layout.json)."""
        if params is not None and not isinstance(params, Mapping):
            raise TypeError(f"params: expected a mapping of parameter name to value, e.g. "
                            f"{{'h': 0.05}}, got {_describe(params)}")
        values = self.default_params()
        blocks = {b["name"]: b for b in self.layout["params"]}
        for name, value in (params or {}).items():
            if not isinstance(name, str):
                raise TypeError(f"params: keys must be parameter names (str), got {_describe(name)}")
            if name not in values:
                raise KeyError(f"unknown parameter {name!r} (allowed: {', '.join(values)})")
            arr = _vector(value, values[name].size, f"params[{name!r}]")
            _check_range(name, arr, blocks[name])
            values[name] = arr
        return np.concatenate([values[b["name"]] for b in self.layout["params"]])

    def default_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lbx, ubx) of the whole decision vector from the model file."""
        N = self.layout["N"]
        lower = _bounds_array(self.layout["bounds"]["lower"], -1.0)
        upper = _bounds_array(self.layout["bounds"]["upper"], 1.0)
        return np.tile(lower, N), np.tile(upper, N)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The handle's current (lbx, ubx)."""
        lbx, ubx = np.zeros(self.layout["n_x"]), np.zeros(self.layout["n_x"])
        self._fn["get_bounds"](self._handle, self._out(lbx), self._out(ubx))
        return lbx, ubx

    def set_bounds(self, lbx: np.ndarray | None = None, ubx: np.ndarray | None = None) -> None:
        """Replace the variable bounds (n_x each, ±inf for unbounded, never NaN, lbx <= ubx);
        None keeps the current ones."""
        n_x = self.layout["n_x"]
        current = self.bounds()
        lo = current[0] if lbx is None else _vector(lbx, n_x, "lbx", allow_inf=True, locate=self._x_place)
        hi = current[1] if ubx is None else _vector(ubx, n_x, "ubx", allow_inf=True, locate=self._x_place)
        _check_order(lo, hi, self._x_place)
        rc = self._fn["set_bounds"](self._handle, self._in(lo), self._in(hi))
        if rc:
            raise ValueError(f"{self._prefix}_set_bounds refused the bounds (code {rc})")

    def initial_guess(self, params: Mapping[str, Any] | None = None) -> np.ndarray:
        """Straight-line guess: the end postures q_init and q_final (joint coordinates; a free
        final entry keeps its initial value; a floating base advances by ``distance``) mapped to
        q by the compiled ``q_of_joints``, q interpolated linearly between them (in the plane,
        where the map is linear, that is the straight line in joint space; where it is not, a
        spatial model, layout ``guess_in_joint_space``, the joint coordinates are interpolated
        and every node mapped, joint rates constant), rates constant,
        accelerations, torques and contact variables zero, time scales one. The C
        ``NAME_initial_guess`` follows the same rule."""
        return self._straight_line(self.param_vector(params))

    def _straight_line(self, p: np.ndarray) -> np.ndarray:
        """``initial_guess`` for the checked parameter vector ``p`` (from ``param_vector``)."""
        lay = self.layout
        nodes = np.zeros((lay["N"], lay["nz"]))
        ends = self._end_postures(p)
        duration = self._step(p) * (lay["N"] - 1) / lay.get("collocation", {}).get("stride", 1)
        if lay.get("guess_in_joint_space"):
            # a nonlinear joint-space map (3D): the straight line in joint space, every node
            # mapped, so each guessed posture satisfies the joint constraints φ(q) = 0
            joints = np.linspace(ends[0], ends[1], lay["N"])
            rates = np.tile((ends[1] - ends[0]) / duration, (lay["N"], 1))
            nodes[:, _slice(lay, "q")], nodes[:, _slice(lay, "v")] = self.q_of_joints(joints, rates)
        else:
            start, end = self.q_of_joints(ends)
            q = np.linspace(start, end, lay["N"])
            nodes[:, _slice(lay, "q")] = q
            nodes[:, _slice(lay, "v")] = (q[-1] - q[0]) / duration
        if _has_block(lay, "s"):
            nodes[:, _slice(lay, "s")] = 1.0
        return nodes.ravel()

    def random_guess(self, seed: int, params: Mapping[str, Any] | None = None,
                     spread: float = 0.5) -> np.ndarray:
        """A seeded random start: the straight-line guess with every joint coordinate perturbed
        by N(0, spread²) at interior nodes (rad for angles, m for a floating base's x and z, so
        a start may put the base below the ground; the solver restores feasibility), rates and
        accelerations differentiated from them (backward differences, as the collocation does),
        torques zero. The perturbation reaches q through the Jacobian of ``q_of_joints`` (exact
        in the plane, where the map is linear). Same seed, same guess, in either formulation."""
        lay = self.layout
        p = self.param_vector(params)
        N, h = lay["N"], self._step(p)
        nodes = self._straight_line(p).reshape(N, lay["nz"])
        q = nodes[:, _slice(lay, "q")]
        noise = np.random.default_rng(seed).normal(0.0, spread, size=(N, lay["nj"]))
        noise[[0, -1]] = 0.0
        q = q + _apply_maps(self.joint_jacobian(self.joints_of_q(q)), noise)
        spacing = _point_spacing(lay)
        dt = h if spacing is None else h * spacing[:, None]
        if lay.get("mesh") is not None:  # each point's own interval step
            dt = np.repeat(_mesh.layout_steps(lay, h), _mesh.stride_of(lay))[:, None]
            dt = dt if spacing is None else dt * spacing[:, None]
        v = np.vstack([nodes[:1, _slice(lay, "v")], np.diff(q, axis=0) / dt])
        a = np.vstack([np.zeros((1, q.shape[1])), np.diff(v, axis=0) / dt])
        nodes[:, _slice(lay, "q")], nodes[:, _slice(lay, "v")], nodes[:, _slice(lay, "a")] = q, v, a
        return nodes.ravel()

    def solve_many(self, seeds: Iterable[int], params: Mapping[str, Any] | None = None,
                   options: Mapping[str, Any] | None = None,
                   progress: Callable[[Iteration], object] | None = None) -> list[Result]:
        """Solve from ``random_guess(seed)`` for every seed; results sorted best first
        (successful before failed, then by objective). Each result records its seed."""
        results = []
        watch = {"progress": progress} if progress is not None else {}
        for seed in seeds:
            res = self.solve(params=params, guess=self.random_guess(seed, params), options=options, **watch)
            res.seed = int(seed)
            results.append(res)
        return sorted(results, key=lambda r: (not r.success, r.objective))

    def solve(self, params: Mapping[str, Any] | None = None, guess: Any = None,
              options: Mapping[str, Any] | None = None, warm_start: bool | None = None,
              progress: Callable[[Iteration], object] | None = None) -> Result:
        """Solve once.

        guess: None (straight line), a Result of this same problem (warm start from its primal
        and dual solution unless warm_start=False), a Start from ``guess_from`` (another
        formulation's result carried over), a dict of per-node blocks (others from the straight
        line), or a full x vector (n_x). options: Ipopt options (name → str, int, float or bool;
        True/False mean "yes"/"no"), checked against the linked Ipopt's own option list,
        over the task's own (layout "ipopt": the model file's task.ipopt, and on a cold start of
        a spatial model the adaptive barrier, SPATIAL_OPTIONS) over DEFAULT_OPTIONS.
        progress: called with an ``Iteration`` after every Ipopt iteration (iteration 0 too);
        returning False stops the solve (status User_Requested_Stop); an exception raised in it
        stops the solve and is re-raised here. The first solve of the process tunes it for speed
        and reproducibility unless ABSGEN_TUNE=0 (absgen.tuning: one BLAS thread, glibc malloc
        keeping MUMPS's work arrays; ``tuning`` says what was done).
        """
        _tuning.ensure_tuned()
        if warm_start not in (None, True, False):
            raise TypeError(f"warm_start: expected None, True or False, got {_describe(warm_start)}")
        if progress is not None and not callable(progress):
            raise TypeError(f"progress: expected a callable taking an Iteration, got {_describe(progress)}")
        p = self.param_vector(params)
        x0, lam_g0, lam_x0 = self._start(guess, p, warm_start)
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"options: expected a mapping of Ipopt option name to value, e.g. "
                            f"{{'max_iter': 100}}, got {_describe(options)}")
        warm = WARM_START_OPTIONS if lam_g0 is not None else self._cold_options()
        merged = self._checked_options({**DEFAULT_OPTIONS, **warm, **self.task_options(), **(options or {})})
        self._set_options(merged)
        self._set_params(p)
        with _Progress(self, progress) as watch:
            self._fn["solve"](self._handle, self._in(x0), self._in(lam_g0), self._in(lam_x0))
        watch.reraise()
        return self._result(p, iterated=watch.reported > 0)

    def _cold_options(self) -> dict[str, Any]:
        """Defaults of a start without multipliers: the layout's "ipopt" "cold_start" options
        (SPATIAL_OPTIONS for a spatial model, unless its task sets them itself; a layout written
        before that entry existed: SPATIAL_OPTIONS by dimension)."""
        if "ipopt" not in self.layout:
            return dict(SPATIAL_OPTIONS) if self.layout.get("dimension") == 3 else {}
        return {o["name"]: o["value"] for o in self.layout["ipopt"]["cold_start"]}

    def task_options(self) -> dict[str, Any]:
        """The Ipopt options every solve starts from (the model file's task.ipopt; layout
        "ipopt" "task"), under the ones a caller gives."""
        return {o["name"]: o["value"] for o in self.layout.get("ipopt", {}).get("task", [])}

    def guess_from(self, result: Any) -> Start:
        """Carry a solution of another formulation of the same model and task over to this one.

        x: q, v and a are mapped through joint coordinates, the common ground of both
        formulations: the source's compiled ``joints_of_q`` (``result.solver``), then this
        solver's ``q_of_joints``, rates and accelerations through their Jacobians (exact for
        the planar maps, which are linear; in space without the curvature J̇ θ̇, see
        ``_mapped_kinematics``); u, s and contact variables are copied block by block when
        both have the block with the same name and entry names; constraint torques Tc
        (absolute only) are the least-squares balance of each point's dynamics rows at the
        carried values (seed eq. 3.3), within their bounds; other blocks start at zero.
        Multipliers: every constraint block present in both with the same name and size
        carries over; "defect" (rows in coordinates) and "dynamics" (rows in generalised
        forces) are transformed with the coordinate map so that λᵀg is unchanged; joint
        ranges, range_of_motion rows in the absolute formulation and bounds on q in the
        relative one, move between lam_g and lam_x; other blocks found in one formulation
        only are reset to zero. Bound multipliers of copied blocks carry over, other ones of
        q, v, a are reset. Start.carried and Start.reset list the names. On the examples
        every carried multiplier is the one the other formulation converges to
        (tests/test_solve.py), so a warm start from it takes a few iterations.
        """
        if not _is_result(result) and not _is_start(result):
            raise TypeError(f"guess_from: expected a Result, got {_describe(result)}")
        source = getattr(result, "solver", None)
        if source is None and _signature(result.layout) == _signature(self.layout):
            source = self
        if source is None:
            raise ValueError("guess_from: this result has no solver to map its q to joint "
                             "coordinates (a loaded result does not carry one): load it with "
                             "Result.load(path, solver=absgen.load(FOLDER)) or set result.solver")
        return _carry_over(result.layout, self, result.x, result.lam_g, result.lam_x, source)

    def evaluate(self, x: np.ndarray, params: Mapping[str, Any] | None = None) -> tuple[float, np.ndarray]:
        """Objective and constraint values (f, g) of the generated NLP at ``x``."""
        self._set_params(self.param_vector(params))
        x = _vector(x, self.layout["n_x"], "x", locate=self._x_place)
        f, g, ok = self._evaluate(x)
        if not ok:
            raise RuntimeError("evaluation of the NLP functions failed")
        return f, g

    def _evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray, bool]:
        """(f, g, ok) at ``x`` with the handle's parameters; x is not checked (internal use)."""
        f = self._ffi.new("double *")
        g = np.zeros(self.layout["n_g"])
        ok = self._fn["eval"](self._handle, self._in(np.ascontiguousarray(x, dtype=float)), f, self._out(g)) == 0
        return float(f[0]), g, ok

    def jacobian(self, x: np.ndarray, params: Mapping[str, Any] | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The constraint Jacobian at ``x`` as the triplets Ipopt receives: (rows, cols, values)."""
        rows, cols = self._structure("jacobian_structure", self.layout["nnz_jac"])
        values = np.zeros(self.layout["nnz_jac"])
        self._set_params(self.param_vector(params))
        x = _vector(x, self.layout["n_x"], "x", locate=self._x_place)
        if self._fn["eval_jacobian"](self._handle, self._in(x), self._out(values)):
            raise RuntimeError("evaluation of the constraint Jacobian failed")
        return rows, cols, values

    def hessian(self, x: np.ndarray, lam_g: np.ndarray, sigma: float = 1.0,
                params: Mapping[str, Any] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lower triangle of σ∇²f + Σ λ_i ∇²g_i at ``x`` as Ipopt receives it: (rows, cols, values).
        Entries may repeat (neighbouring blocks); they add up."""
        rows, cols = self._structure("hessian_structure", self.layout["nnz_hess"])
        values = np.zeros(self.layout["nnz_hess"])
        self._set_params(self.param_vector(params))
        x = _vector(x, self.layout["n_x"], "x", locate=self._x_place)
        lam = _vector(lam_g, self.layout["n_g"], "lam_g", locate=self._g_place)
        sig = float(_vector(sigma, 1, "sigma")[0])
        rc = self._fn["eval_hessian"](self._handle, self._in(x), sig, self._in(lam), self._out(values))
        if rc:
            raise RuntimeError("evaluation of the Lagrangian Hessian failed")
        return rows, cols, values

    def kinematics(self, q: np.ndarray) -> np.ndarray:
        """World (x, z) of every body's origin and tip for each row of ``q``: (rows × 2·nb × 2);
        (x, y, z), (rows × 2·nb × 3), for a spatial model (layout ``dimension`` 3)."""
        rows = self._rows(q, self.layout["nq"], "q")
        n_points = 2 * len(self.layout["bodies"])
        dim = int(self.layout.get("dimension", 2))
        out = np.zeros((rows.shape[0], n_points, dim))
        buf = np.zeros(dim * n_points)
        for i, row in enumerate(rows):
            self._fn["kinematics"](self._handle, self._in(row), self._out(buf))
            out[i] = buf.reshape(n_points, dim)
        return out

    def q_of_joints(self, joints: Any, joint_rates: Any = None) -> Any:
        """The formulation's q (and v = J · joint_rates, when rates are given) of joint
        coordinates, through the compiled ``<name>_q_of_joints``. joints: (nj,) or (rows × nj);
        returns q of the same leading shape with nq columns, or (q, v)."""
        return self._map("q_of_joints", joints, joint_rates, self.layout["nj"], self.layout["nq"],
                         ("joints", "joint_rates"))

    def joints_of_q(self, q: Any, v: Any = None) -> Any:
        """Joint coordinates (and their rates, when v is given) of the formulation's q, through
        the compiled ``<name>_joints_of_q``. q: (nq,) or (rows × nq); returns joints, or
        (joints, joint_rates)."""
        return self._map("joints_of_q", q, v, self.layout["nq"], self.layout["nj"], ("q", "v"))

    def joint_jacobian(self, joints: Any) -> np.ndarray:
        """J = ∂q/∂joints (nq × nj) at joint coordinates ``joints`` (nj,), or (rows × nq × nj)
        for (rows × nj), through the compiled ``<name>_joint_jacobian``."""
        nq, nj = self.layout["nq"], self.layout["nj"]
        rows = self._rows(joints, nj, "joints")
        out = np.zeros((rows.shape[0], nq, nj))
        buf = np.zeros(nq * nj)
        for i, row in enumerate(rows):
            if self._fn["joint_jacobian"](self._handle, self._in(row), self._out(buf)):
                raise RuntimeError(f"{self._prefix}_joint_jacobian failed")
            out[i] = buf.reshape(nj, nq).T  # CasADi writes dense matrices column by column
        return out if np.ndim(joints) == 2 else out[0]

    def dynamics_terms(self, q: Any, v: Any) -> dict[str, Any]:
        """The terms of M(q) q̈ + C(q, q̇) q̇ + G(q) = B u + J_Lᵀ λ + J_cᵀ T_c at one state, through
        the compiled ``<name>_dynamics_terms`` (no casadi): q, v (nq,) → named arrays "M" (nq × nq),
        "h" = C q̇ + G (nq,), "B" (nq × nu), "JL" (nl × nq, the contact points' world Jacobian,
        nl = dimension · contacts), "Jc" (nc × nq), "Jc_dot_v" = J̇_c q̇ (nc,), "phi" = φ(q)
        (nc,), and the floats "kinetic" and "potential" (J). Rows of q and v ((rows × nq) each)
        give arrays with a leading rows axis (floats become (rows,) arrays)."""
        nq = self.layout["nq"]
        rows_q, rows_v = self._rows(q, nq, "q"), self._rows(v, nq, "v")
        if rows_q.shape != rows_v.shape:
            raise ValueError(f"v: expected the shape of q, {np.shape(q)}, got {np.shape(v)}")
        terms = [self._terms_unchecked(a, b) for a, b in zip(rows_q, rows_v)]
        if np.ndim(q) == 1:
            return terms[0]
        return {key: np.array([t[key] for t in terms]) for key in terms[0]}

    def _terms_unchecked(self, q: np.ndarray, v: np.ndarray) -> dict[str, Any]:
        """``dynamics_terms`` of one state, q and v float64 (nq,) arrays, unchecked: the audit's
        inner loop calls this at every integrator stage, so the buffers are made once per handle."""
        if self._terms_buffers is None:
            self._terms_buffers = _TermsBuffers(self)
        return self._terms_buffers.call(q, v)

    def _map(self, fn: str, a: Any, b: Any, n_in: int, n_out: int, names: tuple[str, str]) -> Any:
        """Rows of (a, b) through the two-input, two-output compiled map ``fn``."""
        rows_a = self._rows(a, n_in, names[0])
        rows_b = None if b is None else self._rows(b, n_in, names[1])
        if rows_b is not None and rows_b.shape != rows_a.shape:
            raise ValueError(f"{names[1]}: expected the shape of {names[0]}, {np.shape(a)}, got {np.shape(b)}")
        out_a, out_b = np.zeros((rows_a.shape[0], n_out)), np.zeros((rows_a.shape[0], n_out))
        for i, row in enumerate(rows_a):
            rate = None if rows_b is None else rows_b[i]
            if self._fn[fn](self._handle, self._in(row), self._in(rate), self._out(out_a[i]),
                            self._out(out_b[i]) if rows_b is not None else self._ffi.NULL):
                raise RuntimeError(f"{self._prefix}_{fn} failed")
        if np.ndim(a) == 1:
            out_a, out_b = out_a[0], out_b[0]
        return out_a if rows_b is None else (out_a, out_b)

    def _rows(self, value: Any, size: int, what: str) -> np.ndarray:
        """``value`` as checked, finite rows of ``size`` entries: (size,) → (1 × size)."""
        arr = _real_array(value, what)
        if arr.ndim not in (1, 2) or arr.shape[-1] != size:
            raise ValueError(f"{what}: expected shape (rows, {size}) or ({size},), got {arr.shape}")
        rows = np.ascontiguousarray(np.atleast_2d(arr), dtype=float)
        for i, row in enumerate(rows):
            _vector(row, size, f"{what}[{i}]" if arr.ndim == 2 else what)
        return rows

    def _end_postures(self, p: np.ndarray) -> np.ndarray:
        """The straight-line guess's first and last joint coordinates (2 × nj) for the parameter
        vector ``p``: q_init, and q_final where the task gives it (a free final entry keeps its
        initial value; a floating base advances by ``distance``)."""
        lay = self.layout
        block = {b["name"]: p[b["offset"]:b["offset"] + b["size"]] for b in lay["params"]}
        final = np.where(lay["boundary"]["final"]["q"], block["q_final"], block["q_init"])
        if "distance" in block:
            final[0] = max(final[0], block["q_init"][0] + block["distance"][0])
        return np.vstack([block["q_init"], final])

    def _step(self, p: np.ndarray) -> float:
        """The time step h of the parameter vector ``p``."""
        return float(p[_find(self.layout["params"], "h", "parameter")["offset"]])

    # ---------------------------------------------------------------- internals

    def _set_params(self, p: np.ndarray) -> None:
        p = _vector(p, self.layout["n_p"], "params")
        rc = self._fn["set_params"](self._handle, self._in(p))
        if rc:
            raise ValueError(f"{self._prefix}_set_params refused the parameters (code {rc}): "
                             "a value outside its range (see layout.json)")

    def _structure(self, which: str, nnz: int) -> tuple[np.ndarray, np.ndarray]:
        rows, cols = np.zeros(nnz, dtype=np.intc), np.zeros(nnz, dtype=np.intc)
        self._fn[which](self._handle, self._ffi.from_buffer("int[]", rows, require_writable=True),
                        self._ffi.from_buffer("int[]", cols, require_writable=True))
        return rows.astype(int), cols.astype(int)

    def _x_place(self, i: int) -> str:
        """Where index i of x falls: node, block and entry name."""
        return _x_place(self.layout, i)

    def _g_place(self, i: int) -> str:
        """Which constraint block and instance row i of g belongs to."""
        for c in self.layout["constraints"]:
            if c["offset"] <= i < c["offset"] + c["count"] * c["rows"]:
                k, r = divmod(i - c["offset"], c["rows"])
                return f"block {c['name']!r}, instance {k}, row {r}"
        return "outside every block"

    def _start(self, guess: Any, p: np.ndarray, warm_start: bool | None
               ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """(x0, lam_g0, lam_x0) of ``solve``'s guess under the parameter vector ``p``; the
        multipliers are None unless a Result or Start warm-starts the solve."""
        n_x, n_g = self.layout["n_x"], self.layout["n_g"]
        if _is_result(guess) or _is_start(guess):
            self._check_same_problem(guess)
            x = _vector(guess.x, n_x, "guess.x", locate=self._x_place)
            if warm_start is False:
                return x, None, None
            return (x, _vector(guess.lam_g, n_g, "guess.lam_g", locate=self._g_place),
                    _vector(guess.lam_x, n_x, "guess.lam_x", locate=self._x_place))
        if guess is None:
            return self._straight_line(p), None, None
        if isinstance(guess, Mapping):
            return self._guess_from_blocks(guess, p), None, None
        return _vector(guess, n_x, "guess", locate=self._x_place), None, None

    def _check_same_problem(self, guess: Any) -> None:
        """A Result (or Start) must come from this very problem for its vectors to mean anything."""
        layout = getattr(guess, "layout", None)
        if not isinstance(layout, Mapping) or _signature(layout) != _signature(self.layout):
            given = _problem_text(layout) if isinstance(layout, Mapping) else "no layout"
            hint = ("carry it over with solver.guess_from(result) (or result.to(solver))"
                    if isinstance(layout, Mapping) and _carry_over_problem(layout, self.layout) is None
                    else "it cannot be carried over; pass guess=None or a dict of per-node blocks")
            raise ValueError(f"guess: this result belongs to another problem ({given}); this solver "
                             f"solves {_problem_text(self.layout)}: {hint}")

    def _guess_from_blocks(self, guess: Mapping[Any, Any], p: np.ndarray) -> np.ndarray:
        """The straight-line guess under ``p`` with the given per-node blocks written over it."""
        nodes = self._straight_line(p).reshape(self.layout["N"], self.layout["nz"])
        for name, value in guess.items():
            if not isinstance(name, str):
                raise TypeError(f"guess: keys must be variable block names (str), got {_describe(name)}")
            block = nodes[:, _slice(self.layout, name)]
            arr = _real_array(value, f"guess[{name!r}]")
            if arr.shape != block.shape and not (arr.ndim == 1 and arr.shape[0] == block.shape[1]):
                raise ValueError(f"guess[{name!r}]: expected shape {block.shape} (nodes x size) "
                                 f"or ({block.shape[1]},), got {arr.shape}")
            _vector(arr, arr.size, f"guess[{name!r}]")
            nodes[:, _slice(self.layout, name)] = arr
        return nodes.ravel()

    def _checked_options(self, options: Mapping[Any, Any]) -> list[tuple[str, str, Any]]:
        """(name, kind, value) with kind "str", "int" or "num", each checked against the linked
        Ipopt's option list (when it could be read) so that Ipopt itself never sees a bad one."""
        table = _ipopt_options(self)
        return [checked_option(key, value, table) for key, value in options.items()]

    def _set_options(self, options: list[tuple[str, str, Any]]) -> None:
        self._fn["clear_options"](self._handle)
        setters = {"str": "set_option_str", "int": "set_option_int", "num": "set_option_num"}
        for key, kind, value in options:
            arg = value.encode() if kind == "str" else value
            if self._fn[setters[kind]](self._handle, key.encode(), arg) != 0:
                raise MemoryError("out of memory while storing Ipopt options")

    def _result(self, p: np.ndarray, iterated: bool) -> Result:
        """The handle's solution and statistics. g is the C driver's own g at the returned x (its
        solve's last evaluation there, NAME_get_solution), so it is not evaluated again here;
        constr_viol is recomputed from it, the objective only when Ipopt never evaluated f;
        dual_inf NaN unless an iteration ran."""
        lay = self.layout
        x, lam_x = np.zeros(lay["n_x"]), np.zeros(lay["n_x"])
        g, lam_g = np.zeros(lay["n_g"]), np.zeros(lay["n_g"])
        self._fn["get_solution"](self._handle, self._out(x), self._out(g), self._out(lam_g), self._out(lam_x))
        st = self._ffi.new(self._stats_type)
        self._fn["get_stats"](self._handle, st)
        status_name = self._ffi.string(self._fn["status_string"](st.status)).decode()
        if status_name == "Invalid_Option_Name_Or_Value":
            raise ValueError("Ipopt rejected an option name or value (its message is printed above)")
        if status_name == "Invalid_Option":
            raise ValueError("Ipopt rejected an option value when the solve started, e.g. a "
                             "linear_solver this Ipopt was not built with (the casadi wheel has mumps)")
        if st.status == ERROR_INPUT:
            raise ValueError(f"{self._prefix}_solve refused a non-finite start or multiplier")
        evaluations = {k: int(getattr(st, f"n_eval_{k}")) for k in ("f", "grad_f", "g", "jac_g", "h")}
        ok = bool(np.isfinite(x).all()) and not np.isnan(g).any()  # C: g(x) at x, NaN if not evaluable
        if evaluations["f"] > 0:
            objective = float(st.objective)
        else:  # Ipopt never evaluated f (it stopped before its first iteration)
            f, _, evaluated = self._evaluate(x) if ok else (math.nan, g, False)
            objective = f if evaluated else math.nan
        return Result(
            layout=lay, x=x, g=g, lam_g=lam_g, lam_x=lam_x, params=p, status=int(st.status),
            status_name=status_name, iterations=int(st.iterations), objective=objective,
            constr_viol=_violation(x, g, self.bounds(), self._g_bounds) if ok else math.nan,
            dual_inf=float(st.dual_inf) if iterated else math.nan,
            solve_time=float(st.solve_time), eval_time=float(st.eval_time), evaluations=evaluations,
            solver=self,
        )

    def _in(self, array: np.ndarray | None) -> Any:
        """A checked float64 array as a C pointer (NULL for None); the cdata keeps it alive."""
        if array is None:
            return self._ffi.NULL
        return self._ffi.from_buffer("double[]", array)

    def _out(self, array: np.ndarray) -> Any:
        return self._ffi.from_buffer("double[]", array, require_writable=True)

    def refine(self, result: Any = None, tol: float = 1e-3, **kwargs: Any) -> Any:
        """Mesh refinement of ``result`` (None: solve first): audit, split the failing intervals,
        solve again from the interpolated result, until the audit passes at position tolerance
        ``tol`` or a limit is hit; a ``RefineReport`` (``absgen.refine.refine``, whose keywords
        ``energy_tolerance``, ``rounds``, ``max_intervals``, ``pieces``, ``neighbours``, ``uniform``, ``params``,
        ``options``, ``progress``, ``on_round`` pass through). Needs absgen itself installed."""
        try:
            from absgen.refine import refine
        except ImportError as exc:
            raise ImportError("Solver.refine needs the absgen package (pip install absgen); a "
                              "generated folder alone cannot refine") from exc
        return refine(self, result, tol, **kwargs)


class _TermsBuffers:
    """Input and output arrays of one handle's ``<name>_dynamics_terms``, with their C pointers."""

    def __init__(self, solver: Solver) -> None:
        lay = solver.layout
        nq, nu, nc = lay["nq"], lay["nu"], lay["nc"]
        nl = len(lay.get("contacts", ())) * int(lay.get("dimension", 2))
        self._shapes = {"M": (nq, nq), "h": (nq,), "B": (nq, nu), "JL": (nl, nq), "Jc": (nc, nq),
                        "Jc_dot_v": (nc,), "phi": (nc,), "energy": (2,)}
        self._solver = solver
        self._q, self._v = np.zeros(nq), np.zeros(nq)
        # + 1: never an empty buffer (cffi needs an address even for a 0-row Jacobian)
        self._out = {key: np.zeros(int(np.prod(shape)) + 1) for key, shape in self._shapes.items()}
        self._args = [solver._handle, solver._in(self._q), solver._in(self._v),
                      *(solver._out(buf) for buf in self._out.values())]

    def call(self, q: np.ndarray, v: np.ndarray) -> dict[str, Any]:
        self._q[:], self._v[:] = q, v
        if self._solver._fn["dynamics_terms"](*self._args):
            raise RuntimeError(f"{self._solver._prefix}_dynamics_terms failed")
        terms: dict[str, Any] = {}
        for key, shape in self._shapes.items():
            flat = self._out[key][:-1].copy()
            # CasADi writes dense matrices column by column
            terms[key] = flat.reshape(shape[::-1]).T if len(shape) == 2 else flat
        energy = terms.pop("energy")
        terms["kinetic"], terms["potential"] = float(energy[0]), float(energy[1])
        return terms


def _constraint_bounds(layout: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(lbg, ubg) of the whole constraint vector from layout.json (null = unbounded)."""
    blocks = layout["constraints"]
    return (np.concatenate([np.tile(_bounds_array(c["lower"], -1.0), c["count"]) for c in blocks]),
            np.concatenate([np.tile(_bounds_array(c["upper"], 1.0), c["count"]) for c in blocks]))


def _violation(x: np.ndarray, g: np.ndarray, x_bounds: tuple[np.ndarray, np.ndarray],
               g_bounds: tuple[np.ndarray, np.ndarray]) -> float:
    """Largest violation of lbx <= x <= ubx and lbg <= g <= ubg (0 when all hold)."""
    (lbx, ubx), (lbg, ubg) = x_bounds, g_bounds
    parts = [np.maximum(lbx - x, x - ubx), np.maximum(lbg - g, g - ubg), np.zeros(1)]
    return float(max(np.max(p) for p in parts if p.size))


class _Progress:
    """The C progress callback of one solve (contract 7): counts the iterations Ipopt reports
    (so a result can tell whether any ran) and passes each to the user's function, if any.

    The cffi callback object is kept alive by this context for the whole solve; an exception
    raised by the user's function stops the solve and is re-raised after it returns."""

    def __init__(self, solver: Solver, progress: Callable[[Iteration], object] | None) -> None:
        self._solver = solver
        self._progress = progress
        self._error: BaseException | None = None
        self._callback: Any = None
        self.reported = 0

    def __enter__(self) -> _Progress:
        s = self._solver
        self._callback = s._ffi.callback(f"{s._prefix}_progress_fn", self._call)
        s._fn["set_progress"](s._handle, self._callback, s._ffi.NULL)
        return self

    def _call(self, _data: Any, it: Any) -> int:
        self.reported += 1
        if self._progress is None:
            return 1
        try:
            keep = self._progress(Iteration(int(it.iteration), float(it.objective), float(it.inf_pr),
                                            float(it.inf_du), float(it.mu), float(it.elapsed)))
        except BaseException as exc:  # re-raised by solve(), never into C
            self._error = exc
            return 0
        return 0 if keep is False or keep is np.False_ else 1

    def __exit__(self, *exc: object) -> None:
        s = self._solver
        s._fn["set_progress"](s._handle, s._ffi.NULL, s._ffi.NULL)

    def reraise(self) -> None:
        if self._error is not None:
            raise self._error


# ------------------------------------------------------------------ carrying a solution over


def _carry_over_problem(src: Mapping[str, Any], dst: Mapping[str, Any]) -> str | None:
    """Why a solution of ``src`` cannot be carried over to ``dst`` (None: it can)."""
    for key in ("model", "N", "joints", "collocation", "mesh"):
        if src.get(key) != dst.get(key):
            return f"{key} differs ({src.get(key)!r} vs {dst.get(key)!r})"
    src_params = [(b["name"], b["size"]) for b in src.get("params", ())]
    if src_params != [(b["name"], b["size"]) for b in dst.get("params", ())]:
        return "the parameters differ"
    if src.get("nj") is None or src.get("nj") != dst.get("nj"):
        return f"the joint coordinates differ (nj {src.get('nj')!r} vs {dst.get('nj')!r})"
    return None


def _carry_over(src: Mapping[str, Any], target: Solver, x: Any, lam_g: Any, lam_x: Any,
                source: Solver) -> Start:
    """See ``Solver.guess_from``: ``source`` maps the src layout's q to joint coordinates,
    ``target`` (whose layout is dst) maps them on. M_k = J_dst J_src⁺ at node k's joint
    coordinates maps src coordinate changes to dst ones (one constant matrix in the plane)."""
    dst = target.layout
    why = _carry_over_problem(src, dst)
    if why is not None:
        raise ValueError(f"cannot carry a solution of {_problem_text(src)} over to "
                         f"{_problem_text(dst)}: {why}")
    x = _vector(x, src["n_x"], "result.x")
    lam_g = _vector(lam_g, src["n_g"], "result.lam_g")
    lam_x = _vector(lam_x, src["n_x"], "result.lam_x")
    N = dst["N"]
    xs, ls = x.reshape(N, -1), lam_x.reshape(N, -1)
    kinematic, M = _mapped_kinematics(src, xs, source, target)
    xd, ld, carried, reset = _carry_nodes(src, dst, xs, ls, kinematic)
    if "Tc" in reset and _fill_constraint_torques(target, xd):
        reset.remove("Tc")
        carried.append("Tc (least squares on the dynamics rows)")
    lam, more_carried, more_reset = _carry_constraints(src, dst, lam_g, M)
    carried += more_carried
    reset += more_reset
    moved = _carry_ranges(src, dst, lam_g, ls, lam, ld)
    if moved:
        carried.append(moved)
        reset.remove("lam_g[range_of_motion]" if "range_of_motion" in _names(dst["constraints"]) else "lam_x[q]")
    return Start(dict(dst), xd.ravel(), lam, ld.ravel(), tuple(carried), tuple(reset), target)


def _mapped_kinematics(src: Mapping[str, Any], xs: np.ndarray, source: Solver, target: Solver
                       ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """q, v, a of every node (N × nq_dst each) in the target's coordinates, and M (N × nq_dst ×
    nq_src). Accelerations go through the Jacobians as rates do. The curvature term J̇ · rates
    of a nonlinear map is left out (it is zero for the linear planar maps): it makes the carried
    a the continuous-time image of the source's, but the scheme's velocity defects then disagree
    with it wherever rates are large, and near a body's Euler singularity J̇ θ̇ is huge: on the
    quadruped sprint it raised the carried start's worst defect from 133 to 955 and the
    absolute solve from it diverged (docs/benchmarks.md, "Sprint, solved")."""
    q, v, a = (xs[:, _slice(src, name)] for name in ("q", "v", "a"))
    joints = source.joints_of_q(q)
    M = target.joint_jacobian(joints) @ np.linalg.pinv(source.joint_jacobian(joints))
    return {"q": target.q_of_joints(joints), "v": _apply_maps(M, v), "a": _apply_maps(M, a)}, M


def _fill_constraint_torques(target: Solver, xd: np.ndarray) -> bool:
    """Constraint torques T_c (the absolute formulation's, which the relative one has no
    counterpart of) that best balance each point's dynamics rows, M a + h − B u − J_Lᵀ λ − J_cᵀ T_c
    (seed eq. 3.3), at the carried q, v, a, u and contact forces: those rows are linear in T_c,
    so one least-squares solve per point of the compiled Jacobian's T_c columns against the
    rows' values at T_c = 0 gives it, then clipped to the T_c bounds. In place on xd (N × nz);
    False (xd untouched) when the layout has no per-point dynamics block."""
    lay = target.layout
    dyn = next((c for c in lay["constraints"] if c["name"] == "dynamics"), None)
    if dyn is None or dyn.get("arity", 1) != 1:
        return False
    tc = _slice(lay, "Tc")
    trial = xd.copy()
    trial[:, tc] = 0.0
    flat = trial.ravel()
    _, g = target.evaluate(flat)
    rows, cols, values = target.jacobian(flat)
    nz, stride, width, count = lay["nz"], dyn.get("stride", 1), dyn["rows"], dyn["count"]
    local = rows - dyn["offset"]
    instance, row = np.divmod(local, width)
    column = cols - (dyn["first"] + instance * stride) * nz - tc.start
    hit = (local >= 0) & (instance < count) & (column >= 0) & (column < tc.stop - tc.start)
    D = np.zeros((count, width, tc.stop - tc.start))
    np.add.at(D, (instance[hit], row[hit], column[hit]), values[hit])
    lower, upper = target.bounds()
    for i in range(count):
        node = dyn["first"] + i * stride
        residual = g[dyn["offset"] + i * width:dyn["offset"] + (i + 1) * width]
        torques = np.linalg.lstsq(D[i], -residual, rcond=None)[0]
        span = slice(node * nz + tc.start, node * nz + tc.stop)
        xd[node, tc] = np.clip(torques, lower[span], upper[span])
    return True


def _apply_maps(M: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Row k of ``rows`` mapped by M[k] (N × m × n, rows N × n): one matrix product when every
    M[k] is the same (a linear map, as in the plane), so the arithmetic is that of a constant map."""
    if np.all(M == M[0]):
        return rows @ M[0].T
    return np.einsum("kij,kj->ki", M, rows)


def _names(blocks: Iterable[Mapping[str, Any]]) -> list[str]:
    return [b["name"] for b in blocks]


def _carry_nodes(src: Mapping[str, Any], dst: Mapping[str, Any], xs: np.ndarray, ls: np.ndarray,
                 kinematic: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
    """Per-node variables and their bound multipliers in dst: (x, lam_x, carried, reset);
    ``kinematic`` holds q, v and a already mapped to dst (``_mapped_kinematics``)."""
    N = dst["N"]
    xd, ld = np.zeros((N, dst["nz"])), np.zeros((N, dst["nz"]))
    carried, reset = [], []
    for block in dst["node"]:
        sl = _slice(dst, block["name"])
        if block["name"] in ("q", "v", "a"):
            xd[:, sl] = kinematic[block["name"]]
            carried.append(block["name"])
            reset.append(f"lam_x[{block['name']}]")
        elif _same_block(src["node"], block):
            xd[:, sl], ld[:, sl] = xs[:, _slice(src, block["name"])], ls[:, _slice(src, block["name"])]
            carried.append(block["name"])
        else:
            reset.append(block["name"])
    return xd, ld, carried, reset


def _carry_constraints(src: Mapping[str, Any], dst: Mapping[str, Any], lam_g: np.ndarray,
                       M: np.ndarray) -> tuple[np.ndarray, list[str], list[str]]:
    """Constraint multipliers in dst: blocks of the same name and size, mapped (instance i with
    the map M of its first node, ``first`` + i); others zero."""
    lam = np.zeros(dst["n_g"])
    carried, reset = [], []
    for c in dst["constraints"]:
        other = next((o for o in src["constraints"] if (o["name"], o["count"], o["rows"])
                      == (c["name"], c["count"], c["rows"])), None)
        if other is None:
            reset.append(f"lam_g[{c['name']}]")
            continue
        rows = lam_g[other["offset"]:other["offset"] + other["count"] * other["rows"]].reshape(c["count"], -1)
        Ms = M[c["first"]:c["first"] + c["count"] * c.get("stride", 1):c.get("stride", 1)]
        lam[c["offset"]:c["offset"] + c["count"] * c["rows"]] = _map_multipliers(c["name"], rows, Ms).ravel()
        carried.append(f"lam_g[{c['name']}]")
    return lam, carried, reset


def _ranged_q(layout: Mapping[str, Any]) -> list[int]:
    """Entries of q with a finite bound: the ranged joints of a relative layout, in joint order."""
    q = _find(layout["node"], "q", "variable block")
    lower, upper = layout["bounds"]["lower"], layout["bounds"]["upper"]
    return [i for i in range(q["size"]) if lower[q["offset"] + i] is not None or upper[q["offset"] + i] is not None]


def _carry_ranges(src: Mapping[str, Any], dst: Mapping[str, Any], lam_g: np.ndarray, ls: np.ndarray,
                  lam: np.ndarray, ld: np.ndarray) -> str | None:
    """Joint ranges are constraint rows (range_of_motion, one per ranged joint in joint order) in
    the absolute formulation and bounds on the joint-angle entries of q in the relative one: move
    their multipliers across, in place. Ipopt's stationarity ∇f + ∇g λ − z_L + z_U = 0 with
    g_r = q_i gives z_L − z_U = −λ_r. Returns what was carried, or None."""
    src_rows = next((c for c in src["constraints"] if c["name"] == "range_of_motion"), None)
    dst_rows = next((c for c in dst["constraints"] if c["name"] == "range_of_motion"), None)
    if (src_rows is None) == (dst_rows is None):
        return None
    rows = src_rows or dst_rows
    ranged = _ranged_q(dst if src_rows else src)
    if len(ranged) != rows["rows"] or rows["count"] != dst["N"]:
        return None
    span = slice(rows["offset"], rows["offset"] + rows["count"] * rows["rows"])
    q = _find(dst["node"] if src_rows else src["node"], "q", "variable block")
    cols = [q["offset"] + i for i in ranged]
    if src_rows is not None:
        ld[:, cols] = -lam_g[span].reshape(rows["count"], rows["rows"])
        return "lam_x[q] (from lam_g[range_of_motion])"
    lam[span] = (-ls[:, cols]).ravel()
    return "lam_g[range_of_motion] (from lam_x[q])"


def _same_block(blocks: list[dict[str, Any]], block: Mapping[str, Any]) -> bool:
    return any((b["name"], b["size"], b.get("names")) == (block["name"], block["size"], block.get("names"))
               for b in blocks)


def _map_multipliers(name: str, rows: np.ndarray, Ms: np.ndarray) -> np.ndarray:
    """Multipliers of one block, one row per instance, in the destination formulation; Ms holds
    each instance's coordinate map M (count × nq × nq).

    With g_dst = T g_src, λ_dstᵀ g_dst = λ_srcᵀ g_src needs λ_dst = T⁻ᵀ λ_src. Defect rows are
    coordinate differences (T = diag(M, M)); dynamics rows are generalised forces, which map by
    the transpose of the rate map (T = M⁻ᵀ, so λ_dst = M λ_src); other rows are physical
    quantities shared by both formulations (T = I)."""
    nq = Ms.shape[1]
    square = Ms.shape[1] == Ms.shape[2]
    if name == "dynamics" and rows.shape[1] == nq and square:
        return _apply_maps(Ms, rows)
    if name == "defect" and rows.shape[1] == 2 * nq and square:
        # λ = M⁻ᵀ λ_src for each half
        inv_t = np.linalg.inv(Ms[:1]) if np.all(Ms == Ms[0]) else np.linalg.inv(Ms)
        inv_t = np.broadcast_to(np.transpose(inv_t, (0, 2, 1)), Ms.shape)
        return np.hstack([_apply_maps(inv_t, rows[:, :nq]), _apply_maps(inv_t, rows[:, nq:])])
    return rows


# ------------------------------------------------------------------------- Ipopt options


_OPTION_TABLES: dict[str, dict[str, dict[str, Any]] | None] = {}
_OPTION_LOCK = threading.Lock()
_INT_MAX = 2**31 - 1


def _ipopt_options(solver: Solver) -> dict[str, dict[str, Any]] | None:
    """name → {"type": "real" | "integer" | "string", "lower", "upper", strict bounds, "values"}
    of the linked Ipopt, read once per process from its own documentation (printed to a
    temporary file by a throwaway handle, nothing on the console). None if that failed."""
    with _OPTION_LOCK:
        if solver._prefix not in _OPTION_TABLES:
            _OPTION_TABLES[solver._prefix] = _read_option_table(solver)
        return _OPTION_TABLES[solver._prefix]


def _read_option_table(solver: Solver) -> dict[str, dict[str, Any]] | None:
    fn, ffi = solver._fn, solver._ffi
    handle = ffi.gc(fn["create"](), fn["free"])
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "ipopt_options.txt")
        settings = [("print_options_documentation", "yes"), ("print_options_mode", "doxygen"),
                    ("print_advanced_options", "yes"), ("output_file", path), ("sb", "yes")]
        for key, value in settings:
            fn["set_option_str"](handle, key.encode(), value.encode())
        for key, value in (("print_level", 0), ("file_print_level", 3), ("max_iter", 0)):
            fn["set_option_int"](handle, key.encode(), value)
        fn["set_option_num"](handle, b"constr_mult_init_max", 0.0)
        fn["solve"](handle, ffi.NULL, ffi.NULL, ffi.NULL)
        try:
            text = Path(path).read_text(errors="replace")
        except OSError:
            return None
    return option_table(text)


def option_table(documentation: str) -> dict[str, dict[str, Any]] | None:
    """The option table (as _ipopt_options) of an Ipopt's doxygen-formatted option
    documentation, with the options it leaves undocumented; None if it lists too few options
    to be a real documentation (a failed or truncated read)."""
    table = _parse_option_documentation(documentation)
    return {**_UNDOCUMENTED_OPTIONS, **table} if len(table) > 50 else None


_YES_NO = {"type": "string", "values": ["yes", "no"], "lower": None, "upper": None,
           "strict_lower": False, "strict_upper": False}
_UNDOCUMENTED_OPTIONS: dict[str, dict[str, Any]] = {
    "sb": _YES_NO, "suppress_all_output": _YES_NO, "magic_steps": _YES_NO, "wsmp_iterative": _YES_NO,
    "adaptive_mu_safeguard_factor": {"type": "real", "lower": 0.0, "upper": None,
                                     "strict_lower": False, "strict_upper": False},
}
"""Options Ipopt 3.14 registers in its "Undocumented" category, which its documentation (and so
the table read from it) leaves out."""

_RANGE = re.compile(r"valid range for this (real|integer) option is (.*?) and its default")
_BOUND = re.compile(r"^(?:(\S+) (<|&le;) )?[A-Za-z0-9_]+(?: (<|&le;) (\S+))?$")


def _parse_option_documentation(text: str) -> dict[str, dict[str, Any]]:
    """Option entries of Ipopt's doxygen-formatted option documentation."""
    table: dict[str, dict[str, Any]] = {}
    for chunk in text.split("\\anchor OPT_")[1:]:
        name = chunk.split(None, 1)[0]
        entry: dict[str, Any] = {"lower": None, "upper": None, "strict_lower": False, "strict_upper": False}
        kind = re.search(r"for this (real|integer|string) option", chunk)
        if kind is None:
            continue
        entry["type"] = kind.group(1)
        found = _RANGE.search(chunk)
        if found and found.group(2) != "unrestricted":
            bound = _BOUND.match(found.group(2).strip())
            if bound:
                lo, op_lo, op_hi, hi = bound.groups()
                entry.update(lower=_number(lo), upper=_number(hi),
                             strict_lower=op_lo == "<", strict_upper=op_hi == "<")
        if entry["type"] == "string":
            listed = chunk.split("Possible values:", 1)[1] if "Possible values:" in chunk else ""
            inline = listed.split("\n", 1)[0].strip()  # "yes, no" for boolean options
            values = ([v.strip() for v in inline.split(",")] if inline
                      else re.findall(r"^ - ([^:\s]+):", listed, re.MULTILINE))
            entry["values"] = None if not values or "*" in values else [v.lower() for v in values]
        table[name] = entry
    return table


def _number(text: str | None) -> float | None:
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def checked_option(key: Any, value: Any, table: Mapping[str, Mapping[str, Any]] | None) -> tuple[str, str, Any]:
    """(key, "str" | "int" | "num", value) for one option, or a TypeError / ValueError saying why not."""
    if not isinstance(key, str):
        raise TypeError(f"options: keys must be Ipopt option names (str), got {_describe(key)}")
    if not key or "\0" in key or not key.isascii():
        raise ValueError(f"options: {key!r} is not an Ipopt option name (ASCII, no NUL characters)")
    entry = table.get(key) if table is not None else None
    if table is not None and entry is None:
        close = difflib.get_close_matches(key, list(table), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise ValueError(f"option {key!r}: not an option of the linked Ipopt{hint}")
    kind = entry["type"] if entry else None
    if isinstance(value, (bool, np.bool_)):
        if kind not in (None, "string") or (entry and entry.get("values") and "yes" not in entry["values"]):
            raise TypeError(f"option {key!r}: True/False stand for 'yes'/'no', which this "
                            f"{kind} option does not take; got {value!r}")
        value = "yes" if value else "no"
    if isinstance(value, str):
        return key, "str", _checked_string(key, value, entry)
    if not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"option {key!r}: expected a str, int, float or bool, got {_describe(value)}")
    if kind == "string":
        raise TypeError(f"option {key!r}: expected a string ({_allowed_text(entry)}), got {_describe(value)}")
    as_integer = kind == "integer" or (kind is None and isinstance(value, (int, np.integer)))
    number = _option_number(key, value, as_integer)
    if as_integer:
        if number != math.floor(number) or abs(number) > _INT_MAX:
            raise ValueError(f"option {key!r}: expected an integer (32-bit), got {_option_value_text(value)}")
        _check_option_range(key, number, entry)
        return key, "int", int(number)
    _check_option_range(key, number, entry)
    return key, "num", number


def _option_number(key: str, value: Any, as_integer: bool) -> float:
    """A numeric option value as a finite float, its size checked before the conversion: a
    Python int of any size (10**400 from a model file or --option) is a ValueError naming the
    option, never an OverflowError."""
    if isinstance(value, (int, np.integer)) and abs(int(value)) > (_INT_MAX if as_integer else sys.float_info.max):
        kind = "an integer (32-bit)" if as_integer else "a finite number"
        raise ValueError(f"option {key!r}: expected {kind}, got {_option_value_text(value)}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"option {key!r}: expected a finite number, got {number}")
    return number


def _option_value_text(value: Any) -> str:
    """repr of an option value, a huge integer by its size (its repr could run to thousands of
    digits, or fail past Python's 4300-digit limit)."""
    if isinstance(value, (int, np.integer)) and abs(int(value)) >= 10**20:
        bits = int(value).bit_length()
        return f"an integer of {bits} bits (about {'-' if value < 0 else ''}2**{bits - 1})"
    return repr(value)


def _checked_string(key: str, value: str, entry: Mapping[str, Any] | None) -> str:
    if "\0" in value:
        raise ValueError(f"option {key!r}: value contains a NUL character: {value!r}")
    if entry is not None and entry["type"] != "string":
        raise TypeError(f"option {key!r}: expected a number ({entry['type']}), got the string {value!r}")
    allowed = entry.get("values") if entry else None
    if allowed and value.lower() not in allowed:
        raise ValueError(f"option {key!r}: expected one of {', '.join(allowed)}, got {value!r}")
    return value


def _allowed_text(entry: Mapping[str, Any] | None) -> str:
    values = entry.get("values") if entry else None
    return "one of " + ", ".join(values) if values else "any text"


def _check_option_range(key: str, number: float, entry: Mapping[str, Any] | None) -> None:
    if entry is None:
        return
    lo, hi = entry["lower"], entry["upper"]
    below = lo is not None and (number <= lo if entry["strict_lower"] else number < lo)
    above = hi is not None and (number >= hi if entry["strict_upper"] else number > hi)
    if below or above:
        text = " ".join(filter(None, [
            None if lo is None else f"{lo:g} {'<' if entry['strict_lower'] else '<='}", key,
            None if hi is None else f"{'<' if entry['strict_upper'] else '<='} {hi:g}"]))
        raise ValueError(f"option {key!r}: expected {text}, got {number:g}")


# ------------------------------------------------------- Ipopt options a model file may carry


MODEL_FILE_OPTIONS: Mapping[str, tuple[str | int, ...] | None] = MappingProxyType({
    # termination: tolerances and the barrier target
    **dict.fromkeys(("tol", "dual_inf_tol", "constr_viol_tol", "compl_inf_tol", "acceptable_tol",
                     "acceptable_iter", "acceptable_dual_inf_tol", "acceptable_constr_viol_tol",
                     "acceptable_compl_inf_tol", "acceptable_obj_change_tol", "diverging_iterates_tol",
                     "mu_target")),
    # iteration and time limits
    **dict.fromkeys(("max_iter", "max_cpu_time", "max_wall_time", "max_resto_iter", "max_soc",
                     "max_soft_resto_iters", "max_filter_resets", "accept_after_max_steps",
                     "watchdog_shortened_iter_trigger", "watchdog_trial_iter_max")),
    # the barrier parameter's update
    **dict.fromkeys(("mu_strategy", "mu_oracle", "fixed_mu_oracle", "mu_init", "mu_max", "mu_max_fact",
                     "mu_min", "mu_linear_decrease_factor", "mu_superlinear_decrease_power",
                     "mu_allow_fast_monotone_decrease", "barrier_tol_factor", "tau_min", "sigma_max",
                     "sigma_min", "mehrotra_algorithm", "adaptive_mu_globalization",
                     "adaptive_mu_kkterror_red_iters", "adaptive_mu_kkterror_red_fact",
                     "adaptive_mu_kkt_norm_type", "adaptive_mu_monotone_init_factor",
                     "adaptive_mu_restore_previous_iterate", "adaptive_mu_safeguard_factor",
                     "filter_margin_fact", "filter_max_margin", "quality_function_norm_type",
                     "quality_function_centrality", "quality_function_balancing_term",
                     "quality_function_max_section_steps", "quality_function_section_sigma_tol",
                     "quality_function_section_qf_tol")),
    # the starting point, cold and warm
    **dict.fromkeys(("bound_push", "bound_frac", "slack_bound_push", "slack_bound_frac",
                     "constr_mult_init_max", "bound_mult_init_val", "bound_mult_init_method",
                     "least_square_init_primal", "least_square_init_duals", "warm_start_init_point",
                     "warm_start_bound_push", "warm_start_bound_frac", "warm_start_slack_bound_push",
                     "warm_start_slack_bound_frac", "warm_start_mult_bound_push", "warm_start_mult_init_max",
                     "warm_start_target_mu")),
    # bounds, line search and restoration phase
    **dict.fromkeys(("bound_relax_factor", "honor_original_bounds", "fixed_variable_treatment",
                     "line_search_method", "alpha_for_y", "alpha_for_y_tol", "alpha_min_frac",
                     "alpha_red_factor", "accept_every_trial_step", "corrector_type",
                     "corrector_compl_avrg_red_fact", "skip_corr_if_neg_curv", "skip_corr_in_monotone_mode",
                     "kappa_soc", "kappa_sigma", "kappa_d", "obj_max_inc", "recalc_y", "recalc_y_feas_tol",
                     "s_max", "slack_move", "theta_max_fact", "theta_min_fact", "eta_phi", "delta", "s_phi",
                     "s_theta", "gamma_phi", "gamma_theta", "nu_init", "nu_inc", "rho", "tiny_step_tol",
                     "tiny_step_y_tol", "filter_reset_trigger", "soc_method", "constraint_violation_norm_type",
                     "bound_mult_reset_threshold", "constr_mult_reset_threshold", "expect_infeasible_problem",
                     "expect_infeasible_problem_ctol", "expect_infeasible_problem_ytol", "start_with_resto",
                     "required_infeasibility_reduction", "soft_resto_pderror_reduction_factor",
                     "resto_penalty_parameter", "resto_proximity_weight", "resto_failure_feasibility_threshold",
                     "evaluate_orig_obj_at_resto_trial")),
    # the Hessian: exact or quasi-Newton, and its regularisation
    **dict.fromkeys(("hessian_approximation", "hessian_approximation_space", "limited_memory_aug_solver",
                     "limited_memory_init_val", "limited_memory_init_val_max", "limited_memory_init_val_min",
                     "limited_memory_initialization", "limited_memory_max_history", "limited_memory_max_skipping",
                     "limited_memory_special_for_resto", "limited_memory_update_type",
                     "max_hessian_perturbation", "min_hessian_perturbation", "first_hessian_perturbation",
                     "perturb_inc_fact_first", "perturb_inc_fact", "perturb_dec_fact", "perturb_always_cd",
                     "jacobian_regularization_value", "jacobian_regularization_exponent",
                     "neg_curv_test_tol", "neg_curv_test_reg")),
    # the linear solver: one of the two compiled into the casadi wheel's Ipopt, and its tuning
    "linear_solver": ("mumps", "spral"),
    "linear_system_scaling": ("none", "slack-based"),  # mc19 is HSL's: it loads libhsl
    "dependency_detector": ("none", "mumps"),
    **dict.fromkeys(("linear_scaling_on_demand", "max_refinement_steps", "min_refinement_steps",
                     "residual_ratio_max", "residual_ratio_singular", "residual_improvement_factor",
                     "fast_step_computation", "dependency_detection_with_rhs", "mumps_pivtol",
                     "mumps_pivtolmax", "mumps_permuting_scaling", "mumps_pivot_order", "mumps_scaling",
                     "mumps_dep_tol", "spral_cpu_block_size", "spral_ignore_numa", "spral_max_load_inbalance",
                     "spral_nemin", "spral_order", "spral_pivot_method", "spral_scaling", "spral_scaling_1",
                     "spral_scaling_2", "spral_scaling_3", "spral_small", "spral_small_subtree_threshold",
                     "spral_switch_1", "spral_switch_2", "spral_switch_3", "spral_u", "spral_umax")),
    # scaling of the NLP (equilibration-based and user-scaling need HSL's MC19 or a callback)
    "nlp_scaling_method": ("none", "gradient-based"),
    **dict.fromkeys(("obj_scaling_factor", "nlp_scaling_max_gradient", "nlp_scaling_obj_target_gradient",
                     "nlp_scaling_constr_target_gradient", "nlp_scaling_min_value")),
    # what the terminal shows (levels above 5 are Ipopt's debugging output)
    "print_level": tuple(range(6)),
    **dict.fromkeys(("print_frequency_iter", "print_frequency_time", "print_info_string", "inf_pr_output",
                     "print_user_options", "print_timing_statistics", "timing_statistics", "sb")),
})
"""The allow-list of Ipopt options a model file's ``task.ipopt`` (and so a solver folder's preset
options, layout.json "ipopt" and the C driver's TASK_OPTIONS) may set: name → None (any value the
linked Ipopt takes) or the only values allowed. A model file is data that people mail each other;
these are the algorithmic options (tolerances, limits, barrier, starting point, line search,
Hessian, MUMPS or SPRAL, scaling, terminal print level), none of which names a file, loads a
library, turns on a debugging mode or changes how the driver and Ipopt talk. Every other option of
the linked Ipopt (``output_file``, ``hsllib``, ``option_file_name``, ``derivative_test``, ...) is
refused there, with the reason ``model_option_refusal`` gives, and stays available to the person
at the keyboard: ``absgen solve --option``, ``Solver.solve(options=...)``, ``NAME_set_option``.
The list was drawn up from Ipopt 3.14's option table (``_ipopt_options``); an option added by a
later Ipopt is refused until it is added here on purpose. MUMPS and SPRAL are the linear solvers
compiled into the casadi wheel's Ipopt; ma27/ma57/ma77/ma86/ma97, pardiso and custom load an
external library (``hsllib``, ``pardisolib`` or a default name on the library path)."""

_REFUSAL_REASONS: tuple[tuple[tuple[str, ...], str], ...] = (
    (("output_file", "file_print_level", "file_append", "option_file_name", "ma77_"),
     "it writes or reads a file"),
    (("hsllib", "pardisolib"), "it loads a shared library, which runs that library's code"),
    (("derivative_test", "print_options_", "print_advanced_options", "check_derivatives_for_naninf",
      "findiff_perturbation", "gradient_approximation", "jacobian_approximation",
      "point_perturbation_radius"),
     "it turns on a debugging mode (checks or finite differences that make a solve far slower)"),
    (("grad_f_constant", "hessian_constant", "jac_c_constant", "jac_d_constant", "nlp_lower_bound_inf",
      "nlp_upper_bound_inf", "num_linear_variables", "skip_finalize_solution_call", "replace_bounds",
      "warm_start_entire_iterate", "warm_start_same_structure"),
     "it changes what the generated driver tells Ipopt about the problem, which absgen decides"),
    (("ma27_", "ma57_", "ma86_", "ma97_", "pardiso_", "wsmp_"),
     "it tunes a linear solver the casadi wheel's Ipopt loads from an external library"),
)
"""Why an option is not on MODEL_FILE_OPTIONS, by name prefix (for the message only: the gate is
the allow-list, and a name matched by none of these is refused all the same)."""

_AT_THE_KEYBOARD = ("set it at solve time instead (absgen solve --option, "
                    "Solver.solve(options=...) or NAME_set_option)")


def model_option_refusal(key: str, value: Any = None) -> str | None:
    """Why a model file (or a solver folder's layout.json) may not set Ipopt option ``key`` to
    ``value`` (already of the option's type; None: only the name is asked about); None if it may.
    One sentence, ending with where the option can be set instead."""
    if key not in MODEL_FILE_OPTIONS:
        reason = next((why for prefixes, why in _REFUSAL_REASONS if key.startswith(prefixes)),
                      "it is not on the list of algorithmic options a model file may set "
                      "(absgen.runtime.MODEL_FILE_OPTIONS)")
        return f"a model file may not set this option: {reason}; {_AT_THE_KEYBOARD}"
    allowed = MODEL_FILE_OPTIONS[key]
    if allowed is None or value is None:
        return None
    typed = value.lower() if isinstance(value, str) else value
    if typed in allowed:
        return None
    extra = (" (the linear solvers built into the casadi wheel's Ipopt; the others load an external "
             "library)" if key == "linear_solver" else " (higher levels are Ipopt's debugging output)"
             if key == "print_level" else " (the others need an external library or a callback)")
    return (f"a model file may set it only to {', '.join(map(str, allowed))}{extra}, got {value!r}; "
            f"{_AT_THE_KEYBOARD}")


def checked_model_option(key: Any, value: Any, table: Mapping[str, Mapping[str, Any]] | None
                         ) -> tuple[str, str, Any]:
    """checked_option for an option a model file or a solver folder's presets carry: besides the
    linked Ipopt's own rules, only MODEL_FILE_OPTIONS. A name the linked Ipopt does not know is
    reported as checked_option does (with its suggestion); a known one off the list, or a value
    the list does not allow, is a ValueError ``option 'key': <model_option_refusal>``."""
    if isinstance(key, str) and (table is None or key in table) and (why := model_option_refusal(key)):
        raise ValueError(f"option {key!r}: {why}")
    key, kind, typed = checked_option(key, value, table)
    why = model_option_refusal(key, typed)
    if why:
        raise ValueError(f"option {key!r}: {why}")
    return key, kind, typed


# ------------------------------------------------------------------- layout and folder checks


SOLVE_BYTES_PER_NONZERO = 200
"""Memory one solve takes per Jacobian and Hessian nonzero (the runtime's and the C driver's
buffers, Ipopt's copies, the linear solver's factor): 218 to 240 bytes measured (peak RSS) on
the 2-link pendulum at 2000 to 32000 intervals, rounded down so that only a mesh that cannot fit
is refused."""


class MeshTooLargeError(ValueError):
    """A mesh whose solve needs more memory than this machine (or this process) can give."""


def solve_memory_estimate(layout: Mapping[str, Any]) -> int:
    """Bytes a solve of ``layout`` (an effective layout, absgen.mesh) needs, about: the nonzeros
    of the constraint Jacobian and the Lagrangian Hessian dominate (layout nnz_jac, nnz_hess),
    plus a few vectors of the variables and constraints."""
    nonzeros = int(layout["nnz_jac"]) + int(layout["nnz_hess"])
    return SOLVE_BYTES_PER_NONZERO * nonzeros + 8 * 16 * (int(layout["n_x"]) + int(layout["n_g"]))


def memory_limit() -> tuple[int, str] | None:
    """(bytes, what they are) of the memory this process can still get: the smaller of the
    machine's available memory (Linux MemAvailable, else its physical memory) and the room left
    under the process's address-space limit (ulimit -v); None where neither can be read."""
    limits: list[tuple[int, str]] = []
    try:
        with open("/proc/meminfo") as f:
            info = dict(line.split(":", 1) for line in f if ":" in line)
        limits.append((int(info["MemAvailable"].split()[0]) * 1024, "the machine's available memory"))
    except (OSError, KeyError, ValueError):
        try:
            limits.append((os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"), "the machine's memory"))
        except (AttributeError, OSError, ValueError):
            pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            with open("/proc/self/statm") as f:
                used = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
            limits.append((max(soft - used, 0), "the room left under this process's address-space "
                                                "limit (ulimit -v)"))
    except (ImportError, OSError, ValueError, AttributeError):
        pass
    return min(limits) if limits else None


def _gib(n: int) -> str:
    return f"{n / 2**30:.1f} GiB"


def check_solve_memory(layout: Mapping[str, Any]) -> None:
    """MeshTooLargeError, with the estimate and the limit, for a mesh whose solve cannot fit in
    memory: refused before anything is allocated instead of a MemoryError or a swap-bound run."""
    limit = memory_limit()
    need = solve_memory_estimate(layout)
    if limit is not None and need > limit[0]:
        raise MeshTooLargeError(
            f"intervals: {layout['intervals']} intervals need about {_gib(need)} to solve "
            f"({layout['n_x']} variables, {layout['nnz_jac']} Jacobian and {layout['nnz_hess']} "
            f"Hessian nonzeros), more than {limit[1]}, {_gib(limit[0])}; choose fewer intervals")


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
    needed = {"layout.json", "__init__.py", "_absgen_runtime.py", record.get("module")}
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
    import sys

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
    _check_layout_consistency(layout, where)
    check_layout_options(layout, where)


def check_layout_options(layout: Mapping[str, Any], where: str) -> None:
    """A layout's preset Ipopt options ("ipopt" → "cold_start" and "task": the ones every solve
    starts from) must be ones a model file may set (MODEL_FILE_OPTIONS), each a {"name", "type",
    "value"} whose value is of its type: a layout.json edited to carry ``output_file`` or
    ``hsllib`` is refused when the folder loads, whatever build.json's checksums say (they can be
    recomputed by whoever edited the file). Ranges are checked again against the linked Ipopt's
    own table when a solve starts (Solver._checked_options)."""
    presets = layout.get("ipopt", {})
    if not isinstance(presets, Mapping) or set(presets) - {"cold_start", "task"}:
        raise DamagedFolderError(f"{where}: \"ipopt\" must map cold_start and task to option lists; rebuild the folder")
    for role in ("cold_start", "task"):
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
                                 f"{_describe(entry)}; rebuild the folder")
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
        ("placement rules give first and count", _rules_hold(layout)),
    ]
    for text, ok in checks:
        if not ok:
            raise DamagedFolderError(f"{where}: inconsistent ({text} fails); rebuild the folder")


def _rules_hold(layout: Mapping[str, Any]) -> bool:
    """Every block's placement rule (layout ``rule``, absgen.mesh) gives its first and count at
    the layout's own interval count; a block without a rule (an older layout) passes."""
    m = _mesh.build_intervals(layout)
    return all(_mesh.placement(block["rule"], m) == (block["first"], block["count"])
               for block in (*layout["constraints"], *layout["costs"]) if block.get("rule") is not None)


def _bounds_array(values: list[float | None], sign: float) -> np.ndarray:
    """JSON bounds (null = unbounded) as floats, null → sign·∞."""
    return np.array([sign * math.inf if v is None else v for v in values], dtype=float)


def _point_spacing(layout: Mapping[str, Any]) -> np.ndarray | None:
    """Δτ of points 1 … N − 1 (fractions of their interval's step h·s) for a scheme with
    interior points, layout ``collocation``; None where every point is a mesh node (Δτ ≡ 1)."""
    entry = layout.get("collocation")
    if not entry or entry["stride"] == 1:
        return None
    return np.tile(np.diff(entry["tau"]), entry["intervals"])


def _has_block(layout: Mapping[str, Any], name: str) -> bool:
    return any(b["name"] == name for b in layout["node"])


def _slice(layout: Mapping[str, Any], name: str) -> slice:
    block = _find(layout["node"], name, "variable block")
    return slice(block["offset"], block["offset"] + block["size"])


def _x_place(layout: Mapping[str, Any], i: int) -> str:
    node, j = divmod(i, layout["nz"])
    for b in layout["node"]:
        if b["offset"] <= j < b["offset"] + b["size"]:
            k = j - b["offset"]
            names = b.get("names") or []
            label = f" {names[k]!r}" if k < len(names) else ""
            return f"node {node}, {b['name']}[{k}]{label}"
    return f"node {node}"


_C_FUNCTIONS = ("create", "create_mesh", "intervals", "nodes", "nx", "ng", "nnz_jac", "nnz_hess", "free", "set_params", "set_bounds", "get_bounds", "set_option_str",
                "set_option_int", "set_option_num", "clear_options", "set_progress", "solve",
                "get_solution", "get_stats", "status_string", "eval", "kinematics",
                "q_of_joints", "joints_of_q", "joint_jacobian", "dynamics_terms",
                "jacobian_structure", "hessian_structure", "eval_jacobian", "eval_hessian")


_LOADED: dict[str, str] = {}
"""Folder → build key of every generated folder this process has loaded."""


def load(path: str | Path) -> Solver:
    """A solver handle for the generated folder ``path`` (e.g. ``generated/pendulum4``).

    The folder is checked first (``verify_folder``). Each folder is imported under a name of
    its own, so folders with the same model name (an absolute and a relative build, say) can be
    loaded side by side in one process.
    """
    import importlib.util
    import sys

    folder = Path(path).resolve()
    if not (folder / "layout.json").exists():
        raise FileNotFoundError(f"{folder} is not a generated absgen folder (no layout.json); "
                                "build one with `absgen build MODEL.yaml`")
    verify_folder(folder)
    stamp = (folder / BUILD_RECORD).read_bytes()
    key = hashlib.sha256(str(folder).encode() + stamp).hexdigest()[:12]
    if _LOADED.setdefault(str(folder), key) != key:
        # the dynamic loader would hand back the old build's code for the same file path
        raise RuntimeError(f"{folder} was rebuilt after this process loaded it; the new build "
                           "can only be loaded in a new process (or build to another folder)")
    module_name = f"_absgen_generated_{key}"
    module = sys.modules.get(module_name)
    if module is None:
        spec = importlib.util.spec_from_file_location(
            module_name, folder / "__init__.py", submodule_search_locations=[str(folder)])
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import {folder}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[module_name]
            raise
    return module.solver()
