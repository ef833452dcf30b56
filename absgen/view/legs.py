"""Which leg each body belongs to, and the colour and line style it is drawn in.

A stick figure of a legged robot is readable only if each leg can be followed from pose to pose:
left legs are drawn warm (red, orange), right legs cool (blue, cyan); front legs solid, hind legs
dashed; the trunk and whatever lies on the body's centre line (a spine, a tail) dark grey. Every
leg gets a legend entry: its place ("front left") and the name part its bodies share ("FL").

Side and end are read from the first pose, so they need no naming convention and work for URDF
robots (Solo-12, ANYmal, Bolt) as for the model files: every body's origin is expressed in the
floating base's frame (its world angles at the first node: yaw, roll, pitch in space, pitch in
the plane), +x forward and +y left. A body is on the left (right) when its origin lies more than
``SIDE_SHARE`` of the pose's size to +y (−y) of the base origin, else on the centre line. The
legs have ends (front and hind) when their bodies' x values fall into two groups split by a gap
of at least ``END_GAP_SHARE`` of the pose's size (a quadruped's shoulders and hips), else they
are one pair (a biped). A robot with at most one leg, or a fixed base, keeps one colour.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

SIDE_SHARE = 0.05
"""|y| of a body origin, as a share of the pose's size, beyond which it is on a side."""
END_GAP_SHARE = 0.2
"""Gap in x between two groups of leg bodies, as a share of the pose's size, that makes them
front and hind legs."""
TRUNK_COLOUR = "0.25"
"""The trunk and the centre line's bodies."""
COLOURS = {("left", "front"): "#d62728", ("left", "hind"): "#ff7f0e", ("left", None): "#d62728",
           ("right", "front"): "#1f77b4", ("right", "hind"): "#17becf", ("right", None): "#1f77b4",
           (None, "front"): "#9467bd", (None, "hind"): "#2ca02c"}
"""Leg colour by (side, end): left warm, right cool."""
DASHES = {"front": "-", "hind": "--", None: "-"}
"""Line style by end: front solid, hind dashed."""


@dataclass(frozen=True)
class BodyStyle:
    """How one body is drawn: colour, line style, and the legend label of its group ("trunk",
    "front left (FL)", …; None for a robot drawn in one colour)."""

    colour: str
    dash: str = "-"
    group: str | None = None
    rank: int = 0
    """Place of the group in the legend: left before right, front before hind (0: the trunk,
    listed last)."""


def base_frame_origins(origins: np.ndarray, base: np.ndarray | None, euler: str = "ZXY") -> np.ndarray:
    """Body origins (nb × d) in the frame of body 0 (the floating base): relative to its origin
    and turned back by its world angles ``base`` (in space in the sequence ``euler``, yaw, roll,
    pitch for ZXY; pitch in the plane; None: not turned). Planar (x, z) points come back as (x, 0, z)."""
    pts = np.asarray(origins, dtype=float)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts[:, 0], np.zeros(len(pts)), pts[:, 1]])
    rel = pts - pts[0]
    if base is None:
        return rel
    from absgen.physics.rotations import rotation_matrix, rotation_y, sequence_named

    angles = np.asarray(base, dtype=float)
    R = np.asarray(rotation_matrix(sequence_named(euler), angles) if angles.size == 3
                   else rotation_y(float(angles[0])), dtype=float)
    return rel @ R  # rows: Rᵀ p


def leg_places(local: np.ndarray, trunk: int | None) -> list[tuple[str | None, str | None] | None]:
    """Per body its (side, end) in the base frame ``local`` (nb × 3), None for the trunk and the
    centre line's bodies; see the module docstring for the rule."""
    nb = len(local)
    if trunk is None or nb < 2:
        return [None] * nb
    size = float(np.linalg.norm(local, axis=1).max()) or 1.0
    side = [None if b == trunk or abs(y) <= SIDE_SHARE * size else ("left" if y > 0 else "right")
            for b, y in enumerate(local[:, 1])]
    legs = [b for b in range(nb) if side[b] is not None]
    ends: dict[int, str | None] = {b: None for b in legs}
    xs = np.sort(local[legs, 0]) if legs else np.array([])
    if len(xs) > 1 and float(np.diff(xs).max()) >= END_GAP_SHARE * size:
        k = int(np.argmax(np.diff(xs)))
        split = 0.5 * (xs[k] + xs[k + 1])
        ends = {b: "front" if local[b, 0] > split else "hind" for b in legs}
    return [None if side[b] is None else (side[b], ends[b]) for b in range(nb)]


def body_styles(names: Sequence[str], local: np.ndarray, trunk: int | None,
                colour: str = "C0") -> tuple[BodyStyle, ...]:
    """Per body its ``BodyStyle``; one colour (``colour``, no groups) unless at least two legs
    are found."""
    places = leg_places(local, trunk)
    legs = sorted({p for p in places if p is not None}, key=_place_order)
    if len(legs) < 2:
        return tuple(BodyStyle(colour) for _ in names)
    labels = {p: _leg_label(p, [n for n, q in zip(names, places) if q == p]) for p in legs}
    return tuple(BodyStyle(TRUNK_COLOUR, "-", "trunk") if p is None else
                 BodyStyle(COLOURS[p], DASHES[p[1]], labels[p], 1 + legs.index(p)) for p in places)


def _place_order(place: tuple[str | None, str | None]) -> tuple[int, int]:
    side, end = place
    return ({"left": 0, None: 1, "right": 2}[side], {"front": 0, None: 1, "hind": 2}[end])


def _leg_label(place: tuple[str | None, str | None], names: Sequence[str]) -> str:
    """"front left (FL)": the place, and the name part every body of the leg shares, if any."""
    side, end = place
    where = " ".join(w for w in (end, side) if w) + ("" if end else " leg")
    common = shared_token(names)
    return f"{where} ({common})" if common else where


def shared_token(names: Sequence[str]) -> str | None:
    """The first part (split at ``_``, ``-``, ``.`` and spaces) of the first name that every
    name has, e.g. ``FL`` of FL_UPPER_LEG, FL_LOWER_LEG; None when there is none (or one name
    only, whose parts say nothing of a leg)."""
    if len(names) < 2:
        return None
    parts = [re.split(r"[_\-. ]+", n) for n in names]
    return next((p for p in parts[0] if p and all(p in q for q in parts[1:])), None)


def motion_styles(result: Any, segments: np.ndarray, trunk: int | None,
                  colour: str = "C0") -> tuple[BodyStyle, ...]:
    """The styles of ``result``'s bodies from its first pose (``segments``: N × nb × 2 × d) and
    its floating base's world angles at the first node (the base's q, the same in both
    formulations)."""
    lay = result.layout
    names = list(lay.get("bodies") or [f"body{b + 1}" for b in range(segments.shape[1])])
    if trunk is None or len(names) != segments.shape[1]:
        return tuple(BodyStyle(colour) for _ in range(segments.shape[1]))
    d = segments.shape[-1]
    q0 = np.asarray(result["q"])[0]
    base = q0[3:6] if d == 3 else q0[2:3]
    axis = {"roll": "X", "pitch": "Y", "yaw": "Z"}  # the base's angles in its sequence's order
    suffixes = [str(n).rpartition(".")[2] for n in (lay.get("coordinates") or [])[3:6]]
    euler = "".join(axis[s] for s in suffixes) if d == 3 and all(s in axis for s in suffixes) and len(
        set(suffixes)) == 3 else "ZXY"
    return body_styles(names, base_frame_origins(segments[0, :, 0], base, euler), trunk, colour)


def legend_handles(styles: Sequence[BodyStyle]) -> list[Any]:
    """One line handle per group of ``styles``: the legs left before right, front before hind,
    then the trunk; none for a robot in one colour. Laid out in ``legend_columns`` columns
    (filled column by column) the left legs form one column and the right legs the next."""
    from matplotlib.lines import Line2D

    seen: dict[str, BodyStyle] = {}
    for s in styles:
        if s.group is not None and s.group not in seen:
            seen[s.group] = s
    ordered = sorted(seen.values(), key=lambda s: s.rank or len(styles) + 1)
    return [Line2D([], [], color=s.colour, ls=s.dash, lw=2.5, label=s.group) for s in ordered]


def legend_columns(handles: Sequence[Any]) -> int:
    """Columns of the legend of ``handles`` (``legend_handles``): one per side, one for the trunk."""
    legs = [h for h in handles if h.get_label() != "trunk"]
    sides = {side for side in ("left", "right") if any(side in h.get_label().split(" (")[0] for h in legs)}
    rows = max(1, -(-len(legs) // max(len(sides), 1)))
    return max(len(sides), 1) + (len(handles) - len(legs)) if rows > 1 else len(handles)
