"""``Solver.guess_from`` between the spatial formulations: the absolute formulation's constraint
torques T_c, which the relative formulation has no counterpart of, are carried as the
least-squares balance of each point's dynamics rows (seed eq. 3.3), not as zeros.

The oracle is the other formulation's physics. The two formulations' dynamics are derived
independently (joint-space Lagrangian against world angles with explicit constraint torques),
and at a point at rest (the start, v = 0) the carried q, v, a are the exact image of the
relative optimum's (the map's curvature J̇ θ̇, which the carry leaves out, vanishes with the
rates), so there the absolute dynamics rows must balance to round-off, which only the right
constraint torques do; with T_c = 0 they are off by newtons. At the moving points the rows
keep the curvature's residual, which the fill can only reduce. The model: a floating trunk, a
Hooke's hip and a rotary knee, standing on one foot, 6 nodes.
"""

from __future__ import annotations

import numpy as np
import pytest

from absgen.build.pipeline import build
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
  initial: {q: [0, 0, 0.4752818929610317, 0.2, 0, 0, 0.1, 0.3, 0.6], v: rest}
  final: {q: free, v: free}
"""
"""Started at rest, turned 0.2 rad, standing on its foot (hip roll 0.1 and pitch 0.3, knee 0.6,
so the calf's world pitch is −0.3 and the trunk is 0.5 cos 0.3 cos 0.1 m up), so that at the
start the foot pushes and the joints carry load; the base's range keeps the trunk from tipping
over onto roll = −π/2, where its ZXY angles (the absolute formulation's) are singular."""

DYNAMICS_TOL = 1e-6
"""Largest |dynamics row| (N, N m) at the point at rest: the relative optimum's own rows are at
Ipopt's tolerance."""


@pytest.fixture(scope="module")
def solvers(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Solver]:
    out = tmp_path_factory.mktemp("knee3d")
    model = parse_model(LEG)
    return {f: load(build(model, formulation=f, out=out / f).path) for f in ("absolute", "relative")}


def rows(solver: Solver, g: np.ndarray, name: str) -> np.ndarray:
    block = next(c for c in solver.layout["constraints"] if c["name"] == name)
    return g[block["offset"]:block["offset"] + block["count"] * block["rows"]]


@pytest.mark.slow
def test_carried_constraint_torques_balance_the_absolute_dynamics(solvers: dict[str, Solver]) -> None:
    relative, absolute = solvers["relative"], solvers["absolute"]
    source = relative.solve()
    assert source.success, source.summary()
    assert float(np.max(np.abs(rows(relative, source.g, "dynamics")))) <= 1e-7
    assert float(np.max(np.abs(source["v"][0]))) <= 1e-12
    first = next(c for c in absolute.layout["constraints"] if c["name"] == "dynamics")["first"]
    assert first == 1 and float(np.max(np.abs(source["a"][first]))) > 1.0   # backward Euler: node 0 has none
    start = absolute.guess_from(source)
    width = absolute.layout["nq"]
    _, g = absolute.evaluate(start.x)
    filled = rows(absolute, g, "dynamics").reshape(-1, width)
    zeroed = start.x.reshape(absolute.layout["N"], -1).copy()
    tc = next(b for b in absolute.layout["node"] if b["name"] == "Tc")
    zeroed[:, tc["offset"]:tc["offset"] + tc["size"]] = 0.0
    _, g0 = absolute.evaluate(zeroed.ravel())
    unfilled = rows(absolute, g0, "dynamics").reshape(-1, width)
    # node 1 holds the first dynamics rows (node 0's a_0 enters no defect and is held at 0): there
    # the carried torques balance what zero torques miss (measured 5e-6 against 0.026). Later
    # nodes balance only to 0.02 of 0.1: the carried a is the relative a through the joint
    # Jacobian alone, without the J̇ v term that grows with the speed (left out on purpose, to
    # keep the scheme's velocity defects consistent: runtime/carry.py, _mapped_kinematics).
    assert float(np.max(np.abs(filled[0]))) <= 10 * DYNAMICS_TOL < 1e-2 < float(np.max(np.abs(unfilled[0])))
    assert np.all(np.linalg.norm(filled, axis=1) <= np.linalg.norm(unfilled, axis=1) + 1e-12)
    assert "Tc (least squares on the dynamics rows)" in start.carried and "Tc" not in start.reset
    assert float(np.max(np.abs(rows(absolute, g, "joint_constraint")))) <= 1e-12
    assert float(np.max(np.abs(rows(absolute, g, "joint_constraint_rate")))) <= 1e-10
    lbx, ubx = absolute.bounds()         # Ipopt's own iterates sit within 1e-8 of their bounds
    assert np.all(start.x >= lbx - 1e-7) and np.all(start.x <= ubx + 1e-7)
    solved = absolute.solve(guess=start)
    assert solved.success, solved.summary()
