"""The relative formulation's inverse dynamics by the recursive Newton–Euler pass
(``absgen.physics.rnea``), against oracles nobody here wrote and against the closed form:

- Pinocchio's ``rnea`` on the seeded random trees of every spatial joint type (random axes,
  orientations, attachment points and full inertia tensors; tests/test_spatial_dynamics.py), at
  20 random states each, to 1e-10 (the URDF robots of example-robot-data are compared with
  Pinocchio's rnea of the same file by tests/test_urdf_pinocchio.py, whose ``inverse`` is this
  pass now that it is the default);
- the closed form (``derive(..., inverse="lagrange")``) on the chapter's spatial monoped and
  quadruped and on the random trees;
- the choice of method (``dynamics.inverse_dynamics_method``), the structural sparsity (no row
  depends on the base's ẋ, ẏ, ż, as in the closed form) and the size: linear in the bodies.
"""

from __future__ import annotations

import functools
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from pinocchio_models import pinocchio_model
from test_spatial_dynamics import TREES, random_tree

from absgen.model import chain_model, load_model
from absgen.physics import dynamics, rnea
from absgen.physics.dynamics import derive

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
STATES = 20
TOLERANCE = 1e-10


def _states(n: int, seed: int, count: int = STATES, floating: bool = False):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.uniform(-1.2, 1.2, n)
        if floating:
            q[4] = rng.uniform(-0.9, 0.9)  # base roll away from the ZXY singularity
        yield q, rng.uniform(-2.0, 2.0, n), rng.uniform(-3.0, 3.0, n)


def _close(actual, expected, what: str) -> None:
    expected = np.asarray(expected, float).ravel()
    scale = max(1.0, float(np.abs(expected).max()))
    error = float(np.abs(np.asarray(actual, float).ravel() - expected).max())
    assert error <= TOLERANCE * scale, f"{what}: max error {error:.3e} (scale {scale:.3g})"


def _function(dyn) -> ca.Function:
    return ca.Function("inverse", [dyn.q, dyn.v, dyn.a], [dyn.inverse])


@functools.cache
def _example(name: str):
    model = load_model(EXAMPLES / name)
    return model, derive(model, "relative", inverse="lagrange"), derive(model, "relative", inverse="newton-euler")


@pytest.mark.parametrize("seed,n_bodies,floating", TREES)
def test_newton_euler_equals_pinocchio_rnea_on_random_trees(seed: int, n_bodies: int, floating: bool) -> None:
    model = random_tree(seed, n_bodies, floating)
    f = _function(derive(model, "relative", inverse="newton-euler"))
    pm, _, index = pinocchio_model(model)
    data = pm.createData()
    for q, v, a in _states(model.n_coordinates, 200 + seed, floating=floating):
        qp, vp, ap = np.zeros(pm.nq), np.zeros(pm.nv), np.zeros(pm.nv)
        qp[index], vp[index], ap[index] = q, v, a
        tau = np.asarray(pin.rnea(pm, data, qp, vp, ap))[index]
        _close(f(q, v, a), tau, f"tree {seed}")


@pytest.mark.parametrize("seed,n_bodies,floating", TREES)
def test_newton_euler_equals_the_closed_form_on_random_trees(seed: int, n_bodies: int, floating: bool) -> None:
    model = random_tree(seed, n_bodies, floating)
    closed = _function(derive(model, "relative", inverse="lagrange"))
    recursive = _function(derive(model, "relative", inverse="newton-euler"))
    for q, v, a in _states(model.n_coordinates, 300 + seed, count=5, floating=floating):
        _close(recursive(q, v, a), closed(q, v, a), f"tree {seed}")


@pytest.mark.parametrize("name", ["monoped3d.yaml", "quadruped3d.yaml"])
def test_newton_euler_equals_the_closed_form_on_the_chapters_models(name: str) -> None:
    model, closed, recursive = _example(name)
    fc, fr = _function(closed), _function(recursive)
    for q, v, a in _states(model.n_coordinates, 7, floating=True):
        _close(fr(q, v, a), fc(q, v, a), name)


@pytest.mark.parametrize("name", ["monoped3d.yaml", "quadruped3d.yaml"])
def test_no_row_depends_on_the_bases_linear_velocity(name: str) -> None:
    """Galilean invariance made structural: the pass zeroes the base's ẋ, ẏ, ż, so the Jacobian's
    pattern in v is the closed form's (where those columns are structurally empty)."""
    _, closed, recursive = _example(name)
    for dyn in (closed, recursive):
        assert ca.jacobian(dyn.inverse, dyn.v[:3]).nnz() == 0
    assert (ca.jacobian(recursive.inverse, recursive.v).nnz()
            <= ca.jacobian(closed.inverse, closed.v).nnz() + 1)  # + the z row's yaw-rate term


def test_the_quadrupeds_inverse_dynamics_is_several_times_smaller() -> None:
    _, closed, recursive = _example("quadruped3d.yaml")
    ops = [_function(d).n_instructions() for d in (closed, recursive)]
    assert ops[1] * 4 < ops[0], ops


def test_its_size_grows_linearly_with_the_bodies() -> None:
    """A spatial chain of n revolute links: the pass adds the same operations per body (the
    closed form's Jacobians add a column per ancestor)."""
    sizes = {}
    for n in (4, 8, 16):
        model = chain_model(n)
        model = _spatial(model)
        sizes[n] = _function(derive(model, "relative", inverse="newton-euler")).n_instructions()
    per_body = [(sizes[8] - sizes[4]) / 4, (sizes[16] - sizes[8]) / 8]
    assert per_body[1] <= 1.05 * per_body[0], sizes


def _spatial(model):
    from test_spatial_dynamics import as_spatial

    return as_spatial(model)


def test_which_method_derive_uses(monkeypatch: pytest.MonkeyPatch) -> None:
    spatial, planar = load_model(EXAMPLES / "monoped3d.yaml"), chain_model(2)
    method = dynamics.inverse_dynamics_method
    monkeypatch.delenv("ABSGEN_INVERSE_DYNAMICS", raising=False)
    assert method(spatial, "relative") == "newton-euler"
    assert method(spatial, "absolute") == "lagrange"
    assert method(planar, "relative") == "lagrange"
    assert method(spatial, "relative", "lagrange") == "lagrange"
    monkeypatch.setenv("ABSGEN_INVERSE_DYNAMICS", "lagrange")
    assert method(spatial, "relative") == "lagrange"
    monkeypatch.setenv("ABSGEN_INVERSE_DYNAMICS", "rnea")
    with pytest.raises(ValueError, match="ABSGEN_INVERSE_DYNAMICS.*'rnea'"):
        method(spatial, "relative")


def test_the_pass_refuses_a_planar_model() -> None:
    model = chain_model(2)
    q = ca.SX.sym("q", 2)
    with pytest.raises(ValueError, match="spatial"):
        rnea.inverse_dynamics(model, q, q, q)


def test_a_slider_on_the_world_equals_pinocchio() -> None:
    """A prismatic root (its translation rate left out of the pass like the base's ẋ, ẏ, ż) along
    a skew axis, under a random tree: Pinocchio's rnea at 20 states."""
    import dataclasses

    tree = random_tree(5, 5, False)
    axis = tuple(np.array([0.6, -0.48, 0.64]))
    root = dataclasses.replace(tree.joints[0], type="prismatic", axes=(axis,))
    model = dataclasses.replace(tree, joints=(root, *tree.joints[1:]))
    f = _function(derive(model, "relative", inverse="newton-euler"))
    pm, _, index = pinocchio_model(model)
    data = pm.createData()
    for q, v, a in _states(model.n_coordinates, 11):
        qp, vp, ap = np.zeros(pm.nq), np.zeros(pm.nv), np.zeros(pm.nv)
        qp[index], vp[index], ap[index] = q, v, a
        _close(f(q, v, a), np.asarray(pin.rnea(pm, data, qp, vp, ap))[index], "slider root")
