"""Mesh refinement (absgen.refine, absgen.refine_mesh, Solver.refine, absgen solve --refine).

Oracles: hand arithmetic for the split rule and the fractions; polynomials, which a scheme's
interpolation must reproduce exactly (a straight line for a stride of 1, the degree of the
scheme's points otherwise); a result carried onto its own mesh, which must come back bit for
bit; and for the refined pendulum2 an independent re-simulation of the whole motion by CasADi's
CVODES on the Dynamics' own forward dynamics (not the audit's Dormand–Prince on the compiled
terms), chained from the initial state, never restarted at the optimised nodes.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import EXAMPLES

from absgen import refine_mesh as rm
from absgen.build import build
from absgen.cli import main
from absgen.dynamics import derive
from absgen.model import load_model
from absgen.refine import RefineReport, check_settings, refine
from absgen.runtime import load
from absgen.schemes import SCHEMES


# ------------------------------------------------------------------------- the split rule


def hand_audit(scores: list[float]) -> SimpleNamespace:
    """An audit reduced to what the split rule reads: per point-to-point interval scores."""
    return SimpleNamespace(score=lambda: np.array(scores, dtype=float))


def test_split_rule_on_a_hand_made_audit() -> None:
    audit = hand_audit([0.5, 3.0, 1.0, math.inf, 2.0])      # 1.0 passes (the audit's ≤), inf: unresolved
    scores = rm.interval_scores(audit.score(), 1)
    assert rm.split_pieces(scores).tolist() == [1, 2, 1, 2, 2]
    assert rm.split_pieces(scores, pieces=3).tolist() == [1, 3, 1, 3, 3]
    # a budget of 7 intervals: worst first (inf, then 3.0); 2.0 would make 8
    assert rm.split_pieces(scores, budget=7).tolist() == [1, 2, 1, 2, 1]
    assert rm.split_pieces(scores, budget=5).tolist() == [1] * 5
    assert rm.split_pieces(scores, uniform=True).tolist() == [2] * 5
    assert rm.split_pieces(scores, uniform=True, budget=9).tolist() == [1] * 5
    assert rm.split_pieces(np.array([0.2, 1.0])).tolist() == [1, 1]


def test_interval_scores_take_the_worst_sub_interval_of_each_mesh_interval() -> None:
    # Hermite–Simpson: 2 audit intervals per mesh interval; NaN counts as unresolved
    scores = rm.interval_scores(np.array([0.1, 0.4, 2.0, 0.3, 0.2, math.nan]), 2)
    assert scores.tolist() == [0.4, 2.0, math.inf]
    with pytest.raises(ValueError, match="stride 2"):
        rm.interval_scores(np.ones(5), 2)


def test_split_fractions_by_hand() -> None:
    f = rm.split_fractions(np.array([0.5, 0.25, 0.25]), np.array([2, 1, 4]))
    assert f.tolist() == [0.25, 0.25, 0.25, 0.0625, 0.0625, 0.0625, 0.0625]
    assert rm.checked_fractions(f).sum() == 1.0
    assert rm.is_uniform(rm.split_fractions(np.full(3, 1 / 3), np.full(3, 2)))
    assert not rm.is_uniform(f)
    with pytest.raises(ValueError, match="piece count"):
        rm.split_fractions(np.array([0.5, 0.5]), np.array([2, 0]))


def test_point_positions_by_hand() -> None:
    hs = SCHEMES["hermite_simpson"].tau
    assert rm.point_positions(np.array([0.5, 0.5]), hs).tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert rm.point_positions(np.array([0.25, 0.75]), (0.0, 1.0)).tolist() == [0.0, 0.25, 1.0]


@pytest.mark.parametrize("bad, match", [([0.5, 0.6], "sum of 1"), ([1.5, -0.5], "> 0"),
                                        ([0.5, math.nan], "finite"), ([], "non-empty")])
def test_bad_fractions_are_refused(bad: list[float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        rm.checked_fractions(bad)


# -------------------------------------------------------------------------- interpolation


def fake_layout(scheme: str, intervals: int) -> dict[str, Any]:
    """A layout with one state column (q) and one control column (u) per node."""
    s = SCHEMES[scheme]
    lay: dict[str, Any] = {"N": intervals * s.stride + 1, "nz": 2,
                           "node": [{"name": "q", "offset": 0, "size": 1}, {"name": "u", "offset": 1, "size": 1}]}
    if scheme != "implicit_euler":
        lay["collocation"] = {**s.entry(), "intervals": intervals, "mesh_nodes": intervals + 1}
    return lay


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_interpolation_reproduces_the_polynomials_of_the_scheme(scheme: str) -> None:
    """States: a polynomial of degree stride (a line for implicit Euler and trapezoidal) is
    reproduced at every new point; controls: a line (trapezoidal), a polynomial through the
    control points (Hermite–Simpson: degree 2 through all three; Radau: degree 2 through the
    three collocation points, the interval's start ignored, so each old interval gets its own
    polynomial and the first point holds noise), implicit Euler: the old interval's END value."""
    s = SCHEMES[scheme]
    old = np.array([0.2, 0.5, 0.3])
    new = rm.split_fractions(old, np.array([3, 1, 2]))
    theta_old, theta_new = rm.point_positions(old, s.tau), rm.point_positions(new, s.tau)
    starts = rm.interval_starts(old)
    rng = np.random.default_rng(1)
    state = np.polynomial.Polynomial(rng.normal(size=s.stride + 1))
    degree = {"zero_order_hold_end": 0, "linear": 1, "lagrange": len(s.control_points) - 1}[s.control_interpolation]
    controls = [np.polynomial.Polynomial(rng.normal(size=degree + 1)) for _ in old]
    own = 0 in s.control_points or s.control_interpolation == "linear"   # one polynomial for the whole horizon

    def interval_of(theta: float) -> int:
        """The old interval whose points after the start include θ (a point's own interval)."""
        return int(np.clip(np.searchsorted(starts, theta, side="left") - 1, 0, old.size - 1))

    def control(theta: float) -> float:
        return float(controls[0 if own else interval_of(theta)](theta))

    nodes = np.column_stack([state(theta_old), [control(t) for t in theta_old]])
    if s.control_interpolation == "zero_order_hold_end":
        nodes[:, 1] = rng.normal(size=theta_old.size)
    elif not own:
        nodes[0, 1] = rng.normal()          # the first start only: every other is the previous interval's end
    got = rm.interpolate_nodes(nodes, fake_layout(scheme, old.size), old, new)
    assert got.shape == (theta_new.size, 2)
    shared = np.array([np.min(np.abs(theta_old - t)) <= 1e-12 for t in theta_new])
    inner = np.flatnonzero(~shared)
    assert inner.size >= 3
    assert np.allclose(got[inner, 0], state(theta_new[inner]), rtol=0, atol=1e-12)
    if s.control_interpolation == "zero_order_hold_end":
        ends = [(interval_of(theta_new[i]) + 1) * s.stride for i in inner]
        assert np.array_equal(got[inner, 1], nodes[ends, 1])
    else:
        assert np.allclose(got[inner, 1], [control(theta_new[i]) for i in inner], rtol=0, atol=1e-12)
    # the old points come back exactly, every column
    for i in np.flatnonzero(shared):
        assert np.array_equal(got[i], nodes[int(np.argmin(np.abs(theta_old - theta_new[i])))])


def test_interpolation_refuses_a_wrong_number_of_rows() -> None:
    with pytest.raises(ValueError, match="expected 4 rows"):
        rm.interpolate_nodes(np.zeros((5, 2)), fake_layout("implicit_euler", 3), np.full(3, 1 / 3), np.full(2, 0.5))


# ------------------------------------------------------------------------ argument checks


@pytest.mark.parametrize("kwargs, error, match", [
    ({"tol": 0.0}, ValueError, "tol: expected a finite number > 0, got 0.0"),
    ({"tol": -1e-3}, ValueError, "tol: expected a finite number > 0"),
    ({"tol": math.nan}, ValueError, "tol: expected a finite number > 0, got nan"),
    ({"tol": math.inf}, ValueError, "tol: expected a finite number > 0, got inf"),
    ({"tol": "1e-3"}, TypeError, "tol: expected a finite number"),
    ({"tol": True}, TypeError, "tol: expected a finite number"),
    ({"energy_tolerance": math.nan}, ValueError, "energy_tolerance: expected a finite number > 0"),
    ({"rounds": 0}, ValueError, "rounds: expected an integer >= 1, got 0"),
    ({"rounds": 2.5}, TypeError, "rounds: expected an integer"),
    ({"max_intervals": 0}, ValueError, "max_intervals: expected an integer >= 1"),
    ({"pieces": 1}, ValueError, "pieces: expected an integer in 2 … 16, got 1"),
    ({"pieces": 17}, ValueError, "pieces: expected an integer in 2 … 16"),
    ({"uniform": "yes"}, TypeError, "uniform: expected True or False"),
])
def test_hostile_arguments_are_refused_before_any_solve(kwargs: dict[str, Any], error: type, match: str) -> None:
    class NeverSolves:
        layout: dict[str, Any] = {}

        def with_mesh(self, *args: Any) -> None:
            raise AssertionError("with_mesh called")

        def solve(self, *args: Any, **kw: Any) -> None:
            raise AssertionError("solve called")

    args = {"tol": 1e-3, "energy_tolerance": None, "rounds": 3, "max_intervals": None, "pieces": 2,
            "uniform": False, **kwargs}
    with pytest.raises(error, match=match):
        check_settings(**args)
    tol = args.pop("tol")
    with pytest.raises(error, match=match):
        refine(NeverSolves(), None, tol, **args)


def test_max_intervals_above_the_solvers_own_limit_is_refused() -> None:
    with pytest.raises(ValueError, match=r"max_intervals: expected an integer in 1 … 100, got 101"):
        check_settings(1e-3, None, 3, 101, 2, False, ceiling=100)
    assert check_settings(1e-3, None, 3, None, 2, False, ceiling=100).max_intervals == 100


# ------------------------------------------------------------------ results of real solves


@pytest.fixture(scope="module")
def pendulum2(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """pendulum2 (relative) built at N = 40, implicit Euler (the issue's case) and Hermite–Simpson,
    each with its solve from the straight line."""
    out = tmp_path_factory.mktemp("refine")
    model = load_model(EXAMPLES / "pendulum2.yaml")
    made = {}
    for scheme in ("implicit_euler", "hermite_simpson"):
        path = build(model, formulation="relative", out=out, nodes=40, name=f"p2_{scheme}", scheme=scheme).path
        solver = load(path)
        made[scheme] = SimpleNamespace(path=path, solver=solver, result=solver.solve(), model=model)
    return made


@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("scheme", ["implicit_euler", "hermite_simpson"])
def test_a_result_carried_onto_its_own_mesh_or_a_split_keeps_every_node(pendulum2: dict[str, Any],
                                                                        scheme: str) -> None:
    res = pendulum2[scheme].result
    assert res.success
    lay = res.layout
    m, stride = rm.intervals_of(lay), rm.stride_of(lay)
    assert m == 39 and lay["N"] == 39 * stride + 1
    f = rm.fractions_of(lay)
    assert np.array_equal(rm.interpolate_x(res, f), res.x)
    # every interval split in two but the third: old points sit at known new indices
    pieces = np.full(m, 2)
    pieces[2] = 1
    new = rm.split_fractions(f, pieces)
    x = rm.interpolate_x(res, new).reshape(-1, lay["nz"])
    old_nodes = res.x.reshape(lay["N"], lay["nz"])
    starts = np.concatenate([[0], np.cumsum(pieces)]) * stride      # old mesh node k → new point index
    for k in range(m + 1):
        assert np.array_equal(x[starts[k]], old_nodes[k * stride])
    assert x.shape[0] == int(pieces.sum()) * stride + 1
