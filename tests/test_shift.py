"""Shifted warm starts for receding-horizon use (Solver.shifted, absgen.runtime.shift).

- hand-checkable: node i of the shifted x (and of lam_x) is node i + k of the source, the last k
  nodes repeat the source's last; per-node constraint blocks' multipliers move by k instances,
  single-instance blocks (initial, final) keep theirs;
- refused: k outside [0, intervals), a non-uniform mesh, another problem's result;
- an MPC step (the state k intervals on as the new start) solved from the shifted start
  converges, in fewer iterations than from the straight line, to an optimum at least as good.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import pytest

from absgen.build.pipeline import BuildReport
from absgen.runtime.blocks import held_at_start
from absgen.runtime import load


@pytest.fixture(scope="module")
def swing(built: Callable[..., BuildReport]) -> dict[str, Any]:
    solver = load(built(2, "absolute").path)
    return {"solver": solver, "res": solver.solve()}


def test_shifting_moves_nodes_and_per_node_multipliers_and_holds_the_end(swing: dict[str, Any]) -> None:
    solver, res = swing["solver"], swing["res"]
    lay, k = solver.layout, 3
    start = solver.shifted(res, k)
    N, nz = lay["N"], lay["nz"]
    x, sx = res.x.reshape(N, nz), start.x.reshape(N, nz)
    # the new first node's a and u are held at 0 (backward Euler's start_point), the rest moves
    held = held_at_start(lay)
    assert held and np.all(sx[0, held] == 0.0)
    moved = x[k:].copy()
    moved[0, held] = 0.0
    assert np.array_equal(sx[:N - k], moved) and all(np.array_equal(row, x[-1]) for row in sx[N - k:])
    lx, slx = res.lam_x.reshape(N, nz), start.lam_x.reshape(N, nz)
    assert np.array_equal(slx[:N - k], lx[k:])
    for block in lay["constraints"]:
        span = slice(block["offset"], block["offset"] + block["count"] * block["rows"])
        before = res.lam_g[span].reshape(block["count"], -1)
        after = start.lam_g[span].reshape(block["count"], -1)
        if block["count"] == 1:
            assert np.array_equal(after, before), block["name"]
        else:
            assert np.array_equal(after[:-k], before[k:]) and np.array_equal(after[-1], before[-1]), block["name"]
    assert start.neighbour and np.array_equal(solver.shifted(res, 0).x, res.x)


def test_bad_shifts_are_refused(swing: dict[str, Any], built: Callable[..., BuildReport]) -> None:
    solver, res = swing["solver"], swing["res"]
    intervals = solver.layout["N"] - 1
    for bad in (-1, intervals, 1.5, True, "1"):
        with pytest.raises(ValueError, match="intervals must be an integer"):
            solver.shifted(res, bad)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="expected a Result"):
        solver.shifted(res.x)
    other = load(built(2, "relative").path)
    with pytest.raises(ValueError, match="another problem"):
        other.shifted(res)
    fractions = np.linspace(1.0, 2.0, intervals)
    meshed = solver.with_mesh(fractions=fractions / fractions.sum())
    with pytest.raises(ValueError, match="non-uniform mesh"):
        meshed.shifted(meshed.solve(options={"max_iter": 5}))
    uniform = solver.with_mesh(intervals=intervals + 5)  # a uniform run-time mesh shifts like a build's
    assert uniform.shifted(uniform.solve(options={"max_iter": 5}), 2).neighbour


@pytest.mark.solve
def test_an_mpc_step_from_the_shifted_start_converges_to_the_cold_optimum_sooner(swing: dict[str, Any]) -> None:
    solver, res = swing["solver"], swing["res"]
    k = 5
    params = {"q_init": res.joint_angles[k], "v_init": res.joint_rates[k]}
    cold = solver.solve(params=params)
    warm = solver.solve(params=params, guess=solver.shifted(res, k))
    assert cold.success and warm.success
    assert warm.iterations < cold.iterations
    # the swing-up is not convex: the shifted start finds an optimum at least as good as the cold one
    assert warm.objective <= cold.objective * (1 + 1e-9)
