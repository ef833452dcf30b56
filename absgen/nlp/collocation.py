"""Per-node kernels of the direct collocation (implicit Euler by default; the other schemes of
``absgen.nlp.schemes`` change only the per-interval defect and effort kernels, see ``defect_kernel``).

Every kernel is a CasADi Function ``(w, p) -> out`` where ``w`` stacks the decision variables of
``arity`` consecutive nodes and ``p`` is the full runtime parameter vector. The driver calls the
same kernel at every node, so generated code does not grow with the number of nodes.

Backward Euler between nodes k−1 and k, with step h_k = h·s_k (s_k ≡ 1 without time scaling):

    q_k = q_{k−1} + h_k q̇_k,    q̇_k = q̇_{k−1} + h_k q̈_k

and the dynamics (seed eq. 3.1) hold at every node but the first: M q̈_k + C q̇_k + G − B u_k −
J_Lᵀ λ_k = 0 (q̈_0 enters no defect, so node 0's rows would tie nothing: ``start_point_blocks``).

Ground contact (contact-implicit, one point per contact, per node), around a polygonal friction
basis of K unit tangent directions d_1 … d_K in the ground plane (``FrictionBasis``; K = 2 in the
plane, ±x): normal force f_n ≥ 0, one-sided friction forces f_k ≥ 0 (tangential world force
Σ_k f_k d_k), slip speed γ ≥ 0, and penalty variables π_c, π_f, π_s ∈ [0, 1] that relax the
complementarity conditions

    f_n,k · z_k ≤ π_c,k              (no normal force off the ground, at the node the force acts)
    (μ f_n − Σ_k f_k) · γ ≤ π_f      (friction inside the cone only while sticking)
    Σ_k f_k (γ + d_kᵀ v_t) ≤ π_s     (friction opposes slip)

with z ≥ 0, μ f_n − Σ_k f_k ≥ 0 and γ + d_kᵀ v_t ≥ 0 (each k) as hard constraints, v_t the contact
point's tangential velocity, and every joint kept above the ground. In the plane (d = ±1, the
node blocks f_pos, f_neg) this is f₊ − f₋ along x, μ f_n ≥ f₊ + f₋ and γ ≥ |ẋ|. Forces are
decision variables in units of the model's total weight m·g₀ under standard gravity
g₀ = 9.81 m/s² (``Model.force_scale``, never zero even with ``gravity: 0``), for conditioning
(λ = m·g₀·(Σ_k f_k d_k, f_n)), with f_n ≤ MAX_NORMAL_FORCE and γ ≤ MAX_SLIP.

Every contact row has a name (``contact_row_names``), written to layout.json, by which the
consistency report and the plots find it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from absgen.physics.dynamics import Dynamics
from absgen.physics.rotations import middle_angle_sine
from absgen.nlp.schemes import DEFAULT_SCHEME, SCHEMES, Scheme, control_weights

MAX_NORMAL_FORCE = 10.0
"""Upper bound of a normal force in body weights: ample for landings at the time steps used
here. (The first node's force, which only its own dynamics row saw, sat on it before issue 19;
``start_point_blocks`` holds it at 0 now.)"""

MAX_SLIP = 50.0
"""Upper bound of the slip speed γ, m/s: in flight nothing else bounds it."""

SPATIAL_FRICTION_DIRECTIONS = 8
"""K of the polygonal friction cone in space (a regular octagon in the ground plane)."""


@dataclass(frozen=True)
class FrictionBasis:
    """K unit tangent directions d_1 … d_K in the ground plane, one friction force each.

    directions: K × dt (dt = 1 in the plane: x; 2 in space: x, y), entries exactly 0 or ±1 where
    the direction is axis-aligned, so that no zero or unit coefficient reaches the kernels.
    labels: one per direction, for row names (``<contact>.slip<label>``).
    blocks: one node-variable block name per direction (each of size ncontact).
    """

    directions: tuple[tuple[float, ...], ...]
    labels: tuple[str, ...]
    blocks: tuple[str, ...]

    @property
    def K(self) -> int:
        return len(self.directions)

    @property
    def tangent_dimension(self) -> int:
        return len(self.directions[0])


PLANAR_BASIS = FrictionBasis(((1.0,), (-1.0,)), ("+x", "-x"), ("f_pos", "f_neg"))
"""The plane's basis: d = +x (block f_pos, f₊) and −x (block f_neg, f₋)."""


def polygon_basis(K: int = SPATIAL_FRICTION_DIRECTIONS) -> FrictionBasis:
    """K directions at angles 2π(k − 1)/K from +x in the x–y plane (labels d1 … dK; K ≥ 3)."""
    if K < 3:
        raise ValueError(f"a friction polygon needs at least 3 directions, got {K}")

    def snap(value: float) -> float:
        return float(round(value)) if abs(value - round(value)) < 1e-12 else value

    directions = tuple((snap(math.cos(2 * math.pi * k / K)), snap(math.sin(2 * math.pi * k / K)))
                       for k in range(K))
    return FrictionBasis(directions, tuple(f"d{k + 1}" for k in range(K)),
                         tuple(f"f_d{k + 1}" for k in range(K)))


def friction_basis(dyn: Dynamics) -> FrictionBasis:
    """The basis of ``dyn``'s contacts: ±x for planar contact points (world x, z), the
    SPATIAL_FRICTION_DIRECTIONS-gon for spatial ones (world x, y, z)."""
    n = len(dyn.coords.model.contacts)
    per_contact = dyn.contact_position.numel() // n if n else 2
    return PLANAR_BASIS if per_contact == 2 else polygon_basis()


def contact_blocks(basis: FrictionBasis) -> tuple[str, ...]:
    """Per-contact node variables, each of size ncontact, in node-vector order."""
    return ("f_n", *basis.blocks, "slip", "pen_contact", "pen_friction", "pen_slip")


@dataclass(frozen=True)
class Node:
    """Symbols of one node's variables by block name, in node-vector order; ``z`` stacks them."""

    blocks: dict[str, ca.SX]

    def __getitem__(self, name: str) -> ca.SX:
        return self.blocks[name]

    @property
    def z(self) -> ca.SX:
        return ca.vertcat(*self.blocks.values())


def node_sizes(dyn: Dynamics, time_scaling: bool) -> dict[str, int]:
    """Block sizes of one node: q, v, a (nq each), u (nu), Tc (nc), then s (1, only with time
    scaling) and the contact blocks (ncontact each, only for models with contacts)."""
    ncontact = len(dyn.coords.model.contacts)
    sizes = {"q": dyn.nq, "v": dyn.nq, "a": dyn.nq, "u": dyn.nu, "Tc": dyn.nc}
    if time_scaling:
        sizes["s"] = 1
    if ncontact:
        sizes.update({name: ncontact for name in contact_blocks(friction_basis(dyn))})
    return sizes


def node_symbols(sizes: dict[str, int], tag: str) -> Node:
    """Fresh symbols for one node; ``tag`` keeps the names of different nodes apart."""
    return Node({name: ca.SX.sym(f"{name}{tag}", size) for name, size in sizes.items()})


def _at(dyn: Dynamics, expr: ca.SX, node: Node) -> ca.SX:
    """``expr`` (written in the dynamics' own q, v, a, u, Tc, λ) evaluated at ``node``."""
    f = ca.Function("f", [dyn.q, dyn.v, dyn.a, dyn.u, dyn.Tc, dyn.lam], [expr])
    return f(node["q"], node["v"], node["a"], node["u"], node["Tc"], contact_forces(dyn, node))


def contact_forces(dyn: Dynamics, node: Node) -> ca.SX:
    """World forces λ = m·g₀·(Σ_k f_k d_k, f_n) per contact (``Model.force_scale``), stacked like
    the dynamics' λ (N): tangential components first, the normal one last."""
    model = dyn.coords.model
    if not model.contacts:
        return ca.SX(0, 1)
    weight = model.force_scale
    basis = friction_basis(dyn)
    parts = []
    for i in range(len(model.contacts)):
        friction = [node[b][i] for b in basis.blocks]
        tangential = [combine([d[j] for d in basis.directions], friction)
                      for j in range(basis.tangent_dimension)]
        parts.append(weight * ca.vertcat(*tangential, node["f_n"][i]))
    return ca.vertcat(*parts)


def combine(coefficients: list[float], terms: list[ca.SX]) -> ca.SX:
    """Σ c_i t_i written without multiplying by 0 or ±1 (a +1 adds, a −1 subtracts, a 0 is left
    out), so an axis-aligned basis gives the plain expression f₊ − f₋."""
    total: ca.SX | None = None
    for c, t in zip(coefficients, terms):
        if c == 0:
            continue
        if total is None:
            total = t if c == 1 else -t if c == -1 else c * t
        else:
            total = total + t if c == 1 else total - t if c == -1 else total + c * t
    return ca.SX(0) if total is None else total


def _split_contacts(point: ca.SX, n: int) -> list[tuple[ca.SX, ca.SX]]:
    """(tangential components, normal component) of each contact's stacked world vector."""
    per = point.numel() // n
    return [(point[i * per:(i + 1) * per - 1], point[(i + 1) * per - 1]) for i in range(n)]


def step(node: Node, h: ca.SX) -> ca.SX:
    """This node's time step h·s (or h without time scaling)."""
    return h * node["s"] if "s" in node.blocks else h


def kernel(name: str, nodes: list[Node], p: ca.SX, out: ca.SX) -> ca.Function:
    """A per-node kernel ``name(w, p)`` reading the stacked ``nodes``."""
    w = ca.vertcat(*[n.z for n in nodes])
    return ca.Function(name, [w, p], [out], ["w", "p"], ["g"])


def dynamics_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX) -> ca.Function:
    """Residual of seed eq. 3.1 at one node (nq rows, all equalities)."""
    k = node_symbols(sizes, "")
    return kernel("dynamics", [k], p, _at(dyn, dyn.residual(), k))


def defect_kernel(sizes: dict[str, int], p: ca.SX, h: ca.SX,
                  scheme: Scheme = SCHEMES[DEFAULT_SCHEME]) -> ca.Function:
    """Integration defects of one interval of ``scheme`` (``schemes`` module): the interval's
    ``arity`` points stacked, for every point i after the start 2·nq rows
    q_i − q_0 − h_k Σ_j A_ij v_j and v_i − v_0 − h_k Σ_j A_ij a_j, then (time scaling with
    interior points only) s_i − s_end = 0 for every interior point, so the interval has one
    time scale, that of its last point. Backward Euler (the default) is
    q_1 − q_0 − h_k v_1, v_1 − v_0 − h_k a_1 (2·nq rows between two consecutive nodes)."""
    pts = [node_symbols(sizes, str(j)) for j in range(scheme.arity)]
    hk = step(pts[-1], h)
    rows = []
    for i, a_row in enumerate(scheme.A, start=1):
        v_sum = combine(list(a_row), [pt["v"] for pt in pts])
        a_sum = combine(list(a_row), [pt["a"] for pt in pts])
        rows += [pts[i]["q"] - pts[0]["q"] - hk * v_sum, pts[i]["v"] - pts[0]["v"] - hk * a_sum]
    if "s" in sizes:
        rows += [pt["s"] - pts[-1]["s"] for pt in pts[1:-1]]
    return kernel("defect", pts, p, ca.vertcat(*rows))


def defect_row_names(coordinates: tuple[str, ...], scheme: Scheme, time_scaling: bool) -> tuple[str, ...]:
    """Names of one defect instance's rows: ``q.<c>``, ``v.<c>`` with one point per interval;
    ``p<i>.q.<c>``, ``p<i>.v.<c>`` per point i ≥ 1 otherwise, then ``p<i>.s`` (interior points,
    with time scaling)."""
    def point(i: int) -> tuple[str, ...]:
        prefix = f"p{i}." if scheme.stride > 1 else ""
        return (*(f"{prefix}q.{c}" for c in coordinates), *(f"{prefix}v.{c}" for c in coordinates))
    names = tuple(n for i in range(1, scheme.arity) for n in point(i))
    return names + (tuple(f"p{i}.s" for i in range(1, scheme.stride)) if time_scaling else ())


def start_control_kernel(sizes: dict[str, int], p: ca.SX, scheme: Scheme) -> ca.Function:
    """u_0 − Σ_j ℓ_j(0) u_j = 0 over the first interval (nu rows): for a scheme whose start
    point is not a collocation point (Radau IIA), the first point's control is the scheme's own
    interpolation of the interval's controls at t = 0; without it u_0 (and a_0) would be free."""
    pts = [node_symbols(sizes, str(j)) for j in range(scheme.arity)]
    weights = control_weights(scheme, 0.0)
    return kernel("start_control", pts, p, pts[0]["u"] - combine(weights, [pt["u"] for pt in pts]))


def start_point_blocks(sizes: dict[str, int], scheme: Scheme, forces: tuple[str, ...]) -> tuple[str, ...]:
    """The node blocks held at 0 at the first node (in node order): for a scheme whose start
    point is not collocated (``Scheme.start_collocated`` False: backward Euler, Radau IIA) a_0
    enters no defect, so node 0's dynamics rows could always be met by a_0 and would tie
    nothing; the transcription drops them and holds a_0, T_c,0 and the contact forces
    ``forces`` (f_n and the friction blocks) at 0, and u_0 too unless ``start_control_kernel``
    interpolates it (Radau). Nothing reads them: backward Euler's u and forces act over
    (t_{k−1}, t_k] from node k, Radau's are the polynomial through its collocation points.
    () for the other schemes (every a_k enters a defect)."""
    if scheme.start_collocated:
        return ()
    interpolated = scheme.control_interpolation == "lagrange" and 0 not in scheme.control_points
    held = ("a", *(() if interpolated else ("u",)), "Tc", *forces)
    return tuple(name for name in sizes if name in held and sizes[name])


def start_point_kernel(sizes: dict[str, int], p: ca.SX, blocks: tuple[str, ...]) -> ca.Function:
    """The first node's rows (arity 2: nodes 0 and 1): every entry of ``blocks``
    (``start_point_blocks``) at node 0, = 0, then with time scaling s_0 − s_1 = 0 (the first
    point's time scale is read by no step: it is tied to the first interval's)."""
    pts = [node_symbols(sizes, str(j)) for j in range(2)]
    rows = [pts[0][name] for name in blocks]
    if "s" in sizes:
        rows.append(pts[0]["s"] - pts[1]["s"])
    return kernel("start_point", pts, p, ca.vertcat(*rows) if rows else ca.SX(0, 1))


def start_point_row_names(names: dict[str, tuple[str, ...]], blocks: tuple[str, ...],
                          time_scaling: bool) -> tuple[str, ...]:
    """``<block>.<entry>`` per held entry (``names``: a node block's entry names), then ``s``."""
    return (*(f"{b}.{n}" for b in blocks for n in names[b]), *(("s",) if time_scaling else ()))


def effort_quadrature_kernel(sizes: dict[str, int], p: ca.SX, h: ca.SX, weight: ca.SX,
                             scheme: Scheme) -> ca.Function:
    """Actuator effort of one interval by the scheme's quadrature, weight · h_k · Σ_j b_j ‖u_j‖²
    (summed over the intervals; ``effort_kernel`` is backward Euler's per-node form)."""
    pts = [node_symbols(sizes, str(j)) for j in range(scheme.arity)]
    total = combine(list(scheme.b), [ca.sumsqr(pt["u"]) for pt in pts])
    value = weight * step(pts[-1], h) * total
    return ca.Function("effort", [ca.vertcat(*[pt.z for pt in pts]), p], [value], ["w", "p"], ["f"])


def boundary_kernel(name: str, dyn: Dynamics, sizes: dict[str, int], p: ca.SX, q_ref: ca.SX,
                    v_ref: ca.SX, q_rows: list[int], v_rows: list[int]) -> ca.Function:
    """Joint coordinates ``q_rows`` and rates ``v_rows`` at a node equal ``q_ref``, ``v_ref``.

    Boundary states are given in joint space in both formulations, so the same parameters
    mean the same physical state whichever coordinates the problem uses; free entries have
    no row. Rates are ``joint_rate_expression`` (in absolute spatial coordinates the relative
    angular velocity about the joint axes, equal to the rate of the atan2 joint angles where
    φ(q) = 0, which the joint_constraint rows hold at every node).
    """
    k = node_symbols(sizes, "")
    theta = dyn.coords.joint_angle
    rate = joint_rate_expression(dyn)
    q_res = _at(dyn, theta, k) - q_ref
    v_res = _at(dyn, rate, k) - v_ref
    return kernel(name, [k], p, ca.vertcat(q_res[q_rows], v_res[v_rows]))


def joint_rate_expression(dyn: Dynamics) -> ca.SX:
    """Joint-space rates θ̇ (model.n_coordinates × 1) in the dynamics' q, v: in the plane the
    derivative of the (linear) joint angles, ∂θ/∂q · v; in space ``Coordinates.joint_rates`` @ v
    (the relative angular velocity about each joint axis in absolute coordinates: far smaller
    than differentiating the atan2 joint angles, and equal to it on φ(q) = 0)."""
    coords = dyn.coords
    if coords.model.dimension == 2:
        return ca.jtimes(coords.joint_angle, dyn.q, dyn.v)
    return coords.joint_rates @ dyn.v


def joint_constraint_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX) -> ca.Function:
    """The joint constraints φ(q_k) (nc rows, equalities) at one node: absolute spatial joints'
    orientation rows (seed eqs. 3.2, 3.3), held at every node, not only through J_cᵀ T_c."""
    k = node_symbols(sizes, "")
    return kernel("joint_constraint", [k], p, _at(dyn, dyn.phi, k))


def joint_constraint_rate_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX) -> ca.Function:
    """φ̇ = J_c(q) q̇ (nc rows, equalities) at one node (the first).

    Backward Euler ties q̇_k to q_k − q_{k−1} only for k ≥ 1, so with φ(q_k) = 0 at every node
    the first node's rates are still free along the constrained directions: a start with a free
    "constraint velocity", which the optimiser turns into energy through the constraint torques.
    At later nodes φ(q_k) = φ(q_{k−1}) = 0 bounds J_c q̇_k to O(h) already, and an exact row
    there would over-determine the collocation."""
    k = node_symbols(sizes, "")
    return kernel("joint_constraint_rate", [k], p, _at(dyn, dyn.Jc @ dyn.v, k))


def final_bounds_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, joint_rows: list[int],
                        body_angles: list[tuple[str, int]], rolled: list[str] | None = None) -> ca.Function:
    """At one node (the last): the joint-space coordinates ``joint_rows`` (``joint_angle``
    rows), then the world Euler angle ``index`` of each (body, index) in ``body_angles``
    (``Orientation.angles``: q entries in absolute coordinates, expressions of q in relative
    ones), then sin θ2 of the middle angle (world roll for ZXY) of each body in ``rolled``
    (``rotations.middle_angle_sine`` of its world rotation: an entry of R, smooth everywhere), to
    be bounded."""
    k = node_symbols(sizes, "")
    frames = dyn.coords.frames
    parts = [dyn.coords.joint_angle[i] for i in joint_rows]
    parts += [frames[body].orientation.angles[i] for body, i in body_angles]
    parts += [middle_angle_sine(frames[b].orientation.sequence, frames[b].orientation.matrix) for b in rolled or ()]
    return kernel("final_bounds", [k], p, _at(dyn, ca.vertcat(*parts), k))


def range_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, rows: list[int]) -> ca.Function:
    """Joint coordinates ``rows`` at one node, to be bounded (absolute formulation only).

    In relative coordinates a joint angle is a coordinate and its range is a variable bound;
    in absolute coordinates it is a difference of two coordinates, hence a constraint (seed §3.2.2).
    """
    k = node_symbols(sizes, "")
    return kernel("range_of_motion", [k], p, _at(dyn, dyn.coords.joint_angle, k)[rows])


def torque_speed_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX,
                        limits: list[tuple[int, int, float, float]]) -> ca.Function:
    """Motor torque–speed limits, two rows ≥ 0 per (u index, joint row, τ_max, ω_max):

    τ_max(1 − ω/ω_max) − u ≥ 0 and u + τ_max(1 + ω/ω_max) ≥ 0, ω the joint rate
    (``joint_rate_expression``). In space "joint" means one coordinate of an actuated joint
    (u index and joint-space row of that coordinate).
    """
    k = node_symbols(sizes, "")
    omega = _at(dyn, joint_rate_expression(dyn), k)
    rows = []
    for ui, row, tau, w_max in limits:
        u, w = k["u"][ui], omega[row]
        rows += [tau * (1 - w / w_max) - u, u + tau * (1 + w / w_max)]
    return kernel("torque_speed", [k], p, ca.vertcat(*rows))


def contact_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, ground: ca.SX) -> ca.Function:
    """Per contact and node, K + 4 rows (``contact_row_names``): height ≥ 0, friction cone ≥ 0,
    γ + d_kᵀ v_t ≥ 0 (one row per direction k), and the friction and slip complementarity
    products minus their penalties ≤ 0 (``contact_row_bounds``)."""
    k = node_symbols(sizes, "")
    basis = friction_basis(dyn)
    n = len(dyn.coords.model.contacts)
    pos = _split_contacts(_at(dyn, dyn.contact_position, k), n)
    vel = _split_contacts(_at(dyn, dyn.contact_velocity, k), n)
    rows = []
    for i, contact in enumerate(dyn.coords.model.contacts):
        fn, gamma = k["f_n"][i], k["slip"][i]
        friction = [k[b][i] for b in basis.blocks]
        margin = contact.friction * fn
        for f in friction:
            margin = margin - f
        terms = [gamma, *(vel[i][0][j] for j in range(basis.tangent_dimension))]
        # γ + d_kᵀ v_t, built afresh for its row and for its product (as the kernel always was)
        slips = [combine([1.0, *d], terms) for d in basis.directions]
        products = [f * combine([1.0, *d], terms) for f, d in zip(friction, basis.directions)]
        velocity_product = products[0]
        for term in products[1:]:
            velocity_product = velocity_product + term
        rows += [pos[i][1] - ground, margin, *slips, margin * gamma - k["pen_friction"][i],
                 velocity_product - k["pen_slip"][i]]
    return kernel("contact", [k], p, ca.vertcat(*rows))


def contact_row_names(contact: str, basis: FrictionBasis) -> tuple[str, ...]:
    """Names of one contact's rows of the ``contact`` block, in kernel order."""
    return (f"{contact}.height", f"{contact}.cone", *(f"{contact}.slip{label}" for label in basis.labels),
            f"{contact}.cone_slip_product", f"{contact}.friction_velocity_product")


def contact_row_bounds(basis: FrictionBasis) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(lower, upper) of one contact's rows: height, cone and slip rows ≥ 0, products ≤ 0."""
    inf = float("inf")
    nonneg = 2 + basis.K
    return (0.0,) * nonneg + (-inf, -inf), (inf,) * nonneg + (0.0, 0.0)


def clearance_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, ground: ca.SX) -> ca.Function:
    """Height above the ground of every body-frame origin (its parent joint), ≥ 0: in a model
    with ground contacts no joint may pass through the ground, only contact points touch it."""
    k = node_symbols(sizes, "")
    frames = dyn.coords.frames
    heights = ca.vertcat(*[frames[b.name].origin[2] for b in dyn.coords.model.bodies])
    return kernel("clearance", [k], p, _at(dyn, heights, k) - ground)


def contact_complementarity_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX,
                                   ground: ca.SX) -> ca.Function:
    """f_n · (height − ground) − π_c ≤ 0 per contact, force and height of the same node.

    With backward Euler the force of node k acts over the interval (k − 1, k] that ends at
    q_k, so it must vanish when the contact point is off the ground at node k. (Pairing it with
    node k + 1, as a forward-Euler scheme would, lets a foot push on the ground one node before
    it lands, which optimisers exploit to "tap" the ground in flight.)
    """
    k = node_symbols(sizes, "")
    n = len(dyn.coords.model.contacts)
    points = _split_contacts(_at(dyn, dyn.contact_position, k), n)
    rows = [k["f_n"][i] * (points[i][1] - ground) - k["pen_contact"][i] for i in range(n)]
    return kernel("contact_complementarity", [k], p, ca.vertcat(*rows))


def distance_kernel(dyn: Dynamics, sizes: dict[str, int], p: ca.SX, x_start: ca.SX,
                    distance: ca.SX) -> ca.Function:
    """Floating-base x at the last node minus (initial x + distance), ≥ 0."""
    k = node_symbols(sizes, "")
    return kernel("distance", [k], p, k["q"][0] - x_start - distance)


def effort_kernel(sizes: dict[str, int], p: ca.SX, h: ca.SX, weight: ca.SX) -> ca.Function:
    """Actuator effort of one node, weight · h_k · ‖u_k‖² (summed over all nodes)."""
    k = node_symbols(sizes, "")
    return _cost("effort", k, p, weight * step(k, h) * ca.sumsqr(k["u"]))


def time_kernel(sizes: dict[str, int], p: ca.SX, h: ca.SX, weight: ca.SX) -> ca.Function:
    """Duration of one interval, weight · h_k (summed over the N − 1 intervals)."""
    k = node_symbols(sizes, "")
    return _cost("time", k, p, weight * step(k, h))


def penalty_kernel(sizes: dict[str, int], p: ca.SX, p0: ca.SX, weights: ca.SX) -> ca.Function:
    """Contact penalties of one node, P0 · Σ_contacts (w_c π_c + w_f π_f + w_s π_s)."""
    k = node_symbols(sizes, "")
    total = weights[0] * ca.sum1(k["pen_contact"]) + weights[1] * ca.sum1(k["pen_friction"]) \
        + weights[2] * ca.sum1(k["pen_slip"])
    return _cost("penalty", k, p, p0 * total)


def _cost(name: str, k: Node, p: ca.SX, value: ca.SX) -> ca.Function:
    return ca.Function(name, [k.z, p], [value], ["w", "p"], ["f"])
