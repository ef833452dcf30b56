"""Warm starts of a spatial model (runtime.options.primal_only_warm_start), on the monoped's drop test.

- After a change of the drop height, the default warm start from the previous Result tries its
  multipliers for DUAL_BUDGET iterations and then starts from its x alone (the same bits as
  warm_start=False, DUAL_BUDGET iterations more). With the drop test's Hessian floor
  (runtime.options.PENALTY_ONLY_OPTIONS) and the try's own options (runtime.warm.DUAL_OPTIONS:
  pushes of 1e-6, no monotone mode) the multipliers converge within the budget after +1 %
  (6 iterations against 74 cold) and after +10 % too (5 against 73), the same bits as the
  primal-dual start with those options; x alone converges as well. In relative coordinates the
  try converges after +1 % as well (10 against 59 cold; 20 + 10 via x alone with pushes of 1e-9
  and the monotone mode).
- With the same parameters the multipliers are kept: the default is the primal-dual start,
  which converges in a few iterations.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from absgen.build.pipeline import build
from absgen.model import load_model
from absgen.runtime import load
from absgen.runtime.warm import DUAL_BUDGET, DUAL_OPTIONS

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "monoped3d.yaml"
OPTIONS = {"max_iter": 1000}


@pytest.fixture(scope="module")
def drop(build_root: Path) -> dict[str, Any]:
    solver = load(build(load_model(EXAMPLE), formulation="absolute", out=build_root, name="warm_monoped3d").path)
    return {"solver": solver, "source": solver.solve(options=OPTIONS)}


def _higher(solver: Any, factor: float) -> dict[str, np.ndarray]:
    q = np.array(solver.default_params()["q_init"], dtype=float)
    q[2] *= factor  # base.z: the drop height
    return {"q_init": q}


@pytest.mark.slow
@pytest.mark.solve
def test_after_a_10_percent_change_the_default_warm_start_beats_cold(drop: dict[str, Any]) -> None:
    solver, source = drop["solver"], drop["source"]
    assert source.success
    params = _higher(solver, 1.1)
    cold = solver.solve(params=params, options=OPTIONS)
    warm = solver.solve(params=params, guess=source, options=OPTIONS)
    primal = solver.solve(params=params, guess=source, warm_start=False, options=OPTIONS)
    assert warm.success and cold.success and primal.success
    # with PENALTY_ONLY_OPTIONS' Hessian floor the multipliers' try converges within its budget
    # even after 10 % (5 iterations against 73 cold; without the floor 10 + 30 via x alone)
    dual = solver.solve(params=params, guess=source, options={**OPTIONS, **DUAL_OPTIONS},
                        warm_start=True)
    assert warm.iterations == dual.iterations < DUAL_BUDGET and np.array_equal(warm.x, dual.x)
    assert warm.iterations <= 0.5 * cold.iterations  # issue 19's target for a 10 % change
    assert primal.iterations <= cold.iterations       # x alone, the chain's next try, pays as well


@pytest.mark.slow
@pytest.mark.solve
def test_after_a_small_change_the_multipliers_converge_within_their_budget(drop: dict[str, Any]) -> None:
    """+1 % drop height: the default warm start is the primal-dual one (the same bits as
    warm_start=True with DUAL_OPTIONS), within DUAL_BUDGET iterations and at most 0.2x the
    cold start's (issue 19's target for a 1 % change)."""
    solver, source = drop["solver"], drop["source"]
    params = _higher(solver, 1.01)
    cold = solver.solve(params=params, options=OPTIONS)
    warm = solver.solve(params=params, guess=source, options=OPTIONS)
    dual = solver.solve(params=params, guess=source, warm_start=True, options={**OPTIONS, **DUAL_OPTIONS})
    assert warm.success and cold.success
    assert warm.iterations == dual.iterations < DUAL_BUDGET and np.array_equal(warm.x, dual.x)
    assert warm.iterations <= 0.2 * cold.iterations


@pytest.mark.slow
@pytest.mark.solve
def test_with_the_same_parameters_the_multipliers_are_kept(drop: dict[str, Any]) -> None:
    solver, source = drop["solver"], drop["source"]
    again = solver.solve(guess=source, options=OPTIONS)
    dual = solver.solve(guess=source, warm_start=True, options=OPTIONS)
    assert again.iterations == dual.iterations and np.array_equal(again.x, dual.x)
    assert again.success and again.iterations <= 10 < source.iterations


@pytest.mark.slow
@pytest.mark.solve
def test_in_relative_coordinates_the_multipliers_pay_after_a_small_change(build_root: Path) -> None:
    """+1 % drop height, relative monoped: the multipliers' try converges within its budget, at
    most 0.2x the cold start's iterations (10 against 59; before DUAL_OPTIONS 10 + 20 via x
    alone, 0.51x)."""
    solver = load(build(load_model(EXAMPLE), formulation="relative", out=build_root,
                        name="warm_monoped3d_relative").path)
    source = solver.solve(options=OPTIONS)
    params = _higher(solver, 1.01)
    cold = solver.solve(params=params, options=OPTIONS)
    warm = solver.solve(params=params, guess=source, options=OPTIONS)
    assert source.success and warm.success and cold.success
    assert warm.iterations < DUAL_BUDGET and warm.iterations <= 0.2 * cold.iterations
