"""absgen.runtime.warm's choice of start, without a solve: which guesses try a neighbour's
multipliers first (dual_first), and which options a start from a solution's x alone gets
(start_options). The solves behind the choice are in tests/test_warm_start3d.py (slow) and
docs/benchmarks.md, "Warm starts that try the multipliers first"."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from absgen.runtime.options import PRIMAL_WARM_START_OPTIONS, WARM_START_OPTIONS
from absgen.runtime.warm import DUAL_BUDGET, DUAL_OPTIONS, dual_first, start_options

P = np.array([1.0, 2.0])
SPACE, PLANE = {"dimension": 3}, {"dimension": 2}
COLD, WARM = {"mu_strategy": "adaptive"}, {"mu_strategy": "adaptive", **WARM_START_OPTIONS}


def _result(params: np.ndarray) -> SimpleNamespace:
    """A stand-in Result (runtime.result.is_result reads these attributes)."""
    return SimpleNamespace(x=np.zeros(3), lam_g=np.zeros(2), lam_x=np.zeros(3), layout=SPACE,
                           status_name="Solve_Succeeded", params=params, iterations=50)


def _start(neighbour: bool) -> SimpleNamespace:
    """A stand-in Start (runtime.result.is_start)."""
    return SimpleNamespace(x=np.zeros(3), lam_g=np.zeros(2), lam_x=np.zeros(3), layout=SPACE,
                           carried=(), reset=(), neighbour=neighbour)


def test_only_a_spatial_neighbours_result_tries_its_multipliers_first() -> None:
    neighbour = _result(P + 0.01)
    options = dual_first(SPACE, WARM, neighbour, P, None, 3000)
    assert options == {**WARM, **DUAL_OPTIONS} and options["warm_start_bound_push"] == 1e-6
    assert options["adaptive_mu_globalization"] == "never-monotone-mode"
    assert dual_first(PLANE, WARM, neighbour, P, None, 3000) is None          # planar: multipliers kept anyway
    assert dual_first(SPACE, WARM, _result(P.copy()), P, None, 3000) is None  # same problem: kept anyway
    assert dual_first(SPACE, WARM, neighbour, P, False, 3000) is None         # the caller chose
    assert dual_first(SPACE, WARM, neighbour, P, True, 3000) is None
    assert dual_first(SPACE, WARM, _start(True), P, None, 3000) is None       # a shifted Start: x alone
    assert dual_first(SPACE, WARM, neighbour, P, None, DUAL_BUDGET) is None   # no room left
    assert dual_first(SPACE, WARM, None, P, None, 3000) is None               # the straight line


def test_a_start_from_a_solutions_x_gets_mu_based_multipliers_and_others_the_cold_options() -> None:
    primal = {**COLD, **PRIMAL_WARM_START_OPTIONS}
    assert PRIMAL_WARM_START_OPTIONS == {"bound_mult_init_method": "mu-based", "mu_init": 1e-3}
    assert start_options(COLD, WARM, _result(P + 0.01), P, False) == primal
    assert start_options(COLD, WARM, _start(True), P, False) == primal
    for guess in (None, np.zeros(3), {"q": np.zeros((2, 1))}):
        assert start_options(COLD, WARM, guess, P, False) == COLD
    assert start_options(COLD, WARM, _result(P.copy()), P, True) == WARM
    assert start_options(COLD, WARM, _result(P + 0.01), P, True)["warm_start_bound_push"] == 1e-3
