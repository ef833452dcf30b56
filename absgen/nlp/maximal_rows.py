"""What the transcription adds for maximal coordinates (``absgen.physics.maximal``): the bounds
of the joint-constraint multipliers by row kind, and the roll limits of the joint-space Euler
angles as range rows.

- ``constraint_limits``: a rotational row's T_c (N·m) as in the absolute formulation (the
  caller's per-joint torque limit); a point row's force (N) within
  ``FORCE_WEIGHTS`` model weights plus every contact's largest normal force
  (``collocation.MAX_NORMAL_FORCE`` weights each), so it can always hold and accelerate the whole
  model on any landing; a norm row's multiplier is no force and stays unbounded.
- ``with_roll_ranges``: a quaternion has no singularity, but a ball joint's three ZXY angles (its
  actuated coordinates: B = J_θᵀ of them) and the floating base's angles are still read from the
  bodies' rotations by atan2/asin, singular at roll ±π/2. The relative formulation bounds those
  rolls by the child's ``Body.roll_limit`` (``transcription.roll_limits``); maximal coordinates
  bound the same joint-space angles by range rows, so all formulations solve the same problem.
"""

from __future__ import annotations

from absgen.model.joints import euler_triples
from absgen.model.types import Model
from absgen.nlp import collocation
from absgen.physics import maximal

FORCE_WEIGHTS = 2.0
"""A joint's reaction force is bounded by this many model weights plus the contacts' caps."""


def constraint_limits(model: Model, torque_limits: dict[str, float], nc: int) -> tuple[float, ...]:
    """|T_c| bound of every row of the maximal φ (``maximal.row_kinds`` order): ``torque_limits``
    [joint] for a rotational row, the force cap for a point row, ∞ for a norm row."""
    force = (FORCE_WEIGHTS + collocation.MAX_NORMAL_FORCE * len(model.contacts)) * model.force_scale
    caps = {"norm": float("inf"), "force": force}
    limits = [caps.get(kind, torque_limits.get(name, 0.0)) for name, kind in maximal.row_kinds(model)]
    if len(limits) != nc:
        raise RuntimeError(f"{len(limits)} constraint limits for nc = {nc}")
    return tuple(limits)


def with_roll_ranges(model: Model, ranged: list[tuple[int, tuple[float, float]]]) -> list[tuple[int, tuple[float, float]]]:
    """``ranged`` (joint-space row, (lower, upper)) with ±``Body.roll_limit`` added on the middle
    angle of every ball joint's and the floating base's Euler triple whose row has no range, in
    row order (the relative formulation's ``roll_limits``, as rows on the joint angles)."""
    triples = euler_triples(model.coordinate_names)
    owners = {joint.child: joint.name for joint in model.joints}
    rows = dict(ranged)
    for body in model.bodies:
        owner = owners.get(body.name)
        if body.roll_limit is not None and owner in triples and triples[owner][1] not in rows:
            rows[triples[owner][1]] = (-float(body.roll_limit), float(body.roll_limit))
    return sorted(rows.items())
