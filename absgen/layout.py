"""The variable, parameter and constraint layout of a Problem, as plain JSON-ready data.

This dictionary is the one contract between Python and C: codegen renders the templates from it
and writes it to ``layout.json``; the runtime slices results by name from it. Unbounded limits
are written as ``null`` (JSON has no infinity).
"""

from __future__ import annotations

import math
from typing import Any

from absgen import __version__
from absgen.problem import Problem

LAYOUT_FORMAT = 1
"""Version of the layout.json structure; bump when a key changes meaning."""


def _finite_or_none(values: tuple[float, ...] | list[float]) -> list[float | None]:
    return [None if math.isinf(v) else float(v) for v in values]


def layout_of(problem: Problem, kernel_nnz: dict[str, dict[str, int]]) -> dict[str, Any]:
    """The layout of ``problem``; ``kernel_nnz[block]`` gives that block's jac and hess non-zeros."""
    model = problem.model
    dyn = problem.dynamics
    nnz_jac = sum(c.count * kernel_nnz[c.name]["jac"] for c in problem.constraints)
    nnz_hess = sum(c.count * kernel_nnz[c.name]["hess"] for c in (*problem.constraints, *problem.costs))
    return {
        "format": LAYOUT_FORMAT,
        "absgen_version": __version__,
        "name": problem.name,
        "model": model.name,
        "formulation": problem.formulation,
        "N": problem.N,
        "nz": problem.nz,
        "nq": dyn.nq,
        "nu": dyn.nu,
        "nc": dyn.nc,
        "n_x": problem.n_x,
        "n_g": problem.n_g,
        "n_p": problem.n_p,
        "nnz_jac": nnz_jac,
        "nnz_hess": nnz_hess,
        "node": [
            {"name": b.name, "offset": b.offset, "size": b.size, "names": list(b.names)}
            for b in problem.node
        ],
        "params": [
            {"name": b.name, "offset": b.offset, "size": b.size, "default": list(b.default),
             "description": b.description}
            for b in problem.params
        ],
        "constraints": [
            {"name": c.name, "arity": c.arity, "first": c.first, "count": c.count,
             "offset": c.offset, "rows": c.rows, "lower": _finite_or_none(c.lower),
             "upper": _finite_or_none(c.upper), **kernel_nnz[c.name]}
            for c in problem.constraints
        ],
        "costs": [
            {"name": c.name, "arity": c.arity, "first": c.first, "count": c.count,
             **kernel_nnz[c.name]}
            for c in problem.costs
        ],
        "bounds": {"lower": _finite_or_none(problem.lower), "upper": _finite_or_none(problem.upper)},
        "boundary": {
            name: {"q": [v is not None for v in state.q], "v": [v is not None for v in state.v]}
            for name, state in (("initial", model.task.initial), ("final", model.task.final))
        },
        "contacts": [c.name for c in model.contacts],
        "force_scale": model.total_mass * model.gravity,
        "floating_base": model.floating_base is not None,
        "joints": [j.name for j in model.joints],
        "bodies": [b.name for b in model.bodies],
        "coordinates": list(dyn.coords.names),
        "joint_to_q": problem.joint_to_q.tolist(),
    }
