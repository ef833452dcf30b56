"""``transcribe``: a model and its task → a ``Problem`` (absgen.nlp.problem), block by block.

The variables of every node and their bounds (``_node_blocks``, ``_node_bounds``: torque limits,
ranges as q bounds, ``constraint_torque_limits``), the runtime parameters with their defaults and
ranges (``PARAM_RANGES``), the constraint blocks of g in order (boundary states, dynamics,
defects, joint constraints, range of motion, torque–speed, contacts, distance, final bounds) and
the cost blocks of the objective (effort, duration, contact penalties). Each block's kernel comes
from ``collocation``; the layout of x, p and g is described in ``absgen.nlp.problem``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca

from absgen.model.joints import euler_triples
from absgen.model.types import DEFAULT_EULER, IDENTITY, MAXIMAL, Body, Joint, Model, State
from absgen.nlp import collocation, maximal_rows, schemes
from absgen.nlp.problem import Block, ConstraintBlock, CostBlock, ParamBlock, Problem
from absgen.nlp.schemes import Scheme
from absgen.physics.dynamics import Dynamics, derive


def transcribe(model: Model, formulation: str | None = None, nodes: int | None = None,
               name: str | None = None, scheme: str | None = None) -> Problem:
    """Derive the dynamics of ``model`` and transcribe its task into a per-node NLP.

    formulation, nodes (mesh nodes, interval ends) and scheme (``schemes.SCHEMES``) default to
    those of the model file; name defaults to the model's. The problem has
    ``(nodes − 1)·stride + 1`` points (Problem.N).
    """
    dyn = derive(model, formulation or model.formulation)
    mesh = nodes if nodes is not None else model.task.nodes
    if mesh < 2:
        raise ValueError(f"nodes: expected an integer >= 2, got {mesh}")
    sch = schemes.scheme(scheme or model.task.collocation)
    N = sch.points(mesh)
    params = _param_blocks(model)
    p = ca.SX.sym("p", sum(b.size for b in params))
    ps = {b.name: p[b.offset:b.offset + b.size] for b in params}
    sizes = collocation.node_sizes(dyn, model.task.time_scaling is not None)
    node = _node_blocks(dyn, sizes)
    lower, upper = _node_bounds(dyn, sizes)
    constraints = _assign_offsets(_constraint_specs(dyn, sizes, p, ps, N, sch))
    return Problem(
        name=name or model.name, model=model, dynamics=dyn, N=N, node=node, params=params,
        lower=lower, upper=upper, constraints=constraints,
        costs=_cost_blocks(model, sizes, p, ps, N, sch), scheme=sch,
    )


PARAM_RANGES: dict[str, tuple[float | None, float | None]] = {
    "h": (1e-6, 10.0),
    "q_init": (-1e3, 1e3),
    "v_init": (-1e4, 1e4),
    "q_final": (-1e3, 1e3),
    "v_final": (-1e4, 1e4),
    "effort_weight": (0.0, 1e8),
    "time_weight": (0.0, 1e8),
    "distance": (0.0, 1e3),
    "penalty_weight": (0.0, 1e8),
    "contact_penalties": (0.0, 1e8),
    "ground_height": (-1e3, 1e3),
}
"""Inclusive range of every element of each runtime parameter (None: unbounded). Wide enough for
any physical task (a 10 s step, 1 km of travel, 10⁴ rad/s), narrow enough that every value gives
finite, solvable arithmetic: a negative step or weight turns the NLP into a different problem and
h = 1e308 overflows the linear solver. The runtime and the C driver refuse values outside."""


def _number_text(value: float) -> str:
    """A short form of a range end: 1e-06 → 1e-6, 1e+08 → 1e8."""
    return f"{value:g}".replace("e+0", "e").replace("e-0", "e-").replace("e+", "e")


def _range_text(name: str) -> str:
    """``[lo, hi]`` of parameter ``name`` as the descriptions and messages print it."""
    lo, hi = PARAM_RANGES[name]
    return f"[{'-inf' if lo is None else _number_text(lo)}, {'inf' if hi is None else _number_text(hi)}]"


def _param_blocks(model: Model) -> tuple[ParamBlock, ...]:
    """Runtime parameters with their defaults from the model's task (free entries default 0)
    and their ranges (PARAM_RANGES); a model default outside its range is refused here."""
    t = model.task
    specs = [
        ("h", (t.time_step,), "time step between nodes, s (scaled by s_k with time scaling)"),
        ("q_init", t.initial.q, "joint coordinates at the first node (rad; m for base x, z)"),
        ("v_init", t.initial.v, "joint rates at the first node (rad/s; m/s)"),
        ("q_final", t.final.q, "joint coordinates at the last node (rad; m for base x, z)"),
        ("v_final", t.final.v, "joint rates at the last node (rad/s; m/s)"),
        ("effort_weight", (t.effort_weight,), "weight of Σ h_k‖u_k‖² in the objective"),
    ]
    if t.time_scaling is not None:
        specs.append(("time_weight", (t.time_weight,), "weight of the duration Σ h_k in the objective"))
    if t.distance is not None:
        specs.append(("distance", (t.distance,), "least forward travel of the floating base, m"))
    if model.contacts:
        specs += [
            ("penalty_weight", (t.penalty_weight,), "P0: weight of the contact penalty sum"),
            ("contact_penalties", t.contact_penalties, "weights of contact, friction, slip penalties"),
            ("ground_height", (t.ground_height,), "height of the flat ground, m"),
        ]
    blocks, offset = [], 0
    for name, default, text in specs:
        values = tuple(0.0 if v is None else float(v) for v in default)
        lo, hi = PARAM_RANGES[name]
        _check_default(name, values, lo, hi)
        blocks.append(ParamBlock(name, offset, len(values), values, f"{text}; in {_range_text(name)}",
                                 (lo,) * len(values), (hi,) * len(values)))
        offset += len(values)
    return tuple(blocks)


def _check_default(name: str, values: tuple[float, ...], lo: float | None, hi: float | None) -> None:
    """Refuse a model-file default that the generated solver would refuse at every solve."""
    for i, v in enumerate(values):
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            where = f"{name}[{i}]" if len(values) > 1 else name
            raise ValueError(f"parameter {where} (from the model's task): expected a value in "
                             f"{_range_text(name)}, got {v!r}; change the model file")


def _node_blocks(dyn: Dynamics, sizes: dict[str, int]) -> tuple[Block, ...]:
    """The per-node layout (see collocation.node_sizes) with a name for every entry."""
    model = dyn.coords.model
    entry_names = {
        "q": dyn.coords.names, "v": dyn.coords.names, "a": dyn.coords.names,
        "u": actuated_coordinates(model),
        "Tc": dyn.coords.constraint_names, "s": ("s",),
    }
    contacts = tuple(c.name for c in model.contacts)
    blocks, offset = [], 0
    for name, size in sizes.items():
        names = entry_names.get(name, contacts)
        blocks.append(Block(name, offset, size, tuple(names)))
        offset += size
    return tuple(blocks)


def _node_bounds(dyn: Dynamics, sizes: dict[str, int]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per-node variable bounds: torque limits on u; joint ranges on q in relative coordinates;
    a floating base's ranges on its q in both (x, z, pitch are the same variables in both);
    world rolls within ``roll_limits`` where no range bounds them;
    constraint torques within ``constraint_torque_limits``;
    time scale within its range; contact forces and slip ≥ 0; penalties in [0, 1]."""
    model = dyn.coords.model
    inf = float("inf")
    bounds: dict[str, tuple[list[float], list[float]]] = {
        name: ([-inf] * size, [inf] * size) for name, size in sizes.items()}
    for joint in model.joints:
        start = dyn.coords.coordinate_slice(joint.name).start
        for i, limits in enumerate(_q_bounds(joint, dyn.formulation), start):
            if limits is not None:
                bounds["q"][0][i], bounds["q"][1][i] = limits
    for i, limit in roll_limits(dyn).items():
        if bounds["q"][0][i] == -inf and bounds["q"][1][i] == inf:
            bounds["q"][0][i], bounds["q"][1][i] = -limit, limit
    limits = [inf if t is None else t for j in model.actuated_joints for t in j.coordinate_torque_limits]
    bounds["u"] = ([-t for t in limits], limits)
    if dyn.nc:
        caps = list(constraint_torque_limits(dyn))
        bounds["Tc"] = ([-c for c in caps], caps)
    if "s" in sizes:
        bounds["s"] = ([model.task.time_scaling[0]], [model.task.time_scaling[1]])
    caps = {"f_n": collocation.MAX_NORMAL_FORCE, "slip": collocation.MAX_SLIP}
    basis = collocation.friction_basis(dyn)
    for name in collocation.contact_blocks(basis) if model.contacts else ():
        upper = caps.get(name, 1.0 if name.startswith("pen_") else inf)
        bounds[name] = ([0.0] * sizes[name], [upper] * sizes[name])
    lo = [v for name in sizes for v in bounds[name][0]]
    hi = [v for name in sizes for v in bounds[name][1]]
    return tuple(map(float, lo)), tuple(map(float, hi))


def roll_limits(dyn: Dynamics) -> dict[int, float]:
    """Position in q → ``Body.roll_limit`` of every singular Euler angle that is a coordinate of a
    spatial formulation: the middle angle of each body's own sequence (``euler``; its world roll
    ``<body>.roll`` for the default ZXY, ``<body>.pitch`` for ZYX) in absolute coordinates, the
    floating base's ``<joint>.<middle angle>`` and a ball joint's own ``<joint>.roll`` (its ZXY
    angles in the joint frame, singular at roll ±π/2 like a body's) in relative ones, each with
    the joint's child's limit (a body whose roll_limit is None has none; ``joints.euler_triples``:
    the middle of a triple in q order). The variable bounds apply them where no range bounds that
    entry already (a floating base's or ball joint's range on it wins), so no body or ball joint
    reaches its Euler singularity (middle angle ±π/2) unless the model asks for it
    (``DEFAULT_ROLL_LIMIT``). {} in the plane."""
    model = dyn.coords.model
    if model.dimension != 3:
        return {}
    triples = euler_triples(dyn.coords.names)
    owners = {joint.child: joint.name for joint in model.joints}  # a triple's owner: a floating base or ball
    limits = {}
    for body in model.bodies:
        if body.roll_limit is None:
            continue
        owner = body.name if dyn.formulation == "absolute" else owners.get(body.name)
        if owner in triples:
            limits[triples[owner][1]] = float(body.roll_limit)
    return limits


def final_roll_bodies(dyn: Dynamics) -> list[Body]:
    """The bodies whose world roll (the middle angle of their ``euler`` sequence) the task's final
    bounds also bound, |sin θ2| ≤ sin(roll_limit) at the last node, rows ``<body>.sin_roll``: in the
    relative formulation of a spatial model, every body with a ``roll_limit`` whose world angles
    a final body bound reads (``Task.final_body_bounds``) and are not coordinates (not the
    floating base's child, nor a ball's child on the world, whose rolls ``roll_limits`` bounds).
    There a body's world angles are atan2 expressions of its rotation (``Orientation.angles``),
    which jump by π where its roll passes ±π/2, so a bound on its world pitch is discontinuous
    there: the relative monoped's drop test from seeds 6 and 8 ended Infeasible_Problem_Detected
    with the thigh rolled past −π/2 at the last node and its world pitch read as −2.5 against
    ≥ 0.01 (docs/benchmarks.md, "A floor on the Hessian's regularisation, and the final roll in
    relative coordinates"). The absolute formulation bounds every body's world roll as a
    variable at every node, so its final bounds are continuous already. [] otherwise."""
    model = dyn.coords.model
    if model.dimension != 3 or dyn.formulation != "relative":
        return []
    covered = {j.child for j in model.joints if j.kind.is_floating or (
        j.parent == "world" and j.kind.name == "ball" and j.orientation == IDENTITY
        and model.body(j.child).euler == DEFAULT_EULER)}  # a ball's own ZXY roll is its child's world roll
    bounded = {body for body, *_ in model.task.final_body_bounds}
    return [b for b in model.bodies if b.name in bounded and b.roll_limit is not None and b.name not in covered]


def _q_bounds(joint: Joint, formulation: str) -> tuple[tuple[float, float] | None, ...]:
    """(lower, upper) or None for each of ``joint``'s own coordinates as variable bounds, in the
    formulations where the joint table says its q is its joint coordinate (a floating base's
    x, z, pitch in both; a revolute joint's angle in relative ones only: an absolute q is a
    world angle, and range_of_motion rows bound the joint angle there). In such a formulation
    the joint's q entries are its joint-space coordinates (``Joint.coordinate_ranges`` order),
    except a prismatic joint's absolute q, whose translation comes first (its ranges are the
    translation's), followed by the child's world angles (unbounded)."""
    if formulation not in joint.kind.range_as_bounds:
        return ()
    return joint.coordinate_ranges


def actuated_coordinates(model: Model) -> tuple[str, ...]:
    """Names of the control inputs u: every coordinate of every actuated joint, in joint order
    (``hip.roll``, ``hip.pitch``; a one-coordinate joint's is the joint's name)."""
    return tuple(name for j in model.actuated_joints for name in j.coordinate_names)


CONSTRAINT_TORQUE_WEIGHTS = 2.0
"""Constraint torques are bounded by this many model weights times a lever arm (see
``constraint_torque_limits``)."""


def subtree_length(model: Model, body: str) -> float:
    """Σ of the lengths of ``body`` and every body below it in the tree, m (> 0: every body has
    a positive length): an upper bound on the lever arm of any force on that subtree about the
    joint above it."""
    children = {j.child for j in model.joints if j.parent == body}
    return model.body(body).length + sum(subtree_length(model, c) for c in children)


def constraint_torque_limits(dyn: Dynamics) -> tuple[float, ...]:
    """|T_c| bound of every joint-constraint row (``Coordinates.constraint_names`` order), N·m:
    CONSTRAINT_TORQUE_WEIGHTS × the model's weight (``Model.force_scale``, m·g₀) × the length of
    the constrained joint's child subtree (``subtree_length``). The issue's "±2 body weights ×
    m·g·l of the child", with the whole model's weight and the subtree's length so that a
    constraint torque can always carry every body below the joint and a landing on it; finite
    and never 0 (positive masses and lengths)."""
    model = dyn.coords.model
    if dyn.formulation == MAXIMAL:
        return maximal_rows.constraint_limits(model, {j.name: CONSTRAINT_TORQUE_WEIGHTS * model.force_scale *
                                                      subtree_length(model, j.child) for j in model.joints}, dyn.nc)
    limits = []
    for joint in model.joints:
        rows = sum(1 for name in dyn.coords.constraint_names if name.rsplit(".", 1)[0] == joint.name)
        limit = CONSTRAINT_TORQUE_WEIGHTS * model.force_scale * subtree_length(model, joint.child)
        limits += [limit] * rows
    if len(limits) != dyn.nc:
        raise RuntimeError(f"{len(limits)} constraint-torque limits for nc = {dyn.nc}")
    return tuple(limits)


def _equality(name: str, kernel: ca.Function, arity: int, first: int, count: int,
              row_names: tuple[str, ...]) -> ConstraintBlock:
    """A block of equalities g = 0; its offset in g is set by ``_assign_offsets``."""
    zeros = (0.0,) * kernel.size1_out(0)
    return ConstraintBlock(name, kernel, arity, first, count, 0, zeros, zeros, row_names)


def _inequality(name: str, kernel: ca.Function, arity: int, first: int, count: int,
                lower: float, upper: float, row_names: tuple[str, ...]) -> ConstraintBlock:
    """A block whose every row is bounded by the same ``lower`` ≤ g ≤ ``upper``."""
    rows = kernel.size1_out(0)
    return ConstraintBlock(name, kernel, arity, first, count, 0, (lower,) * rows, (upper,) * rows,
                           row_names)


def _constraint_specs(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, ps: dict[str, ca.SX],
                      N: int, scheme: Scheme) -> list[ConstraintBlock]:
    """All constraint blocks in g order (see module docstring); per-point blocks cover all N
    points, the defect one instance per interval (``_defect_specs``)."""
    task = dyn.coords.model.task
    coords = dyn.coords.names
    every, last = scheme.stride, scheme.stride  # count_m of a per-point block, first_m at the last node
    start = 0 if scheme.start_collocated else 1  # the first node with dynamics rows (_start_point)
    specs = [
        _boundary("initial", dyn, sizes, p, ps["q_init"], ps["v_init"], task.initial, 0),
        replace(_boundary("final", dyn, sizes, p, ps["q_final"], ps["v_final"], task.final, N - 1),
                first_m=last),
        replace(_equality("dynamics", collocation.dynamics_kernel(dyn, sizes, p), 1, start, N - start,
                          tuple(coords)), count_m=every),
        *_defect_specs(sizes, p, ps, N, scheme, tuple(coords), actuated_coordinates(dyn.coords.model)),
        _start_point(dyn, sizes, p, scheme),
    ]
    if dyn.nc:
        specs.append(replace(_equality(JOINT_CONSTRAINT, collocation.joint_constraint_kernel(dyn, sizes, p),
                                       1, 0, N, dyn.coords.constraint_names), count_m=every))
        specs.append(_equality("joint_constraint_rate", collocation.joint_constraint_rate_kernel(dyn, sizes, p),
                               1, 0, 1, tuple(f"{name}.rate" for name in dyn.coords.constraint_names)))
    specs += [replace(b, count_m=every) for b in _path_specs(dyn, sizes, p, N)]
    if dyn.coords.model.contacts:
        specs += [replace(b, count_m=every) for b in _contact_specs(dyn, sizes, p, ps, N)]
    if task.distance is not None:
        kernel = collocation.distance_kernel(dyn, sizes, p, ps["q_init"][0], ps["distance"])
        specs.append(replace(_inequality("distance", kernel, 1, N - 1, 1, 0.0, float("inf"), ("distance",)),
                             first_m=last))
    if task.final_joint_bounds or task.final_body_bounds:
        specs.append(replace(_final_bounds(dyn, sizes, p, N), first_m=last))
    return specs


def _defect_specs(sizes: dict[str, int], p: ca.SX, ps: dict[str, ca.SX], N: int, scheme: Scheme,
                  coords: tuple[str, ...], controls: tuple[str, ...]) -> list[ConstraintBlock]:
    """The defect block (one instance per interval, every ``stride`` points) and, for a scheme
    whose start point is not a collocation point (control points without 0: Radau IIA), the
    one-instance ``start_control`` block (collocation.start_control_kernel)."""
    intervals = (N - 1) // scheme.stride
    kernel = collocation.defect_kernel(sizes, p, ps["h"], scheme)
    names = collocation.defect_row_names(coords, scheme, "s" in sizes)
    zeros = (0.0,) * kernel.size1_out(0)
    specs = [ConstraintBlock("defect", kernel, scheme.arity, 0, intervals, 0, zeros, zeros, names,
                             scheme.stride, count_m=1)]
    if scheme.control_interpolation == "lagrange" and 0 not in scheme.control_points and sizes["u"]:
        start = collocation.start_control_kernel(sizes, p, scheme)
        specs.append(_equality("start_control", start, scheme.arity, 0, 1,
                               tuple(f"u.{c}" for c in controls)))
    return specs


def _start_point(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, scheme: Scheme) -> ConstraintBlock:
    """The first node's ``start_point`` block (collocation.start_point_kernel): where the
    scheme's start point is not collocated (backward Euler, Radau IIA) node 0 has no dynamics
    rows and its a, T_c, contact forces (and backward Euler's u) are held at 0; with time scaling
    s_0 = s_1. Without rows (trapezoidal or Hermite–Simpson, no time scaling) ``_assign_offsets``
    leaves it out. docs/architecture.md, "Collocation schemes", derives which variables enter no
    defect; tests/test_free_variables.py finds them from the NLP's sparsity."""
    forces = ("f_n", *collocation.friction_basis(dyn).blocks) if dyn.coords.model.contacts else ()
    blocks = collocation.start_point_blocks(sizes, scheme, forces)
    names = {b.name: b.names for b in _node_blocks(dyn, sizes)}
    kernel = collocation.start_point_kernel(sizes, p, blocks)
    return _equality("start_point", kernel, 2, 0, 1,
                     collocation.start_point_row_names(names, blocks, "s" in sizes))


JOINT_CONSTRAINT = "joint_constraint"
"""Name of the block φ(q_k) = 0 (``consistency.JOINT_CONSTRAINT_BLOCK`` reads it by this name)."""


def _final_bounds(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, N: int) -> ConstraintBlock:
    """The task's final-node inequalities (``Task.final_joint_bounds`` then ``final_body_bounds``)
    at the last node: rows ``q.<coordinate>`` on joint-space coordinates and ``<body>.<angle>``
    on bodies' world Euler angles, each with its own (lower, upper), ±inf for an open side; then,
    in relative coordinates, ``<body>.sin_roll`` for each of those bodies (``final_roll_bodies``)."""
    model = dyn.coords.model
    task = model.task
    joint_space, angle_names = model.coordinate_names, model.world_angle_names
    body_names = {b.name for b in model.bodies}
    for name, *_ in task.final_joint_bounds:
        if name not in joint_space:
            raise ValueError(f"final bound on {name!r}: not a joint coordinate (known: {', '.join(joint_space)})")
    for body, angle, *_ in task.final_body_bounds:
        if body not in body_names or angle not in angle_names:
            raise ValueError(f"final bound on {body!r} {angle!r}: expected a body and one of "
                             f"{', '.join(angle_names)}")
    joint_rows = [joint_space.index(name) for name, _, _ in task.final_joint_bounds]
    body_angles = [(body, model.body_angle_names(body).index(angle)) for body, angle, _, _ in task.final_body_bounds]
    rolled = final_roll_bodies(dyn)
    kernel = collocation.final_bounds_kernel(dyn, sizes, p, joint_rows, body_angles, [b.name for b in rolled])
    sines = [math.sin(float(b.roll_limit)) for b in rolled]  # type: ignore[arg-type]
    bounds = [(lo, hi) for _, lo, hi in task.final_joint_bounds] + \
        [(lo, hi) for _, _, lo, hi in task.final_body_bounds] + [(-v, v) for v in sines]
    names = (*(f"q.{name}" for name, _, _ in task.final_joint_bounds),
             *(f"{body}.{angle}" for body, angle, _, _ in task.final_body_bounds),
             *(f"{b.name}.sin_{model.body_angle_names(b.name)[1]}" for b in rolled))
    return ConstraintBlock("final_bounds", kernel, 1, N - 1, 1, 0, tuple(float(lo) for lo, _ in bounds),
                           tuple(float(hi) for _, hi in bounds), names)


def _boundary(name: str, dyn: Dynamics, sizes: dict[str, int], p: ca.SX, q_ref: ca.SX,
              v_ref: ca.SX, state: State, node: int) -> ConstraintBlock:
    """Equalities for the given (non-free) entries of a boundary state: joint coordinates, rows
    ``q.<joint coordinate>``, then joint rates, rows ``v.<joint coordinate>``."""
    q_rows = [i for i, value in enumerate(state.q) if value is not None]
    v_rows = [i for i, value in enumerate(state.v) if value is not None]
    kernel = collocation.boundary_kernel(name, dyn, sizes, p, q_ref, v_ref, q_rows, v_rows)
    joint_space = dyn.coords.model.coordinate_names
    names = (*(f"q.{joint_space[i]}" for i in q_rows), *(f"v.{joint_space[i]}" for i in v_rows))
    return _equality(name, kernel, 1, node, 1, names)


def _path_specs(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, N: int) -> list[ConstraintBlock]:
    """Range of motion and torque–speed limits at every node, per joint-space coordinate.

    range_of_motion: ``Joint.coordinate_ranges`` of the joints whose q is not their joint
    coordinate in this formulation (``JointType.range_as_bounds``; there the ranges are q
    bounds), on the ``Coordinates.joint_angle`` rows, one row per ranged coordinate named after
    it. torque_speed, per actuated coordinate with a no-load speed
    (``Joint.coordinate_max_speeds``): τ_max(1 − ω/ω_max) − u ≥ 0 is row ``<coordinate>.upper``,
    u + τ_max(1 + ω/ω_max) ≥ 0 ``<coordinate>.lower``."""
    model = dyn.coords.model
    specs: list[ConstraintBlock] = []
    names = model.coordinate_names
    ranged = [(model.coordinate_slice(j.name).start + i, limits)
              for j in model.joints if dyn.formulation not in j.kind.range_as_bounds
              for i, limits in enumerate(j.coordinate_ranges) if limits is not None]
    if dyn.formulation == MAXIMAL:
        ranged = maximal_rows.with_roll_ranges(model, ranged)
    if ranged:
        kernel = collocation.range_kernel(dyn, sizes, p, [row for row, _ in ranged])
        specs.append(ConstraintBlock("range_of_motion", kernel, 1, 0, N, 0,
                                     tuple(float(lo) for _, (lo, _) in ranged),
                                     tuple(float(hi) for _, (_, hi) in ranged),
                                     tuple(names[row] for row, _ in ranged)))
    inputs = [(model.coordinate_slice(j.name).start + i, tau, w_max)
              for j in model.actuated_joints
              for i, (tau, w_max) in enumerate(zip(j.coordinate_torque_limits, j.coordinate_max_speeds))]
    limits = [(ui, row, tau, w_max) for ui, (row, tau, w_max) in enumerate(inputs) if w_max is not None]
    if limits:
        kernel = collocation.torque_speed_kernel(dyn, sizes, p, limits)
        row_names = tuple(f"{names[row]}.{side}" for _, row, _, _ in limits for side in ("upper", "lower"))
        specs.append(_inequality("torque_speed", kernel, 1, 0, N, 0.0, float("inf"), row_names))
    return specs


def _contact_specs(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, ps: dict[str, ca.SX],
                   N: int) -> list[ConstraintBlock]:
    """Per-node contact rows (height, cone and one slip row per friction direction ≥ 0, two
    penalised products ≤ 0, per contact) and force–height complementarity."""
    inf = float("inf")
    ground = ps["ground_height"]
    kernel = collocation.contact_kernel(dyn, sizes, p, ground)
    basis = collocation.friction_basis(dyn)
    per_contact_lo, per_contact_hi = collocation.contact_row_bounds(basis)
    model = dyn.coords.model
    n = len(model.contacts)
    names = tuple(name for c in model.contacts for name in collocation.contact_row_names(c.name, basis))
    contact = ConstraintBlock("contact", kernel, 1, 0, N, 0, per_contact_lo * n, per_contact_hi * n, names)
    complementarity = collocation.contact_complementarity_kernel(dyn, sizes, p, ground)
    clearance = collocation.clearance_kernel(dyn, sizes, p, ground)
    return [contact,
            _inequality("contact_complementarity", complementarity, 1, 0, N, -inf, 0.0,
                        tuple(f"{c.name}.force_height" for c in model.contacts)),
            _inequality("clearance", clearance, 1, 0, N, 0.0, inf,
                        tuple(f"{b.name}.origin" for b in model.bodies))]


def _assign_offsets(blocks: list[ConstraintBlock]) -> tuple[ConstraintBlock, ...]:
    """The blocks with their first rows in g, in sequence; a block without rows (e.g. the final
    state of a drop test, every entry free) is left out: it constrains nothing, and C has no
    zero-length arrays for its bounds."""
    placed, offset = [], 0
    for block in blocks:
        if block.rows == 0:
            continue
        placed.append(replace(block, offset=offset))
        offset += block.count * block.rows
    return tuple(placed)


def _cost_blocks(model: Model, sizes: dict[str, int], p: ca.SX, ps: dict[str, ca.SX],
                 N: int, scheme: Scheme) -> tuple[CostBlock, ...]:
    """Effort: backward Euler's h_k‖u_k‖² at every node, other schemes their quadrature per
    interval (collocation.effort_quadrature_kernel); duration h_k at every interval's last
    point; contact penalties at every point (unweighted by the quadrature, as always)."""
    stride, intervals = scheme.stride, (N - 1) // scheme.stride
    if scheme.name == schemes.DEFAULT_SCHEME:
        costs = [CostBlock("effort", collocation.effort_kernel(sizes, p, ps["h"], ps["effort_weight"]), 1, 0, N,
                           count_m=1)]
    else:
        kernel = collocation.effort_quadrature_kernel(sizes, p, ps["h"], ps["effort_weight"], scheme)
        costs = [CostBlock("effort", kernel, scheme.arity, 0, intervals, stride, count_m=1)]
    if "time_weight" in ps:
        costs.append(CostBlock("time", collocation.time_kernel(sizes, p, ps["h"], ps["time_weight"]), 1,
                               stride, intervals, stride, count_m=1))
    if model.contacts:
        kernel = collocation.penalty_kernel(sizes, p, ps["penalty_weight"], ps["contact_penalties"])
        costs.append(CostBlock("penalty", kernel, 1, 0, N, count_m=stride))
    return tuple(costs)
