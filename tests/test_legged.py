"""Legged 2D (planar floating base, contact-implicit ground contact) against independent oracles.

- Pinocchio, with the floating base as a composite PX·PZ·RY joint (absgen's x–z plane about +y;
  Pinocchio's own JointModelPlanar is x–y about z): M, C q̇ + G, the whole inverse dynamics the
  NLP uses, B, the contact points, their velocities and J_L (a LOCAL_WORLD_ALIGNED frame
  Jacobian). The absolute formulation through the change of variables q_abs = L q_rel.
- Absolute and relative coordinates are one NLP: either optimum, mapped linearly, is feasible
  for the other (CasADi's own evaluation of Problem.flat_nlp) and accepted as optimal at once.
- Physics of solved hops and sprints recomputed from the result's blocks: heights from
  Pinocchio's kinematics, forces in newtons, friction cone, penalties, the dynamics residual with
  the explicit M, C q̇, G (the NLP uses a different expression), the backward-Euler defects with
  h·s_k, travelled distance, torque–speed limits.
- Forward simulation of the model's continuous dynamics (RK4) with the solution's torques and
  contact forces held piecewise constant, and its convergence when the hop is re-solved finer.
- The generated solver against CasADi's nlpsol on the identical NLP.
- solve_many / random_guess: ordering, seeds, determinism.
- Named constraint rows: counts and names written out by hand for one and two contacts; the
  K-direction friction basis at K = 2 against the old two-direction formulas (kernels and the
  whole g at random points); the consistency report against raw slices of g.

"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from absgen.nlp import collocation
from absgen.build.pipeline import build
from absgen.codegen.generate import generated_files
from absgen.analysis.consistency import consistency, contact_rows, prefixed_rows, rows
from absgen.physics.dynamics import Dynamics, derive
from absgen.model import Model, load_model, parse_model
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe
from absgen.runtime import Result, Solver, load

from helpers import ancestry, dm, rel_close
from pinocchio_models import pinocchio_in_absgen_order

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

OPTIONS = {"max_iter": 3000}
"""Ipopt options of every cold solve (the generated solver adds print_level 0 and sb yes)."""
RESTART = {"mu_init": 1e-9, "bound_push": 1e-9, "bound_frac": 1e-9, "slack_bound_push": 1e-9,
           "slack_bound_frac": 1e-9}
"""Ipopt options for a primal-only start at an optimum (see test_hop_formulations_are_one_problem)."""
CASADI_OPTIONS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}

# ----------------------------------------------------------------------------------- fixtures


@dataclass
class Legged:
    """Builds and cold solves of the legged examples, each made once per test session."""

    root: Path
    _paths: dict = field(default_factory=dict)
    _cold: dict = field(default_factory=dict)
    _problems: dict = field(default_factory=dict)

    def model(self, stem: str) -> Model:
        return load_model(EXAMPLES / f"{stem}.yaml")

    def path(self, stem: str, formulation: str, nodes: int | None = None) -> Path:
        key = (stem, formulation, nodes)
        if key not in self._paths:
            name = f"{stem}_{formulation}" + (f"_N{nodes}" if nodes else "")
            self._paths[key] = build(self.model(stem), formulation=formulation, out=self.root,
                                     nodes=nodes, name=name).path
        return self._paths[key]

    def solver(self, stem: str, formulation: str, nodes: int | None = None) -> Solver:
        return load(self.path(stem, formulation, nodes))

    def problem(self, stem: str, formulation: str, nodes: int | None = None) -> Problem:
        key = (stem, formulation, nodes)
        if key not in self._problems:
            self._problems[key] = transcribe(self.model(stem), formulation, nodes)
        return self._problems[key]

    def cold(self, stem: str, formulation: str, nodes: int | None = None) -> Result:
        """The solve from the straight-line guess; with ``nodes`` the time step is scaled so that
        the nominal duration stays the model file's."""
        key = (stem, formulation, nodes)
        if key not in self._cold:
            params = None
            if nodes is not None:
                task = self.model(stem).task
                params = {"h": task.time_step * (task.nodes - 1) / (nodes - 1)}
            self._cold[key] = self.solver(stem, formulation, nodes).solve(params=params, options=OPTIONS)
        return self._cold[key]


@pytest.fixture(scope="session")
def legged(tmp_path_factory: pytest.TempPathFactory) -> Legged:
    return Legged(tmp_path_factory.mktemp("legged"))


# ------------------------------------------------------------------------ independent helpers


def actuation(model: Model) -> np.ndarray:
    """Pinocchio's actuation: the actuated joints' own velocity columns (nq × nu)."""
    S = np.zeros((model.n_coordinates, len(model.actuated_joints)))
    for col, joint in enumerate(model.actuated_joints):
        S[model.coordinate_slice(joint.name).start, col] = 1.0
    return S


def relative_q(model: Model, q: np.ndarray, formulation: str) -> np.ndarray:
    """Rows of q (either formulation) as relative coordinates (= Pinocchio's q)."""
    q = np.atleast_2d(q)
    return q.copy() if formulation == "relative" else np.linalg.solve(ancestry(model), q.T).T


def dynamics_functions(dyn: Dynamics) -> dict[str, ca.Function]:
    """The explicit terms of M q̈ + C q̇ + G = B u + J_Lᵀ λ, as functions of (q, v)."""
    q, v = dyn.q, dyn.v
    return {
        "M": ca.Function("M", [q], [dyn.M]), "Cv": ca.Function("Cv", [q, v], [dyn.Cv]),
        "G": ca.Function("G", [q], [dyn.G]), "B": ca.Function("B", [q], [dyn.B]),
        "JL": ca.Function("JL", [q], [dyn.JL]),
        "pos": ca.Function("pos", [q], [dyn.contact_position]),
        "vel": ca.Function("vel", [q, v], [dyn.contact_velocity]),
        "inverse": ca.Function("inverse", [q, v, dyn.a], [dyn.inverse]),
    }


def forces(res: Result, model: Model) -> np.ndarray:
    """World contact forces λ per node (N × 2·ncontact, N): m·9.81·(f₊ − f₋, f_n) per contact
    (the NLP's force unit is ``Model.force_scale``, the weight under standard gravity)."""
    weight = model.force_scale
    parts = []
    for i in range(len(model.contacts)):
        parts += [weight * (res["f_pos"][:, i] - res["f_neg"][:, i]), weight * res["f_n"][:, i]]
    return np.stack(parts, axis=1)


def steps(res: Result) -> np.ndarray:
    """h_k = h·s_k of interval (k − 1, k], k = 1 … N − 1 (s of the interval's end node)."""
    return res.param("h")[0] * res["s"][1:, 0]


def block(layout: dict, name: str) -> slice:
    entry = next(b for b in layout["node"] if b["name"] == name)
    return slice(entry["offset"], entry["offset"] + entry["size"])


def map_coordinates(x: np.ndarray, layout: dict, matrix: np.ndarray) -> np.ndarray:
    """x with q, v, a of every node multiplied by ``matrix``; all other blocks unchanged."""
    nodes = x.reshape(layout["N"], layout["nz"]).copy()
    for name in ("q", "v", "a"):
        nodes[:, block(layout, name)] = nodes[:, block(layout, name)] @ matrix.T
    return nodes.ravel()


# --------------------------------------------------------------- 1. Pinocchio floating base

LUMPY_BIPED = """\
name: lumpy_biped
dimension: 2
formulation: relative
gravity: 9.7
bodies:
  trunk: {mass: 7.3, length: 0.5, com: [0.03, 0.21], inertia: 0.21}
  lthigh: {mass: 1.1, length: 0.4, com: [0.02, -0.17], inertia: 0.016}
  lshank: {mass: 0.7, length: 0.42, com: [-0.01, -0.2], inertia: 0.011}
  rthigh: {mass: 0.9, length: 0.38}
  rshank: {mass: 0.5, length: 0.4}
joints:
  base: {type: floating, parent: world, child: trunk}
  lhip: {parent: trunk, child: lthigh, parent_point: [0.05, -0.02], child_point: [0.01, 0.02]}
  lknee: {parent: lthigh, child: lshank, parent_point: [0.01, -0.39]}
  rhip: {parent: trunk, child: rthigh, parent_point: [-0.04, 0.0]}
  rknee: {parent: rthigh, child: rshank, child_point: [0.0, 0.015], actuated: false}
contacts:
  lfoot: {body: lshank, point: [0.03, -0.42], friction: 0.8}
  rfoot: {body: rshank}
task:
  nodes: 5
  time_step: 0.05
  initial: {q: [0, 1.0, 0, 0, 0, 0, 0]}
  final: {q: free}
  distance: 0.1
"""
"""A floating base with two legs that differ in everything (COM off the link axis, attachment
points away from origins and tips, a contact not at a tip, an unactuated knee)."""

PIN_MODELS = {"hop2d": lambda: load_model(EXAMPLES / "hop2d.yaml"),
              "lumpy_biped": lambda: parse_model(LUMPY_BIPED)}


@pytest.mark.parametrize("name", sorted(PIN_MODELS))
def test_floating_base_dynamics_match_pinocchio(name: str) -> None:
    """Relative formulation: M, C q̇, G, the inverse dynamics and the full dynamics residual
    with contact forces equal Pinocchio's at random states to 1e-9; contact points, their
    velocities and J_L equal Pinocchio's LOCAL_WORLD_ALIGNED frame quantities (x and z rows)."""
    model = PIN_MODELS[name]()
    dyn = derive(model, "relative")
    fs = dynamics_functions(dyn)
    residual = ca.Function("r", [dyn.q, dyn.v, dyn.a, dyn.u, dyn.lam], [dyn.residual()])
    pm, frames = pinocchio_in_absgen_order(model)
    data = pm.createData()
    nq, nu, nl = model.n_coordinates, dyn.nu, 2 * len(model.contacts)
    S = actuation(model)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi, nq - 2)]
        v, a = rng.uniform(-3, 3, nq), rng.uniform(-10, 10, nq)
        u, lam = rng.uniform(-20, 20, nu), rng.uniform(-100, 100, nl)
        upper = pin.crba(pm, data, q).copy()
        M_pin = np.triu(upper) + np.triu(upper, 1).T
        G_pin = pin.computeGeneralizedGravity(pm, data, q).copy()
        h_pin = pin.rnea(pm, data, q, v, np.zeros(nq)).copy()
        id_pin = pin.rnea(pm, data, q, v, a).copy()
        np.testing.assert_allclose(dm(fs["M"](q)), M_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dm(fs["G"](q)).ravel(), G_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dm(fs["Cv"](q, v)).ravel() + G_pin, h_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dm(fs["inverse"](q, v, a)).ravel(), id_pin, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(dm(fs["B"](q)), S)

        pin.forwardKinematics(pm, data, q, v)
        pin.updateFramePlacements(pm, data)
        J_rows, p_rows, v_rows = [], [], []
        for fid in frames:
            J = pin.computeFrameJacobian(pm, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            J_rows.append(J[[0, 2], :])
            p_rows.append(data.oMf[fid].translation[[0, 2]])
            v_rows.append(pin.getFrameVelocity(pm, data, fid, pin.LOCAL_WORLD_ALIGNED).linear[[0, 2]])
        J_pin = np.vstack(J_rows)
        np.testing.assert_allclose(dm(fs["JL"](q)), J_pin, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dm(fs["pos"](q)).ravel(), np.concatenate(p_rows), rtol=0, atol=1e-12)
        np.testing.assert_allclose(dm(fs["vel"](q, v)).ravel(), np.concatenate(v_rows), rtol=0, atol=1e-12)
        # the dynamics row of the NLP: rnea − S u − J_Lᵀ λ (contact forces in world x, z)
        np.testing.assert_allclose(dm(residual(q, v, a, u, lam)).ravel(), id_pin - S @ u - J_pin.T @ lam,
                                   rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", sorted(PIN_MODELS))
def test_absolute_floating_base_is_the_same_system(name: str) -> None:
    """Absolute coordinates q_abs = L q_rel (L from the model's tree, built here): the absolute
    M, C q̇ + G, inverse dynamics, B and J_L are Pinocchio's transformed by L (M_abs = L⁻ᵀ M L⁻¹,
    τ_abs = L⁻ᵀ τ, J_abs = J L⁻¹), and the compiled joint-space map's Jacobian is that L (identity in relative)."""
    model = PIN_MODELS[name]()
    L = ancestry(model)
    Li = np.linalg.inv(L)
    fs = dynamics_functions(derive(model, "absolute"))
    pm, frames = pinocchio_in_absgen_order(model)
    data = pm.createData()
    nq = model.n_coordinates
    S = actuation(model)
    rng = np.random.default_rng(12)
    for _ in range(10):
        q = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi, nq - 2)]
        v, a = rng.uniform(-3, 3, nq), rng.uniform(-10, 10, nq)
        upper = pin.crba(pm, data, q).copy()
        M_pin = np.triu(upper) + np.triu(upper, 1).T
        h_pin = pin.rnea(pm, data, q, v, np.zeros(nq)).copy()
        id_pin = pin.rnea(pm, data, q, v, a).copy()
        J_pin = np.vstack([pin.computeFrameJacobian(pm, data, q, f, pin.LOCAL_WORLD_ALIGNED)[[0, 2], :]
                           for f in frames])
        qa, va, aa = L @ q, L @ v, L @ a
        np.testing.assert_allclose(dm(fs["M"](qa)), Li.T @ M_pin @ Li, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dm(fs["Cv"](qa, va) + fs["G"](qa)).ravel(), Li.T @ h_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dm(fs["inverse"](qa, va, aa)).ravel(), Li.T @ id_pin, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dm(fs["B"](qa)), Li.T @ S, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dm(fs["JL"](qa)), J_pin @ Li, rtol=0, atol=1e-12)
    from absgen.nlp.kernels import joint_map_functions

    joints = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi, nq - 2)]
    for formulation, expected in (("absolute", L), ("relative", np.eye(nq))):
        jacobian = joint_map_functions(transcribe(model, formulation))["joint_jacobian"]
        np.testing.assert_array_equal(np.array(jacobian(joints)), expected)


# ------------------------------------------------------------ 2. one NLP, two coordinates


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize(("src", "dst"), [("relative", "absolute"), ("absolute", "relative")])
def test_hop_formulations_are_one_problem(legged: Legged, src: str, dst: str) -> None:
    """The hop2d optimum of ``src``, mapped into ``dst``'s variables (q, v, a by L or L⁻¹, every
    other block unchanged), is feasible for ``dst`` (CasADi's own evaluation of flat_nlp, 1e-7)
    with the same objective, and ``dst``'s solver, started there (primal only), accepts it within
    a few iterations: as few as a restart of ``dst`` from its own optimum takes.

    The two cold solves end in different local optima (objective 18.80 relative, 32.98
    absolute), so the check is not that both find the same hop but that each one's hop is a
    solution of the other's NLP. RESTART: mu_init 1e-9 as in tests/test_solve.py, and here also
    the bound pushes, since many variables sit on their bounds (f_n = 0 in flight, π = 0): the
    default pushes (1e-2) move them into the interior and cost 50–70 more iterations.
    Measured: rel → abs 9 iterations, abs → rel 7; restarting abs (rel) from its own optimum 7 (9).
    """
    model = legged.model("hop2d")
    L = ancestry(model)
    to_dst = L if dst == "absolute" else np.linalg.inv(L)
    res = legged.cold("hop2d", src)
    assert res.success
    prob = legged.problem("hop2d", dst)
    x = map_coordinates(res.x, res.layout, to_dst)
    N = prob.N

    x_sym, p_sym, f_sym, g_sym = prob.flat_nlp()
    f, g = (dm(v).ravel() for v in ca.Function("fg", [x_sym, p_sym], [f_sym, g_sym])(x, prob.param_defaults()))
    lbx, ubx, lbg, ubg = prob.bounds()
    assert np.all(g >= lbg - 1e-7) and np.all(g <= ubg + 1e-7)
    assert np.all(x >= lbx - 1e-7) and np.all(x <= ubx + 1e-7)
    assert rel_close(float(f[0]), res.objective, 1e-10)

    solver = legged.solver("hop2d", dst)
    again = solver.solve(guess=x, options={**OPTIONS, **RESTART})
    own = solver.solve(guess=legged.cold("hop2d", dst).x, options={**OPTIONS, **RESTART})
    assert again.status_name == own.status_name == "Solve_Succeeded"
    assert again.iterations <= 12
    assert again.iterations <= own.iterations + 2
    assert rel_close(again.objective, res.objective, 1e-6)
    # it stays there; node 0's force and acceleration are left out: only node 0's own dynamics
    # row reads them (no defect uses a_0), so they are not unique (f_n,0 moved 3e-3 here)
    after, before = again.x.reshape(N, -1), x.reshape(N, -1)
    for name in ("q", "v", "u", "f_n"):
        cols = block(again.layout, name)
        assert np.max(np.abs(after[1:, cols] - before[1:, cols])) <= 1e-4, name  # measured ≤ 1.6e-5


# ------------------------------------------------------------------- 3. physics of solutions

PHYSICS_CASES = [("hop2d", "relative"), ("hop2d", "absolute"),
                 ("monoped2d", "absolute"), ("monoped2d", "relative")]

HEIGHT_TOL = 1e-6
"""m: the lowest a contact point or body origin may be below the ground (measured −1e-8)."""
OFF_GROUND = 1e-4
"""m: a contact point higher than this is off the ground."""
FORCE_OFF_GROUND = 1e-3
"""N: the largest normal force allowed at node k while the paired height (node k + 1; the last
node its own) is off the ground (measured: at most −2e-7 N, i.e. zero, for the hop and the
chapter's sprint)."""
CONE_TOL = 1e-6
"""Body weights: f₊ + f₋ ≤ μ f_n + CONE_TOL (measured excess ≤ 6.4e-9)."""
PENALTY_TOL = 1e-4
"""Σ of all penalty variables π over nodes and contacts (measured |Σ| ≤ 1.5e-6, slightly
negative: Ipopt relaxes the bounds π ≥ 0 by 1e-8)."""
DYNAMICS_TOL = 1e-8
"""N or N·m: |M q̈ + C q̇ + G − B u − J_Lᵀ λ| at every node, explicit terms (measured ≤ 1.2e-13)."""
DEFECT_TOL = 1e-8
"""Backward-Euler defects with h·s_k (measured ≤ 1.5e-14)."""


@dataclass
class Kinematics:
    """Pinocchio's view of a solution: per node, contact positions and velocities (N × nc × 2)
    and every body frame origin (N × nb × 2), all world x, z."""

    contact: np.ndarray
    contact_velocity: np.ndarray
    origins: np.ndarray


def pinocchio_kinematics(model: Model, q_rel: np.ndarray, v_rel: np.ndarray) -> Kinematics:
    pm, frames = pinocchio_in_absgen_order(model)
    data = pm.createData()
    names = [pm.names[i] for i in range(pm.njoints)]
    contact, velocity, origins = [], [], []
    for q, v in zip(q_rel, v_rel):
        pin.forwardKinematics(pm, data, q, v)
        pin.updateFramePlacements(pm, data)
        contact.append([data.oMf[f].translation[[0, 2]] for f in frames])
        velocity.append([pin.getFrameVelocity(pm, data, f, pin.LOCAL_WORLD_ALIGNED).linear[[0, 2]]
                         for f in frames])
        origins.append([data.oMi[names.index(j.name)].act(-np.asarray(j.child_point))[[0, 2]]
                        for j in model.joints])
    return Kinematics(np.array(contact), np.array(velocity), np.array(origins))


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize(("stem", "formulation"), PHYSICS_CASES, ids=[f"{s}_{f}" for s, f in PHYSICS_CASES])
def test_solved_motion_is_physical(legged: Legged, stem: str, formulation: str) -> None:
    """Everything recomputed from the result's blocks, with Pinocchio for the kinematics and the
    explicit M, C q̇, G, B, J_L for the dynamics (the NLP's kernels use another expression)."""
    res = legged.cold(stem, formulation)
    assert res.success, res.summary()
    model = legged.model(stem)
    task = model.task
    N = res.layout["N"]
    weight = model.force_scale                                               # N per unit of f
    ground = res.param("ground_height")[0]
    q, v, a, u = res["q"], res["v"], res["a"], res["u"]
    q_rel, v_rel = relative_q(model, q, formulation), relative_q(model, v, formulation)
    kin = pinocchio_kinematics(model, q_rel, v_rel)
    heights = kin.contact[:, :, 1] - ground                                  # N × nc

    # the NLP's own rows and the generated kinematics agree with Pinocchio
    np.testing.assert_allclose(contact_rows(res, "contact", "height"), heights, rtol=0, atol=1e-9)
    tips = legged.solver(stem, formulation).kinematics(q)                   # N × 2 nb × 2
    bodies = [b.name for b in model.bodies]
    for i, contact in enumerate(model.contacts):
        assert contact.point == model.body(contact.body).tip                 # true of both examples
        np.testing.assert_allclose(tips[:, 2 * bodies.index(contact.body) + 1], kin.contact[:, i],
                                   rtol=0, atol=1e-9)

    # on or above the ground: contacts and every body origin (the clearance rows)
    assert heights.min() >= -HEIGHT_TOL
    assert (kin.origins[:, :, 1] - ground).min() >= -HEIGHT_TOL
    assert heights.max() > 0.01                                              # it does leave the ground

    # no normal force while the paired height is off the ground; friction inside the cone
    f_n, f_pos, f_neg = res["f_n"], res["f_pos"], res["f_neg"]
    off = heights > OFF_GROUND  # a node's force is paired with its own height
    assert off.any() and (~off).any()
    assert (weight * f_n[off]).max(initial=0.0) <= FORCE_OFF_GROUND
    mu = np.array([c.friction for c in model.contacts])
    assert np.all(f_pos + f_neg <= mu * f_n + CONE_TOL)
    assert weight * f_n.max() > model.total_mass * model.gravity             # it does push off
    # slip speed bounds the contact's x speed; products within their penalties
    xdot = kin.contact_velocity[:, :, 0]
    slip = res["slip"]
    assert np.all(slip >= np.abs(xdot) - 1e-6)
    pens = [res["pen_contact"], res["pen_friction"], res["pen_slip"]]
    assert abs(sum(p.sum() for p in pens)) <= PENALTY_TOL
    assert min(p.min() for p in pens) >= -1e-8                               # Ipopt's bound relaxation
    assert np.all(f_n * heights <= res["pen_contact"] + 1e-7)
    assert np.all(f_pos * (slip + xdot) + f_neg * (slip - xdot) <= res["pen_slip"] + 1e-6)

    # the dynamics at every node that has its rows (backward Euler: all but node 0, whose a_0 enters
    # no defect and is held at 0 with its forces and torques), from the explicit terms
    fs = dynamics_functions(derive(model, formulation))
    lam = forces(res, model)
    dynamics = next(c for c in res.layout["constraints"] if c["name"] == "dynamics")
    assert (dynamics["first"], dynamics["count"]) == (1, N - 1)
    assert max(np.abs(a[0]).max(), np.abs(u[0]).max(), np.abs(lam[0]).max()) <= 1e-12
    for k in range(1, N):
        r = (dm(fs["M"](q[k])) @ a[k] + dm(fs["Cv"](q[k], v[k])).ravel() + dm(fs["G"](q[k])).ravel()
             - dm(fs["B"](q[k])) @ u[k] - dm(fs["JL"](q[k])).T @ lam[k])
        assert np.max(np.abs(r)) <= DYNAMICS_TOL, k
    # backward Euler with the node's own step h·s_k; the step within its range
    h = steps(res)[:, None]
    assert np.max(np.abs(q[1:] - q[:-1] - h * v[1:])) <= DEFECT_TOL
    assert np.max(np.abs(v[1:] - v[:-1] - h * a[1:])) <= DEFECT_TOL
    lo, hi = task.time_scaling
    assert np.all(res["s"] >= lo - 1e-7) and np.all(res["s"] <= hi + 1e-7)  # Ipopt relaxes bounds by 1e-8 relative

    # boundary states in joint space, travelled distance
    for state, k in ((task.initial, 0), (task.final, N - 1)):
        for i, value in enumerate(state.q):
            if value is not None:
                assert abs(q_rel[k, i] - value) <= 1e-8, (k, i)
        for i, value in enumerate(state.v):
            if value is not None:
                assert abs(v_rel[k, i] - value) <= 1e-8, (k, i)
    assert q[-1, 0] >= q[0, 0] + task.distance - 1e-8

    # torque limits, ranges, and the torque–speed rows as absgen implements them:
    # u ≤ τ(1 − ω/ω_max) and u ≥ −τ(1 + ω/ω_max) (the documented DC-motor line)
    for col, joint in enumerate(model.actuated_joints):
        i = model.coordinate_slice(joint.name).start
        tau, w_max, omega = joint.torque_limit, joint.max_speed, v_rel[:, i]
        assert np.all(np.abs(u[:, col]) <= tau + 1e-6)
        assert np.all(u[:, col] <= tau * (1 - omega / w_max) + 1e-6)
        assert np.all(u[:, col] >= -tau * (1 + omega / w_max) - 1e-6)
        assert np.all(q_rel[:, i] >= joint.range[0] - 1e-7) and np.all(q_rel[:, i] <= joint.range[1] + 1e-7)

    # absgen.analysis.consistency reports the same numbers
    report = consistency(res, tol=OFF_GROUND)
    assert report["min_height"] == pytest.approx(heights.min(), abs=1e-9)
    assert report["max_force_off_ground"] == pytest.approx((weight * f_n[off]).max(), abs=1e-9)
    assert report["max_normal_force"] == pytest.approx(weight * f_n.max(), rel=1e-12)
    assert report["max_dynamics_residual"] <= DYNAMICS_TOL


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_no_ground_force_on_a_foot_in_the_air(legged: Legged) -> None:
    """Backward Euler's association: λ_k acts with q_k, so it must vanish where z_k > 0."""
    res = legged.cold("hop2d", "relative")
    model = legged.model("hop2d")
    heights = contact_rows(res, "contact", "height")
    weight = model.force_scale
    in_air = heights > 0.01
    assert (weight * res["f_n"][in_air]).max() <= 1.0


# ------------------------------------------------ named constraint rows and the friction basis


def layout_json(problem: Problem) -> dict:
    """layout.json as codegen writes it for ``problem`` (no compile)."""
    return json.loads(generated_files(problem)["layout.json"])


def test_row_names_are_unique_and_count_the_rows_of_every_block() -> None:
    """Every constraint block of every legged example, both formulations: one distinct name per
    row of one instance."""
    for model in (load_model(EXAMPLES / "hop2d.yaml"), load_model(EXAMPLES / "monoped2d.yaml"),
                  parse_model(LUMPY_BIPED)):
        for formulation in ("absolute", "relative"):
            for c in layout_json(transcribe(model, formulation))["constraints"]:
                assert len(c["row_names"]) == c["rows"], (model.name, formulation, c["name"])
                assert len(set(c["row_names"])) == c["rows"], (model.name, formulation, c["name"])


def test_row_names_of_one_and_two_contacts_by_hand() -> None:
    """hop2d (one contact, foot) and the lumpy biped (lfoot, rfoot), names written out here from
    the model files: K = 2 friction directions in the plane, so six contact rows per contact."""
    def contact(c: str) -> list[str]:
        return [f"{c}.height", f"{c}.cone", f"{c}.slip+x", f"{c}.slip-x", f"{c}.cone_slip_product",
                f"{c}.friction_velocity_product"]

    hop = {c["name"]: c["row_names"] for c in layout_json(transcribe(load_model(EXAMPLES / "hop2d.yaml"),
                                                                      "relative"))["constraints"]}
    assert hop["contact"] == contact("foot")
    assert hop["contact_complementarity"] == ["foot.force_height"]
    assert hop["clearance"] == ["body.origin", "thigh.origin", "shank.origin"]

    lay = layout_json(transcribe(parse_model(LUMPY_BIPED), "absolute"))
    biped = {c["name"]: c["row_names"] for c in lay["constraints"]}
    joint_space = ["base.x", "base.z", "base.pitch", "lhip", "lknee", "rhip", "rknee"]
    absolute = ["base.x", "base.z", "trunk", "lthigh", "lshank", "rthigh", "rshank"]
    assert list(biped) == ["initial", "final", "dynamics", "defect", "start_point", "contact",
                           "contact_complementarity", "clearance", "distance"]
    feet = ("lfoot", "rfoot")
    assert biped["start_point"] == [f"a.{n}" for n in absolute] + [f"u.{n}" for n in joint_space[3:6]] + \
        [f"{b}.{c}" for b in ("f_n", "f_pos", "f_neg") for c in feet]  # backward Euler's node 0
    assert biped["initial"] == [f"q.{n}" for n in joint_space] + [f"v.{n}" for n in joint_space]
    assert biped["final"] == [f"v.{n}" for n in joint_space]                     # final q is free
    assert biped["dynamics"] == absolute
    assert biped["defect"] == [f"q.{n}" for n in absolute] + [f"v.{n}" for n in absolute]
    assert biped["contact"] == contact("lfoot") + contact("rfoot")
    assert biped["contact_complementarity"] == ["lfoot.force_height", "rfoot.force_height"]
    assert biped["clearance"] == [f"{b}.origin" for b in ("trunk", "lthigh", "lshank", "rthigh", "rshank")]
    assert biped["distance"] == ["distance"]
    assert lay["friction_basis"] == {"directions": [[1.0], [-1.0]], "labels": ["+x", "-x"],
                                     "blocks": ["f_pos", "f_neg"]}
    monoped = {c["name"]: c["row_names"] for c in layout_json(
        transcribe(load_model(EXAMPLES / "monoped2d.yaml"), "absolute"))["constraints"]}
    assert monoped["range_of_motion"] == ["hip", "knee"]
    assert monoped["torque_speed"] == ["hip.upper", "hip.lower", "knee.upper", "knee.lower"]


def old_contact_rows(dyn: Dynamics, k: collocation.Node, ground: ca.SX) -> ca.SX:
    """The contact rows as absgen wrote them before the friction basis: f₊, f₋ and six rows
    per contact in a fixed order (a copy of the old kernel, for comparison)."""
    pos = ca.Function("pos", [dyn.q], [dyn.contact_position])(k["q"])
    vel = ca.Function("vel", [dyn.q, dyn.v], [dyn.contact_velocity])(k["q"], k["v"])
    out = []
    for i, c in enumerate(dyn.coords.model.contacts):
        fn, fp, fm, gamma = k["f_n"][i], k["f_pos"][i], k["f_neg"][i], k["slip"][i]
        xdot, margin = vel[2 * i], c.friction * fn - fp - fm
        out += [pos[2 * i + 1] - ground, margin, gamma + xdot, gamma - xdot,
                margin * gamma - k["pen_friction"][i],
                fp * (gamma + xdot) + fm * (gamma - xdot) - k["pen_slip"][i]]
    return ca.vertcat(*out)


def old_dynamics_rows(dyn: Dynamics, k: collocation.Node) -> ca.SX:
    """Seed eq. 3.1 with the old force map λ = m·g₀ (f₊ − f₋, f_n) per contact."""
    weight = dyn.coords.model.force_scale
    lam = ca.vertcat(*[weight * ca.vertcat(k["f_pos"][i] - k["f_neg"][i], k["f_n"][i])
                       for i in range(len(dyn.coords.model.contacts))])
    f = ca.Function("r", [dyn.q, dyn.v, dyn.a, dyn.u, dyn.Tc, dyn.lam], [dyn.residual()])
    return f(k["q"], k["v"], k["a"], k["u"], k["Tc"], lam)


@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_planar_friction_basis_is_the_old_contact_model(formulation: str) -> None:
    """K = 2 (±x): the problem's contact and dynamics blocks equal the old two-direction formulas
    (copied above) at random points to 1e-12, the contact bounds are the basis's, and the whole
    NLP's f and g are unchanged where the old formulas replace the new blocks."""
    model = parse_model(LUMPY_BIPED)
    problem = transcribe(model, formulation)
    dyn = problem.dynamics
    assert collocation.friction_basis(dyn) == collocation.PLANAR_BASIS
    sizes = {b.name: b.size for b in problem.node}
    assert tuple(sizes)[-7:] == ("f_n", "f_pos", "f_neg", "slip", "pen_contact", "pen_friction", "pen_slip")
    k = collocation.node_symbols(sizes, "")
    p = ca.SX.sym("p", problem.n_p)
    ground = p[next(b for b in problem.params if b.name == "ground_height").offset]
    old = {"contact": ca.Function("old", [k.z, p], [old_contact_rows(dyn, k, ground)]),
           "dynamics": ca.Function("old", [k.z, p], [old_dynamics_rows(dyn, k)])}
    blocks = {c.name: c for c in problem.constraints}
    rng = np.random.default_rng(3)
    for _ in range(20):
        z, pv = rng.normal(0, 2, problem.nz), problem.param_defaults() + rng.normal(0, 0.1, problem.n_p)
        for name, f in old.items():
            new = dm(blocks[name].kernel(z, pv)).ravel()
            np.testing.assert_allclose(new, dm(f(z, pv)).ravel(), rtol=1e-12, atol=1e-12)
    lo, hi = collocation.contact_row_bounds(collocation.PLANAR_BASIS)
    assert (lo, hi) == ((0.0,) * 4 + (-np.inf,) * 2, (np.inf,) * 4 + (0.0,) * 2)
    assert blocks["contact"].lower == lo * 2 and blocks["contact"].upper == hi * 2

    # the whole NLP, with the old formulas in place of the new blocks
    x, p_all, f_new, g_new = problem.flat_nlp()
    nz, g_old = problem.nz, []
    for c in problem.constraints:
        for i in range(c.count):
            w = x[(c.first + i) * nz:(c.first + i + c.arity) * nz]
            g_old.append(old[c.name](w, p_all) if c.name in old else c.kernel(w, p_all))
    fg = ca.Function("fg", [x, p_all], [f_new, g_new, ca.vertcat(*g_old)])
    for _ in range(5):
        xv, pv = rng.normal(0, 1, problem.n_x), problem.param_defaults()
        f_val, g_val, g_ref = (dm(v).ravel() for v in fg(xv, pv))
        np.testing.assert_allclose(g_val, g_ref, rtol=1e-12, atol=1e-12)
        assert np.isfinite(f_val).all()


def test_polygon_basis_directions_and_row_names() -> None:
    """The spatial basis: K unit directions 2π/K apart from +x, axis-aligned entries exactly 0
    or ±1 (no multiplication by them reaches a kernel), K + 4 distinct rows per contact whose
    bounds are K + 2 rows ≥ 0 and two ≤ 0; fewer than three directions are refused."""
    basis = collocation.polygon_basis()
    assert basis.K == collocation.SPATIAL_FRICTION_DIRECTIONS == 8 and basis.tangent_dimension == 2
    d = np.array(basis.directions)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.arctan2(d[:, 1], d[:, 0]) % (2 * np.pi), np.arange(8) * np.pi / 4,
                               rtol=0, atol=1e-15)
    assert basis.directions[0] == (1.0, 0.0) and basis.directions[2] == (0.0, 1.0)
    assert basis.directions[4] == (-1.0, 0.0) and basis.directions[6] == (0.0, -1.0)
    names = collocation.contact_row_names("toe", basis)
    assert len(names) == len(set(names)) == 12 and names[2:10] == tuple(f"toe.slip{label}" for label in basis.labels)
    lo, hi = collocation.contact_row_bounds(basis)
    assert lo == (0.0,) * 10 + (-np.inf,) * 2 and hi == (np.inf,) * 10 + (0.0,) * 2
    assert len(collocation.contact_blocks(basis)) == 1 + 8 + 1 + 3   # f_n, f_1..f_8, γ, three π
    with pytest.raises(ValueError, match="at least 3"):
        collocation.polygon_basis(2)


def test_combine_writes_unit_coefficients_as_sums() -> None:
    """Σ c_i t_i with c ∈ {0, ±1} is the plain sum and difference (the expression the old kernel
    had), other coefficients multiply; checked on values and on the expression's operations."""
    a, b, c = ca.SX.sym("a"), ca.SX.sym("b"), ca.SX.sym("c")
    assert str(collocation.combine([1.0, -1.0, 0.0], [a, b, c])) == str(a - b)
    assert str(collocation.combine([-1.0, 1.0], [a, b])) == str(-a + b)
    value = ca.Function("v", [a, b, c], [collocation.combine([0.5, -1.0, 2.0], [a, b, c])])
    assert float(value(1.0, 2.0, 3.0)) == 0.5 - 2.0 + 6.0
    assert float(ca.Function("z", [a], [collocation.combine([0.0], [a])])(7.0)) == 0.0


class FakeResult:
    """Just what ``absgen.view.plot.tangential_force`` reads: a layout and node blocks by name."""

    def __init__(self, layout: dict, blocks: dict[str, np.ndarray]) -> None:
        self.layout, self.blocks = layout, blocks

    def __getitem__(self, name: str) -> np.ndarray:
        return self.blocks[name]


def test_plotted_tangential_force_follows_the_friction_basis() -> None:
    """In the plane (the layout's basis, or none in a layout older than the key) it is
    m·g₀ (f₊ − f₋); for a basis in space its magnitude |m·g₀ Σ_k f_k d_k|."""
    from absgen.view.plot import tangential_force

    rng = np.random.default_rng(8)
    fp, fm = rng.uniform(0, 1, (5, 2)), rng.uniform(0, 1, (5, 2))
    planar = layout_json(transcribe(parse_model(LUMPY_BIPED), "relative"))
    for lay in (planar, {k: v for k, v in planar.items() if k != "friction_basis"}):
        got = tangential_force(FakeResult(lay, {"f_pos": fp, "f_neg": fm}))
        np.testing.assert_allclose(got, lay["force_scale"] * (fp - fm), rtol=1e-15, atol=1e-15)
    basis = collocation.polygon_basis(4)                        # +x, +y, −x, −y
    forces = {b: rng.uniform(0, 1, (5, 2)) for b in basis.blocks}
    lay = {"force_scale": 3.0, "friction_basis": {"directions": [list(d) for d in basis.directions],
                                                  "labels": list(basis.labels), "blocks": list(basis.blocks)}}
    fx, fy = forces["f_d1"] - forces["f_d3"], forces["f_d2"] - forces["f_d4"]
    np.testing.assert_allclose(tangential_force(FakeResult(lay, forces)), 3.0 * np.hypot(fx, fy),
                               rtol=1e-14, atol=1e-14)


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_consistency_reads_the_monoped_rows_by_name(legged: Legged) -> None:
    """consistency() on the solved monoped equals the numbers recomputed here from raw slices of
    g at the positions the kernel fills (six rows per contact: height, cone, γ + ẋ, γ − ẋ,
    friction product − π_f, slip product − π_s) and from the variables, i.e. what the report
    gave before it read rows by name."""
    res = legged.cold("monoped2d", "absolute")
    lay = res.layout
    N, n = lay["N"], len(lay["contacts"])
    entry = {c["name"]: c for c in lay["constraints"]}
    raw = res.g[entry["contact"]["offset"]:entry["contact"]["offset"] + N * 6 * n].reshape(N, n, 6)
    comp = res.g[entry["contact_complementarity"]["offset"]:][:N * n].reshape(N, n)
    dyn = res.g[entry["dynamics"]["offset"]:][:entry["dynamics"]["count"] * lay["nq"]]  # nodes 1 … N − 1
    scale, f_n = lay["force_scale"], res["f_n"]
    weights = res.param("contact_penalties")
    pens = [res["pen_contact"], res["pen_friction"], res["pen_slip"]]
    off = raw[:, :, 0] > 1e-6
    expected = {
        "max_dynamics_residual": np.abs(dyn).max(),
        "max_constraint_violation": res.constr_viol,
        "min_height": raw[:, :, 0].min(),
        "min_friction_margin": raw[:, :, 1].min() * scale,
        "max_force_height_product": (comp + pens[0]).max(),
        "max_friction_slip_product": (raw[:, :, 4] + pens[1]).max(),
        "max_friction_velocity_product": (raw[:, :, 5] + pens[2]).max(),
        "penalty_sum": sum(p.sum() for p in pens),
        "penalty_weighted": sum(w * p.sum() for w, p in zip(weights, pens)),
        "max_force_off_ground": (f_n * scale)[off].max(),
        "max_normal_force": f_n.max() * scale,
    }
    report = consistency(res)
    for key, value in expected.items():
        assert report[key] == float(value), key
    assert report["max_joint_constraint_residual"] is None                   # planar: no φ(q)
    # the helpers: by prefix, by names, and an unknown name is refused with the names there are
    np.testing.assert_array_equal(prefixed_rows(res, "contact", "foot.slip"), raw[:, 0, 2:4])
    np.testing.assert_array_equal(prefixed_rows(res, "contact", "foot."), raw[:, 0, :])
    np.testing.assert_array_equal(rows(res, "contact", ["foot.friction_velocity_product", "foot.height"]),
                                  raw[:, 0, [5, 0]])
    with pytest.raises(KeyError, match="no rows \\['foot.slip\\+y'\\]"):
        rows(res, "contact", ["foot.slip+y"])
    # and the named cone row is the physics: μ f_n − f₊ − f₋
    mu = legged.model("monoped2d").contacts[0].friction
    np.testing.assert_allclose(contact_rows(res, "contact", "cone")[:, 0],
                               mu * f_n[:, 0] - res["f_pos"][:, 0] - res["f_neg"][:, 0], rtol=0, atol=1e-12)


@dataclass
class RawResult:
    """Just what ``consistency`` reads for a model without contacts: layout, g, constr_viol."""

    layout: dict
    g: np.ndarray
    constr_viol: float = 0.0


def test_joint_constraint_residual_is_read_by_name_or_reported_absent() -> None:
    """Without joint constraints (every planar formulation) the residual is absent (None) and
    printed as such, never a made-up 0; with a ``joint_constraint`` block it is max |φ| over the
    block's rows, whatever else g holds; a layout counting joint constraints without the block
    is refused."""
    from absgen.analysis.consistency import NO_JOINT_CONSTRAINTS, format_report

    lay = layout_json(transcribe(load_model(EXAMPLES / "pendulum2.yaml"), "absolute"))
    rng = np.random.default_rng(4)
    g = rng.uniform(-1, 1, lay["n_g"])
    report = consistency(RawResult(lay, g))
    assert lay["nc"] == 0 and report["max_joint_constraint_residual"] is None
    dyn = next(c for c in lay["constraints"] if c["name"] == "dynamics")
    assert report["max_dynamics_residual"] == np.abs(g[dyn["offset"]:][:dyn["count"] * dyn["rows"]]).max()
    line = next(t for t in format_report(report).splitlines() if t.startswith("max joint constraint"))
    assert line.endswith(NO_JOINT_CONSTRAINTS) and "0.000" not in line

    phi = np.array([[1e-9, -3e-7], [2e-8, 5e-8], [0.0, -1e-10]])            # 3 nodes × 2 rows
    block = {"name": "joint_constraint", "arity": 1, "first": 0, "count": 3, "offset": lay["n_g"],
             "rows": 2, "row_names": ["knee.x", "knee.y"], "lower": [0, 0], "upper": [0, 0]}
    spatial = {**lay, "nc": 2, "n_g": lay["n_g"] + 6, "constraints": [*lay["constraints"], block]}
    report = consistency(RawResult(spatial, np.r_[g, phi.ravel()]))
    assert report["max_joint_constraint_residual"] == 3e-7
    assert "max joint constraint residual   3.000e-07" in format_report(report)
    with pytest.raises(KeyError, match="nc = 2 joint constraints but no 'joint_constraint'"):
        consistency(RawResult({**lay, "nc": 2}, g))


# ------------------------------------------------------- the sprint: a floating base's range

SPRINT_RANGE = {"z": (0.4, float("inf")), "pitch": (-0.7, 0.7)}
"""The range of examples/monoped2d.yaml's floating base, as written in the file."""
BOUND_TOL = 1e-7
"""m or rad: how far Ipopt may leave a variable bound (bound_relax_factor 1e-8; measured 1e-8)."""


def test_floating_base_range_bounds_q_at_every_node_in_both_formulations() -> None:
    """A base range is the same variable bound in both formulations (x, z, pitch are the same
    variables); a revolute joint's range is a bound on q in relative coordinates only (in
    absolute ones q is a world angle and range_of_motion rows bound the joint angle)."""
    text = (EXAMPLES / "monoped2d.yaml").read_text(encoding="utf-8").replace(
        "range: {z: [0.4, .inf], pitch: [-0.7, 0.7]}", "range: {x: [-1, 9], z: [0.3, .inf], pitch: [-0.5, 0.5]}")
    model = parse_model(text)
    inf = np.inf
    for formulation in ("absolute", "relative"):
        problem = transcribe(model, formulation)
        lbx, ubx, _, _ = problem.bounds()
        q = problem.node_block("q")
        assert q.names[:2] == ("base.x", "base.z")  # pitch is 'body', the trunk's world angle, in absolute
        at = (np.arange(problem.N)[:, None] * problem.nz + q.offset + np.arange(q.size)).ravel()
        lo, hi = lbx[at].reshape(problem.N, -1), ubx[at].reshape(problem.N, -1)
        joints = [[-1.6, 0.0], [1.6, 2.6]] if formulation == "relative" else [[-inf, -inf], [inf, inf]]
        np.testing.assert_array_equal(lo, np.tile([-1, 0.3, -0.5, *joints[0]], (problem.N, 1)))
        np.testing.assert_array_equal(hi, np.tile([9, inf, 0.5, *joints[1]], (problem.N, 1)))
        ranged = [c for c in problem.constraints if c.name == "range_of_motion"]
        assert [c.lower for c in ranged] == ([(-1.6, 0.0)] if formulation == "absolute" else [])


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("formulation", ["absolute", "relative"])
def test_sprint_keeps_the_hip_up_and_hops(legged: Legged, formulation: str) -> None:
    """examples/monoped2d.yaml runs: its range is in layout.json for base.z and base.pitch at
    every node, and the solved motion keeps it (the hip never on the ground, unlike the chapter's
    task, whose optima end with it there), ends upright 5 m on, and hops: the foot leaves the
    ground and comes back several times."""
    path = legged.path("monoped2d", formulation)
    layout = json.loads((path / "layout.json").read_text(encoding="utf-8"))
    q = next(b for b in layout["node"] if b["name"] == "q")
    z, pitch = q["offset"] + 1, q["offset"] + 2
    assert q["names"][1] == "base.z" and layout["coordinates"][2] in ("base.pitch", "body")
    assert layout["bounds"]["lower"][z] == 0.4 and layout["bounds"]["upper"][z] is None  # null: no limit
    assert (layout["bounds"]["lower"][pitch], layout["bounds"]["upper"][pitch]) == (-0.7, 0.7)
    lbx, ubx = legged.solver("monoped2d", formulation).default_bounds()
    nz, N = len(layout["bounds"]["lower"]), layout["N"]
    assert np.all(lbx[z::nz] == 0.4) and np.all(np.isinf(ubx[z::nz])) and lbx[z::nz].size == N

    res = legged.cold("monoped2d", formulation)
    assert res.success, res.summary()
    base = res["q"][:, :3]
    assert base[:, 1].min() >= SPRINT_RANGE["z"][0] - BOUND_TOL                 # hip >= 0.4 m up
    assert base[:, 1].min() == pytest.approx(0.4, abs=1e-6)                     # and the limit binds
    assert np.all(np.abs(base[:, 2]) <= SPRINT_RANGE["pitch"][1] + BOUND_TOL)
    assert base[-1, 0] - base[0, 0] >= 5.0 - 1e-6 and base[-1, 2] == pytest.approx(0.0, abs=1e-9)
    heights = contact_rows(res, "contact", "height")[:, 0]
    on = heights < OFF_GROUND
    take_offs, landings = np.sum(on[:-1] & ~on[1:]), np.sum(~on[:-1] & on[1:])
    assert take_offs >= 3 and landings >= 3, (take_offs, landings)             # measured 5 and 4-5
    assert heights.max() > 0.2                                                 # real flights


# -------------------------------------------------------------------- 4. forward simulation

SUBSTEPS = 20
"""RK4 steps per collocation interval of the reference simulation."""
AIRBORNE_FORCE = 1e-3
"""N: an interval whose contact forces are all below this, with every contact above
OFF_GROUND at its end node, is a flight interval."""


def flow(dyn: Dynamics, substeps: int = SUBSTEPS) -> ca.Function:
    """(y = [q; v], u, λ, T) → y after T seconds of M q̈ = B u + J_Lᵀ λ − C q̇ − G with u and λ
    held constant: classical RK4 in ``substeps`` equal steps, the explicit terms of the model."""
    nq = dyn.nq
    rhs = ca.solve(dyn.M, dyn.B @ dyn.u + dyn.JL.T @ dyn.lam - dyn.Cv - dyn.G)
    acc = ca.Function("acc", [dyn.q, dyn.v, dyn.u, dyn.lam], [rhs])
    y0, u = ca.MX.sym("y", 2 * nq), ca.MX.sym("u", dyn.nu)
    lam, T = ca.MX.sym("lam", dyn.lam.numel()), ca.MX.sym("T")

    def f(y: ca.MX) -> ca.MX:
        return ca.vertcat(y[nq:], acc(y[:nq], y[nq:], u, lam))

    y, dt = y0, T / substeps
    for _ in range(substeps):
        k1 = f(y)
        k2 = f(y + dt / 2 * k1)
        k3 = f(y + dt / 2 * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("flow", [y0, u, lam, T], [y])


@dataclass
class Simulation:
    """One solution against the continuous dynamics. Points compared: the floating base (x, z)
    and every contact point (x, z), m; a distance is the largest coordinate difference."""

    res: Result
    model: Model
    formulation: str
    substeps: int = SUBSTEPS

    def __post_init__(self) -> None:
        dyn = derive(self.model, self.formulation)
        self.flow = flow(dyn, self.substeps)
        self.position = ca.Function("pos", [dyn.q], [dyn.contact_position])
        self.y = np.hstack([self.res["q"], self.res["v"]])
        self.lam = forces(self.res, self.model)
        self.h = np.r_[np.nan, steps(self.res)]
        self.t = np.r_[0.0, np.cumsum(steps(self.res))]  # node times with time scaling

    def interval(self, y: np.ndarray, k: int) -> np.ndarray:
        """Integrate over (k − 1, k] with node k's torques and forces, for h·s_k seconds: the
        association of backward Euler (node k's dynamics row drives v_k − v_{k−1} = h_k a_k)."""
        return dm(self.flow(y, self.res["u"][k], self.lam[k], self.h[k])).ravel()

    def points(self, y: np.ndarray) -> np.ndarray:
        nq = self.model.n_coordinates
        return np.r_[y[:2], dm(self.position(y[:nq])).ravel()]

    def drift(self, start: int, stop: int) -> float:
        """Largest point distance between the simulation started at node ``start``'s state and
        the solution at nodes start + 1 … stop."""
        y, worst = self.y[start], 0.0
        for k in range(start + 1, stop + 1):
            y = self.interval(y, k)
            worst = max(worst, np.max(np.abs(self.points(y) - self.points(self.y[k]))))
        return worst

    def local_errors(self) -> np.ndarray:
        """Per interval: point distance after one interval simulated from the solution's own
        state at its start (the one-step error of backward Euler, no error carried over)."""
        return np.array([np.max(np.abs(self.points(self.interval(self.y[k - 1], k)) - self.points(self.y[k])))
                         for k in range(1, len(self.y))])

    def first_flight(self, min_intervals: int = 3) -> tuple[int, int]:
        """(take-off node, last node) of the first run of ≥ ``min_intervals`` flight intervals."""
        heights = contact_rows(self.res, "contact", "height")
        airborne = (np.abs(self.lam).max(axis=1) < AIRBORNE_FORCE) & (heights.min(axis=1) > OFF_GROUND)
        k = 1
        while k < len(self.y):
            end = k
            while end < len(self.y) and airborne[end]:
                end += 1
            if end - k >= min_intervals:
                return k - 1, end - 1
            k = end + 1
        raise AssertionError("no flight phase")

    def nodes_before(self, T: float) -> int:
        return int(np.searchsorted(self.t, T + 1e-12, side="right") - 1)


FLIGHT_DRIFT = 0.6
"""m: hop2d relative, 30 nodes, first flight phase (nodes 8 → 18, t = 0.29 → 0.58 s): measured
0.30 m (the largest |Δx| or |Δz| of base or foot between simulation and solution; the foot,
at the end of a swinging leg, drifts most)."""
EARLY = 0.1
"""s: the window of the refinement check, from the start at rest."""


@pytest.mark.compile
@pytest.mark.solve
def test_forward_simulation_follows_the_first_flight(legged: Legged) -> None:
    """RK4 of the continuous dynamics with the hop's torques and forces, piecewise constant.

    Over the whole horizon the simulation does not follow the solution (measured: the points
    part by 0.99 m, and by 1.0 m at 59 and 117 nodes too): in stance the forces are applied open
    loop, and with u and λ held the linearised flow is unstable (its largest real eigenvalue is
    35–165 /s at the stance nodes, e^1 to e^6 per interval; ≤ 20 /s in flight), so every
    one-step error is amplified. One-step errors are large as well: the light leg's
    accelerations reach 2000 rad/s² at h ≈ 0.03 s. In flight there are no forces, and from the
    take-off state the simulation stays within a few cm of the solution; the RK4 reference is
    converged (20 vs 80 substeps: 2e-9 m)."""
    res = legged.cold("hop2d", "relative")
    sim = Simulation(res, legged.model("hop2d"), "relative")
    start, stop = sim.first_flight()
    assert (start, stop) == (9, 17), "another optimum: measure its flight drift again"
    drift = sim.drift(start, stop)
    assert drift <= FLIGHT_DRIFT
    assert drift > 1e-3  # it is the O(h) error of implicit Euler, not nothing
    fine = Simulation(res, legged.model("hop2d"), "relative", substeps=4 * SUBSTEPS)
    assert abs(fine.drift(start, stop) - drift) <= 1e-6
    assert sim.drift(0, len(sim.y) - 1) > 0.5  # documented above: no open-loop agreement in stance


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_forward_simulation_converges_with_refinement(legged: Legged) -> None:
    """Re-solved with twice the nodes and half the time step (59 nodes, h = 0.015 s), the
    solution is closer to the continuous dynamics: the mean one-step error over all intervals
    and the drift over the first 0.1 s both shrink.

    Measured (30 → 59 nodes; 117 nodes, not run here, in brackets): mean one-step error
    0.083 → 0.0095 m [0.0022], drift over 0.1 s 0.43 → 0.13 m [0.016]. The re-solved hops are
    different local optima (objective 18.8 → 42.4 [60.9]: the coarse mesh lets the optimizer
    take cheaper, unresolved motions), so the flight phases are not comparable between them
    and are not used here."""
    model = legged.model("hop2d")
    coarse = Simulation(legged.cold("hop2d", "relative"), model, "relative")
    fine = Simulation(legged.cold("hop2d", "relative", nodes=59), model, "relative")
    assert fine.res.success
    assert fine.res.param("h")[0] == pytest.approx(coarse.res.param("h")[0] / 2, rel=1e-12)
    e_coarse, e_fine = coarse.local_errors().mean(), fine.local_errors().mean()
    assert e_fine < 0.5 * e_coarse
    d_coarse = coarse.drift(0, coarse.nodes_before(EARLY))
    d_fine = fine.drift(0, fine.nodes_before(EARLY))
    assert d_fine < d_coarse


# ------------------------------------------------------- 5. generated solver vs CasADi nlpsol


@dataclass
class Oracle:
    """CasADi's own view of one Problem: (x, p) → (f, g) and nlpsol with given Ipopt options."""

    problem: Problem

    def __post_init__(self) -> None:
        self.x, self.p, self.f, self.g = self.problem.flat_nlp()
        self.fg = ca.Function("fg", [self.x, self.p], [self.f, self.g])

    def solve(self, x0: np.ndarray, options: dict) -> tuple[dict[str, np.ndarray], dict]:
        opts = {**CASADI_OPTIONS, **{f"ipopt.{k}": v for k, v in options.items()}}
        nlp = ca.nlpsol("oracle", "ipopt", {"x": self.x, "p": self.p, "f": self.f, "g": self.g}, opts)
        lbx, ubx, lbg, ubg = self.problem.bounds()
        sol = nlp(x0=x0, p=self.problem.param_defaults(), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        return {k: np.array(v, dtype=float).ravel() for k, v in sol.items()}, nlp.stats()


PHYSICAL_BLOCKS = ("q", "v", "u", "s", "f_n", "f_pos", "f_neg")
"""Blocks compared between solutions. Not compared: ``slip`` in flight, where no force and no
cost bounds it from above (both solvers leave it near 1/μ_final ≈ 1.7e5, differing by 1.5e5),
the penalties (all ≈ 0), and node 0's a and forces (only node 0's own dynamics row reads them)."""


def physical_difference(x: np.ndarray, y: np.ndarray, layout: dict) -> float:
    X, Y = x.reshape(layout["N"], -1), y.reshape(layout["N"], -1)
    return max(np.max(np.abs(X[1:, block(layout, n)] - Y[1:, block(layout, n)])) for n in PHYSICAL_BLOCKS)


SHORT = 20
"""Iterations of the short comparison solve: both logs are equal to the printed digits up to
iteration 28 of hop2d absolute (measured), so 20 is inside the part where they agree."""


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
@pytest.mark.parametrize("formulation", ["relative", "absolute"])
def test_generated_solver_and_casadi_agree_short_and_at_the_optimum(legged: Legged, formulation: str) -> None:
    """A whole cold solve of ~400 iterations cannot be compared: round-off alone sends the two
    solvers to different optima or statuses (measured: hop2d absolute from the straight line ends
    Solve_Succeeded after 373 iterations in the generated solver but Restoration_Failed after
    325 in CasADi's nlpsol (measured; the iteration logs agree to every printed digit up to
    iteration 28, differ in the 8th digit of the objective at 29, and part from iteration 36
    on; relative: objectives 29.84 vs 29.11 after the same start). So compare (1) a short
    solve of SHORT iterations from the identical start: the same iterate, and (2) a start of
    both from the generated optimum (primal only, RESTART options): both accept it within a few
    iterations with the same objective."""
    solver = legged.solver("hop2d", formulation)
    oracle = Oracle(legged.problem("hop2d", formulation))
    x0 = solver.initial_guess()
    short = solver.solve(guess=x0, options={"max_iter": SHORT})
    sol, stats = oracle.solve(x0, {"max_iter": SHORT})
    assert short.status_name == stats["return_status"] == "Maximum_Iterations_Exceeded"
    assert short.iterations == stats["iter_count"] == SHORT
    assert rel_close(short.objective, float(sol["f"][0]), 1e-8)
    assert np.max(np.abs(short.x - sol["x"])) <= 1e-6 * max(1.0, np.max(np.abs(sol["x"])))

    res = legged.cold("hop2d", formulation)
    assert res.success
    again = solver.solve(guess=res.x, options={**OPTIONS, **RESTART})
    sol, stats = oracle.solve(res.x, {**OPTIONS, **RESTART})
    assert again.status_name == "Solve_Succeeded"
    assert stats["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    # the generated solver accepts its own optimum at once; CasADi's accepts it too, though on
    # the relative hop it needed 65 iterations (measured; degenerate complementarity rows make
    # these restarts sensitive to round-off), so only its verdict and objective are compared
    assert again.iterations <= 12
    assert rel_close(again.objective, res.objective, 1e-6)
    assert rel_close(float(sol["f"][0]), res.objective, 1e-6)
    # not x: with the contact penalties at zero the optimum is not unique (measured: CasADi's
    # restart of the relative hop ends 0.19 away in a flat direction, at the same objective)


# ------------------------------------------------------------- 6. solve_many and random_guess


@pytest.mark.compile
def test_random_guess_is_seeded_and_consistent(legged: Legged) -> None:
    """Same seed, same guess; different seeds, different guesses. The guess is the straight
    line with joint coordinates perturbed at interior nodes only, and its rates and
    accelerations are backward differences (s = 1), so it satisfies the defects exactly."""
    solver = legged.solver("hop2d", "absolute")
    lay = solver.layout
    N, h = lay["N"], solver.default_params()["h"][0]
    guesses = [solver.random_guess(seed) for seed in (0, 1, 2)]
    assert np.array_equal(guesses[0], solver.random_guess(0))
    assert not np.array_equal(guesses[0], guesses[1]) and not np.array_equal(guesses[1], guesses[2])
    line = solver.initial_guess().reshape(N, -1)
    model = legged.model("hop2d")
    for x in guesses:
        nodes = x.reshape(N, -1)
        for k in (0, N - 1):
            np.testing.assert_array_equal(nodes[k, block(lay, "q")], line[k, block(lay, "q")])
        q, v, a = (nodes[:, block(lay, n)] for n in ("q", "v", "a"))
        np.testing.assert_allclose(q[1:] - q[:-1], h * v[1:], rtol=0, atol=1e-12)
        np.testing.assert_allclose(v[1:] - v[:-1], h * a[1:], rtol=0, atol=1e-9)
        others = [n for n in (b["name"] for b in lay["node"]) if n not in ("q", "v", "a")]
        for name in others:
            np.testing.assert_array_equal(nodes[:, block(lay, name)], line[:, block(lay, name)])
        # the perturbation is in joint space: joint angles (through the model's own L) move
        theta = relative_q(model, q, "absolute")
        assert np.abs(theta[1:-1] - relative_q(model, line[1:-1, block(lay, "q")], "absolute")).max() > 0.1
    # params reach the guess: another h, other backward differences
    other = solver.random_guess(0, params={"h": 2 * h}).reshape(N, -1)
    np.testing.assert_array_equal(other[:, block(lay, "q")], guesses[0].reshape(N, -1)[:, block(lay, "q")])
    np.testing.assert_allclose(other[1:, block(lay, "v")], guesses[0].reshape(N, -1)[1:, block(lay, "v")] / 2,
                               rtol=1e-12, atol=1e-12)


@pytest.mark.compile
@pytest.mark.solve
def test_solve_many_records_seeds_and_sorts_by_objective(legged: Legged) -> None:
    """Real solves, kept short (SHORT iterations each, so all three stop at the limit and the
    order is by objective alone; measured objectives 272, 436, 476 for seeds 2, 0, 1): each
    result is the solve from random_guess(its seed), bit for bit."""
    solver = legged.solver("hop2d", "absolute")
    options = {"max_iter": SHORT}
    many = solver.solve_many(range(3), options=options)
    assert len(many) == 3
    assert sorted(r.seed for r in many) == [0, 1, 2]
    assert all(r.status_name == "Maximum_Iterations_Exceeded" for r in many)
    objectives = [r.objective for r in many]
    assert objectives == sorted(objectives) and len(set(objectives)) == 3
    for r in many:
        again = solver.solve(guess=solver.random_guess(r.seed), options=options)
        assert np.array_equal(again.x, r.x) and again.objective == r.objective


@pytest.mark.compile
def test_solve_many_puts_successes_first(legged: Legged, monkeypatch: pytest.MonkeyPatch) -> None:
    """The ordering rule on chosen outcomes (full solves from random guesses take ~1000
    iterations each, and whether one fails is not ours to choose): successful (status 0 or 1)
    before failed, each group by objective. The solver's solve is replaced by one that returns
    a canned result for the guess it is given, after checking that the guess is the seed's and
    that params and options are passed on."""
    solver = legged.solver("hop2d", "absolute")
    params, options = {"h": 0.031}, {"max_iter": 7}
    outcomes = {0: (-1, 1.0), 1: (0, 5.0), 2: (1, 3.0), 3: (-2, 0.5), 4: (0, 4.0)}
    guesses = {seed: solver.random_guess(seed, params) for seed in outcomes}
    template = Result(layout=solver.layout, x=np.zeros(solver.layout["n_x"]), g=np.zeros(solver.layout["n_g"]),
                      lam_g=np.zeros(solver.layout["n_g"]), lam_x=np.zeros(solver.layout["n_x"]),
                      params=solver.param_vector(params), status=0, status_name="", iterations=0,
                      objective=0.0, constr_viol=0.0, dual_inf=0.0, solve_time=0.0, eval_time=0.0)

    def fake(params=None, guess=None, options=None, warm_start=None):  # noqa: ANN001, ANN202
        assert params == {"h": 0.031} and options == {"max_iter": 7}
        seed = next(s for s, g in guesses.items() if np.array_equal(g, guess))
        status, objective = outcomes[seed]
        return Result(**{**template.__dict__, "status": status, "objective": objective, "x": guess})

    monkeypatch.setattr(solver, "solve", fake)
    many = solver.solve_many([3, 0, 1, 4, 2], params=params, options=options)
    assert [r.seed for r in many] == [2, 4, 1, 3, 0]
    assert [r.success for r in many] == [True, True, True, False, False]
    for r in many:
        np.testing.assert_array_equal(r.x, guesses[r.seed])


@pytest.mark.slow
@pytest.mark.compile
@pytest.mark.solve
def test_solve_many_full_solves(legged: Legged) -> None:
    """Three full solves of hop2d absolute from random guesses: all succeed and come back best
    first with their seeds, and the best beats the straight-line start's local optimum.
    Measured: seeds 1, 0, 2 with objectives 17.9, 32.1, 42.2 (1018, 1176, 1315 iterations);
    the straight line gives 32.98."""
    solver = legged.solver("hop2d", "absolute")
    many = solver.solve_many(range(3), options=OPTIONS)
    assert sorted(r.seed for r in many) == [0, 1, 2]
    assert all(r.success for r in many)
    assert [r.objective for r in many] == sorted(r.objective for r in many)
    assert many[0].objective < legged.cold("hop2d", "absolute").objective
    assert all(np.array_equal(r.params, solver.param_vector()) for r in many)
