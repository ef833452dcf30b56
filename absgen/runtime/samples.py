"""A result as a table a controller reads: one row per sample time, named columns, SI units.

``sample_table(result, rate)`` resamples a result at ``rate`` Hz (t = 0, 1/rate, … up to the
motion's duration; without a rate, at the result's own collocation points) by the collocation
scheme's own interpolation, read from the layout (``collocation``: tau, control interpolation,
control points; a layout without it is implicit Euler). Inside an interval of duration h_k
(h·s_k, any mesh), at fraction τ:

- controls u, accelerations a and contact forces: u(τ) = Σ_j ℓ_j(τ) u_j, the Lagrange
  polynomial through the scheme's control points (implicit Euler: the interval's end, held;
  trapezoidal: a straight line; Hermite–Simpson: the quadratic through its three points;
  Radau IIA: the quadratic through its three collocation points);
- states: x(τ) = x_0 + h_k Σ_j (∫_0^τ ℓ_j) f_j with (x, f) = (q, v) and (v, a): the
  collocation polynomial, whose values at the points are the scheme's own defect equations
  (its integration matrix A), so it meets the solution at every point to within the solve's
  defect residual (implicit Euler: straight lines; trapezoidal: quadratics; Hermite–Simpson:
  the cubic Hermite of the interval; Radau IIA: the cubic through its four points).

A sample within 1e-9 of an interval's length of a collocation point takes that point's values
exactly. A sample at an interval's end belongs to that interval (backward Euler's held u).
Joint angles and rates are the joint-space maps of the interpolated q and v (the result's
solver, or q itself where ``joints_are_q``, or a caller's function); contact positions the
world points of the contacts at the interpolated q (a caller's function: they need the model's
kinematics, ``absgen.physics.evaluate``). numpy only, as every runtime module.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import mesh as _mesh

SNAP = 1e-9
"""A sample this close to a collocation point (as a fraction of its interval) takes its values."""

MAX_ROWS = 10_000_000
"""Most rows a table may have (a typo in --rate should not fill the disk)."""

JointMap = Callable[[np.ndarray, np.ndarray], "tuple[np.ndarray, np.ndarray]"]
PointMap = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Interpolation:
    """How a layout's scheme reads between its points: ``tau`` (stride + 1 fractions of an
    interval) and ``points`` (indices into tau through which u, a and the state derivatives
    are interpolated)."""

    scheme: str
    tau: tuple[float, ...]
    points: tuple[int, ...]
    control_interpolation: str

    @property
    def stride(self) -> int:
        return len(self.tau) - 1


def interpolation_of(layout: dict[str, Any]) -> Interpolation:
    """The Interpolation of a layout (its ``collocation`` entry, implicit Euler without one)."""
    entry = layout.get("collocation")
    if not entry:
        return Interpolation("implicit_euler", (0.0, 1.0), (1,), "zero_order_hold_end")
    tau = tuple(float(t) for t in entry["tau"])
    kind = entry.get("control_interpolation")
    last = len(tau) - 1
    if kind == "zero_order_hold_end":
        points: tuple[int, ...] = (last,)
    elif kind == "linear":
        points = (0, last)
    elif kind == "lagrange":
        points = tuple(int(i) for i in entry["control_points"])
        if not points or any(not 0 <= i <= last for i in points) or len(set(points)) != len(points):
            raise ValueError(f"layout collocation control_points: {list(points)} are not distinct "
                             f"indices of the {last + 1} points")
    else:
        raise ValueError(f"layout collocation control_interpolation: {kind!r} is not one this "
                         "runtime knows (zero_order_hold_end, linear, lagrange); use the absgen "
                         "that solved it")
    return Interpolation(str(entry.get("scheme")), tau, points, str(kind))


def _basis(nodes: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ℓ_j(τ), ∫_0^τ ℓ_j) for the Lagrange basis over ``nodes``: two (len(tau) × len(nodes))."""
    P = np.polynomial.polynomial
    values, integrals = [], []
    for j, node in enumerate(nodes):
        others = np.delete(nodes, j)
        coefficients = P.polyfromroots(others) / np.prod(node - others) if others.size else np.ones(1)
        values.append(P.polyval(tau, coefficients))
        integrals.append(P.polyval(tau, P.polyint(coefficients)))
    return np.array(values).T, np.array(integrals).T


def sample_times(result: Any, rate: float | None) -> np.ndarray:
    """t = k / rate for k = 0, 1, … while t ≤ the duration (plus 1e-9 of a sample), or the
    result's own point times without a rate."""
    t = result.t
    if rate is None:
        return t.copy()
    if not (isinstance(rate, numbers.Real) and not isinstance(rate, bool) and math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate: expected a finite number of samples per second > 0, got {rate!r}")
    count = math.floor(t[-1] * rate + 1e-9) + 1
    if count > MAX_ROWS:
        raise ValueError(f"rate: {rate:g} Hz over {t[-1]:g} s gives {count} rows, more than the "
                         f"{MAX_ROWS} allowed; choose a lower rate")
    return np.arange(count) / float(rate)


def resample(result: Any, times: np.ndarray) -> dict[str, np.ndarray]:
    """Every per-node block of ``result`` at ``times`` (s, within [0, duration]), by the
    scheme's interpolation (module docstring): q and v as states, every other block (a, u,
    forces, Tc, s, …) as a control. Returns block name → (len(times) × size)."""
    lay = result.layout
    scheme = interpolation_of(lay)
    stride = scheme.stride
    if stride != _mesh.stride_of(lay):
        raise ValueError(f"layout collocation: tau has {stride + 1} points but the blocks' stride is "
                         f"{_mesh.stride_of(lay)}")
    t = result.t
    times = np.asarray(times, dtype=float)
    if times.size and (times.min() < -SNAP * (t[1] - t[0]) or times.max() > t[-1] * (1 + 1e-12) + 1e-12):
        raise ValueError(f"times: expected values in [0, {t[-1]:g}] s (the motion's duration)")
    ends = t[::stride]
    intervals = ends.size - 1
    k = np.clip(np.searchsorted(ends, times, side="left") - 1, 0, intervals - 1)
    h = ends[k + 1] - ends[k]
    tau = np.clip((times - ends[k]) / h, 0.0, 1.0)
    nodes = np.array([scheme.tau[i] for i in scheme.points])
    value, integral = _basis(nodes, tau)
    start = k * stride
    columns = [start + i for i in scheme.points]  # each (samples,): the rows of the points used

    def control(block: np.ndarray) -> np.ndarray:
        return sum(value[:, [j]] * block[rows] for j, rows in enumerate(columns))

    def state(x: np.ndarray, f: np.ndarray) -> np.ndarray:
        return x[start] + h[:, None] * sum(integral[:, [j]] * f[rows] for j, rows in enumerate(columns))

    names = [b["name"] for b in lay["node"]]
    out = {name: control(result[name]) for name in names if name not in ("q", "v") and result[name].shape[1]}
    out["q"] = state(result["q"], result["v"])
    out["v"] = state(result["v"], result["a"])
    # at a collocation point: the solution's own values
    offsets = np.array(scheme.tau)
    nearest = np.argmin(np.abs(tau[:, None] - offsets[None, :]), axis=1)
    on_point = np.abs(tau - offsets[nearest]) <= SNAP
    if on_point.any():
        rows = (start + nearest)[on_point]
        for name, values in out.items():
            values[on_point] = result[name][rows]
    return out


@dataclass
class Table:
    """Named columns of equal length (``columns``, in order), with each column's unit and a
    sentence saying what it holds."""

    columns: dict[str, np.ndarray]
    units: dict[str, str]
    descriptions: dict[str, str]

    @property
    def rows(self) -> int:
        return len(next(iter(self.columns.values())))

    def add(self, name: str, values: np.ndarray, unit: str, description: str) -> None:
        self.columns[name] = np.asarray(values, dtype=float)
        self.units[name] = unit
        self.descriptions[name] = description


def coordinate_units(lay: dict[str, Any], key: str) -> tuple[list[str], bool]:
    """(units, read from the layout?) for ``coordinates`` or ``joint_coordinates``: the
    layout's ``coordinate_units`` / ``joint_coordinate_units``; a layout written before them
    gets "m" for names ending in .x, .y or .z and "rad" otherwise (False: guessed)."""
    names = lay.get(key) or []
    given = lay.get("coordinate_units" if key == "coordinates" else "joint_coordinate_units")
    if isinstance(given, list) and len(given) == len(names) and all(u in ("m", "rad") for u in given):
        return list(given), True
    return ["m" if n.endswith((".x", ".y", ".z")) else "rad" for n in names], False


def _rate(unit: str) -> str:
    return f"{unit}/s"


def sample_table(result: Any, rate: float | None = None, joints: JointMap | None = None,
                 contact_points: PointMap | None = None) -> Table:
    """The columns of ``absgen export`` (docs/export.md): ``t``; ``q.<coordinate>`` and
    ``v.<coordinate>`` for every coordinate of q, ``a.<coordinate>``; ``joint.<joint
    coordinate>`` and ``joint_rate.<…>``; ``u.<actuated coordinate>``; per contact
    ``force.<contact>.x|y|z`` (world, N) and ``position.<contact>.x|y|z`` (world, m).

    joints: (q, v) rows → (joint coordinates, joint rates); default the result's solver, or q
    itself where the layout says so. contact_points: q rows → (rows × contacts × dimension)
    world points; needed when the model has contacts. ValueError says what is missing."""
    lay = result.layout
    contacts = list(lay.get("contacts") or [])
    joints = joints or _default_joints(result)
    if contacts and contact_points is None:
        raise ValueError("the contact positions need the model's kinematics: pass the model "
                         "(Result.to_frame(model=...), absgen export --model MODEL.yaml)")
    times = sample_times(result, rate)
    values = resample(result, times)
    table = Table({}, {}, {})
    table.add("t", times, "s", "time since the motion's start")
    names = list(lay.get("coordinates") or _names(lay, "q"))
    units, _ = coordinate_units(lay, "coordinates")
    for block, suffix, text in (("q", "", "coordinate"), ("v", "/s", "rate of coordinate"),
                                ("a", "/s^2", "acceleration of coordinate")):
        for i, (name, unit) in enumerate(zip(names, units)):
            table.add(f"{block}.{name}", values[block][:, i], unit + suffix,
                      f"{text} {name} of q ({lay['formulation']} formulation)")
    angles, rates = joints(values["q"], values["v"])
    joint_units, _ = coordinate_units(lay, "joint_coordinates")
    for i, (name, unit) in enumerate(zip(lay.get("joint_coordinates") or [], joint_units)):
        table.add(f"joint.{name}", angles[:, i], unit, f"joint coordinate {name} of the interpolated q")
    for i, (name, unit) in enumerate(zip(lay.get("joint_coordinates") or [], joint_units)):
        table.add(f"joint_rate.{name}", rates[:, i], _rate(unit), f"rate of joint coordinate {name}")
    unit_of = dict(zip(lay.get("joint_coordinates") or [], joint_units))
    for i, name in enumerate(_names(lay, "u")):
        unit = "N" if unit_of.get(name) == "m" else "N*m"  # a force along a translation
        table.add(f"u.{name}", values["u"][:, i], unit, f"actuator {'force' if unit == 'N' else 'torque'} of {name}")
    if contacts:
        forces = world_forces(lay, values)
        points = np.asarray(contact_points(values["q"]), dtype=float)
        axes = "xyz" if int(lay.get("dimension", 2)) == 3 else "xz"
        for c, name in enumerate(contacts):
            for d, axis in enumerate(axes):
                table.add(f"force.{name}.{axis}", forces[:, c, d], "N",
                          f"ground force on contact {name}, world {axis}")
            for d, axis in enumerate(axes):
                table.add(f"position.{name}.{axis}", points[:, c, d], "m",
                          f"world {axis} of contact {name}")
    return table


def world_forces(lay: dict[str, Any], values: dict[str, np.ndarray]) -> np.ndarray:
    """Each contact's ground force in world axes, N: λ = m·g₀ (Σ_k f_k d_k, f_n) with the layout's
    friction basis (directions d_k in the ground plane, one block per direction), as the audit
    reads it. (samples × contacts × dimension)."""
    basis = lay.get("friction_basis") or {"directions": [[1.0], [-1.0]], "blocks": ["f_pos", "f_neg"]}
    directions = np.array(basis["directions"], dtype=float)
    tangential = sum(values[block][:, :, None] * directions[k][None, None, :]
                     for k, block in enumerate(basis["blocks"]))
    normal = values["f_n"][:, :, None]
    return float(lay["force_scale"]) * np.concatenate([tangential, normal], axis=2)


def _names(lay: dict[str, Any], block: str) -> list[str]:
    entry = next((b for b in lay["node"] if b["name"] == block), None)
    if entry is None:
        return []
    return list(entry.get("names") or [f"{block}{i}" for i in range(entry["size"])])


def _default_joints(result: Any) -> JointMap:
    if getattr(result, "solver", None) is not None:
        return lambda q, v: result.solver.joints_of_q(q, v)
    if result.layout.get("joints_are_q"):
        return lambda q, v: (q.copy(), v.copy())
    raise ValueError("the joint angles of this result need its joint-space maps: attach its "
                     "solver (Result.load(path, solver=absgen.load(FOLDER)), absgen export "
                     "--solver DIR) or pass its model (absgen export --model MODEL.yaml)")
