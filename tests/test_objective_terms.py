"""The objective's terms (Result.objective_terms, absgen.runtime.objective).

- the pendulum's only term, the effort, is effort_weight · h · Σ‖u_k‖² computed by hand from the
  solution, and the terms add up to the objective;
- the spatial drop test's objective is negative (about −3.6e−4) although every term is a sum of
  squares, durations or variables bounded below by 0: its penalty term is that negative value,
  shown as 0 with the note that Ipopt's bound relaxation explains it, because every penalty
  variable is within the relaxation (1e-8) of its bound.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from absgen.build.pipeline import BuildReport, build
from absgen.model import load_model
from absgen.runtime import load

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "monoped3d.yaml"


@pytest.mark.solve
def test_the_pendulums_effort_is_the_hand_computed_sum(built: Callable[..., BuildReport]) -> None:
    solver = load(built(2, "absolute").path)
    res = solver.solve()
    terms = res.objective_terms()
    assert [t.name for t in terms] == ["effort"]
    by_hand = res.param("effort_weight")[0] * res.param("h")[0] * np.sum(res["u"] ** 2)
    assert terms[0].value == pytest.approx(by_hand, rel=1e-12) and terms[0].shown == terms[0].value
    assert sum(t.value for t in terms) == pytest.approx(res.objective, rel=1e-12)
    res.solver = None
    with pytest.raises(ValueError, match="no solver"):
        res.objective_terms()


@pytest.mark.slow
@pytest.mark.solve
def test_a_negative_penalty_within_the_bound_relaxation_is_shown_as_zero(build_root: Path) -> None:
    solver = load(build(load_model(EXAMPLE), formulation="absolute", out=build_root, name="terms_monoped3d").path)
    res = solver.solve()
    terms = {t.name: t for t in res.objective_terms()}
    assert sorted(terms) == ["effort", "penalty", "time"]
    assert sum(t.value for t in terms.values()) == pytest.approx(res.objective, rel=1e-9, abs=1e-15)
    assert res.objective < 0 and terms["penalty"].value < 0
    lowest = min(float(np.min(res[b["name"]])) for b in res.layout["node"] if b["name"].startswith("pen_"))
    assert -2e-8 <= lowest < 0
    assert terms["penalty"].shown == 0.0 and "bound relaxation" in terms["penalty"].note
    assert terms["effort"].value == 0.0 and terms["time"].value == 0.0  # their weights are 0 here
