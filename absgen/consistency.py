"""How physical a solution is: residuals a user should look at before trusting a trajectory.

Works on any ``Result`` (numpy only): it reads the per-node contact variables and the contact
constraint rows back from the solution, so it checks what the solver actually returned.
Contact rows per contact and node, in order (see ``absgen.collocation.contact_kernel``):
height − ground, μ f_n − f₊ − f₋, γ + ẋ, γ − ẋ, friction product − π_f, slip product − π_s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

CONTACT_ROWS = 6


def consistency(res: Any, tol: float = 1e-6) -> dict[str, float]:
    """Residuals of ``res`` (forces in newtons, heights in metres).

    max_dynamics_residual: largest |M q̈ + C q̇ + G − B u − J_Lᵀ λ| row over all nodes.
    max_joint_constraint_residual: largest |φ(q)| (0 in 2D: there are no joint constraints).
    For models with contacts, also: min_height, min_friction_margin, the largest of each
    complementarity product (force × next height, friction margin × slip, friction × slip
    velocity), the penalty sum Σ π and its weighted value P, and max_force_off_ground, the
    largest normal force at a node whose contact point is higher than ``tol`` above the ground.
    """
    report = {
        "max_dynamics_residual": float(np.max(np.abs(res.constraint("dynamics")))),
        "max_joint_constraint_residual": 0.0,
        "max_constraint_violation": float(res.constr_viol),
    }
    if res.layout.get("contacts"):
        report.update(_contact_consistency(res, tol))
    return report


def _contact_consistency(res: Any, tol: float) -> dict[str, float]:
    n = len(res.layout["contacts"])
    rows = res.constraint("contact").reshape(res.layout["N"], n, CONTACT_ROWS)
    height, margin = rows[:, :, 0], rows[:, :, 1]
    scale = res.layout["force_scale"]
    f_n = res["f_n"]
    force_height = res.constraint("contact_complementarity").reshape(-1, n)
    weights = res.param("contact_penalties")
    pens = [res["pen_contact"], res["pen_friction"], res["pen_slip"]]
    off_ground = height > tol
    return {
        "min_height": float(height.min()),
        "min_friction_margin": float(margin.min() * scale),
        "max_force_height_product": float((force_height + res["pen_contact"]).max()),
        "max_friction_slip_product": float((rows[:, :, 4] + res["pen_friction"]).max()),
        "max_friction_velocity_product": float((rows[:, :, 5] + res["pen_slip"]).max()),
        "penalty_sum": float(sum(p.sum() for p in pens)),
        "penalty_weighted": float(sum(w * p.sum() for w, p in zip(weights, pens))),
        "max_force_off_ground": float((f_n * scale)[off_ground].max()) if off_ground.any() else 0.0,
        "max_normal_force": float(f_n.max() * scale),
    }


def format_report(report: dict[str, float]) -> str:
    """The report as aligned lines for a terminal."""
    width = max(len(k) for k in report)
    return "\n".join(f"{k.replace('_', ' '):<{width}}  {v: .3e}" for k, v in report.items())
