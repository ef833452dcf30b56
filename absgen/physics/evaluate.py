"""A model's kinematics as numbers: joint coordinates and rates of q, v, and the world points of
its contacts, for many rows at once (CasADi Functions mapped over the rows, evaluated with numpy).

What ``absgen export`` and ``Result.to_frame(model=...)`` need from the model when they read a
result without its compiled solver: the same expressions the build compiles (``joints_of_q`` is
``Coordinates.joint_angle`` and its directional derivative, as ``absgen.nlp.kernels`` builds it),
so the numbers are the solver's own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from absgen.model.digest import model_sha256
from absgen.model.types import Model
from absgen.physics.coordinates import build_coordinates


@dataclass(frozen=True)
class ModelMaps:
    """The numeric maps of one model and formulation (build with ``model_maps``)."""

    formulation: str
    nq: int
    dimension: int
    _joints: Any
    _points: Any

    def joints(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(joint coordinates, joint rates), each (rows × nj), of q and v (rows × nq)."""
        q, v = np.atleast_2d(q), np.atleast_2d(v)
        if q.shape[0] == 0:
            n = self._joints.size1_out(0)
            return np.zeros((0, n)), np.zeros((0, n))
        angles, rates = self._joints.map(q.shape[0])(q.T, v.T)
        return np.array(angles).T, np.array(rates).T

    def contact_points(self, q: np.ndarray) -> np.ndarray:
        """World points of every contact (rows × contacts × dimension) at q (rows × nq)."""
        q = np.atleast_2d(q)
        contacts = self._points.size1_out(0) // self.dimension
        if q.shape[0] == 0 or contacts == 0:
            return np.zeros((q.shape[0], contacts, self.dimension))
        points = np.array(self._points.map(q.shape[0])(q.T)).T  # rows × (contacts · dimension)
        return points.reshape(q.shape[0], contacts, self.dimension)


def model_maps(model: Model, formulation: str) -> ModelMaps:
    """The joint-space map and the contact points of ``model`` in ``formulation``."""
    coords = build_coordinates(model, formulation)
    q = coords.q
    v = ca.SX.sym("v", coords.nq)
    rows = [0, 1, 2] if model.dimension == 3 else [0, 2]
    joints = ca.Function("joints_of_q", [q, v], [ca.densify(coords.joint_angle),
                                                 ca.densify(ca.jtimes(coords.joint_angle, q, v))])
    feet = [coords.frames[c.body].point(c.point)[rows] for c in model.contacts]
    points = ca.Function("contact_points", [q], [ca.densify(ca.vertcat(*feet)) if feet else ca.DM(0, 1)])
    return ModelMaps(formulation, coords.nq, 3 if model.dimension == 3 else 2, joints, points)


def check_model_of(model: Model, layout: dict[str, Any], what: str) -> None:
    """ValueError unless ``model`` is the robot ``layout`` was built from: its name, coordinates
    and contacts, and its hash (``model_sha256``) where the layout records one."""
    solved = layout.get("model")
    if model.name != solved:
        raise ValueError(f"{what}: is model {model.name!r}, but the result was solved for "
                         f"{solved!r}; give that model's file")
    formulation = layout.get("formulation", "")
    names = list(build_coordinates(model, formulation).names)
    if names != list(layout.get("coordinates") or names):
        raise ValueError(f"{what}: its {formulation} coordinates ({', '.join(names)}) are not the "
                         "result's; give the model file the result was built from")
    contacts = [c.name for c in model.contacts]
    if contacts != list(layout.get("contacts") or []):
        raise ValueError(f"{what}: its contacts ({', '.join(contacts) or 'none'}) are not the "
                         f"result's ({', '.join(layout.get('contacts') or []) or 'none'}); give "
                         "the model file the result was built from")
    recorded = layout.get("model_sha256")
    if recorded is not None and recorded != model_sha256(model):
        raise ValueError(f"{what}: its bodies, joints or contacts differ from the ones the result "
                         f"was solved with (model hash {model_sha256(model)[:12]}…, the result's "
                         f"{str(recorded)[:12]}…); give the model file the result was built from")


def recorded_model(result: Any) -> Model:
    """The model of the file ``result`` records (``Result.model_file``, from ``absgen solve
    MODEL.yaml --save``), read as any model file and checked to be the robot it moved
    (``check_model_of``). ValueError when the result names no model file."""
    from absgen.model import load_model

    path = getattr(result, "model_file", None)
    if path is None:
        raise ValueError("this result names no model file (solved from a folder or from Python): "
                         "pass the Model it was solved for")
    model = load_model(path)
    check_model_of(model, result.layout, f"model file {path}")
    return model
