"""How a solve starts from a previous solution: absgen's warm-start policy, measured on the drop
tests, the pendulum and the planar legged models (docs/benchmarks.md, "Warm starts").

- The solution of this same problem (a Result solved with the same parameters, or a Start
  carried over between formulations) keeps its multipliers, with pushes of 1e-9.
- A neighbour's (a Result solved with other parameters, a shifted Start) keeps them with pushes of
  1e-3 in the plane. In space (options.primal_only_warm_start) a default warm start from a
  neighbour's Result first tries its multipliers (DUAL_OPTIONS: pushes of 1e-6, no monotone mode
  of the barrier) for DUAL_BUDGET iterations (after a 1-10 % change of the drop height they
  converge in 4-16, but after -10 % in relative coordinates), and if that has not converged
  starts again from its x alone, the bound multipliers set from a small barrier parameter
  (options.PRIMAL_WARM_START_OPTIONS); every iteration is counted in the Result.
- Every start keeps the model's barrier strategy (the cold-start options).
- A default warm start from a neighbour that has not converged after as many iterations as that
  neighbour's own solve took starts again from the straight line (the rest of max_iter): the
  pendulum's swing to 1.1π from its swing to π took 1,414 iterations warm, 78 cold.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from .options import NEIGHBOUR_WARM_START_OPTIONS, PRIMAL_WARM_START_OPTIONS, primal_only_warm_start
from .result import Result, is_result, is_start

MAX_ITERATIONS_EXCEEDED = -1
"""Ipopt's status Maximum_Iterations_Exceeded."""
IPOPT_MAX_ITER = 3000
"""Ipopt's default max_iter."""
MIN_BUDGET = 20
"""The fewest iterations a warm start gets before the straight line is tried."""
DUAL_BUDGET = 20
"""The iterations a spatial neighbour's multipliers get before its x alone is tried (dual_first),
MIN_BUDGET: on the monoped's drop test (with DUAL_OPTIONS) they converge in 5-7 after a 1-10 %
change of the drop height in absolute coordinates, and in 4-16 after -1, +1 and +10 % in
relative ones, where -10 % does not converge within 100 (docs/benchmarks.md, "The multipliers'
try: pushes of 1e-6, no monotone mode")."""
DUAL_OPTIONS: dict[str, Any] = {"adaptive_mu_globalization": "never-monotone-mode", **dict.fromkeys(
    ("warm_start_bound_push", "warm_start_slack_bound_push", "warm_start_mult_bound_push"), 1e-6)}
"""Ipopt options, over the layout's warm-start ones, of the multipliers' try (dual_first). From a
neighbour's primal-dual solution with pushes of 1e-9 (the same problem's) the adaptive barrier's
oracle starts from the solution's complementarity (mu about 1e-11), the first step overshoots
where the optimum is degenerate (a step of norm 27 on the relative monoped after +1 %), and the
barrier's globalization falls back to its monotone mode at a fixed mu near 1e-8, where the
relative monoped crawled: 15-212 iterations after a 1-10 % change of the drop height. Pushes of
1e-6 give the pairs whose contact changes room at the first step, and without the monotone mode
(a filter on the KKT error keeps the oracle's mu) the try converges in 4-16 there (not after
-10 %) and in 5-7 in absolute coordinates (5-11 before). The mode matters only for an adaptive
barrier, every spatial model's default (docs/benchmarks.md, "The multipliers' try: pushes of
1e-6, no monotone mode")."""


def same_params(guess: Any, p: np.ndarray) -> bool:
    """Whether ``guess`` is a solution of the problem with exactly the parameter vector ``p``: a
    Result solved with p, or a Start of this same problem (not a ``neighbour`` one)."""
    if is_start(guess):
        return not getattr(guess, "neighbour", False)
    params = np.asarray(getattr(guess, "params", ()), dtype=float)
    return params.shape == p.shape and bool(np.array_equal(params, p))


def keeps_multipliers(layout: Mapping[str, Any], guess: Any, p: np.ndarray, warm_start: bool | None) -> bool:
    """Whether a Result or Start guess passes its multipliers (warm_start None: the policy)."""
    if warm_start is not None:
        return warm_start
    return not primal_only_warm_start(layout, same_params(guess, p))


def start_options(cold: Mapping[str, Any], warm: Mapping[str, Any], guess: Any, p: np.ndarray,
                  multipliers: bool) -> dict[str, Any]:
    """absgen's options for this start: without multipliers ``cold`` (the layout's cold-start
    options: a spatial model's barrier), with PRIMAL_WARM_START_OPTIONS when x is a solution's
    (a Result or Start guess); with them ``warm`` (the layout's warm-start options: the same
    barrier, which a spatial model needs warm as well as cold, the monotone one from mu = 0.1
    lost its way, and WARM_START_OPTIONS), with NEIGHBOUR_WARM_START_OPTIONS' pushes for a
    neighbour's solution."""
    if not multipliers:
        return {**cold, **(PRIMAL_WARM_START_OPTIONS if is_result(guess) or is_start(guess) else {})}
    return {**warm, **({} if same_params(guess, p) else NEIGHBOUR_WARM_START_OPTIONS)}


def dual_first(layout: Mapping[str, Any], warm: Mapping[str, Any], guess: Any, p: np.ndarray,
               warm_start: bool | None, max_iter: int) -> dict[str, Any] | None:
    """absgen's options (``warm``, the layout's warm-start ones: the model's barrier and
    WARM_START_OPTIONS' pushes of 1e-9, and DUAL_OPTIONS; the caller's go over them, and max_iter
    DUAL_BUDGET over those) for a first try with a neighbour's multipliers, before the default start from its x
    alone: for a default warm start (warm_start None) of a spatial model from a Result with other
    parameters that has multipliers, when DUAL_BUDGET leaves room within ``max_iter``; else None."""
    if warm_start is not None or not is_result(guess) or DUAL_BUDGET >= max_iter:
        return None
    if not primal_only_warm_start(layout, same_params(guess, p)) or getattr(guess, "lam_g", None) is None:
        return None
    return {**warm, **DUAL_OPTIONS}


def fallback_budget(guess: Any, p: np.ndarray, warm_start: bool | None, max_iter: int) -> int | None:
    """The iterations a default warm start (warm_start None) from a neighbour's Result may take
    before the solve starts again from the straight line: the neighbour's own iteration count, at
    least MIN_BUDGET, when that leaves room within ``max_iter``; else None (no fallback)."""
    iterations = getattr(guess, "iterations", None)
    if warm_start is not None or is_start(guess) or not isinstance(iterations, int) or same_params(guess, p):
        return None
    budget = max(MIN_BUDGET, iterations)
    return budget if budget < max_iter else None


def max_iter_of(options: Mapping[str, Any]) -> int:
    """The max_iter that ``options`` (absgen's, the task's and the caller's, merged) set."""
    value = options.get("max_iter", IPOPT_MAX_ITER)
    return int(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else IPOPT_MAX_ITER


def combined(warm: Result, cold: Result) -> Result:
    """The solve after a warm start gave up (the straight line, or x alone after a neighbour's
    multipliers), counting both: its solution and status, the iterations, times and evaluations
    of the two."""
    evaluations = {k: warm.evaluations.get(k, 0) + cold.evaluations.get(k, 0) for k in cold.evaluations}
    return dataclasses.replace(cold, iterations=warm.iterations + cold.iterations,
                               solve_time=warm.solve_time + cold.solve_time,
                               eval_time=warm.eval_time + cold.eval_time, evaluations=evaluations)
