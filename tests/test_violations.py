"""Violated constraint rows, by block, row name and node (absgen.runtime.violations), and the CLI's
report of them after a solve that did not converge.

- a hand-made layout and g: every row outside its bounds and nothing else, worst first, node =
  first + instance · stride, None bounds unbounded, NaN reported, tolerance and limit honoured;
- a swing-up over a horizon far too short for its torque limit (the 2-link pendulum at h = 2 ms):
  Ipopt reports it infeasible, and the worst row named is the one the runtime's own max violation
  (constr_viol, computed over all bounds) measures.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pytest
from click.testing import CliRunner

from absgen.build.pipeline import BuildReport
from absgen.cli.main import main
from absgen.runtime import load
from absgen.runtime.violations import violated_rows

LAYOUT = {"constraints": [
    {"name": "path", "first": 1, "count": 3, "stride": 2, "offset": 0, "rows": 2,
     "row_names": ["a", "b"], "lower": [0.0, None], "upper": [1.0, 5.0]},
    {"name": "final", "first": 9, "count": 1, "offset": 6, "rows": 1, "lower": [2.0], "upper": [2.0]},
]}


def test_every_row_outside_its_bounds_worst_first_with_its_node() -> None:
    g = np.array([0.5, 4.0,      # instance 0 (node 1): inside
                  -0.3, 9.0,     # instance 1 (node 3): a below 0 by 0.3, b above 5 by 4
                  1.0, -1e9,     # instance 2 (node 5): a on its bound, b unbounded below
                  2.5])          # final (node 9): above 2 by 0.5
    found = violated_rows(LAYOUT, g)
    assert [(v.block, v.row, v.instance, v.node) for v in found] == \
        [("path", "b", 1, 3), ("final", "row 0", 0, 9), ("path", "a", 1, 3)]
    assert [v.amount for v in found] == pytest.approx([4.0, 0.5, 0.3])
    assert found[0].describe() == "path b at node 3: 9, above its upper bound 5 by 4"
    assert found[2].describe() == "path a at node 3: -0.3, below its lower bound 0 by 0.3"
    assert [v.row for v in violated_rows(LAYOUT, g, tolerance=0.4)] == ["b", "row 0"]
    assert len(violated_rows(LAYOUT, g, limit=1)) == 1
    assert violated_rows(LAYOUT, np.array([0.5, 4.0, 0.5, 4.0, 0.5, 4.0, 2.0 + 1e-7])) == []


def test_nan_rows_come_first_and_bad_tolerances_are_refused() -> None:
    g = np.array([0.5, 4.0, math.nan, 4.0, 0.5, 4.0, 3.0])
    found = violated_rows(LAYOUT, g)
    assert found[0].describe() == "path a at node 3: NaN" and found[1].block == "final"
    for bad in (-1.0, math.inf, math.nan, "1"):
        with pytest.raises(ValueError, match="tolerance"):
            violated_rows(LAYOUT, g, tolerance=bad)  # type: ignore[arg-type]


@pytest.mark.solve
def test_an_infeasible_solve_names_the_rows_it_leaves_violated(built: Callable[..., BuildReport]) -> None:
    folder = built(2, "absolute").path
    res = load(folder).solve(params={"h": 0.002})
    assert not res.success
    rows = res.violated_rows(limit=None)
    assert rows and rows[0].amount == pytest.approx(res.constr_viol, rel=1e-12)
    block = next(b for b in res.layout["constraints"] if b["name"] == rows[0].block)
    row = block["row_names"].index(rows[0].row)
    assert res.constraint(rows[0].block)[rows[0].instance, row] == rows[0].value
    out = CliRunner().invoke(main, ["solve", str(folder), "--param", "h=0.002", "--no-audit", "-q"],
                             catch_exceptions=False)
    assert out.exit_code == 3
    assert f"still violated at the last iterate, worst first:\n  {rows[0].describe()}" in out.output
