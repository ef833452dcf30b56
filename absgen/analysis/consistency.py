"""How physical a solution is: residuals a user should look at before trusting a trajectory.

Works on any ``Result`` (numpy only, no runtime import): it reads the per-node contact variables
and the constraint rows back from the solution, so it checks what the solver actually returned.
Rows are found by the names layout.json gives them (each constraint block's ``row_names``, see
``absgen.nlp.problem.ConstraintBlock``), e.g. ``foot.height`` or ``foot.cone`` of block ``contact``, never
by position, so the report holds for any friction basis and any number of contacts.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from absgen.model.joints import euler_triples

JOINT_CONSTRAINT_BLOCK = "joint_constraint"
"""The constraint block holding φ(q) = 0 in a formulation with joint constraints (absent when
there are none: every planar formulation)."""

NO_JOINT_CONSTRAINTS = "none: this formulation has no joint constraints"
"""How ``format_report`` prints an absent max_joint_constraint_residual."""


def _block(layout: dict[str, Any], name: str) -> dict[str, Any]:
    for block in layout["constraints"]:
        if block["name"] == name:
            return block
    known = ", ".join(b["name"] for b in layout["constraints"])
    raise KeyError(f"no constraint block {name!r} in this layout (it has: {known})")


def has_block(res: Any, name: str) -> bool:
    """True when ``res``'s layout has a constraint block called ``name``."""
    return any(b["name"] == name for b in res.layout["constraints"])


def block_values(res: Any, name: str) -> np.ndarray:
    """All rows of constraint block ``name`` at ``res``'s solution (count × rows)."""
    block = _block(res.layout, name)
    values = np.asarray(res.g)[block["offset"]:block["offset"] + block["count"] * block["rows"]]
    return values.reshape(block["count"], block["rows"])


def row_index(layout: dict[str, Any], block: str, names: Sequence[str]) -> list[int]:
    """Positions of the rows ``names`` within one instance of constraint block ``block``."""
    entry = _block(layout, block)
    if "row_names" not in entry:
        raise KeyError(f"constraint block {block!r} has no row names (a layout written by an older "
                       "absgen); rebuild the solver")
    where = {n: i for i, n in enumerate(entry["row_names"])}
    missing = [n for n in names if n not in where]
    if missing:
        raise KeyError(f"constraint block {block!r} has no rows {missing} (it has: {entry['row_names']})")
    return [where[n] for n in names]


def rows(res: Any, block: str, names: Sequence[str]) -> np.ndarray:
    """The rows ``names`` of constraint block ``block`` (count × len(names)), by name."""
    return block_values(res, block)[:, row_index(res.layout, block, names)]


def prefixed_rows(res: Any, block: str, name_prefix: str) -> np.ndarray:
    """Every row of ``block`` whose name starts with ``name_prefix`` (count × matches), e.g. all
    rows of one contact (``"foot."``) or all its slip rows (``"foot.slip"``: one per friction
    direction; no other contact row name starts so). A plain string prefix: end it with the
    separator (``"foot."``, not ``"foot"``) unless another contact's name may extend it."""
    names = [n for n in _block(res.layout, block).get("row_names", ()) if n.startswith(name_prefix)]
    return rows(res, block, names)


def contact_rows(res: Any, block: str, kind: str) -> np.ndarray:
    """Row ``<contact>.<kind>`` of ``block`` for every contact, in the layout's contact order
    (count × ncontact): e.g. ``contact_rows(res, "contact", "height")``."""
    return rows(res, block, [f"{c}.{kind}" for c in res.layout["contacts"]])


def consistency(res: Any, tol: float = 1e-6) -> dict[str, float | None]:
    """Residuals of ``res`` (forces in newtons, heights in metres).

    max_dynamics_residual: largest |M q̈ + C q̇ + G − B u − J_Lᵀ λ| row over all nodes.
    max_joint_constraint_residual: largest |φ(q)| over all nodes and rows of the
    JOINT_CONSTRAINT_BLOCK, None when the formulation has no joint constraints (every planar one).
    For models with contacts, also: min_height, min_friction_margin (μ f_n − Σ_k f_k), the
    largest of each complementarity product (force × height, friction margin × slip, friction ×
    slip velocity), the penalty sum Σ π and its weighted value P, and max_force_off_ground, the
    largest normal force at a node whose contact point is higher than ``tol`` above the ground.
    Spatial models, also: min_abs_cos_roll, the smallest |cos θ2| of any Euler triple's
    singular angle θ2 (roll for ZXY) at any node (``euler_rolls``; near 0 means near the singularity, ``singularity_warnings``), and
    rolls_on_bound, how many (node, triple) pairs rest on their roll bound (``rolls_on_bound``,
    ``roll_bound_warnings``; 0: the roll limits shape nothing).
    """
    report: dict[str, float | None] = {
        "max_dynamics_residual": float(np.max(np.abs(block_values(res, "dynamics")))),
        "max_joint_constraint_residual": joint_constraint_residual(res),
        "max_constraint_violation": float(res.constr_viol),
    }
    if res.layout.get("contacts"):
        report.update(_contact_consistency(res, tol))
    rolls = euler_rolls(res.layout)
    if rolls:
        q = res["q"]
        report["min_abs_cos_roll"] = float(np.min(np.abs(np.cos(q[:, list(rolls.values())]))))
        report["rolls_on_bound"] = float(sum(len(nodes) for _, nodes, _ in rolls_on_bound(res)))
    return report


ROLL_BOUND_TOLERANCE = 1e-6
"""A roll counts as resting on its bound when it is within this (rad) of it: Ipopt's iterates stay
inside their bounds up to its bound relaxation (1e-8 relative), far below this."""


def rolls_on_bound(res: Any, tol: float = ROLL_BOUND_TOLERANCE) -> list[tuple[str, np.ndarray, float]]:
    """(owner, nodes, bound) of every Euler triple (``euler_rolls``) whose roll rests on a finite
    variable bound of ``res``'s layout (the model's ``roll_limit``, ``DEFAULT_ROLL_LIMIT`` by
    default, or a floating base's range on roll) at some node, then of every body whose
    final-node ``<body>.sin_roll`` row (relative coordinates) rests on ±sin(roll_limit): the optimum is then the best
    motion *with* that bound, and raising the body's ``roll_limit`` in the model file (or setting
    it to null) may find a better one. [] in the plane and when no roll is bounded."""
    return [(owner, nodes, roll) for owner, _, nodes, roll in _rolls_on_bound(res, tol)]


def _rolls_on_bound(res: Any, tol: float) -> list[tuple[str, str, np.ndarray, float]]:
    """``rolls_on_bound`` with each roll's angle name: (owner, angle, nodes, roll)."""
    q = res["q"]
    lower, upper = res.layout["bounds"]["lower"], res.layout["bounds"]["upper"]
    offset = next(b["offset"] for b in res.layout["node"] if b["name"] == "q")
    found = []
    for owner, i in euler_rolls(res.layout).items():
        lo, hi = lower[offset + i], upper[offset + i]
        at_lo = np.zeros(len(q), bool) if lo is None else q[:, i] <= lo + tol
        at_hi = np.zeros(len(q), bool) if hi is None else q[:, i] >= hi - tol
        nodes = np.flatnonzero(at_lo | at_hi)
        if nodes.size:
            found.append((owner, _angle_name(res.layout, i), nodes, float(q[nodes[0], i])))
    return found + _world_rolls_on_bound(res, tol)


def _world_rolls_on_bound(res: Any, tol: float) -> list[tuple[str, str, np.ndarray, float]]:
    """(body, angle, nodes, roll) of every ``<body>.sin_<angle>`` row of ``final_bounds`` (a body's
    sin θ2 at the last node in relative coordinates, bounded by ±sin(roll_limit):
    ``nlp.transcription.final_roll_bodies``) that rests on its bound, roll = asin of its value;
    [] without those rows or g."""
    block = next((c for c in res.layout.get("constraints", ()) if c["name"] == "final_bounds"), None)
    g = getattr(res, "g", None)
    if block is None or g is None:
        return []
    values = np.asarray(g)[block["offset"]:block["offset"] + block["count"] * block["rows"]].reshape(
        block["count"], block["rows"])
    found = []
    for j, name in enumerate(block["row_names"]):
        body, sep, angle = name.rpartition(".sin_")
        if not sep or block["upper"][j] is None:
            continue
        at = np.flatnonzero(np.abs(values[:, j]) >= abs(float(block["upper"][j])) - tol)
        if at.size:
            roll = float(np.arcsin(np.clip(values[at[0], j], -1.0, 1.0)))
            found.append((body, angle, block["first"] + at, roll))
    return found


def roll_bound_warnings(res: Any, tol: float = ROLL_BOUND_TOLERANCE) -> list[str]:
    """One line per Euler triple whose roll rests on its bound at some node (``rolls_on_bound``)."""
    lines = []
    for owner, angle, nodes, roll in _rolls_on_bound(res, tol):
        lines.append(f"{owner}: {angle} {roll:+.4f} rad rests on its bound at {nodes.size} node(s), first "
                     f"node {int(nodes[0])}: the optimum is limited by it (its body's roll_limit in the "
                     f"model file, default 1.3 rad, keeps it off its Euler sequence's singularity at "
                     f"{angle} ±π/2; raise it or set it to null if the motion needs more {angle}, or give "
                     "the body an euler sequence singular elsewhere)")
    return lines


SINGULARITY_COS = 0.1
"""An Euler triple is reported near its singularity when |cos θ2| < this for its middle angle θ2
(roll for ZXY; within about 5.7° of ±π/2): there the angle-rate map E loses rank (det E = cos roll for ZXY,
``rotations.map_determinant``), yaw and pitch turn about the same axis, and their rates blow up."""


def euler_rolls(layout: dict[str, Any]) -> dict[str, int]:
    """Owner → position in q of the singular angle of every Euler triple of the layout's
    coordinates: every body's world angles in absolute spatial coordinates (``<body>.yaw/.roll/
    .pitch``), a floating base's and a ball joint's own angles in relative ones (``<joint>.yaw/
    ...``). Read by name (``joints.euler_triples``): a triple is an owner with all three of yaw,
    roll and pitch (a Hooke's joint's ``hip.roll, hip.pitch`` is no triple and has no
    singularity), listed in its sequence's order, so its middle entry is the angle whose ±π/2 is
    the singularity: the roll of the default ZXY, the pitch of a ZYX body (its ``euler``). {} in
    the plane."""
    names = layout["coordinates"]
    return {owner: middle for owner, (_, middle, _) in euler_triples(names).items()}


def _angle_name(layout: dict[str, Any], i: int) -> str:
    """The angle's name of coordinate ``i`` (``roll`` of ``trunk.roll``)."""
    return str(layout["coordinates"][i]).rpartition(".")[2]


def singularity_warnings(res: Any, threshold: float = SINGULARITY_COS) -> list[str]:
    """One line per Euler triple of ``res`` (``euler_rolls``) that comes near its
    singularity (|cos θ2| < threshold for its middle angle θ2, roll for ZXY) at some node,
    naming the body (absolute) or joint (relative), the angle, the first such node, the angle
    there and how many nodes are near; [] when none
    is (or in the plane)."""
    q = res["q"]
    lines = []
    for owner, i in euler_rolls(res.layout).items():
        near = np.flatnonzero(np.abs(np.cos(q[:, i])) < threshold)
        if near.size:
            k, angle = int(near[0]), _angle_name(res.layout, i)
            lines.append(f"{owner}: {angle} {q[k, i]:+.4f} rad at node {k} (|cos {angle}| = "
                         f"{abs(np.cos(q[k, i])):.3g} < {threshold:g}; {near.size} node(s) near its Euler "
                         f"singularity {angle} = ±π/2): its other two angles' rates are ill-conditioned "
                         "there; check the motion, reorient the body frame or give the body another "
                         "euler sequence")
    return lines


def joint_constraint_residual(res: Any) -> float | None:
    """max |φ(q)| over the rows of the JOINT_CONSTRAINT_BLOCK, or None when the formulation has
    no joint constraints (nc = 0 and no such block). A layout that counts joint constraints
    (nc > 0) but has no such block cannot be checked, and says so."""
    if not has_block(res, JOINT_CONSTRAINT_BLOCK):
        if res.layout.get("nc", 0):
            raise KeyError(f"the layout has nc = {res.layout['nc']} joint constraints but no "
                           f"{JOINT_CONSTRAINT_BLOCK!r} constraint block to read φ(q) from")
        return None
    values = block_values(res, JOINT_CONSTRAINT_BLOCK)
    return float(np.max(np.abs(values))) if values.size else None


def _contact_consistency(res: Any, tol: float) -> dict[str, float]:
    height = contact_rows(res, "contact", "height")
    margin = contact_rows(res, "contact", "cone")
    scale = res.layout["force_scale"]
    f_n = res["f_n"]
    weights = res.param("contact_penalties")
    pens = [res["pen_contact"], res["pen_friction"], res["pen_slip"]]
    products = {
        "force_height": contact_rows(res, "contact_complementarity", "force_height") + res["pen_contact"],
        "friction_slip": contact_rows(res, "contact", "cone_slip_product") + res["pen_friction"],
        "friction_velocity": contact_rows(res, "contact", "friction_velocity_product") + res["pen_slip"],
    }
    off_ground = height > tol
    return {
        "min_height": float(height.min()),
        "min_friction_margin": float(margin.min() * scale),
        "max_force_height_product": float(products["force_height"].max()),
        "max_friction_slip_product": float(products["friction_slip"].max()),
        "max_friction_velocity_product": float(products["friction_velocity"].max()),
        "penalty_sum": float(sum(p.sum() for p in pens)),
        "penalty_weighted": float(sum(w * p.sum() for w, p in zip(weights, pens))),
        "max_force_off_ground": float((f_n * scale)[off_ground].max()) if off_ground.any() else 0.0,
        "max_normal_force": float(f_n.max() * scale),
    }


ABSENT = {"max_joint_constraint_residual": NO_JOINT_CONSTRAINTS}
"""What ``format_report`` prints for an entry that is None (absent, not zero)."""


def format_report(report: dict[str, float | None]) -> str:
    """The report as aligned lines for a terminal; an absent (None) entry says why it is absent."""
    width = max(len(k) for k in report)
    return "\n".join(
        f"{k.replace('_', ' '):<{width}}  {ABSENT.get(k, 'none') if v is None else f'{v: .3e}'}"
        for k, v in report.items())
