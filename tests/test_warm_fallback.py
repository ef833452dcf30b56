"""A default warm start that stalls starts again from the straight line (absgen.runtime.warm).

The pendulum's swing to 1.1π warm-started from its swing to π took about 1,400 iterations with
every warm-start setting, against 78 from the straight line (docs/benchmarks.md, "Warm starts").
By default the warm start gets as many iterations as the source's own solve took; then the
straight-line solve runs with the rest of max_iter, and the Result is that solve's, counting
both: its x is the cold solve's bit for bit, its iterations the budget plus the cold ones.
An explicit warm_start, or a max_iter at or below the budget, keeps the warm start alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from absgen.build.pipeline import build
from absgen.model import load_model
from absgen.runtime import load
from absgen.runtime.warm import MIN_BUDGET

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "pendulum4.yaml"


@pytest.mark.solve
def test_a_stalled_warm_start_falls_back_to_the_straight_line(build_root: Path) -> None:
    solver = load(build(load_model(EXAMPLE), formulation="absolute", out=build_root, name="fallback_pendulum4").path)
    source = solver.solve()
    final = np.array(solver.default_params()["q_final"], dtype=float)
    final[0] *= 1.1
    params = {"q_final": final}
    cold = solver.solve(params=params)
    plain = solver.solve(params=params, guess=source, warm_start=True, options={"max_iter": 3000})
    assert cold.success and plain.iterations > 10 * cold.iterations  # the stall itself
    budget = max(MIN_BUDGET, source.iterations)
    default = solver.solve(params=params, guess=source)
    assert default.success and np.array_equal(default.x, cold.x)
    assert default.iterations == budget + cold.iterations
    capped = solver.solve(params=params, guess=source, options={"max_iter": budget})
    assert capped.iterations == budget and not capped.success  # the caller's limit: no second solve
    # both tries are counted: the stalled try (the capped solve, Ipopt is deterministic) and the
    # straight line's, evaluation by evaluation (no wall-clock comparison: times are noise)
    assert default.evaluations == {k: capped.evaluations[k] + cold.evaluations[k] for k in cold.evaluations}
    assert default.solve_time > 0 and default.eval_time > 0
