"""Carrying a solution over between formulations of one model and task (``Solver.guess_from``):
x through joint coordinates, multipliers through the coordinate maps so that λᵀg is unchanged.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .blocks import block_slice, find, problem_text
from .result import Start
from .values import vector

if TYPE_CHECKING:
    from .solver import Solver


def carry_over_problem(src: Mapping[str, Any], dst: Mapping[str, Any]) -> str | None:
    """Why a solution of ``src`` cannot be carried over to ``dst`` (None: it can)."""
    for key in ("model", "N", "joints", "collocation", "mesh"):
        if src.get(key) != dst.get(key):
            return f"{key} differs ({src.get(key)!r} vs {dst.get(key)!r})"
    src_params = [(b["name"], b["size"]) for b in src.get("params", ())]
    if src_params != [(b["name"], b["size"]) for b in dst.get("params", ())]:
        return "the parameters differ"
    if src.get("nj") is None or src.get("nj") != dst.get("nj"):
        return f"the joint coordinates differ (nj {src.get('nj')!r} vs {dst.get('nj')!r})"
    return None


def carry_over(src: Mapping[str, Any], target: Solver, x: Any, lam_g: Any, lam_x: Any,
                source: Solver) -> Start:
    """See ``Solver.guess_from``: ``source`` maps the src layout's q to joint coordinates,
    ``target`` (whose layout is dst) maps them on. M_k = J_dst J_src⁺ at node k's joint
    coordinates maps src coordinate changes to dst ones (one constant matrix in the plane)."""
    dst = target.layout
    why = carry_over_problem(src, dst)
    if why is not None:
        raise ValueError(f"cannot carry a solution of {problem_text(src)} over to "
                         f"{problem_text(dst)}: {why}")
    x = vector(x, src["n_x"], "result.x")
    lam_g = vector(lam_g, src["n_g"], "result.lam_g")
    lam_x = vector(lam_x, src["n_x"], "result.lam_x")
    N = dst["N"]
    xs, ls = x.reshape(N, -1), lam_x.reshape(N, -1)
    kinematic, M = _mapped_kinematics(src, xs, source, target)
    xd, ld, carried, reset = _carry_nodes(src, dst, xs, ls, kinematic)
    if "Tc" in reset and fill_constraint_torques(target, xd):
        reset.remove("Tc")
        carried.append("Tc (least squares on the dynamics rows)")
    lam, more_carried, more_reset = _carry_constraints(src, dst, lam_g, M)
    carried += more_carried
    reset += more_reset
    moved = _carry_ranges(src, dst, lam_g, ls, lam, ld)
    if moved:
        carried.append(moved)
        reset.remove("lam_g[range_of_motion]" if "range_of_motion" in _names(dst["constraints"]) else "lam_x[q]")
    return Start(dict(dst), xd.ravel(), lam, ld.ravel(), tuple(carried), tuple(reset), target)


def _mapped_kinematics(src: Mapping[str, Any], xs: np.ndarray, source: Solver, target: Solver
                       ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """q, v, a of every node (N × nq_dst each) in the target's coordinates, and M (N × nq_dst ×
    nq_src). Accelerations go through the Jacobians as rates do. The curvature term J̇ · rates
    of a nonlinear map is left out (it is zero for the linear planar maps): it makes the carried
    a the continuous-time image of the source's, but the scheme's velocity defects then disagree
    with it wherever rates are large, and near a body's Euler singularity J̇ θ̇ is huge: on the
    quadruped sprint it raised the carried start's worst defect from 133 to 955 and the
    absolute solve from it diverged (docs/benchmarks.md, "Sprint, solved")."""
    q, v, a = (xs[:, block_slice(src, name)] for name in ("q", "v", "a"))
    joints = source.joints_of_q(q)
    M = target.joint_jacobian(joints) @ np.linalg.pinv(source.joint_jacobian(joints))
    return {"q": target.q_of_joints(joints), "v": apply_maps(M, v), "a": apply_maps(M, a)}, M


def fill_constraint_torques(target: Solver, xd: np.ndarray, params: np.ndarray | None = None) -> bool:
    """Constraint torques T_c (the absolute formulation's, which the relative one has no
    counterpart of) that best balance each point's dynamics rows, M a + h − B u − J_Lᵀ λ − J_cᵀ T_c
    (seed eq. 3.3), at the carried q, v, a, u and contact forces: those rows are linear in T_c,
    so one least-squares solve per point of the compiled Jacobian's T_c columns against the
    rows' values at T_c = 0 gives it, then clipped to the T_c bounds. In place on xd (N × nz);
    False (xd untouched) when the layout has no per-point dynamics block. ``params``: the checked
    parameter vector to evaluate at (None: the defaults)."""
    lay = target.layout
    dyn = next((c for c in lay["constraints"] if c["name"] == "dynamics"), None)
    if dyn is None or dyn.get("arity", 1) != 1:
        return False
    tc = block_slice(lay, "Tc")
    trial = xd.copy()
    trial[:, tc] = 0.0
    flat = trial.ravel()
    named = None if params is None else _named_params(target, params)
    _, g = target.evaluate(flat, named)
    rows, cols, values = target.jacobian(flat, named)
    nz, stride, width, count = lay["nz"], dyn.get("stride", 1), dyn["rows"], dyn["count"]
    local = rows - dyn["offset"]
    instance, row = np.divmod(local, width)
    column = cols - (dyn["first"] + instance * stride) * nz - tc.start
    hit = (local >= 0) & (instance < count) & (column >= 0) & (column < tc.stop - tc.start)
    D = np.zeros((count, width, tc.stop - tc.start))
    np.add.at(D, (instance[hit], row[hit], column[hit]), values[hit])
    lower, upper = target.bounds()
    for i in range(count):
        node = dyn["first"] + i * stride
        residual = g[dyn["offset"] + i * width:dyn["offset"] + (i + 1) * width]
        torques = np.linalg.lstsq(D[i], -residual, rcond=None)[0]
        span = slice(node * nz + tc.start, node * nz + tc.stop)
        xd[node, tc] = np.clip(torques, lower[span], upper[span])
    return True


def _named_params(target: Solver, p: np.ndarray) -> dict[str, np.ndarray]:
    """The parameter vector ``p`` by name, as ``evaluate`` takes it."""
    return {b["name"]: p[b["offset"]:b["offset"] + b["size"]] for b in target.layout["params"]}


def apply_maps(M: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Row k of ``rows`` mapped by M[k] (N × m × n, rows N × n): one matrix product when every
    M[k] is the same (a linear map, as in the plane), so the arithmetic is that of a constant map."""
    if np.all(M == M[0]):
        return rows @ M[0].T
    return np.einsum("kij,kj->ki", M, rows)


def _names(blocks: Iterable[Mapping[str, Any]]) -> list[str]:
    return [b["name"] for b in blocks]


def _carry_nodes(src: Mapping[str, Any], dst: Mapping[str, Any], xs: np.ndarray, ls: np.ndarray,
                 kinematic: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
    """Per-node variables and their bound multipliers in dst: (x, lam_x, carried, reset);
    ``kinematic`` holds q, v and a already mapped to dst (``_mapped_kinematics``)."""
    N = dst["N"]
    xd, ld = np.zeros((N, dst["nz"])), np.zeros((N, dst["nz"]))
    carried, reset = [], []
    for block in dst["node"]:
        sl = block_slice(dst, block["name"])
        if block["name"] in ("q", "v", "a"):
            xd[:, sl] = kinematic[block["name"]]
            carried.append(block["name"])
            reset.append(f"lam_x[{block['name']}]")
        elif _same_block(src["node"], block):
            xd[:, sl], ld[:, sl] = xs[:, block_slice(src, block["name"])], ls[:, block_slice(src, block["name"])]
            carried.append(block["name"])
        else:
            reset.append(block["name"])
    return xd, ld, carried, reset


def _carry_constraints(src: Mapping[str, Any], dst: Mapping[str, Any], lam_g: np.ndarray,
                       M: np.ndarray) -> tuple[np.ndarray, list[str], list[str]]:
    """Constraint multipliers in dst: blocks of the same name and size, mapped (instance i with
    the map M of its first node, ``first`` + i); others zero."""
    lam = np.zeros(dst["n_g"])
    carried, reset = [], []
    for c in dst["constraints"]:
        other = next((o for o in src["constraints"] if (o["name"], o["count"], o["rows"])
                      == (c["name"], c["count"], c["rows"])), None)
        if other is None:
            reset.append(f"lam_g[{c['name']}]")
            continue
        rows = lam_g[other["offset"]:other["offset"] + other["count"] * other["rows"]].reshape(c["count"], -1)
        Ms = M[c["first"]:c["first"] + c["count"] * c.get("stride", 1):c.get("stride", 1)]
        lam[c["offset"]:c["offset"] + c["count"] * c["rows"]] = _map_multipliers(c["name"], rows, Ms).ravel()
        carried.append(f"lam_g[{c['name']}]")
    return lam, carried, reset


def _ranged_q(layout: Mapping[str, Any]) -> list[int]:
    """Entries of q with a finite bound: the ranged joints of a relative layout, in joint order."""
    q = find(layout["node"], "q", "variable block")
    lower, upper = layout["bounds"]["lower"], layout["bounds"]["upper"]
    return [i for i in range(q["size"]) if lower[q["offset"] + i] is not None or upper[q["offset"] + i] is not None]


def _carry_ranges(src: Mapping[str, Any], dst: Mapping[str, Any], lam_g: np.ndarray, ls: np.ndarray,
                  lam: np.ndarray, ld: np.ndarray) -> str | None:
    """Joint ranges are constraint rows (range_of_motion, one per ranged joint in joint order) in
    the absolute formulation and bounds on the joint-angle entries of q in the relative one: move
    their multipliers across, in place. Ipopt's stationarity ∇f + ∇g λ − z_L + z_U = 0 with
    g_r = q_i gives z_L − z_U = −λ_r. Returns what was carried, or None."""
    src_rows = next((c for c in src["constraints"] if c["name"] == "range_of_motion"), None)
    dst_rows = next((c for c in dst["constraints"] if c["name"] == "range_of_motion"), None)
    if (src_rows is None) == (dst_rows is None):
        return None
    rows = src_rows or dst_rows
    ranged = _ranged_q(dst if src_rows else src)
    if len(ranged) != rows["rows"] or rows["count"] != dst["N"]:
        return None
    span = slice(rows["offset"], rows["offset"] + rows["count"] * rows["rows"])
    q = find(dst["node"] if src_rows else src["node"], "q", "variable block")
    cols = [q["offset"] + i for i in ranged]
    if src_rows is not None:
        ld[:, cols] = -lam_g[span].reshape(rows["count"], rows["rows"])
        return "lam_x[q] (from lam_g[range_of_motion])"
    lam[span] = (-ls[:, cols]).ravel()
    return "lam_g[range_of_motion] (from lam_x[q])"


def _same_block(blocks: list[dict[str, Any]], block: Mapping[str, Any]) -> bool:
    return any((b["name"], b["size"], b.get("names")) == (block["name"], block["size"], block.get("names"))
               for b in blocks)


def _map_multipliers(name: str, rows: np.ndarray, Ms: np.ndarray) -> np.ndarray:
    """Multipliers of one block, one row per instance, in the destination formulation; Ms holds
    each instance's coordinate map M (count × nq × nq).

    With g_dst = T g_src, λ_dstᵀ g_dst = λ_srcᵀ g_src needs λ_dst = T⁻ᵀ λ_src. Defect rows are
    coordinate differences (T = diag(M, M)); dynamics rows are generalised forces, which map by
    the transpose of the rate map (T = M⁻ᵀ, so λ_dst = M λ_src); other rows are physical
    quantities shared by both formulations (T = I)."""
    nq = Ms.shape[1]
    square = Ms.shape[1] == Ms.shape[2]
    if name == "dynamics" and rows.shape[1] == nq and square:
        return apply_maps(Ms, rows)
    if name == "defect" and rows.shape[1] == 2 * nq and square:
        # λ = M⁻ᵀ λ_src for each half
        inv_t = np.linalg.inv(Ms[:1]) if np.all(Ms == Ms[0]) else np.linalg.inv(Ms)
        inv_t = np.broadcast_to(np.transpose(inv_t, (0, 2, 1)), Ms.shape)
        return np.hstack([apply_maps(inv_t, rows[:, :nq]), apply_maps(inv_t, rows[:, nq:])])
    return rows
