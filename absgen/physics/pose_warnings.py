"""Warnings before a build: what a valid model file says that it probably does not mean.

``absgen check`` prints them with the file and line (``absgen.model.loader.locate``); none of
them stops a build, since each can be meant. Each is a ``(field path, message)`` pair:

- **a contact point below the ground** at the initial pose (the joint-space ``task.initial.q``,
  free entries 0 as the straight-line start takes them): the first node then breaks the
  contact's height ≥ 0 row, and the start is infeasible before the solver moves;
- **a floating base with gravity and no contact**: nothing can push on the model, so it falls
  ballistically whatever the joints do (a flight phase is the only feasible motion);
- **angles that look like degrees**: a joint-space angle (a rotation coordinate of
  ``task.initial.q`` / ``task.final.q``, a joint's ``range``, a ``final_bounds`` entry on an
  angle) of magnitude above 2π rad (``DEGREES_THRESHOLD``) — angles are radians;
- **a straight-line start near an Euler singularity** (3D): the straight-line guess interpolates
  the joint coordinates from ``task.initial.q`` to ``task.final.q``; where a body's world roll
  (the middle angle of its ``euler`` sequence: roll for the default ZXY, pitch for ZYX) on it
  goes beyond the body's ``roll_limit``, or beyond ``SINGULARITY_COS`` for a body without one,
  the absolute formulation (every body's own world angles, singular where that angle is ±π/2)
  starts at or near a posture where M(q) and the joint-constraint Jacobian lose rank.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import casadi as ca
import numpy as np

from absgen.model.errors import Issue
from absgen.model.types import Model

from . import rotations
from .coordinates import build_coordinates

DEGREES_THRESHOLD = 2 * math.pi
"""An angle of larger magnitude than this (rad) is reported as probably meant in degrees."""

SINGULARITY_COS = 0.1
"""A body without a roll limit is reported when |cos roll| < this on the straight-line start
(roll within 5.7° of ±π/2; the same threshold as ``absgen.analysis.consistency``)."""

GUESS_POINTS = 50
"""Postures sampled along the straight-line start (joint space, end points included)."""


def model_warnings(model: Model) -> list[Issue]:
    """Every warning of ``model`` (see the module docstring), in the order above."""
    return [*_below_ground(model), *_falls_freely(model), *_degrees(model), *_singular_start(model)]


def _posture(model: Model, values: tuple[float | None, ...]) -> np.ndarray:
    """A joint-space posture from boundary values, free (None) entries 0."""
    return np.array([0.0 if v is None else float(v) for v in values])


def _below_ground(model: Model) -> Iterator[Issue]:
    if not model.contacts:
        return
    coords = build_coordinates(model, "relative")
    q = _posture(model, model.task.initial.q)
    ground = model.task.ground_height
    for contact in model.contacts:
        point = ca.Function("point", [coords.q], [coords.frames[contact.body].point(contact.point)])
        height = float(np.asarray(point(q)).ravel()[2]) - ground
        if height < -1e-9:
            yield ("task", "initial", "q"), (
                f"warning: at the initial pose contact {contact.name!r} (on body {contact.body!r}) is "
                f"{-height:.4g} m below the ground (z = {ground:g}): the first node breaks its "
                "height >= 0 row before the solver moves; raise the floating base's z or change the "
                "joint angles")


def _falls_freely(model: Model) -> Iterator[Issue]:
    if model.contacts or model.gravity == 0:
        return
    for joint in model.joints:
        if joint.kind.is_floating:
            yield ("joints", joint.name), (
                f"warning: floating base {joint.name!r} with gravity {model.gravity:g} m/s^2 and no "
                "contacts: nothing can hold the model up, so every motion is a ballistic fall; add "
                "contacts: (feet on the ground) or set gravity: 0")


def _degrees(model: Model) -> Iterator[Issue]:
    names = model.coordinate_names
    angular = set()
    for joint in model.joints:
        first = model.coordinate_slice(joint.name).start
        angular |= {first + i for i, c in enumerate(joint.kind.coordinates) if c.kind == "rotation"}
    for state in ("initial", "final"):
        for i, value in enumerate(getattr(model.task, state).q):
            if i in angular and value is not None and abs(value) > DEGREES_THRESHOLD:
                yield (("task", state, "q", i), _degree_text(f"{names[i]} = {value:g}", value))
    for joint in model.joints:
        first = model.coordinate_slice(joint.name).start
        for i, limits in enumerate(joint.coordinate_ranges):
            if first + i in angular and limits is not None:
                worst = max((abs(v) for v in limits if math.isfinite(v)), default=0.0)
                if worst > DEGREES_THRESHOLD:
                    yield (("joints", joint.name, "range"),
                           _degree_text(f"the range of {names[first + i]}, [{limits[0]:g}, {limits[1]:g}],", worst))
    for name, lo, hi in model.task.final_joint_bounds:
        worst = max((abs(v) for v in (lo, hi) if math.isfinite(v)), default=0.0)
        if names.index(name) in angular and worst > DEGREES_THRESHOLD:
            yield (("task", "final_bounds", "joints", name), _degree_text(f"the final bound on {name}", worst))
    for body, angle, lo, hi in model.task.final_body_bounds:
        worst = max((abs(v) for v in (lo, hi) if math.isfinite(v)), default=0.0)
        if worst > DEGREES_THRESHOLD:
            yield (("task", "final_bounds", "bodies", body, angle),
                   _degree_text(f"the final bound on {body}'s {angle}", worst))


def _degree_text(what: str, value: float) -> str:
    return (f"warning: {what} looks like degrees (|{abs(value):g}| > 2 pi rad); angles are in radians: "
            f"{abs(value):g} deg is {math.radians(abs(value)):.4g} rad")


def _singular_start(model: Model) -> Iterator[Issue]:
    if model.dimension != 3:
        return
    coords = build_coordinates(model, "relative")
    start = _posture(model, model.task.initial.q)
    final = np.where([v is None for v in model.task.final.q], start, _posture(model, model.task.final.q))
    where = ("task", "final", "q") if any(v is not None for v in model.task.final.q) else ("task", "initial", "q")
    line = np.linspace(start, final, GUESS_POINTS)
    for body in model.bodies:
        orientation = coords.frames[body.name].orientation
        angle = orientation.sequence.angle_names[1]  # the middle angle: singular at ±π/2
        middle = ca.Function("middle", [coords.q], [rotations.euler_angles(orientation.sequence, orientation.matrix)[1]])
        rolls = np.asarray(middle.map(GUESS_POINTS)(line.T)).ravel()
        if body.roll_limit is not None and body.roll_limit < math.pi / 2:
            near = np.flatnonzero(np.abs(rolls) > body.roll_limit)
            why = f"beyond its roll_limit {body.roll_limit:g} rad"
        else:
            near = np.flatnonzero(np.abs(np.cos(rolls)) < SINGULARITY_COS)
            why = f"|cos {angle}| < {SINGULARITY_COS:g}"
        if near.size:
            k = int(near[0])
            yield where, (
                "warning: the straight-line start (joint coordinates from task.initial.q to task.final.q) "
                f"turns body {body.name!r} to world {angle} {rolls[k]:+.3f} rad at {k / (GUESS_POINTS - 1):.0%} "
                f"of the way ({why}): near {angle} = +-pi/2, where the absolute formulation's "
                f"{orientation.sequence.name} world angles (the body's euler) are singular; give an end "
                f"posture with less {angle}, give the body an euler sequence singular elsewhere (ZYX is "
                "singular at pitch, XZY at yaw), turn the body's frame (the joint's orientation), or start "
                "from another guess")
