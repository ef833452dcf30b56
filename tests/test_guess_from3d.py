"""``Solver.guess_from`` between the spatial formulations: a relative optimum carried over to the
absolute formulation balances the absolute dynamics rows (seed eq. 3.3) at every point.

The two formulations' dynamics are derived independently (joint-space Lagrangian against world
angles with explicit constraint torques), so this holds only if the carried q, v, a are the
same motion (the map's curvature J̇ θ̇ included in a) and the constraint torques T_c are the
ones that hold the joints together; with T_c = 0 or a without the curvature, the rows are off
by tens of newtons (docs/benchmarks.md, "The sprint"). The model: a floating trunk, a Hooke's
hip and a rotary knee, falling onto one foot, 6 nodes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from absgen.build import build
from absgen.model import parse_model
from absgen.runtime import Solver, load

pytestmark = pytest.mark.compile

LEG = """\
name: knee3d
dimension: 3
formulation: relative
bodies:
  trunk: {mass: 5.0, tip: [0.4, 0, 0], radius: 0.05}
  thigh: {mass: 0.6, length: 0.25, radius: 0.01}
  shank: {mass: 0.4, length: 0.25, radius: 0.01}
joints:
  base: {type: floating, parent: world, child: trunk, range: {roll: [-0.5, 0.5], pitch: [-0.7, 0.7]}}
  hip: {type: hooke, parent: trunk, child: thigh, parent_point: [0.2, 0, 0], torque_limit: 20}
  knee: {parent: thigh, child: shank, axis: [0, -1, 0], torque_limit: 20}
contacts:
  foot: {body: shank}
task:
  nodes: 6
  time_step: 0.05
  initial: {q: [0, 0, 0.6, 0.2, 0.1, 0, 0.1, 0.3, 0.6], v: rest}
  final: {q: free, v: free}
"""
"""Started turned and rolled, hip and knee bent, so that every map is away from its linear part;
the base's range keeps the trunk from tipping over onto roll = −π/2, where its ZXY angles (the
absolute formulation's) are singular (without it the optimum ends there)."""

DYNAMICS_TOL = 1e-6
"""Largest |dynamics row| (N, N m) of the carried start: the relative optimum's own rows are at
Ipopt's tolerance and the curvature's central difference is accurate to about 1e-9."""


@pytest.fixture(scope="module")
def solvers(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Solver]:
    out = tmp_path_factory.mktemp("knee3d")
    model = parse_model(LEG)
    return {f: load(build(model, formulation=f, out=out / f).path) for f in ("absolute", "relative")}


def rows(solver: Solver, g: np.ndarray, name: str) -> np.ndarray:
    block = next(c for c in solver.layout["constraints"] if c["name"] == name)
    return g[block["offset"]:block["offset"] + block["count"] * block["rows"]]


def test_a_carried_relative_optimum_balances_the_absolute_dynamics(solvers: dict[str, Solver]) -> None:
    relative, absolute = solvers["relative"], solvers["absolute"]
    source = relative.solve()
    assert source.success, source.summary()
    assert float(np.max(np.abs(rows(relative, source.g, "dynamics")))) <= 1e-7
    start = absolute.guess_from(source)
    _, g = absolute.evaluate(start.x)
    assert float(np.max(np.abs(rows(absolute, g, "dynamics")))) <= DYNAMICS_TOL
    assert "Tc (least squares on the dynamics rows)" in start.carried and "Tc" not in start.reset
    assert float(np.max(np.abs(rows(absolute, g, "joint_constraint")))) <= 1e-12
    assert float(np.max(np.abs(rows(absolute, g, "joint_constraint_rate")))) <= 1e-10
    lbx, ubx = absolute.bounds()         # Ipopt's own iterates sit within 1e-8 of their bounds
    assert np.all(start.x >= lbx - 1e-7) and np.all(start.x <= ubx + 1e-7)
    solved = absolute.solve(guess=start)
    assert solved.success, solved.summary()
