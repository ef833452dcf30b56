"""The real-robot tasks of examples/urdf/ (issue 20 part 4), checked without solving them.

Solving them takes seconds to minutes each (docs/urdf.md, "Real robots solved"), too long for
CI, so what is checked here is what a solve relies on and nobody here computed:

- every model file names its robot's URDF in the installed example-robot-data package by a
  ``package://`` URI, loads, and has the robot's feet as contacts;
- its starting posture is what its comments say, by Pinocchio's forward kinematics of the same
  URDF (``pin.buildModelFromUrdf`` with a free-flyer, joints set by name): a drop test's feet
  level and 0.1 m above the ground, a travel task's four feet on the ground (|z| ≤ 1e-8 m) and
  each under its hip, and its final posture the same standing one (at rest, any x, y and yaw);
- the continuation of examples/urdf/forward.py ends with the task's own parameters.
"""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml
from urdf_robots import FEET, ROBOTS, robot_path

from absgen.model import load_model

pin = pytest.importorskip("pinocchio")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "urdf"
FILES = {
    "solo12_drop": ("solo12", "drop"),
    "solo12_forward": ("solo12", "stand"),
    "anymal_c_drop": ("anymal_c", "drop"),
    "anymal_c_forward": ("anymal_c", "stand"),
    "bolt_drop": ("bolt", "drop"),
}
"""Every model file of examples/urdf/: its robot (tests/urdf_robots.py) and starting posture."""


def test_every_example_is_listed():
    assert sorted(p.stem for p in EXAMPLES.glob("*.yaml")) == sorted(FILES)


@functools.cache
def _pinocchio(robot: str):
    return pin.buildModelFromUrdf(str(robot_path(robot)), pin.JointModelFreeFlyer())


def _feet(robot: str, model, q0: np.ndarray) -> np.ndarray:
    """Pinocchio's world positions (rows) of the robot's feet at absgen's joint coordinates q0."""
    pm = _pinocchio(robot)
    data = pm.createData()
    q = pin.neutral(pm)
    names = model.coordinate_names
    x, y, z, yaw, roll, pitch = q0[:6]
    assert names[:6] == ("base.x", "base.y", "base.z", "base.yaw", "base.roll", "base.pitch")
    rotation = (pin.utils.rotate("z", yaw) @ pin.utils.rotate("x", roll) @ pin.utils.rotate("y", pitch))
    q[:3] = (x, y, z)
    q[3:7] = pin.Quaternion(rotation).coeffs()
    for name, value in zip(names[6:], q0[6:]):
        q[pm.idx_qs[pm.getJointId(name)]] = value
    pin.framesForwardKinematics(pm, data, q)
    return np.array([data.oMf[pm.getFrameId(f)].translation for f in FEET[robot]])


@pytest.mark.parametrize("stem", sorted(FILES))
def test_start_posture_by_pinocchio(stem):
    robot, posture = FILES[stem]
    if robot_path(robot) is None:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    path = EXAMPLES / f"{stem}.yaml"
    assert f"urdf: package://example-robot-data/robots/{ROBOTS[robot]}" in path.read_text()
    model = load_model(path)
    links = [entry["link"] for entry in yaml.safe_load(path.read_text())["contacts"].values()]
    assert sorted(links) == sorted(FEET[robot]) and len(model.contacts) == len(links)
    q0 = np.asarray(model.task.initial.q, dtype=float)
    feet = _feet(robot, model, q0)
    if posture == "drop":
        np.testing.assert_allclose(feet[:, 2], 0.1, atol=1e-6)
    else:
        np.testing.assert_allclose(feet[:, 2], 0.0, atol=1e-8)
        # each foot within 2 cm (in x) of its straight-leg position: under its hip
        straight = _feet(robot, model, np.r_[q0[:6], np.zeros(q0.size - 6)])
        assert np.abs(feet[:, 0] - straight[:, 0]).max() < 0.02
        # it ends standing the same way: the final joints, height and level fixed to the start's
        final = model.task.final.q
        fixed = [i for i, value in enumerate(final) if value is not None]
        assert fixed == [2] + list(range(4, q0.size)) and model.task.final.v == (0.0,) * q0.size
        np.testing.assert_array_equal(np.asarray(final)[fixed], q0[fixed])


def _forward_module():
    spec = importlib.util.spec_from_file_location("forward", EXAMPLES / "forward.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_continuation_ends_with_the_task():
    stages = _forward_module().stages
    plan = stages(0.5, 1000.0, [0.1, 0.3], [1.0, 100.0, 1000.0])
    assert plan == [{"distance": 0.1, "penalty_weight": 1.0}, {"distance": 0.3, "penalty_weight": 1.0},
                    {"distance": 0.5, "penalty_weight": 100.0}, {"distance": 0.5, "penalty_weight": 1000.0}]
    assert stages(0.5, 1000.0, [], [])[-1] == {"distance": 0.5, "penalty_weight": 1000.0}
    assert stages(0.5, 1000.0, [0.5], [1000.0]) == [{"distance": 0.5, "penalty_weight": 1000.0}]


def test_bolt_drop_floors_the_hessian_perturbation():
    """bolt_drop.yaml's task sets the floor on Ipopt's inertia correction that its seeded starts
    need (10 of 10 with it, 0 of 10 without: docs/urdf.md, "Drop tests from ten seeds"); loading
    checks the option against the linked Ipopt's own option table. The other drop tests do not."""
    assert dict(load_model(EXAMPLES / "bolt_drop.yaml").task.ipopt_options) == {"min_hessian_perturbation": 1e-4}
    for stem in ("solo12_drop", "anymal_c_drop"):
        assert "min_hessian_perturbation" not in dict(load_model(EXAMPLES / f"{stem}.yaml").task.ipopt_options)
