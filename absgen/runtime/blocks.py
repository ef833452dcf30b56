"""Reading layout.json: where each variable and constraint block lies in x and g, its bounds, and
what makes two layouts the same problem.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from . import mesh as _mesh


def find(blocks: list[dict[str, Any]], name: str, what: str) -> dict[str, Any]:
    for block in blocks:
        if block["name"] == name:
            return block
    allowed = ", ".join(b["name"] for b in blocks)
    raise KeyError(f"no {what} named {name!r} (allowed: {allowed})")


def signature(layout: Mapping[str, Any]) -> tuple[Any, ...]:
    """What must agree for one problem's x, lam_g and lam_x to mean the same in another."""
    return (layout.get("model"), layout.get("formulation"), layout.get("N"), layout.get("n_x"),
            layout.get("n_g"),
            tuple((b["name"], b["size"], tuple(b.get("names", ()))) for b in layout.get("node", ())),
            tuple((c["name"], c["count"], c["rows"]) for c in layout.get("constraints", ())),
            (layout.get("collocation") or {}).get("scheme"),
            None if layout.get("mesh") is None else tuple(layout["mesh"]))


def problem_text(layout: Mapping[str, Any]) -> str:
    mesh = "" if layout.get("mesh") is None else ", a non-uniform mesh"
    return (f"model {layout.get('model')!r}, {layout.get('formulation')} formulation, "
            f"N = {layout.get('N')}, n_x = {layout.get('n_x')}, n_g = {layout.get('n_g')}"
            f"{_scheme_text(layout)}{mesh}")


def _scheme_text(layout: Mapping[str, Any]) -> str:
    """``, radau3 collocation`` for a layout of a scheme other than implicit Euler, else ''."""
    entry = layout.get("collocation")
    return f", {entry['scheme']} collocation" if entry else ""


def constraint_bounds(layout: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(lbg, ubg) of the whole constraint vector from layout.json (null = unbounded)."""
    blocks = layout["constraints"]
    return (np.concatenate([np.tile(bounds_array(c["lower"], -1.0), c["count"]) for c in blocks]),
            np.concatenate([np.tile(bounds_array(c["upper"], 1.0), c["count"]) for c in blocks]))


def violation(x: np.ndarray, g: np.ndarray, x_bounds: tuple[np.ndarray, np.ndarray],
               g_bounds: tuple[np.ndarray, np.ndarray]) -> float:
    """Largest violation of lbx <= x <= ubx and lbg <= g <= ubg (0 when all hold)."""
    (lbx, ubx), (lbg, ubg) = x_bounds, g_bounds
    parts = [np.maximum(lbx - x, x - ubx), np.maximum(lbg - g, g - ubg), np.zeros(1)]
    return float(max(np.max(p) for p in parts if p.size))


def rules_hold(layout: Mapping[str, Any]) -> bool:
    """Every block's placement rule (layout ``rule``, absgen.runtime.mesh) gives its first and count at
    the layout's own interval count; a block without a rule (an older layout) passes."""
    m = _mesh.build_intervals(layout)
    return all(_mesh.placement(block["rule"], m) == (block["first"], block["count"])
               for block in (*layout["constraints"], *layout["costs"]) if block.get("rule") is not None)


def bounds_array(values: list[float | None], sign: float) -> np.ndarray:
    """JSON bounds (null = unbounded) as floats, null → sign·∞."""
    return np.array([sign * math.inf if v is None else v for v in values], dtype=float)


def point_spacing(layout: Mapping[str, Any]) -> np.ndarray | None:
    """Δτ of points 1 … N − 1 (fractions of their interval's step h·s) for a scheme with
    interior points, layout ``collocation``; None where every point is a mesh node (Δτ ≡ 1)."""
    entry = layout.get("collocation")
    if not entry or entry["stride"] == 1:
        return None
    return np.tile(np.diff(entry["tau"]), entry["intervals"])


def has_block(layout: Mapping[str, Any], name: str) -> bool:
    return any(b["name"] == name for b in layout["node"])


def block_slice(layout: Mapping[str, Any], name: str) -> slice:
    block = find(layout["node"], name, "variable block")
    return slice(block["offset"], block["offset"] + block["size"])


def x_place(layout: Mapping[str, Any], i: int) -> str:
    node, j = divmod(i, layout["nz"])
    for b in layout["node"]:
        if b["offset"] <= j < b["offset"] + b["size"]:
            k = j - b["offset"]
            names = b.get("names") or []
            label = f" {names[k]!r}" if k < len(names) else ""
            return f"node {node}, {b['name']}[{k}]{label}"
    return f"node {node}"


def held_at_start(layout: Mapping[str, Any]) -> list[int]:
    """Positions in the node vector of the entries the ``start_point`` block holds at 0 at node 0
    (backward Euler's and Radau's a_0, T_c,0, contact forces, backward Euler's u_0: they enter no
    defect; docs/architecture.md, "The first node"); [] when the layout has none (other schemes,
    layouts of before)."""
    block = next((c for c in layout.get("constraints", ()) if c["name"] == "start_point"), None)
    if block is None:
        return []
    nodes = {b["name"]: b for b in layout["node"]}
    held = []
    for row in block["row_names"]:
        name, _, entry = row.partition(".")
        if name in nodes and entry:
            held.append(nodes[name]["offset"] + list(nodes[name]["names"]).index(entry))
    return held
