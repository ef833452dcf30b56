"""Mesh refinement (absgen.nlp.refine, absgen.nlp.refine_mesh, Solver.refine, absgen solve --refine).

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
from typing import Any, ClassVar

import casadi as ca
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import EXAMPLES

from absgen.runtime import mesh
from absgen.nlp import refine_mesh as rm
from absgen.build.pipeline import build
from absgen.cli.main import main
from absgen.physics.dynamics import derive
from absgen.model import load_model
from absgen.nlp.refine import RefineReport, check_settings, refine
from absgen.runtime import load
from absgen.nlp.schemes import SCHEMES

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
    # neighbours: one on either side of each failing interval, clipped at the ends, never twice
    assert rm.split_pieces(scores, neighbours=1).tolist() == [2, 2, 2, 2, 2]
    assert rm.split_pieces(np.array([0.1, 0.1, 5.0, 0.1, 0.1, 0.1]), neighbours=1).tolist() == [1, 2, 2, 2, 1, 1]
    assert rm.split_pieces(np.array([5.0, 0.1, 0.1, 0.1, 0.1, 3.0]), neighbours=2).tolist() == [2, 2, 2, 2, 2, 2]
    # the budget counts the neighbours: the worst (5.0) with its two fits 9, the next would not
    assert rm.split_pieces(np.array([0.1, 0.1, 5.0, 0.1, 3.0, 0.1]), neighbours=1, budget=9).tolist() == [1, 2, 2, 2, 1, 1]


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
    ({"neighbours": -1}, ValueError, "neighbours: expected an integer in 0 … 100, got -1"),
])
def test_hostile_arguments_are_refused_before_any_solve(kwargs: dict[str, Any], error: type, match: str) -> None:
    class NeverSolves:
        layout: ClassVar[dict[str, Any]] = {}

        def with_mesh(self, *args: Any) -> None:
            raise AssertionError("with_mesh called")

        def solve(self, *args: Any, **kw: Any) -> None:
            raise AssertionError("solve called")

    args = {"tol": 1e-3, "energy_tolerance": None, "rounds": 3, "max_intervals": None, "pieces": 2,
            "uniform": False, "neighbours": 0, **kwargs}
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


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("scheme", ["implicit_euler", "hermite_simpson"])
def test_a_result_carried_onto_its_own_mesh_or_a_split_keeps_every_node(pendulum2: dict[str, Any],
                                                                        scheme: str) -> None:
    res = pendulum2[scheme].result
    assert res.success
    lay = res.layout
    m, stride = mesh.build_intervals(lay), mesh.stride_of(lay)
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


def cvodes_stepper(dyn: Any, layout: dict[str, Any]) -> Any:
    """CVODES (tolerance 1e-12) over one mesh interval of the true dynamics M q̈ + h = B u from
    CasADi's own Dynamics (not the compiled terms the audit uses), with u interpolated over the
    interval as the layout's scheme says: implicit Euler the END point's u, constant; a table's
    "lagrange" the textbook Lagrange polynomial through its control points. A function
    (q0, v0, U (points × nu), duration, j) → (q, v) from the interval's point j to point j + 1."""
    entry = layout.get("collocation") or {"tau": [0.0, 1.0], "stride": 1,
                                          "control_interpolation": "zero_order_hold_end", "control_points": [1]}
    tau, stride, points = entry["tau"], entry["stride"], entry["control_points"]
    nq, nu = dyn.nq, dyn.nu
    # MX: 'forward' solves numerically, so it takes numbers or MX
    x, U, duration = ca.MX.sym("x", 2 * nq + 1), ca.MX.sym("U", nu, stride + 1), ca.MX.sym("T")
    s = x[-1]                                            # fraction of the interval
    span = ca.MX.sym("span")                             # the fractions integrated over: tau_{j+1} − tau_j
    if entry["control_interpolation"] == "zero_order_hold_end":
        u = U[:, stride]
    else:
        assert entry["control_interpolation"] == "lagrange"
        u = 0
        for j in points:
            w = 1
            for i in points:
                if i != j:
                    w = w * (s - tau[i]) / (tau[j] - tau[i])
            u = u + w * U[:, j]
    a = dyn.functions()["forward"](x[:nq], x[nq:2 * nq], u)
    F = ca.integrator("F", "cvodes", {"x": x, "p": ca.vertcat(ca.vec(U), duration, span),
                                      "ode": ca.vertcat(span * duration * x[nq:2 * nq], span * duration * a, span)},
                      0.0, 1.0, {"abstol": 1e-12, "reltol": 1e-12})

    def step(q0: np.ndarray, v0: np.ndarray, Uk: np.ndarray, T: float, j: int) -> tuple[np.ndarray, np.ndarray]:
        p = np.concatenate([Uk.ravel(), [T, tau[j + 1] - tau[j]]])  # Uk (points × nu) row-major = vec(nu × points)
        xf = np.array(F(x0=np.concatenate([q0, v0, [tau[j]]]), p=p)["xf"]).ravel()
        return xf[:nq], xf[nq:2 * nq]
    return step


def resimulate(result: Any, dyn: Any) -> tuple[np.ndarray, np.ndarray]:
    """Per point-to-point interval i (the audit's), CVODES's end position (a) restarted from the
    optimised state at point i and (b) chained from the initial state through the whole motion,
    both minus the optimised position at point i + 1: ((N − 1) × nq each)."""
    lay = result.layout
    stride, step = mesh.stride_of(lay), cvodes_stepper(dyn, lay)
    q, v, u, t = result["q"], result["v"], result["u"], result.t
    restart, chained = [], []
    qc, vc = q[0], v[0]
    for i in range(lay["N"] - 1):
        k, j = divmod(i, stride)
        a, b = k * stride, (k + 1) * stride
        Uk, T = u[a:b + 1], t[b] - t[a]
        qr, _ = step(q[i], v[i], Uk, T, j)
        qc, vc = step(qc, vc, Uk, T, j)
        restart.append(qr - q[i + 1])
        chained.append(qc - q[i + 1])
    return np.array(restart), np.array(chained)


@pytest.fixture(scope="module")
def refined(pendulum2: dict[str, Any]) -> dict[str, Any]:
    """Refinement of both N = 40 solves: implicit Euler to 1e-2 (a first-order scheme needs
    hundreds of intervals for the audit's 1e-3), Hermite–Simpson to the audit's own 1e-3."""
    tolerances = {"implicit_euler": 1e-2, "hermite_simpson": 1e-3}
    rounds: dict[str, list[Any]] = {k: [] for k in tolerances}
    return {k: pendulum2[k].solver.refine(pendulum2[k].result, tol, rounds=6, on_round=rounds[k].append)
            for k, tol in tolerances.items()} | {"seen": rounds}


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("scheme, tol", [("implicit_euler", 1e-2), ("hermite_simpson", 1e-3)])
def test_refinement_of_pendulum2_reaches_the_tolerance_in_a_few_rounds(
        pendulum2: dict[str, Any], refined: dict[str, Any], scheme: str, tol: float) -> None:
    start = pendulum2[scheme].result
    report: RefineReport = refined[scheme]
    assert not start.audit(position_tolerance=tol).passed          # the finding at N = 40
    assert report.passed and report.reason == "passed" and report.tol == tol
    assert 2 <= len(report.rounds) <= 7
    assert refined["seen"][scheme] == report.rounds               # on_round saw every round, in order
    assert [r.round for r in report.rounds] == list(range(len(report.rounds)))
    assert report.rounds[0].intervals == 39 and not report.rounds[0].passed
    assert all(b.intervals > a.intervals for a, b in zip(report.rounds, report.rounds[1:]))
    final = report.result
    assert final.success and final.layout["N"] == report.rounds[-1].nodes
    assert report.solver.intervals == report.rounds[-1].intervals
    # same problem: the duration and the boundary states of the N = 40 solve
    assert final.t[-1] == pytest.approx(start.t[-1], rel=1e-12)
    assert np.allclose(final["q"][[0, -1]], start["q"][[0, -1]], atol=1e-8)
    # the final audit, recomputed, passes at the tolerance; the report's numbers are its numbers
    again = final.audit(position_tolerance=tol)
    assert again.passed
    assert report.rounds[-1].position_error == pytest.approx(float(np.max(again.position_error)))
    assert report.rounds[-1].failing == 0 and report.rounds[-1].passed
    text = report.text()
    assert len(text.splitlines()) == len(report.rounds) + 1 and "pos err" in text
    assert "refinement reached" in report.summary() and f"{report.rounds[-1].intervals} intervals" in report.summary()
    assert len(report.table()) == len(report.rounds)


@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("scheme, tol", [("implicit_euler", 1e-2), ("hermite_simpson", 1e-3)])
def test_an_independent_resimulation_confirms_the_refined_motion(
        pendulum2: dict[str, Any], refined: dict[str, Any], scheme: str, tol: float) -> None:
    """CVODES on CasADi's forward dynamics, restarted at every mesh node: every interval of the
    refined motion, the last one (the final state) included, ends within the tolerance of the
    optimised state; at N = 40 it does not. Chained through the whole motion from the initial
    state, the final state's error shrinks by refinement (at least five-fold), but it is NOT
    within the per-interval tolerance: the local errors add up over the intervals and the swing
    ends at the unstable upright, which amplifies them (docs/refinement.md has the numbers)."""
    dyn = derive(pendulum2[scheme].model, "relative")
    start, final = pendulum2[scheme].result, refined[scheme].result
    restart0, chained0 = resimulate(start, dyn)
    restart, chained = resimulate(final, dyn)
    assert np.max(np.abs(restart0)) > 3 * tol
    assert np.max(np.abs(restart)) <= tol
    assert np.max(np.abs(restart[-1])) <= tol                     # the final state, from its interval's start
    # the two re-simulations (audit: Dormand–Prince on the compiled terms) agree interval by interval
    assert np.allclose(restart, final.audit(position_tolerance=tol).joint_position_error, rtol=0, atol=1e-7)
    # measured: implicit Euler 26.4 → 3.46 rad, Hermite–Simpson 1.93 → 0.028 rad
    assert np.max(np.abs(chained[-1])) < 0.2 * np.max(np.abs(chained0[-1]))


@pytest.mark.compile
@pytest.mark.solve
def test_uniform_refinement_doubles_every_interval(pendulum2: dict[str, Any]) -> None:
    """uniform=True: 39 → 78 intervals, a uniform mesh (no "mesh" fractions: the runtime's h bit
    for bit), h halved so the horizon keeps its 1.56 s; one round at most here."""
    p2 = pendulum2["hermite_simpson"]
    report = p2.solver.refine(p2.result, 1e-3, uniform=True, rounds=1)
    assert [r.intervals for r in report.rounds] == [39, 78]
    final = report.result
    assert final.layout.get("mesh") is None and final.param("h")[0] == p2.result.param("h")[0] / 2
    assert final.t[-1] == pytest.approx(p2.result.t[-1], rel=1e-12)
    assert report.reason in ("passed", "rounds")


@pytest.mark.compile
@pytest.mark.solve
def test_the_interval_limit_stops_refinement(pendulum2: dict[str, Any]) -> None:
    p2 = pendulum2["implicit_euler"]
    report = p2.solver.refine(p2.result, 1e-3, max_intervals=40, neighbours=0)
    # 39 intervals, the worst one split: 40; then nothing fits
    assert [r.intervals for r in report.rounds] == [39, 40]
    assert report.reason == "max_intervals" and not report.passed
    assert "not reached: interval limit" in report.summary()


@pytest.mark.compile
@pytest.mark.solve
def test_refine_refuses_another_problems_result_and_bad_arguments(pendulum2: dict[str, Any]) -> None:
    ie, hs = pendulum2["implicit_euler"], pendulum2["hermite_simpson"]
    with pytest.raises(ValueError, match="not to this solver's problem"):
        ie.solver.refine(hs.result, 1e-3)
    with pytest.raises(TypeError, match="result: expected a Result"):
        ie.solver.refine("result.npz", 1e-3)
    with pytest.raises(ValueError, match="tol: expected a finite number > 0, got nan"):
        ie.solver.refine(ie.result, math.nan)
    with pytest.raises(ValueError, match="rounds: expected an integer >= 1, got 0"):
        ie.solver.refine(ie.result, 1e-3, rounds=0)
    limit = ie.solver.layout["max_intervals"]
    with pytest.raises(ValueError, match=f"max_intervals: expected an integer in 1 … {limit}"):
        ie.solver.refine(ie.result, 1e-3, max_intervals=limit + 1)
    with pytest.raises(ValueError, match="params apply only when refine solves first"):
        ie.solver.refine(ie.result, 1e-3, params={"h": 0.04})


# ---------------------------------------------------------------------------------- CLI


@pytest.mark.compile
@pytest.mark.solve
def test_cli_refine_prints_a_round_table(pendulum2: dict[str, Any], tmp_path: Any) -> None:
    folder = pendulum2["implicit_euler"].path
    save = tmp_path / "refined.npz"
    res = CliRunner().invoke(main, ["solve", str(folder), "--refine", "1e-2", "--save", str(save), "--quiet"])
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert "mesh refinement of" in out and "pos err" in out and "intervals" in out
    rows = [line for line in out.splitlines() if ("PASS" in line or "FAIL" in line)]
    assert len(rows) >= 2 and "FAIL" in rows[0] and "PASS" in rows[-1]
    assert "refinement reached (position <= 0.01" in out
    assert "audit of" in res.stderr and "PASS" in res.stderr
    # the saved result is the last round's, at its own mesh
    from absgen.runtime import Result

    saved = Result.load(save)
    assert saved.layout["N"] > 40 and saved.layout.get("mesh") is not None


@pytest.mark.parametrize("value", ["0", "-1e-3", "nan", "inf"])
def test_cli_refine_refuses_a_bad_tolerance_before_building(value: str, tmp_path: Any) -> None:
    res = CliRunner().invoke(main, ["solve", str(EXAMPLES / "pendulum2.yaml"), "--out", str(tmp_path),
                                    "--refine", value])
    assert res.exit_code == 1
    assert "--refine: expected a finite tolerance > 0" in res.output
    assert not any(tmp_path.iterdir())


def test_cli_refine_rounds_must_be_positive(tmp_path: Any) -> None:
    res = CliRunner().invoke(main, ["solve", str(EXAMPLES / "pendulum2.yaml"), "--out", str(tmp_path),
                                    "--refine", "1e-3", "--refine-rounds", "0"])
    assert res.exit_code == 1 and "--refine-rounds" in res.output


@pytest.mark.compile
@pytest.mark.solve
def test_a_result_that_already_passes_is_returned_as_it_is(pendulum2: dict[str, Any]) -> None:
    """Hermite–Simpson at 39 intervals passes 1e-2 (worst 6.1e-3): no round is solved."""
    p2 = pendulum2["hermite_simpson"]
    report = p2.solver.refine(p2.result, 1e-2)
    assert report.passed and len(report.rounds) == 1 and report.result is p2.result
    assert report.solver is p2.solver and "after 0 round(s)" in report.summary()
