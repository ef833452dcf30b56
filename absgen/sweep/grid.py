"""The grid of a sweep: which runtime parameters vary, over which values, checked before any solve.

A grid maps a parameter to its values: ``{"distance": np.arange(1, 5.5, 0.5)}``. A key is a
parameter name (values: a 1-D sequence for a one-element parameter, or one row of ``size``
values per grid value, k × size) or one element of a vector parameter, ``"q_final[0]"`` (values:
a 1-D sequence; the other elements keep their fixed value). The points are the Cartesian
product of the axes, the first axis varying slowest. Every value is checked against the
parameter's range in layout.json here, so a bad grid is refused before anything is solved.

On the command line an axis is ``NAME=START:STOP:STEP`` (STOP included when it falls on the
grid), ``NAME=V1,V2,...`` (a list), or for a vector parameter ``NAME=A,B;C,D`` (rows).
"""

from __future__ import annotations

import difflib
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

MAX_POINTS = 1_000_000
"""Largest sweep (grid points × seeds, i.e. solves: one per start) a sweep accepts: a typo such
as a step of 1e-9 or an extra zero in --seeds should be an error, not a table of billions of rows."""

_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


class GridError(ValueError):
    """A grid that cannot be swept (unknown parameter, wrong shape, empty axis, value out of range)."""


@dataclass(frozen=True)
class Axis:
    """One varying parameter (or one element of one): its key, the layout block it writes into,
    the element index (None: the whole block) and its values (k × width)."""

    key: str
    name: str
    index: int | None
    values: np.ndarray

    @property
    def columns(self) -> list[str]:
        """Table column names this axis fills: ``distance``, ``q_final[0]``, ``q_final[1]``, ..."""
        if self.values.shape[1] == 1:
            return [self.key]
        return [f"{self.name}[{i}]" for i in range(self.values.shape[1])]


@dataclass(frozen=True)
class Grid:
    """Checked axes and the fixed parameters shared by every point."""

    axes: tuple[Axis, ...]
    fixed: dict[str, list[float]]
    defaults: dict[str, list[float]]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.values.shape[0] for a in self.axes)

    @property
    def size(self) -> int:
        return math.prod(self.shape) if self.axes else 1

    @property
    def columns(self) -> list[str]:
        return [c for a in self.axes for c in a.columns]

    def index(self, point: int) -> tuple[int, ...]:
        """The per-axis indices of point number ``point`` (row-major: first axis slowest)."""
        return tuple(int(i) for i in np.unravel_index(point, self.shape)) if self.axes else ()

    def params(self, point: int) -> dict[str, list[float]]:
        """The parameters of point ``point`` that differ from the model's defaults (name → values)."""
        values = {k: list(v) for k, v in self.fixed.items()}
        for axis, i in zip(self.axes, self.index(point)):
            row = axis.values[i]
            if axis.index is None:
                values[axis.name] = [float(v) for v in row]
            else:
                base = values.get(axis.name, list(self.defaults[axis.name]))
                base[axis.index] = float(row[0])
                values[axis.name] = base
        return values

    def coordinates(self, point: int) -> dict[str, float]:
        """The table columns of point ``point``: each varying value by column name."""
        out: dict[str, float] = {}
        for axis, i in zip(self.axes, self.index(point)):
            out.update(zip(axis.columns, (float(v) for v in axis.values[i])))
        return out

    def parent(self, point: int) -> int | None:
        """The neighbour point ``point`` is warm-started from under continuation: one step back
        along its last axis whose index is not zero (None for the first point). Every point but
        the first has one, at one grid step, so the points form a tree rooted at point 0 and a
        point is solved after its parent, whatever runs the sweep."""
        idx = list(self.index(point))
        for k in reversed(range(len(idx))):
            if idx[k] > 0:
                idx[k] -= 1
                return int(np.ravel_multi_index(idx, self.shape))
        return None

    def to_json(self) -> dict[str, Any]:
        """A plain description (for the sweep's record on disk, compared on resume)."""
        return {"axes": [{"key": a.key, "values": a.values.tolist()} for a in self.axes],
                "fixed": self.fixed}


def check_grid(grid: Mapping[str, Any], layout: Mapping[str, Any],
               params: Mapping[str, Any] | None = None) -> Grid:
    """The checked Grid of ``grid`` for the problem of ``layout``; ``params`` fixes other
    parameters at every point. GridError (one message per problem, all at once) if not sweepable."""
    if not isinstance(grid, Mapping):
        raise GridError(f"grid: expected a mapping of parameter name to values, e.g. "
                        f"{{'distance': [1, 2, 3]}}, got {type(grid).__name__}")
    blocks = {b["name"]: b for b in layout["params"]}
    problems: list[str] = []
    fixed = _check_fixed(params or {}, blocks, problems)
    axes = []
    seen: dict[tuple[str, int], str] = {}
    for key, values in grid.items():
        axis = _check_axis(key, values, blocks, problems)
        if axis is None:
            continue
        cells = ([(axis.name, i) for i in range(blocks[axis.name]["size"])] if axis.index is None
                 else [(axis.name, axis.index)])
        clash = next((seen[c] for c in cells if c in seen), None)
        if clash is not None:
            problems.append(f"grid[{key!r}]: sweeps what grid[{clash!r}] already sweeps; keep one")
            continue
        if axis.name in fixed:
            problems.append(f"grid[{key!r}]: {axis.name} is also fixed in params; drop one of them")
            continue
        seen.update((c, key) for c in cells)
        axes.append(axis)
    if problems:
        raise GridError("bad grid:\n  " + "\n  ".join(problems))
    checked = Grid(tuple(axes), fixed, {n: list(map(float, b["default"])) for n, b in blocks.items()})
    if checked.size > MAX_POINTS:
        raise GridError(f"grid: {checked.size} points (shape {checked.shape}); at most {MAX_POINTS}")
    return checked


def _check_fixed(params: Mapping[str, Any], blocks: Mapping[str, Any], problems: list[str]) -> dict[str, list[float]]:
    fixed: dict[str, list[float]] = {}
    for name, value in params.items():
        if name not in blocks:
            problems.append(f"params: {_unknown(name, blocks)}")
            continue
        arr = _numbers(value, f"params[{name!r}]", problems)
        if arr is None:
            continue
        if arr.size != blocks[name]["size"]:
            problems.append(f"params[{name!r}]: expected {blocks[name]['size']} values, got {arr.size}")
            continue
        if _in_range(f"params[{name!r}]", arr.reshape(1, -1), blocks[name], None, problems):
            fixed[name] = [float(v) for v in arr.ravel()]
    return fixed


def _check_axis(key: Any, values: Any, blocks: Mapping[str, Any], problems: list[str]) -> Axis | None:
    """One checked axis, or None after appending what is wrong with it to ``problems``."""
    where = f"grid[{key!r}]"
    match = _KEY.match(key) if isinstance(key, str) else None
    if match is None:
        problems.append(f"{where}: expected a parameter name or NAME[INDEX], e.g. 'distance' or 'q_final[0]'")
        return None
    name, index = match.group(1), None if match.group(2) is None else int(match.group(2))
    if name not in blocks:
        problems.append(f"{where}: {_unknown(name, blocks)}")
        return None
    size = blocks[name]["size"]
    if index is not None and index >= size:
        problems.append(f"{where}: {name} has {size} element{'s' if size > 1 else ''} "
                        f"(indices 0..{size - 1}), got index {index}")
        return None
    arr = _numbers(values, where, problems)
    if arr is None:
        return None
    width = 1 if index is not None else size
    rows = _rows(arr, width, where, name, problems)
    if rows is None:
        return None
    if not _in_range(where, rows, blocks[name], index, problems):
        return None
    return Axis(key, name, index, rows)


def _rows(arr: np.ndarray, width: int, where: str, name: str, problems: list[str]) -> np.ndarray | None:
    """``arr`` as k × width grid values; None (and a problem) for a wrong shape or an empty axis."""
    if arr.size == 0:
        problems.append(f"{where}: no values (an empty range?); give at least one")
        return None
    if width == 1 and arr.ndim == 1:
        return arr.reshape(-1, 1)
    if width == 1 and arr.ndim == 2 and arr.shape[1] == 1:
        return arr
    if width > 1 and arr.ndim == 2 and arr.shape[1] == width:
        return arr
    expected = ("a 1-D sequence of values" if width == 1
                else f"one row of {width} values per grid value (k x {width}), or sweep one element as '{name}[i]'")
    problems.append(f"{where}: expected {expected}, got shape {arr.shape}")
    return None


def _numbers(values: Any, where: str, problems: list[str]) -> np.ndarray | None:
    """``values`` as a finite float array, or None (and a problem) for text, NaN, ragged rows."""
    if isinstance(values, (str, bytes)) or values is None:
        problems.append(f"{where}: expected numbers, got {type(values).__name__} {values!r}")
        return None
    try:
        arr = np.asarray(list(values) if isinstance(values, (range, map, itertools.chain)) else values)
    except (TypeError, ValueError):
        problems.append(f"{where}: expected numbers in a regular (k x size) shape, got {values!r:.60}")
        return None
    if arr.dtype.kind == "b" or arr.dtype.kind not in "iuf":
        problems.append(f"{where}: expected real numbers, got dtype {arr.dtype}")
        return None
    arr = arr.astype(float)
    bad = np.flatnonzero(~np.isfinite(arr.ravel()))
    if bad.size:
        problems.append(f"{where}: expected finite numbers, got {arr.ravel()[bad[0]]}")
        return None
    return arr


def _in_range(where: str, rows: np.ndarray, block: Mapping[str, Any], index: int | None,
              problems: list[str]) -> bool:
    """True when every value lies in the parameter's range (layout.json), else one problem."""
    size = block["size"]
    lowers = block.get("lower") or [None] * size
    uppers = block.get("upper") or [None] * size
    elements = [index] if index is not None else list(range(size))
    for col, element in enumerate(elements):
        lo, hi = lowers[element], uppers[element]
        column = rows[:, col]
        bad = np.flatnonzero(((column < lo) if lo is not None else False) | ((column > hi) if hi is not None else False))
        if bad.size:
            label = block["name"] + (f"[{element}]" if size > 1 else "")
            problems.append(f"{where}: {label} must lie in [{'-inf' if lo is None else f'{lo:g}'}, "
                            f"{'inf' if hi is None else f'{hi:g}'}] (layout.json), got {column[bad[0]]:g}"
                            + (f" and {bad.size - 1} more" if bad.size > 1 else ""))
            return False
    return True


def _unknown(name: str, blocks: Mapping[str, Any]) -> str:
    close = difflib.get_close_matches(name, list(blocks), n=2)
    hint = f"; did you mean {' or '.join(close)}?" if close else ""
    return f"unknown parameter {name!r} (this solver has: {', '.join(blocks)}){hint}"


# ---------------------------------------------------------------------- command-line axes


def parse_axis(text: str) -> tuple[str, Any]:
    """``NAME=START:STOP:STEP`` | ``NAME=V1,V2`` | ``NAME=A,B;C,D`` → (key, values); GridError if malformed.

    A range includes STOP when STOP − START is a whole number of steps (to 1e-9 of a step),
    like ``np.arange(start, stop + step/2, step)``; the step must be non-zero and point from
    START towards STOP.
    """
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key or not spec:
        raise GridError(f"--param {text!r}: expected NAME=START:STOP:STEP or NAME=V1,V2,... "
                        "(e.g. distance=1:5:0.5)")
    if ":" in spec:
        return key, _range(key, spec)
    try:
        rows = [[float(v) for v in row.split(",")] for row in spec.split(";")]
    except ValueError:
        raise GridError(f"--param {text!r}: values must be numbers separated by ',' "
                        "(rows of a vector parameter by ';')") from None
    if ";" in spec:
        return key, rows
    return key, rows[0]


def _range(key: str, spec: str) -> np.ndarray:
    parts = spec.split(":")
    try:
        start, stop, step = (float(p) for p in parts) if len(parts) == 3 else (None, None, None)
    except ValueError:
        start = None
    if start is None or stop is None or step is None:
        raise GridError(f"--param {key}={spec}: expected START:STOP:STEP with three numbers, e.g. 1:5:0.5")
    if not all(math.isfinite(v) for v in (start, stop, step)):
        raise GridError(f"--param {key}={spec}: START, STOP and STEP must be finite")
    if step == 0 or (stop - start) * step < 0:
        raise GridError(f"--param {key}={spec}: the step must be non-zero and go from {start:g} "
                        f"towards {stop:g}; this range is empty")
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > MAX_POINTS:
        raise GridError(f"--param {key}={spec}: {count} values; at most {MAX_POINTS}")
    return start + step * np.arange(count)


def seeds_list(seeds: int | Sequence[int] | None) -> list[int | None]:
    """Seeds of the starts: None → one straight-line start ([None]); an int n → 0..n−1; else the
    integers given (each one random start, ``Solver.random_guess(seed)``)."""
    if seeds is None:
        return [None]
    if isinstance(seeds, (bool, np.bool_)):
        raise GridError(f"seeds: expected a count or a sequence of integers, got {seeds!r}")
    if isinstance(seeds, (int, np.integer)):
        if seeds < 1:
            raise GridError(f"seeds: expected at least 1 seed, got {seeds}")
        if seeds > MAX_POINTS:
            raise GridError(f"seeds: {seeds} starts per point; at most {MAX_POINTS} solves in all")
        return list(range(int(seeds)))
    out: list[int | None] = []
    for s in seeds:
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)) or s < 0:
            raise GridError(f"seeds: expected non-negative integers, got {s!r}")
        out.append(int(s))
    if not out:
        raise GridError("seeds: empty; give at least one seed, or None for the straight-line start")
    if len(set(out)) != len(out):
        raise GridError(f"seeds: each seed once, got {out}")
    return out


def check_task_count(grid: Grid, seeds: Sequence[int | None]) -> None:
    """A sweep is points × seeds solves: at most MAX_POINTS of them (GridError otherwise)."""
    tasks = grid.size * len(seeds)
    if tasks > MAX_POINTS:
        raise GridError(f"seeds: {grid.size} points × {len(seeds)} starts = {tasks} solves; at most "
                        f"{MAX_POINTS}: sweep fewer points or seeds")
