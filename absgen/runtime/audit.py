"""The physics audit of a result: how far the optimised motion is from the true dynamics.

Every interval (k − 1, k] of the mesh is re-simulated from its starting node's state
(q_{k−1}, q̇_{k−1}) with an adaptive Dormand–Prince 5(4) integrator (written here with numpy;
relative and absolute tolerance ``INTEGRATOR_TOLERANCE``) of the true dynamics

    M(q) q̈ + C(q, q̇) q̇ + G(q) = B u(t) + J_Lᵀ λ(t) + J_cᵀ T_c,

whose terms come from the solver's compiled ``<name>_dynamics_terms`` (no casadi), under the
scheme's own interpolation of the inputs u and the contact forces λ over the interval
(``SCHEMES``; implicit Euler: the values of the interval's END node, constant). In absolute
coordinates T_c is solved at every stage from the KKT system [[M, J_cᵀ], [J_c, 0]] [q̈; −T_c] =
[B u + J_Lᵀ λ − h; −J̇_c q̇], so φ̈ = 0; the starting rates are first projected onto J_c q̇ = 0
(the impulse of the ideal constraints, ``start_constraint_rate`` reports what it removed), so φ
stays 0 (``constraint_drift`` reports the largest |φ| met). The re-simulated end state is
compared with the optimised (q_k, q̇_k) in joint coordinates (rad, or m for translations), and
the energy balance of the optimised nodes is checked: the change in mechanical energy
E = T + V from node k − 1 to k against the work of the actuators ∫ uᵀBᵀq̇ dt and of the contact
forces ∫ λᵀJ_L q̇ dt along the re-simulated motion (the constraint torques do no work).

Pass: every interval's joint-space position error ≤ POSITION_TOLERANCE (1 mm / 1 mrad) and
energy error ≤ ENERGY_TOLERANCE (1 %) of the motion's energy scale (``energy_scale``). What the
audit cannot see: whether contact forces respect complementarity and the friction cone (the
consistency report, absgen.analysis.consistency, does), ground penetration between nodes, and errors
that cancel within one interval.

This module needs only numpy: codegen copies it into every generated folder (in
its ``_absgen_runtime/`` package), so a result audits with only numpy and cffi installed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

POSITION_TOLERANCE = 1e-3
"""Largest joint-space position error of one interval that passes: 1 mm for a translation,
1 mrad for an angle (the same number in SI units). At 1 m from a joint, 1 mrad is 1 mm at the
tip: a robot's tracking error budget, and 20–50 times finer than the errors found on the
examples at their default meshes."""

ENERGY_TOLERANCE = 0.01
"""Largest energy error of one interval that passes, as a fraction of ``energy_scale``: 1 %,
where the issue found the optimised pendulum2 gaining 24 J in one interval of a 10 J motion."""

INTEGRATOR_TOLERANCE = 1e-9
"""Relative and absolute local error tolerance of the re-simulation (SI units): a million
times below POSITION_TOLERANCE, so the audit's own error never decides a verdict."""

MAX_STEPS = 5000
"""Accepted plus rejected integrator steps allowed per interval; an interval needing more
(a stiff or exploding motion) is reported unresolved and fails."""

DEFAULT_SCHEME = "implicit_euler"


@dataclass(frozen=True)
class IntervalInputs:
    """What acts over one interval, as functions of τ = (t − t_start) / duration ∈ [0, 1]:
    the actuator inputs u (nu,) and the world contact forces λ (nl,), N."""

    u: Callable[[float], np.ndarray]
    lam: Callable[[float], np.ndarray]


def implicit_euler_inputs(u: np.ndarray, lam: np.ndarray, i: int) -> IntervalInputs:
    """Implicit (backward) Euler: over interval i (nodes i → i + 1) the END node's u and λ act,
    constant (the dynamics hold at node i + 1 with them, and q̇_{i+1}, q̈_{i+1} integrate back)."""
    u_end, lam_end = u[i + 1].copy(), lam[i + 1].copy()
    return IntervalInputs(lambda tau: u_end, lambda tau: lam_end)


def trapezoidal_inputs(u: np.ndarray, lam: np.ndarray, i: int) -> IntervalInputs:
    """Trapezoidal collocation: u and λ linear between the interval's two nodes."""
    u0, u1, l0, l1 = u[i].copy(), u[i + 1].copy(), lam[i].copy(), lam[i + 1].copy()
    return IntervalInputs(lambda tau: (1 - tau) * u0 + tau * u1, lambda tau: (1 - tau) * l0 + tau * l1)


SCHEMES: dict[str, Callable[[np.ndarray, np.ndarray, int], IntervalInputs]] = {
    "implicit_euler": implicit_euler_inputs,
    "trapezoidal": trapezoidal_inputs,
}
"""Scheme name (layout.json ``collocation.scheme``) → its interpolation of u and λ over
interval i, from the per-node arrays u (N × nu) and λ (N × nl). A new collocation scheme adds its
entry here (interior collocation points read their own node blocks the same way)."""


def lagrange_weights(nodes: tuple[float, ...] | list[float], x: float) -> list[float]:
    """Weights ℓ_j(x) of the Lagrange polynomial through ``nodes``: p(x) = Σ_j ℓ_j(x) y_j (the one
    rule: the collocation schemes and mesh refinement use it too, absgen.nlp.schemes)."""
    weights = []
    for j, xj in enumerate(nodes):
        w = 1.0
        for m, xm in enumerate(nodes):
            if m != j:
                w *= (x - xm) / (xj - xm)
        weights.append(w)
    return weights


def control_weights(kind: str, tau: list[float], points: list[int], x: float) -> list[tuple[int, float]]:
    """(point of a mesh interval, weight) of a scheme's control interpolation (layout.json
    ``collocation`` ``control_interpolation``: zero_order_hold_end, linear or lagrange through
    ``points``) at fraction ``x`` of the interval whose points sit at ``tau``."""
    stride = len(tau) - 1
    if kind == "zero_order_hold_end":
        return [(stride, 1.0)]
    if kind == "linear":
        return [(0, 1.0 - x), (stride, x)]
    return list(zip(points, lagrange_weights([tau[p] for p in points], x)))


def table_inputs(entry: Mapping[str, Any], u: np.ndarray, lam: np.ndarray, i: int) -> IntervalInputs:
    """A multi-point scheme (layout.json ``collocation``: tau, stride, control_interpolation,
    control_points): audit interval i runs between consecutive points i → i + 1, the j-th
    sub-interval (j = i mod stride) of mesh interval m = i div stride, so τ of the sub-interval
    maps to τ_mesh = tau_j + τ (tau_{j+1} − tau_j); u and λ are the scheme's interpolation over
    the mesh interval's points (every point carries its forces), e.g. the Lagrange polynomial
    through Hermite–Simpson's three points or through Radau's three collocation points."""
    stride, tau = int(entry["stride"]), [float(t) for t in entry["tau"]]
    m, j = divmod(i, stride)
    first = m * stride
    kind = entry["control_interpolation"]
    points = [int(p) for p in entry.get("control_points", range(stride + 1))]

    def weights(t: float) -> list[tuple[int, float]]:
        x = tau[j] + t * (tau[j + 1] - tau[j])
        return [(first + p, w) for p, w in control_weights(kind, tau, points, x)]

    def at(values: np.ndarray) -> Callable[[float], np.ndarray]:
        return lambda t: sum((w * values[k] for k, w in weights(t)), np.zeros(values.shape[1]))

    return IntervalInputs(at(u.copy()), at(lam.copy()))


def scheme_of(layout: Mapping[str, Any]) -> str:
    """The collocation scheme a layout was built with: ``layout["collocation"]["scheme"]`` (or a
    plain string there); layouts written before schemes existed are implicit Euler."""
    entry = layout.get("collocation")
    if entry is None:
        return DEFAULT_SCHEME
    return entry if isinstance(entry, str) else str(entry.get("scheme", DEFAULT_SCHEME))


def interval_durations(result: Any) -> np.ndarray:
    """Duration of every interval (N − 1,), s, from the result's node times (``Result.t``, which
    reads the mesh from the layout: h·s_k with time scaling, h otherwise)."""
    return np.diff(np.asarray(result.t, dtype=float))


def contact_forces(result: Any) -> np.ndarray:
    """World contact forces λ (N × nl), N, from the contact blocks: per contact the tangential
    Σ_k f_k d_k and then the normal f_n, times the model's weight (layout ``force_scale``), in
    the order of the dynamics' J_L rows. (N × 0) without contacts."""
    lay = result.layout
    contacts = lay.get("contacts") or []
    N = lay["N"]
    if not contacts:
        return np.zeros((N, 0))
    basis = lay.get("friction_basis") or {"directions": [[1.0], [-1.0]], "blocks": ["f_pos", "f_neg"]}
    directions = np.asarray(basis["directions"], dtype=float)                    # K × dt
    friction = np.stack([result[b] for b in basis["blocks"]], axis=-1)            # N × nc × K
    tangential = friction @ directions                                            # N × nc × dt
    forces = np.concatenate([tangential, result["f_n"][:, :, None]], axis=-1)     # N × nc × (dt + 1)
    return float(lay["force_scale"]) * forces.reshape(N, -1)


@dataclass(frozen=True)
class Audit:
    """The audit of one result. Interval i (0 … N − 2) runs from node i to node i + 1.

    Per interval (arrays of N − 1): ``position_error`` and ``velocity_error`` (largest absolute
    joint-space difference, re-simulated minus optimised, at the interval's end: rad or m, rad/s
    or m/s; ``joint_position_error`` (N − 1 × nj) keeps the signs), ``delta_energy`` (E at node
    i + 1 minus E at node i, of the optimised states, J), ``work_actuators`` and ``work_contacts``
    (along the re-simulation, J), ``energy_error`` = delta_energy − work (energy from nowhere),
    ``simulation_residual`` (the re-simulation's own energy balance, ≈ 0: a check of the audit),
    ``constraint_drift`` (largest |φ| along the re-simulation; 0 without constraints),
    ``start_constraint_rate`` (|J_c q̇_i| removed at the start), ``steps`` (integrator steps),
    ``resolved`` (False where the integrator gave up or met non-finite numbers).
    ``q_end``, ``v_end`` (N − 1 × nq): the re-simulated end states.
    """

    scheme: str
    t: np.ndarray
    duration: np.ndarray
    coordinates: tuple[str, ...]
    joint_position_error: np.ndarray
    position_error: np.ndarray
    velocity_error: np.ndarray
    delta_energy: np.ndarray
    work_actuators: np.ndarray
    work_contacts: np.ndarray
    energy_error: np.ndarray
    simulation_residual: np.ndarray
    constraint_drift: np.ndarray
    start_constraint_rate: np.ndarray
    steps: np.ndarray
    resolved: np.ndarray
    q_end: np.ndarray
    v_end: np.ndarray
    energy_scale: float
    position_tolerance: float = POSITION_TOLERANCE
    energy_tolerance: float = ENERGY_TOLERANCE
    elapsed: float = field(default=0.0, compare=False)

    @property
    def energy_limit(self) -> float:
        """The largest energy error that passes, J: energy_tolerance × energy_scale."""
        return self.energy_tolerance * self.energy_scale

    @property
    def position_ok(self) -> np.ndarray:
        return self.resolved & (self.position_error <= self.position_tolerance)

    @property
    def energy_ok(self) -> np.ndarray:
        return self.resolved & (np.abs(self.energy_error) <= self.energy_limit)

    @property
    def failing(self) -> np.ndarray:
        """Indices of the intervals that fail (position, energy or unresolved)."""
        return np.flatnonzero(~(self.position_ok & self.energy_ok))

    @property
    def passed(self) -> bool:
        return self.failing.size == 0

    @property
    def total_energy_error(self) -> float:
        """E_last − E_first − total work: the whole motion's energy from nowhere, J."""
        return float(np.sum(self.energy_error))

    def score(self) -> np.ndarray:
        """Per interval, the larger of position error / its tolerance and |energy error| / its
        limit (> 1 fails); infinite where unresolved."""
        with np.errstate(invalid="ignore"):
            s = np.maximum(self.position_error / self.position_tolerance,
                           np.abs(self.energy_error) / self.energy_limit)
        return np.where(self.resolved, s, math.inf)

    def worst(self, n: int = 3) -> list[int]:
        """The n intervals with the largest score, worst first."""
        return [int(i) for i in np.argsort(-self.score(), kind="stable")[:n]]

    def interval_text(self, i: int) -> str:
        """``nodes 9->10 (t 0.360->0.400 s)`` for interval i (ASCII: it reaches terminals)."""
        return f"nodes {i}->{i + 1} (t {self.t[i]:.3f}->{self.t[i + 1]:.3f} s)"

    def summary(self) -> str:
        """One line: the verdict, the worst position error with its interval and coordinate, and
        the worst energy error against its limit."""
        verdict = "PASS" if self.passed else "FAIL"
        if not self.resolved.all():
            bad = np.flatnonzero(~self.resolved)
            return (f"audit {verdict}: {bad.size} interval(s) could not be re-simulated, first "
                    f"{self.interval_text(int(bad[0]))}")
        ip = int(np.argmax(self.position_error))
        coord = self.coordinates[int(np.argmax(np.abs(self.joint_position_error[ip])))] if self.coordinates else "?"
        ie = int(np.argmax(np.abs(self.energy_error)))
        return (f"audit {verdict}: worst position error {self.position_error[ip]:.3g} ({coord}) at "
                f"{self.interval_text(ip)}, tolerance {self.position_tolerance:g}; worst energy error "
                f"{self.energy_error[ie]:+.3g} J at {self.interval_text(ie)}, limit {self.energy_limit:.3g} J "
                f"({100 * self.energy_tolerance:g} % of {self.energy_scale:.3g} J); "
                f"{self.failing.size}/{self.position_error.size} intervals fail")

    def short(self) -> list[str]:
        """Two lines for a terminal (``absgen solve``): the verdict with its tolerances, then the
        worst position and energy errors with their intervals."""
        head = (f"{'PASS' if self.passed else 'FAIL'}: {self.failing.size}/{self.position_error.size} "
                f"intervals fail (position <= {self.position_tolerance:g} m or rad, energy <= "
                f"{100 * self.energy_tolerance:g} % of {self.energy_scale:.3g} J), {1e3 * self.elapsed:.0f} ms")
        if not self.resolved.all():
            bad = np.flatnonzero(~self.resolved)
            return [head, f"{bad.size} interval(s) could not be re-simulated, first {self.interval_text(int(bad[0]))}"]
        ip, ie = int(np.argmax(self.position_error)), int(np.argmax(np.abs(self.energy_error)))
        coord = self.coordinates[int(np.argmax(np.abs(self.joint_position_error[ip])))] if self.coordinates else "?"
        worst = (f"worst position error {self.position_error[ip]:.3g} ({coord}) at {self.interval_text(ip)}; "
                 f"worst energy error {self.energy_error[ie]:+.3g} J at {self.interval_text(ie)}")
        return [head, worst]


def audit(result: Any, position_tolerance: float = POSITION_TOLERANCE,
          energy_tolerance: float = ENERGY_TOLERANCE) -> Audit:
    """Audit ``result`` (see the module docstring) with its solver (``result.solver``), whose
    compiled dynamics terms and joint-space maps it uses."""
    for name, value in (("position_tolerance", position_tolerance), ("energy_tolerance", energy_tolerance)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                or not math.isfinite(value) or value <= 0:
            raise ValueError(f"{name}: expected a finite number > 0, got {value!r}")
    solver = getattr(result, "solver", None)
    if solver is None or not hasattr(solver, "_terms_unchecked"):
        raise ValueError("this Result has no solver whose compiled dynamics the audit can use (a loaded "
                         "result does not carry one): Result.load(path, solver=absgen.load(FOLDER)), or "
                         "result.attach(solver); a folder built before the audit existed must be rebuilt")
    start = time.perf_counter()
    lay = result.layout
    scheme = scheme_of(lay)
    entry = lay.get("collocation")
    table = isinstance(entry, Mapping) and "tau" in entry
    if scheme not in SCHEMES and not table:
        raise ValueError(f"the audit does not know the collocation scheme {scheme!r} of this result "
                         f"(known: {', '.join(SCHEMES)}, or a layout collocation table)")
    q, v, u = (np.ascontiguousarray(result[b], dtype=float) for b in ("q", "v", "u"))
    lam = contact_forces(result)
    durations = interval_durations(result)

    def inputs(i: int) -> IntervalInputs:
        return table_inputs(entry, u, lam, i) if table else SCHEMES[scheme](u, lam, i)

    runs = [_simulate_interval(solver, q[i], v[i], durations[i], inputs(i)) for i in range(lay["N"] - 1)]
    return _assemble(result, solver, scheme, q, v, durations, runs, float(position_tolerance),
                     float(energy_tolerance), start)


# ------------------------------------------------------------------------- re-simulation


@dataclass
class _Run:
    """The re-simulation of one interval."""

    q: np.ndarray
    v: np.ndarray
    work_actuators: float
    work_contacts: float
    energy_start: float
    energy_end: float
    drift: float
    start_rate: float
    steps: int
    resolved: bool


def _energy(terms: Mapping[str, Any]) -> float:
    return float(terms["kinetic"] + terms["potential"])


def _project_rates(solver: Any, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float]:
    """q̇ with its J_c q̇ part removed by the ideal constraints' impulse, M-weighted: q̇ + Δ with
    [[M, J_cᵀ], [J_c, 0]] [Δ; μ] = [0; −J_c q̇] (q̇ − M⁻¹J_cᵀ(J_c M⁻¹ J_cᵀ)⁻¹ J_c q̇ where M is
    invertible; the KKT form also where M is definite only on J_c's null space, as maximal
    coordinates' is); and |J_c q̇| before. Unchanged without constraints."""
    terms = solver._terms_unchecked(q, v)
    Jc = terms["Jc"]
    if Jc.shape[0] == 0:
        return v, 0.0
    rate = Jc @ v
    nq, nc = v.size, Jc.shape[0]
    K = np.zeros((nq + nc, nq + nc))
    K[:nq, :nq], K[:nq, nq:], K[nq:, :nq] = terms["M"], Jc.T, Jc
    step = np.linalg.solve(K, np.concatenate([np.zeros(nq), -rate]))[:nq]
    return v + step, float(np.max(np.abs(rate)))


def _acceleration(terms: Mapping[str, Any], u: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """q̈ of the true dynamics: M⁻¹(B u + J_Lᵀ λ − h), or with joint constraints the KKT solve
    [[M, J_cᵀ], [J_c, 0]] [q̈; −T_c] = [B u + J_Lᵀ λ − h; −J̇_c q̇]."""
    rhs = terms["B"] @ u + terms["JL"].T @ lam - terms["h"]
    Jc = terms["Jc"]
    if Jc.shape[0] == 0:
        return np.linalg.solve(terms["M"], rhs)
    nq, nc = rhs.size, Jc.shape[0]
    K = np.zeros((nq + nc, nq + nc))
    K[:nq, :nq], K[:nq, nq:], K[nq:, :nq] = terms["M"], Jc.T, Jc
    return np.linalg.solve(K, np.concatenate([rhs, -terms["Jc_dot_v"]]))[:nq]


def _simulate_interval(solver: Any, q0: np.ndarray, v0: np.ndarray, duration: float,
                       inputs: IntervalInputs) -> _Run:
    """Integrate the true dynamics over one interval from (q0, v0), with the work of the
    actuators and the contact forces as two extra states."""
    nq = q0.size
    failed = _Run(np.full(nq, np.nan), np.full(nq, np.nan), math.nan, math.nan, math.nan, math.nan,
                  math.nan, math.nan, 0, False)
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(v0)) and math.isfinite(duration) and duration > 0):
        return failed
    drift = [0.0]

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, v = y[:nq], y[nq:2 * nq]
        terms = solver._terms_unchecked(np.ascontiguousarray(q), np.ascontiguousarray(v))
        tau = t / duration
        u, lam = inputs.u(tau), inputs.lam(tau)
        a = _acceleration(terms, u, lam)
        if terms["phi"].size:
            drift[0] = max(drift[0], float(np.max(np.abs(terms["phi"]))))
        return np.concatenate([v, a, [u @ (terms["B"].T @ v), lam @ (terms["JL"] @ v)]])

    try:
        with np.errstate(all="ignore"):
            v0p, start_rate = _project_rates(solver, q0, v0)
            e0 = _energy(solver._terms_unchecked(q0, v0p))
            y, steps = dormand_prince(rhs, np.concatenate([q0, v0p, [0.0, 0.0]]), duration,
                                      INTEGRATOR_TOLERANCE, MAX_STEPS)
            if y is None or not np.all(np.isfinite(y)):     # the integrator gave up (step limit)
                return failed
            q, v = np.ascontiguousarray(y[:nq]), np.ascontiguousarray(y[nq:2 * nq])
            e1 = _energy(solver._terms_unchecked(q, v))
    except (np.linalg.LinAlgError, FloatingPointError):
        return failed
    return _Run(q, v, float(y[-2]), float(y[-1]), e0, e1, drift[0], start_rate, steps, True)


# Dormand–Prince 5(4) coefficients (Hairer, Nørsett & Wanner, Solving ODEs I, table 5.2)
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
]
_B5 = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
_B4 = np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])


def dormand_prince(f: Callable[[float, np.ndarray], np.ndarray], y0: np.ndarray, T: float,
                   tol: float, max_steps: int) -> tuple[np.ndarray | None, int]:
    """y(T) of y' = f(t, y), y(0) = y0, by adaptive Dormand–Prince 5(4) with local
    extrapolation (the 5th-order solution is kept), error per step ≤ tol·(1 + |y|) in the RMS
    norm, and the first-same-as-last stage reused. (None, steps) after max_steps steps."""
    t, y, k1 = 0.0, y0.astype(float), f(0.0, y0)
    h = T / 8
    steps = 0
    while t < T:
        if steps >= max_steps:
            return None, steps
        h = min(h, T - t)
        k = [k1]
        for s in range(1, 7):
            k.append(f(t + _C[s] * h, y + h * sum(a * ki for a, ki in zip(_A[s], k) if a)))
        y5 = y + h * sum(b * ki for b, ki in zip(_B5, k) if b)
        err = h * sum((b5 - b4) * ki for b5, b4, ki in zip(_B5, _B4, k))
        scale = tol * (1.0 + np.maximum(np.abs(y), np.abs(y5)))
        norm = float(np.sqrt(np.mean((err / scale) ** 2)))
        steps += 1
        if not math.isfinite(norm):
            return None, steps
        if norm <= 1.0:
            t, y, k1 = (T if T - t - h <= 1e-15 * T else t + h), y5, k[6]
        h *= min(5.0, max(0.2, 0.9 * norm ** -0.2)) if norm > 0 else 5.0
    return y, steps


# ------------------------------------------------------------------------------- assembly


def _joint_space(result: Any, solver: Any, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint coordinates and rates of rows of (q, v)."""
    if result.layout.get("joints_are_q"):
        return q, v
    return solver.joints_of_q(q, v)


def _assemble(result: Any, solver: Any, scheme: str, q: np.ndarray, v: np.ndarray, durations: np.ndarray,
              runs: list[_Run], position_tolerance: float, energy_tolerance: float, start: float) -> Audit:
    lay = result.layout
    resolved = np.array([r.resolved for r in runs], dtype=bool)
    q_end, v_end = np.array([r.q for r in runs]), np.array([r.v for r in runs])
    ok = resolved & np.all(np.isfinite(q[1:]), axis=1) & np.all(np.isfinite(v[1:]), axis=1)
    nj = int(lay.get("nj", lay["nq"]))
    joint_err, rate_err = np.full((len(runs), nj), np.nan), np.full((len(runs), nj), np.nan)
    if ok.any():
        sim_j, sim_r = _joint_space(result, solver, q_end[ok], v_end[ok])
        opt_j, opt_r = _joint_space(result, solver, q[1:][ok], v[1:][ok])
        joint_err[ok], rate_err[ok] = sim_j - opt_j, sim_r - opt_r
    energy = np.array([_energy(solver._terms_unchecked(qi, vi)) if np.all(np.isfinite(qi)) and np.all(np.isfinite(vi))
                       else math.nan for qi, vi in zip(q, v)])
    w_u = np.array([r.work_actuators for r in runs])
    w_l = np.array([r.work_contacts for r in runs])
    delta = np.diff(energy)
    finite_energy = energy[np.isfinite(energy)]
    energy_range = float(np.ptp(finite_energy)) if finite_energy.size else 0.0
    floor = float(lay.get("force_scale", 1.0)) * position_tolerance
    scale = max(energy_range, float(np.nansum(np.abs(w_u) + np.abs(w_l))), floor)
    with np.errstate(invalid="ignore"):
        pos = np.where(ok, np.max(np.abs(joint_err), axis=1, initial=0.0), np.nan)
        vel = np.where(ok, np.max(np.abs(rate_err), axis=1, initial=0.0), np.nan)
    return Audit(
        scheme=scheme, t=np.asarray(result.t, dtype=float), duration=durations,
        coordinates=tuple(lay.get("joint_coordinates") or lay.get("coordinates") or ()),
        joint_position_error=joint_err, position_error=pos, velocity_error=vel,
        delta_energy=delta, work_actuators=w_u, work_contacts=w_l, energy_error=delta - w_u - w_l,
        simulation_residual=np.array([r.energy_end - r.energy_start - r.work_actuators - r.work_contacts
                                      for r in runs]),
        constraint_drift=np.array([r.drift for r in runs]),
        start_constraint_rate=np.array([r.start_rate for r in runs]),
        steps=np.array([r.steps for r in runs]), resolved=ok & np.isfinite(delta),
        q_end=q_end, v_end=v_end, energy_scale=scale, position_tolerance=position_tolerance,
        energy_tolerance=energy_tolerance, elapsed=time.perf_counter() - start,
    )
