"""Warm starts of a spatial model (runtime.options.primal_only_warm_start), on the monoped's drop test.

- After a change of the drop height, the default warm start from the previous Result is the
  start from its x alone (the same iterations and bits as warm_start=False), and it needs fewer
  iterations than the cold start of the changed problem (measured: 31 against 96 at +10 %);
  the primal-dual start is still there when asked for.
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
def test_after_a_parameter_change_the_default_warm_start_is_primal_and_beats_cold(drop: dict[str, Any]) -> None:
    solver, source = drop["solver"], drop["source"]
    assert source.success
    params = _higher(solver, 1.1)
    cold = solver.solve(params=params, options=OPTIONS)
    warm = solver.solve(params=params, guess=source, options=OPTIONS)
    primal = solver.solve(params=params, guess=source, warm_start=False, options=OPTIONS)
    assert warm.success and cold.success
    assert warm.iterations == primal.iterations and np.array_equal(warm.x, primal.x)
    assert warm.iterations < cold.iterations
    dual = solver.solve(params=params, guess=source, warm_start=True, options=OPTIONS)
    assert dual.iterations != warm.iterations  # the multipliers were passed: another path


@pytest.mark.slow
@pytest.mark.solve
def test_with_the_same_parameters_the_multipliers_are_kept(drop: dict[str, Any]) -> None:
    solver, source = drop["solver"], drop["source"]
    again = solver.solve(guess=source, options=OPTIONS)
    dual = solver.solve(guess=source, warm_start=True, options=OPTIONS)
    assert again.iterations == dual.iterations and np.array_equal(again.x, dual.x)
    assert again.success and again.iterations <= 10 < source.iterations
