"""C helpers for C users: the straight-line initial guess and the constraint bounds.

NAME_initial_guess is checked against the Python runtime's Solver.initial_guess (the rule C
users had to re-implement by hand), on a fixed-base chain in both formulations and on the
floating-base hopper (free final entry, forward distance, time scaling), with default and
changed parameters. NAME_get_constraint_bounds is checked against layout.json's blocks.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

import numpy as np
import pytest

from absgen.build.pipeline import BuildReport, build
from absgen.runtime import load

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.compile


def raw_library(solver: Any, folder: Path) -> ModuleType:
    """The cffi extension module behind a loaded Solver (already imported by load())."""
    for module in list(sys.modules.values()):
        file = getattr(module, "__file__", None) or ""
        if file and Path(file).parent == folder.resolve() and Path(file).name.startswith(f"_{folder.name}_cffi"):
            return module
    raise LookupError(f"the cffi module of {folder} is not loaded")


class Raw:
    """A C handle of the folder's module plus typed-array helpers."""

    def __init__(self, folder: Path) -> None:
        self.solver = load(folder)
        ext = raw_library(self.solver, folder)
        self.ffi, self.lib, self.name = ext.ffi, ext.lib, folder.name
        self.s = self.ffi.gc(self.fn("create")(), self.fn("free"))
        self.layout = json.loads((folder / "layout.json").read_text())

    def fn(self, name: str) -> Any:
        return getattr(self.lib, f"{self.name}_{name}")

    def out(self, n: int) -> tuple[np.ndarray, Any]:
        arr = np.full(n, np.nan)
        return arr, self.ffi.from_buffer("double[]", arr, require_writable=True)

    def set_params(self, p: np.ndarray) -> int:
        return self.fn("set_params")(self.s, self.ffi.from_buffer("double[]", np.ascontiguousarray(p, dtype=float)))

    def c_guess(self) -> np.ndarray:
        x, buf = self.out(self.layout["n_x"])
        assert self.fn("initial_guess")(self.s, buf) == 0
        return x


@pytest.fixture(scope="module")
def hop2d(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The floating-base hopper of examples/hop2d.yaml, 8 nodes (relative, its file's default)."""
    return build(REPO / "examples" / "hop2d.yaml", out=tmp_path_factory.mktemp("hop"), nodes=8).path


@pytest.fixture(scope="module", params=["pendulum2_absolute", "pendulum2_relative", "hop2d"])
def folder(request: pytest.FixtureRequest, built: Callable[..., BuildReport]) -> Path:
    if request.param == "hop2d":
        return request.getfixturevalue("hop2d")
    return built(2, request.param.split("_")[1]).path


def changed_params(raw: Raw) -> dict[str, np.ndarray]:
    """Every joint coordinate moved, a longer step, and (hopper) a longer forward distance."""
    defaults = raw.solver.default_params()
    rng = np.random.default_rng(7)
    out = {"h": defaults["h"] * 1.3,
           "q_init": defaults["q_init"] + rng.uniform(-0.3, 0.3, defaults["q_init"].size),
           "q_final": defaults["q_final"] + rng.uniform(-0.3, 0.3, defaults["q_final"].size)}
    if "distance" in defaults:
        out["distance"] = defaults["distance"] + 0.25
    return out


def test_initial_guess_matches_python_with_default_params(folder: Path) -> None:
    raw = Raw(folder)
    expected = raw.solver.initial_guess()
    np.testing.assert_allclose(raw.c_guess(), expected, rtol=0, atol=1e-12)


def test_initial_guess_follows_the_current_params(folder: Path) -> None:
    raw = Raw(folder)
    params = changed_params(raw)
    p = raw.solver.param_vector(params)
    assert raw.set_params(p) == 0
    expected = raw.solver.initial_guess(params)
    assert not np.allclose(expected, raw.solver.initial_guess())  # the change matters
    np.testing.assert_allclose(raw.c_guess(), expected, rtol=0, atol=1e-12)


def test_hopper_guess_uses_distance_free_final_x_and_time_scales(hop2d: Path) -> None:
    """Hand-checkable on the hopper: base x goes from 0 to distance (its final x is free), the
    time scales are one, and every node's rate is the total change over the duration."""
    raw = Raw(hop2d)
    lay = raw.layout
    assert lay["boundary"]["final"]["q"][0] is False
    nodes = raw.c_guess().reshape(lay["N"], lay["nz"])
    q_block = next(b for b in lay["node"] if b["name"] == "q")
    v_block = next(b for b in lay["node"] if b["name"] == "v")
    s_block = next(b for b in lay["node"] if b["name"] == "s")
    distance = raw.solver.default_params()["distance"][0]
    h = raw.solver.default_params()["h"][0]
    base_x = nodes[:, q_block["offset"]]
    np.testing.assert_allclose(base_x, np.linspace(0.0, distance, lay["N"]), atol=1e-15)
    np.testing.assert_allclose(nodes[:, v_block["offset"]], distance / (h * (lay["N"] - 1)), rtol=1e-14)
    assert np.all(nodes[:, s_block["offset"]:s_block["offset"] + s_block["size"]] == 1.0)


def expanded_constraint_bounds(layout: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """lbg and ubg from layout.json: each block's rows repeated count times at its offset."""
    lbg, ubg = np.full(layout["n_g"], np.nan), np.full(layout["n_g"], np.nan)
    for c in layout["constraints"]:
        rows = slice(c["offset"], c["offset"] + c["count"] * c["rows"])
        lbg[rows] = np.tile([-math.inf if v is None else v for v in c["lower"]], c["count"])
        ubg[rows] = np.tile([math.inf if v is None else v for v in c["upper"]], c["count"])
    return lbg, ubg


def test_constraint_bounds_match_layout(folder: Path) -> None:
    raw = Raw(folder)
    lbg, lbg_buf = raw.out(raw.layout["n_g"])
    ubg, ubg_buf = raw.out(raw.layout["n_g"])
    raw.fn("get_constraint_bounds")(raw.s, lbg_buf, ubg_buf)
    expected_l, expected_u = expanded_constraint_bounds(raw.layout)
    assert not np.isnan(expected_l).any()  # the blocks cover every row of g
    np.testing.assert_array_equal(lbg, expected_l)
    np.testing.assert_array_equal(ubg, expected_u)
    only_upper, _ = raw.out(raw.layout["n_g"])
    raw.fn("get_constraint_bounds")(raw.s, raw.ffi.NULL, raw.ffi.from_buffer("double[]", only_upper, require_writable=True))
    np.testing.assert_array_equal(only_upper, expected_u)
