"""The variable, parameter and constraint layout of a Problem, as plain JSON-ready data.

This dictionary is the one contract between Python and C: codegen renders the templates from it
and writes it to ``layout.json``; the runtime slices results by name from it. Unbounded limits
are written as ``null`` (JSON has no infinity). Every constraint block names its rows
(``row_names``, one per row of one instance, set where transcription.py builds the block), so
readers find a row by name, never by position.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

from absgen._version import __version__
from absgen.nlp import collocation
from absgen.model.digest import model_sha256
from absgen.model.ipopt_options import casadi_ipopt_options, iter_kinds
from absgen.nlp.problem import ConstraintBlock, CostBlock, Problem
from absgen.physics.joint_kinematics import constraint_meanings
from absgen.runtime import SPATIAL_OPTIONS, WARM_START_OPTIONS, checked_model_option
from absgen.runtime.options import PENALTY_ONLY_OPTIONS, penalty_only
from absgen.nlp.schemes import DEFAULT_SCHEME

LAYOUT_FORMAT = 2
"""Version of the layout.json structure; bump when a key changes meaning.
2: the constant ``joint_to_q`` matrix gave way to ``nj``, ``joints_are_q`` and the compiled
joint-space maps (``<name>_q_of_joints`` / ``<name>_joints_of_q`` / ``<name>_joint_jacobian``)."""


def _finite_or_none(values: tuple[float, ...] | list[float]) -> list[float | None]:
    return [None if math.isinf(v) else float(v) for v in values]


def kernel_nnz(functions: dict[str, dict[str, ca.Function]]) -> dict[str, dict[str, int]]:
    """Jacobian (or gradient) and Hessian non-zeros of one instance of every block."""
    return {
        name: {"jac": fs["jac"].nnz_out(0), "hess": fs["hess"].nnz_out(0)}
        for name, fs in functions.items()
    }


def distinct_hessian_entries(problem: Problem, functions: dict[str, dict[str, ca.Function]]) -> int:
    """Positions of the Lagrangian Hessian that some block fills. Blocks at the same node
    (dynamics, contact, clearance, ...) share positions, which the triplet count repeats."""
    positions: set[tuple[int, int]] = set()
    for block in (*problem.constraints, *problem.costs):
        sp = functions[block.name]["hess"].sparsity_out(0)
        rows, cols = sp.get_triplet()
        for i in range(block.count):
            base = (block.first + i * block.stride) * problem.nz
            positions.update(zip((base + r for r in rows), (base + c for c in cols)))
    return len(positions)


def friction_basis_entry(problem: Problem) -> dict[str, Any] | None:
    """The contacts' friction basis (directions, their labels and node blocks), None without contacts."""
    if not problem.model.contacts:
        return None
    basis = collocation.friction_basis(problem.dynamics)
    return {"directions": [list(d) for d in basis.directions], "labels": list(basis.labels),
            "blocks": list(basis.blocks)}


def _joints_are_q(problem: Problem) -> bool:
    """True when the joint coordinates are q itself (a relative formulation; a single-link chain
    in both), so a result maps to joint space without its solver's compiled maps."""
    coords = problem.dynamics.coords
    difference = coords.joint_angle - coords.q if coords.joint_angle.numel() == coords.nq else None
    return difference is not None and all(difference[i].is_zero() for i in range(coords.nq))


def units_entry(problem: Problem) -> dict[str, Any]:
    """``{"coordinate_units": [...], "joint_coordinate_units": [...]}``: "m" for a translation,
    "rad" for an angle, one per entry of q and of the joint coordinates (the joint table's
    kinds; in absolute coordinates the translations keep their joint-coordinate names and every
    other entry of q is a world angle), for readers of a result without its model (absgen export)."""
    model = problem.model
    units = [c.unit for j in model.joints for c in j.kind.coordinates]
    meters = {name for name, unit in zip(model.coordinate_names, units) if unit == "m"}
    return {"coordinate_units": ["m" if n in meters else "rad" for n in problem.dynamics.coords.names],
            "joint_coordinate_units": units}


def layout_of(problem: Problem, functions: dict[str, dict[str, ca.Function]]) -> dict[str, Any]:
    """The layout of ``problem`` whose blocks generate ``functions`` (codegen.kernel_functions).

    nnz_jac and nnz_hess count the triplets the C driver hands to Ipopt (the array lengths);
    nnz_hess_distinct counts distinct Hessian positions, the number to compare formulations by.
    """
    model = problem.model
    dyn = problem.dynamics
    nnz = kernel_nnz(functions)
    nnz_jac = sum(c.count * nnz[c.name]["jac"] for c in problem.constraints)
    nnz_hess = sum(c.count * nnz[c.name]["hess"] for c in (*problem.constraints, *problem.costs))
    return {
        "format": LAYOUT_FORMAT,
        "absgen_version": __version__,
        "name": problem.name,
        "model": model.name,
        "model_sha256": model_sha256(model),
        **({"inputs": [{"file": f, "sha256": h} for f, h in model.inputs]} if model.inputs else {}),
        "dimension": model.dimension,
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
        "nnz_hess_distinct": distinct_hessian_entries(problem, functions),
        "node": [
            {"name": b.name, "offset": b.offset, "size": b.size, "names": list(b.names)}
            for b in problem.node
        ],
        "params": [
            {"name": b.name, "offset": b.offset, "size": b.size, "default": list(b.default),
             "description": b.description, "lower": list(b.lower), "upper": list(b.upper)}
            for b in problem.params
        ],
        "constraints": [
            {"name": c.name, "arity": c.arity, "first": c.first, "count": c.count,
             "offset": c.offset, "rows": c.rows, "row_names": list(c.row_names),
             "lower": _finite_or_none(c.lower), "upper": _finite_or_none(c.upper), **nnz[c.name],
             **_stride_entry(problem, c.stride), **_mesh_entry(problem, c)}
            for c in problem.constraints
        ],
        "costs": [
            {"name": c.name, "arity": c.arity, "first": c.first, "count": c.count,
             **nnz[c.name], **_stride_entry(problem, c.stride), **_mesh_entry(problem, c)}
            for c in problem.costs
        ],
        "max_intervals": max_intervals(problem, nnz),
        "bounds": {"lower": _finite_or_none(problem.lower), "upper": _finite_or_none(problem.upper)},
        "boundary": {
            name: {"q": [v is not None for v in state.q], "v": [v is not None for v in state.v]}
            for name, state in (("initial", model.task.initial), ("final", model.task.final))
        },
        "contacts": [c.name for c in model.contacts],
        "friction_basis": friction_basis_entry(problem),
        "force_scale": model.force_scale,
        "floating_base": model.floating_base is not None,
        "joints": [j.name for j in model.joints],
        "bodies": [b.name for b in model.bodies],
        "coordinates": list(dyn.coords.names),
        "joint_coordinates": list(model.coordinate_names),
        **units_entry(problem),
        **_constraint_meanings(problem),
        "nj": problem.dynamics.coords.joint_angle.numel(),
        "joints_are_q": _joints_are_q(problem),
        **_guess_entry(problem),
        **collocation_entry(problem),
        **ipopt_entry(problem),
    }


def _constraint_meanings(problem: Problem) -> dict[str, Any]:
    """``{"constraint_meanings": ["knee: about x", ...]}``: what each constraint torque (node block
    ``Tc``) holds, the joint and the joint-frame axis it acts about
    (``joint_kinematics.constraint_meanings``); nothing for a problem without constraint rows."""
    coords = problem.dynamics.coords
    meanings = constraint_meanings(coords.model.joints, coords.formulation)
    return {"constraint_meanings": meanings} if meanings and len(meanings) == len(coords.constraint_names) else {}


def ipopt_entry(problem: Problem) -> dict[str, Any]:
    """``{"ipopt": {"cold_start": [...], "warm_start": [...], "task": [...]}}``, each a list of
    {"name", "type" ("str", "int", "num"), "value"}: the default Ipopt options the Python module
    and the C driver apply, those of a start without multipliers (cold_start: the runtime's
    SPATIAL_OPTIONS, spatial models only, and PENALTY_ONLY_OPTIONS for a spatial task whose
    objective is its contact penalties alone; why: their docstrings) or with them (warm_start: the same
    barrier, and the runtime's WARM_START_OPTIONS: from this problem's own solution, kept where
    it is), under the task's (``Task.ipopt_options``, every solve), all under the caller's. An
    option the task sets is not repeated as a start one.

    The task's options are checked again here against the allow-list of options a model file may
    carry (``absgen.runtime.checked_model_option``), because this entry is also the C driver's
    preset table (TASK_OPTIONS): a Model built directly in Python, not read by the loader, must
    not compile ``output_file`` or ``hsllib`` into a solver's defaults. The driver itself does not
    repeat the check: its table is rendered only from this entry, and a driver edited by hand is
    code, trusted as code is."""
    task = [{"name": n, "type": k, "value": v} for n, k, v in iter_kinds(allowed_task_options(problem))]
    given = {o["name"] for o in task}
    barrier = tuple(SPATIAL_OPTIONS.items()) if problem.model.dimension == 3 else ()
    floor = tuple(PENALTY_ONLY_OPTIONS.items()) if barrier and penalty_only(problem.model.task) else ()

    def presets(options: tuple[tuple[str, Any], ...]) -> list[dict[str, Any]]:
        return [{"name": n, "type": k, "value": v} for n, k, v in iter_kinds(options) if n not in given]

    return {"ipopt": {"cold_start": presets((*barrier, *floor)),
                      "warm_start": presets((*barrier, *floor, *WARM_START_OPTIONS.items())), "task": task}}


def allowed_task_options(problem: Problem) -> tuple[tuple[str, str | int | float], ...]:
    """The task's Ipopt options, each of its option's type, or a ValueError naming the first one a
    model file may not set (``task.ipopt.<name>: <reason>``; the loader reports them all, with lines)."""
    options = problem.model.task.ipopt_options
    if not options:
        return ()
    table = casadi_ipopt_options()
    checked: list[tuple[str, str | int | float]] = []
    for name, value in options:
        try:
            key, _, typed = checked_model_option(name, value, table)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{problem.model.name}: task.ipopt.{name}: "
                             f"{str(exc).removeprefix(f'option {name!r}: ')}") from None
        checked.append((key, typed))
    return tuple(checked)


MAX_INTERVALS = 1_000_000
"""Largest interval count a compiled solver accepts at run time (fewer when a size would pass
SIZE_LIMIT first; layout.json ``max_intervals``, NAME_MAX_INTERVALS)."""
SIZE_LIMIT = 2**30
"""Every run-time size (n_x, n_g, Jacobian and Hessian triplets) stays below this, far inside
the C driver's and Ipopt's int indices."""


def reads_step(problem: Problem, block: ConstraintBlock | CostBlock) -> bool:
    """True when the block's kernel depends on the step parameter h: the driver then hands each
    instance its interval's own step h_k on a non-uniform mesh (absgen.runtime.mesh)."""
    h = next(b for b in problem.params if b.name == "h")
    w = ca.SX.sym("w", block.kernel.size1_in(0))
    p = ca.SX.sym("p", problem.n_p)
    return bool(ca.depends_on(block.kernel(w, p), p[h.offset]))


def _mesh_entry(problem: Problem, block: ConstraintBlock | CostBlock) -> dict[str, Any]:
    """``{"rule": {"first": [f0, f1], "count": [c0, c1]}, "reads_h": bool}``: the block's
    placement in the interval count m (Problem.rule) and whether its kernel reads h."""
    return {"rule": problem.rule(block), "reads_h": reads_step(problem, block)}


def max_intervals(problem: Problem, nnz: dict[str, dict[str, int]]) -> int:
    """The largest m the compiled solver accepts: MAX_INTERVALS, or less where n_x, n_g or a
    triplet count at m would reach SIZE_LIMIT (each is affine in m with these coefficients)."""
    blocks = (*problem.constraints, *problem.costs)
    stride = problem.scheme.stride
    rules = {b.name: problem.rule(b)["count"] for b in blocks}
    sizes = [
        (problem.nz, problem.nz * stride),
        (sum(rules[c.name][0] * c.rows for c in problem.constraints),
         sum(rules[c.name][1] * c.rows for c in problem.constraints)),
        (sum(rules[c.name][0] * nnz[c.name]["jac"] for c in problem.constraints),
         sum(rules[c.name][1] * nnz[c.name]["jac"] for c in problem.constraints)),
        (sum(rules[b.name][0] * nnz[b.name]["hess"] for b in blocks),
         sum(rules[b.name][1] * nnz[b.name]["hess"] for b in blocks)),
    ]
    limit = MAX_INTERVALS
    for constant, per_interval in sizes:
        if per_interval > 0:
            limit = min(limit, (SIZE_LIMIT - 1 - constant) // per_interval)
    return int(limit)


def _stride_entry(problem: Problem, stride: int) -> dict[str, int]:
    """``{"stride": n}`` (instances start every n nodes) on every block of a scheme other than
    the default; {} for implicit Euler, whose blocks all have stride 1 (a block without the key
    has stride 1, so layouts of the default scheme keep their bytes)."""
    return {} if problem.scheme.name == DEFAULT_SCHEME and stride == 1 else {"stride": stride}


def collocation_entry(problem: Problem) -> dict[str, Any]:
    """``{"collocation": {...}}``: the scheme's table (``Scheme.entry``: tau, A, b, order, control
    interpolation) with the mesh size (``intervals``, ``mesh_nodes``), for every scheme but the
    default implicit Euler, whose layouts have no such key (``schemes.scheme_of_layout`` reads
    either). "N" stays the number of points, the rows of every node array."""
    if problem.scheme.name == DEFAULT_SCHEME:
        return {}
    return {"collocation": {**problem.scheme.entry(), "intervals": problem.intervals,
                            "mesh_nodes": problem.intervals + 1}}


def _guess_entry(problem: Problem) -> dict[str, bool]:
    """``{"guess_in_joint_space": True}`` for a spatial model, whose joint-space maps are
    nonlinear, so the straight-line guess interpolates joint coordinates and maps every node
    (runtime.Solver.initial_guess, NAME_initial_guess); {} in the plane (the map is linear, the
    guess interpolates q, and layout.json keeps its planar keys)."""
    return {"guess_in_joint_space": True} if problem.model.dimension == 3 else {}
