"""The generated C API beyond solving: progress callback and refusal of invalid numbers.

Two independent callers of the same C functions: a C program (tests/c/check_progress_input.c,
compiled here with -std=c99 -Wall -Wextra -Werror against a generated folder and Ipopt) and
Python through the folder's cffi module, with a Python function as the C callback.
"""

from __future__ import annotations

import importlib.util
import json
import math
import shutil
import subprocess
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

import numpy as np
import pytest

from absgen.build.pipeline import BuildReport

HERE = Path(__file__).resolve().parent
CC = shutil.which("cc") or shutil.which("gcc")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
PREFIX = "pendulum2_absolute"

pytestmark = [pytest.mark.compile, pytest.mark.solve]


def ipopt_dirs(folder: Path) -> tuple[Path, Path]:
    """(include dir, library dir) of the Ipopt the folder's own build_cffi.py links."""
    spec = importlib.util.spec_from_file_location("_capi_build_cffi", folder / "build_cffi.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    include, libdir, _ = script.find_ipopt()
    return include, libdir


def compile_c_program(source: Path, folder: Path, exe: Path, extra: list[str] | None = None) -> Path:
    """Compile ``source`` with the folder's solver and kernels, strict warnings, linked to Ipopt."""
    include, libdir = ipopt_dirs(folder)
    name = folder.name
    kernels = sorted(str(path) for path in folder.glob(f"{name}_kernels*.c"))  # one, or one per large kernel
    cmd = [CC, *STRICT, *(extra or []), "-O1", str(source), str(folder / f"{name}_solver.c"),
           *kernels, f"-I{folder}", f"-I{include}", f"-L{libdir}",
           f"-Wl,-rpath,{libdir}", "-lipopt", "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stderr == "", f"{' '.join(cmd)}\n{proc.stderr}"
    return exe


def extension(folder: Path) -> ModuleType:
    """The folder's compiled cffi module itself (ffi and lib), loaded by file path."""
    path = next(folder.glob(f"_{folder.name}_cffi*.so"))
    spec = importlib.util.spec_from_file_location(f"_{folder.name}_cffi", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def folder(built: Callable[..., BuildReport]) -> Path:
    return built(2, "absolute").path


@pytest.fixture(scope="module")
def ext(folder: Path) -> ModuleType:
    return extension(folder)


@pytest.mark.skipif(CC is None, reason="no C compiler (cc or gcc) on PATH")
def test_c_program_checks_progress_and_invalid_numbers(folder: Path, tmp_path: Path) -> None:
    exe = compile_c_program(HERE / "c" / "check_progress_input.c", folder, tmp_path / "check")
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "OK (0 failed)" in proc.stdout, proc.stdout + proc.stderr


class Handle:
    """A raw C handle of the extension, freed with the object."""

    def __init__(self, ext: ModuleType) -> None:
        self.ffi, self.lib = ext.ffi, ext.lib
        self.s = self.ffi.gc(self.call("create"), getattr(self.lib, f"{PREFIX}_free"))
        self.call("set_option_int", self.s, b"print_level", 0)
        self.call("set_option_str", self.s, b"sb", b"yes")

    def call(self, fn: str, *args: Any) -> Any:
        return getattr(self.lib, f"{PREFIX}_{fn}")(*args)

    def doubles(self, values: np.ndarray) -> Any:
        return self.ffi.from_buffer("double[]", np.ascontiguousarray(values, dtype=float))

    def stats(self) -> Any:
        st = self.ffi.new(f"{PREFIX}_stats *")
        self.call("get_stats", self.s, st)
        return st


def test_python_progress_callback_through_cffi(ext: ModuleType) -> None:
    h = Handle(ext)
    seen: list[tuple[int, float, float, float, float, float]] = []

    def on_iteration(_data: Any, it: Any) -> int:
        seen.append((it.iteration, it.objective, it.inf_pr, it.inf_du, it.mu, it.elapsed))
        return 1

    callback = h.ffi.callback(f"{PREFIX}_progress_fn", on_iteration)
    h.call("set_progress", h.s, callback, h.ffi.NULL)
    assert h.call("solve", h.s, h.ffi.NULL, h.ffi.NULL, h.ffi.NULL) == 0
    st = h.stats()
    assert [i for i, *_ in seen] == list(range(st.iterations + 1))
    assert seen[-1][1] == pytest.approx(st.objective, rel=1e-12)
    elapsed = [e for *_, e in seen]
    assert elapsed == sorted(elapsed) and 0.0 <= elapsed[0] and elapsed[-1] <= st.solve_time
    assert all(math.isfinite(v) for row in seen for v in row[1:]) and all(row[4] > 0 for row in seen)


def test_python_callback_returning_zero_stops(ext: ModuleType) -> None:
    h = Handle(ext)
    seen: list[int] = []

    def stop_at_two(_data: Any, it: Any) -> int:
        seen.append(it.iteration)
        return 0 if it.iteration == 2 else 1

    callback = h.ffi.callback(f"{PREFIX}_progress_fn", stop_at_two)
    h.call("set_progress", h.s, callback, h.ffi.NULL)
    status = h.call("solve", h.s, h.ffi.NULL, h.ffi.NULL, h.ffi.NULL)
    assert status == 5 and h.ffi.string(h.call("status_string", status)) == b"User_Requested_Stop"
    assert seen == [0, 1, 2]


def test_python_user_data_reaches_the_callback(ext: ModuleType) -> None:
    h = Handle(ext)
    box = {"calls": 0}
    handle = h.ffi.new_handle(box)

    def count(data: Any, _it: Any) -> int:
        h.ffi.from_handle(data)["calls"] += 1
        return 1

    callback = h.ffi.callback(f"{PREFIX}_progress_fn", count)
    h.call("set_progress", h.s, callback, handle)
    h.call("solve", h.s, h.ffi.NULL, h.ffi.NULL, h.ffi.NULL)
    assert box["calls"] == h.stats().iterations + 1


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_python_invalid_numbers_refused(ext: ModuleType, bad: float) -> None:
    h = Handle(ext)
    error = getattr(h.lib, f"{PREFIX.upper()}_ERROR_INPUT")
    assert error == -1003
    n_p, n_x, n_g = (getattr(h.lib, f"{PREFIX.upper()}_{k}") for k in ("NP", "NX", "NG"))
    p = np.zeros(n_p)
    h.call("get_params", h.s, h.ffi.from_buffer("double[]", p, require_writable=True))
    bad_p = p.copy()
    bad_p[-1] = bad
    assert h.call("set_params", h.s, h.doubles(bad_p)) == error
    x0 = np.zeros(n_x)
    x0[3] = bad
    assert h.call("solve", h.s, h.doubles(x0), h.ffi.NULL, h.ffi.NULL) == error
    lam_g = np.zeros(n_g)
    lam_g[0] = bad
    assert h.call("solve", h.s, h.ffi.NULL, h.doubles(lam_g), h.ffi.NULL) == error
    lb, ub = np.zeros(n_x), np.zeros(n_x)
    h.call("get_bounds", h.s, h.ffi.from_buffer("double[]", lb, require_writable=True),
           h.ffi.from_buffer("double[]", ub, require_writable=True))
    bad_lb = lb.copy()
    bad_lb[0] = bad if bad != -math.inf else lb[0]  # -inf is a valid lower bound
    expected = 0 if bad == -math.inf else error
    assert h.call("set_bounds", h.s, h.doubles(bad_lb), h.ffi.NULL) == expected


def test_set_params_enforces_layout_ranges(ext: ModuleType, folder: Path) -> None:
    """Every parameter element: its range ends (inclusive) accepted, just outside refused, and a
    refused call leaves the handle's parameters as they were."""
    layout = json.loads((folder / "layout.json").read_text())
    h = Handle(ext)
    error = getattr(h.lib, f"{PREFIX.upper()}_ERROR_INPUT")
    default = np.array([v for b in layout["params"] for v in b["default"]], dtype=float)
    checked = 0
    for block in layout["params"]:
        for i, (lo, hi) in enumerate(zip(block["lower"], block["upper"])):
            k = block["offset"] + i
            for end, outside in ((lo, -1.0), (hi, 1.0)):
                if end is None:
                    continue
                p = default.copy()
                p[k] = end
                assert h.call("set_params", h.s, h.doubles(p)) == 0, (block["name"], i, end)
                p[k] = end + outside * max(abs(end), 1.0) * 1e-9
                assert h.call("set_params", h.s, h.doubles(p)) == error, (block["name"], i, p[k])
                kept = np.zeros(default.size)
                h.call("get_params", h.s, h.ffi.from_buffer("double[]", kept, require_writable=True))
                assert kept[k] == end
                checked += 1
    n_ends = sum(v is not None for b in layout["params"] for v in (*b["lower"], *b["upper"]))
    assert checked == n_ends and checked >= 2 * len(default) - 1  # every weight has at least a lower end
