"""Starting points of a solve: the straight line between the task's end postures, seeded random
starts around it, and a guess given as per-node blocks.

``Guesses`` is the part of :class:`~.solver.Solver` that builds x vectors; it needs the
attributes a Solver sets up (``layout``) and its joint-space maps (``CompiledFunctions``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from . import mesh as _mesh
from .blocks import block_slice, find, has_block, point_spacing
from .carry import apply_maps, fill_constraint_torques
from .compiled import CompiledFunctions
from .values import describe, real_array, vector


SMOOTH_MODES = 4
"""Sine modes of a smooth random start's perturbation (``random_guess(smooth=True)``): four
half-waves over the task at most, so on the 0.7 s drop tests the perturbation's joint rates are
of order spread · 4π / 0.7 s ≈ 9 rad/s, under the motors' 20 rad/s."""


def smooth_noise(rng: np.random.Generator, steps: np.ndarray, spread: float, width: int) -> np.ndarray:
    """(len(steps) + 1) × width perturbations Σ_m c_m sin(mπ t_k), m = 1 … SMOOTH_MODES, t_k the
    node times (cumulative ``steps``) scaled to [0, 1], c_m ~ N(0, 2 spread²/SMOOTH_MODES) drawn
    from ``rng``: exactly zero at the first and last node."""
    times = np.concatenate([[0.0], np.cumsum(steps)])
    t = times / times[-1]
    modes = np.arange(1, SMOOTH_MODES + 1)
    weights = rng.normal(0.0, spread * np.sqrt(2.0 / SMOOTH_MODES), size=(SMOOTH_MODES, width))
    noise = np.sin(np.pi * np.outer(t, modes)) @ weights
    noise[[0, -1]] = 0.0
    return noise


def lowest_points(layout: Mapping[str, Any], g: np.ndarray) -> np.ndarray:
    """Per node, the least height above the ground of any contact point (the ``contact``
    block's ``.height`` rows) or body origin (the ``clearance`` rows) in the constraint values
    ``g``: N entries, +inf at nodes without such rows."""
    lowest = np.full(layout["N"], np.inf)
    for block in layout["constraints"]:
        if block["name"] not in ("contact", "clearance"):
            continue
        names = list(block["row_names"])
        rows = [i for i, n in enumerate(names) if block["name"] == "clearance" or n.endswith(".height")]
        count, width = block["count"], block["rows"]
        values = g[block["offset"]:block["offset"] + count * width].reshape(count, width)[:, rows]
        at = block["first"] + np.arange(count) * block.get("stride", 1)
        np.minimum.at(lowest, at, values.min(axis=1))
    return lowest


class Guesses(CompiledFunctions):
    """The guesses of one solver (mixed into Solver)."""

    def initial_guess(self, params: Mapping[str, Any] | None = None) -> np.ndarray:
        """Straight-line guess: the end postures q_init and q_final (joint coordinates; a free
        final entry keeps its initial value; a floating base advances by ``distance``) mapped to
        q by the compiled ``q_of_joints``, q interpolated linearly between them (in the plane,
        where the map is linear, that is the straight line in joint space; where it is not, a
        spatial model, layout ``guess_in_joint_space``, the joint coordinates are interpolated
        and every node mapped, joint rates constant), rates constant,
        accelerations, torques and contact variables zero, time scales one. The C
        ``NAME_initial_guess`` follows the same rule."""
        return self._straight_line(self.param_vector(params))

    def _straight_line(self, p: np.ndarray) -> np.ndarray:
        """``initial_guess`` for the checked parameter vector ``p`` (from ``param_vector``)."""
        lay = self.layout
        nodes = np.zeros((lay["N"], lay["nz"]))
        ends = self._end_postures(p)
        duration = self._step(p) * (lay["N"] - 1) / lay.get("collocation", {}).get("stride", 1)
        if lay.get("guess_in_joint_space"):
            # a nonlinear joint-space map (3D): the straight line in joint space, every node
            # mapped, so each guessed posture satisfies the joint constraints φ(q) = 0
            joints = np.linspace(ends[0], ends[1], lay["N"])
            rates = np.tile((ends[1] - ends[0]) / duration, (lay["N"], 1))
            nodes[:, block_slice(lay, "q")], nodes[:, block_slice(lay, "v")] = self.q_of_joints(joints, rates)
        else:
            start, end = self.q_of_joints(ends)
            q = np.linspace(start, end, lay["N"])
            nodes[:, block_slice(lay, "q")] = q
            nodes[:, block_slice(lay, "v")] = (q[-1] - q[0]) / duration
        if has_block(lay, "s"):
            nodes[:, block_slice(lay, "s")] = 1.0
        return nodes.ravel()

    def random_guess(self, seed: int, params: Mapping[str, Any] | None = None,
                     spread: float = 0.5, smooth: bool | None = None) -> np.ndarray:
        """A seeded random start: the straight-line guess with every joint coordinate perturbed
        at interior nodes by noise of standard deviation ``spread`` (rad for angles, m for a
        floating base's x and z), rates and accelerations differentiated from the perturbed
        postures (backward differences, as the collocation does), torques zero.

        ``smooth`` says how the perturbation varies along the nodes. False: independent
        N(0, spread²) at every interior node, the seed chapter's random start (the plane's
        numbers in docs/results.md are measured with it); its rates are of order spread/h
        (≈ 100 rad/s on the spatial drop tests, five times their motors' speed limit) and a
        start may put the base below the ground. True: a motion — each joint coordinate's
        perturbation is Σ_m c_m sin(mπ t) over the first SMOOTH_MODES sine modes of the
        task's time t ∈ [0, 1], c_m ~ N(0, 2 spread²/SMOOTH_MODES) (zero at both ends, variance
        spread² on average over the interval), and every interior node is then lifted along
        the floating base's z until no contact point and no body origin is below the ground
        (``_lifted``). None (the default): smooth for a spatial model (layout dimension 3),
        per node in the plane. Measured on the spatial drop tests (docs/benchmarks.md, "Drop
        tests from ten seeds, issue 19"): the smooth start converges more often in both
        formulations and in about half the iterations.

        Where the joint-space map is linear (the plane, and every relative formulation) the
        perturbation reaches q through the Jacobian of ``q_of_joints``; where it is not (an
        absolute spatial model, layout ``guess_in_joint_space``) every node's perturbed joint
        coordinates go through ``q_of_joints`` itself, so every posture is the relative start's
        exactly and satisfies the joint constraints φ(q) = 0, and the constraint torques T_c
        are the least-squares balance of each point's dynamics rows within their bounds
        (``carry.fill_constraint_torques``). Each body's world angles are the map's own, roll
        in [−π/2, π/2] and yaw and pitch in (−π, π]: where the relative start turns a body
        beyond roll ±π/2 (or an angle past ±π) the triple is the other representation of that
        rotation, not a continuation of the previous node's (measured against the
        alternatives in the same section). Same seed, same joint-space postures, in either
        formulation."""
        if smooth is not None and not isinstance(smooth, (bool, np.bool_)):
            raise TypeError(f"smooth: expected None, True or False, got {describe(smooth)}")
        lay = self.layout
        p = self.param_vector(params)
        N, h = lay["N"], self._step(p)
        nodes = self._straight_line(p).reshape(N, lay["nz"])
        q = nodes[:, block_slice(lay, "q")]
        spacing = point_spacing(lay)
        dt = h if spacing is None else h * spacing[:, None]
        if lay.get("mesh") is not None:  # each point's own interval step
            dt = np.repeat(_mesh.layout_steps(lay, h), _mesh.stride_of(lay))[:, None]
            dt = dt if spacing is None else dt * spacing[:, None]
        smooth = lay.get("dimension") == 3 if smooth is None else bool(smooth)
        rng = np.random.default_rng(seed)
        if smooth:
            noise = smooth_noise(rng, np.broadcast_to(dt, (N, 1))[1:, 0], spread, lay["nj"])
        else:
            noise = rng.normal(0.0, spread, size=(N, lay["nj"]))
            noise[[0, -1]] = 0.0
        exact = bool(lay.get("guess_in_joint_space")) and not lay.get("joints_are_q")
        if exact:
            q = self.q_of_joints(self.joints_of_q(q) + noise)
        else:
            q = q + apply_maps(self.joint_jacobian(self.joints_of_q(q)), noise)
        if smooth:
            q = self._lifted(nodes, q, params)
        v = np.vstack([nodes[:1, block_slice(lay, "v")], np.diff(q, axis=0) / dt])
        a = np.vstack([np.zeros((1, q.shape[1])), np.diff(v, axis=0) / dt])
        nodes[:, block_slice(lay, "q")], nodes[:, block_slice(lay, "v")], nodes[:, block_slice(lay, "a")] = q, v, a
        if exact and has_block(lay, "Tc"):
            fill_constraint_torques(self, nodes, p)
        return nodes.ravel()

    def _lifted(self, nodes: np.ndarray, q: np.ndarray, params: Mapping[str, Any] | None) -> np.ndarray:
        """``q`` (N × nq) with every interior node raised along the floating base's z by as much
        as its lowest contact point or body origin is below the ground (the NLP's own
        ``contact`` height and ``clearance`` rows at these postures, ground height included),
        so that none is below it; q itself where nothing is, or where the model has no floating
        base or no contacts. The first and last nodes are left alone (the task's postures, as
        the noise leaves them). Exact in one step: a translation of the base moves every point
        by the same height, and q is affine in it, along the Jacobian of ``q_of_joints``."""
        lay = self.layout
        if not lay.get("floating_base") or not lay.get("contacts"):
            return q
        trial = nodes.copy()
        trial[:, block_slice(lay, "q")] = q
        _, g = self.evaluate(trial.ravel(), params)
        lowest = lowest_points(lay, g)
        lift = np.maximum(0.0, -lowest)
        lift[[0, -1]] = 0.0
        base_z = 2 if lay.get("dimension") == 3 else 1  # the floating base's z, a joint coordinate
        direction = self.joint_jacobian(self.joints_of_q(q))[:, :, base_z]
        return q + lift[:, None] * direction

    def _end_postures(self, p: np.ndarray) -> np.ndarray:
        """The straight-line guess's first and last joint coordinates (2 × nj) for the parameter
        vector ``p``: q_init, and q_final where the task gives it (a free final entry keeps its
        initial value; a floating base advances by ``distance``)."""
        lay = self.layout
        block = {b["name"]: p[b["offset"]:b["offset"] + b["size"]] for b in lay["params"]}
        final = np.where(lay["boundary"]["final"]["q"], block["q_final"], block["q_init"])
        if "distance" in block:
            final[0] = max(final[0], block["q_init"][0] + block["distance"][0])
        return np.vstack([block["q_init"], final])

    def _step(self, p: np.ndarray) -> float:
        """The time step h of the parameter vector ``p``."""
        return float(p[find(self.layout["params"], "h", "parameter")["offset"]])

    def _guess_from_blocks(self, guess: Mapping[Any, Any], p: np.ndarray) -> np.ndarray:
        """The straight-line guess under ``p`` with the given per-node blocks written over it."""
        nodes = self._straight_line(p).reshape(self.layout["N"], self.layout["nz"])
        for name, value in guess.items():
            if not isinstance(name, str):
                raise TypeError(f"guess: keys must be variable block names (str), got {describe(name)}")
            block = nodes[:, block_slice(self.layout, name)]
            arr = real_array(value, f"guess[{name!r}]")
            if arr.shape != block.shape and not (arr.ndim == 1 and arr.shape[0] == block.shape[1]):
                raise ValueError(f"guess[{name!r}]: expected shape {block.shape} (nodes x size) "
                                 f"or ({block.shape[1]},), got {arr.shape}")
            vector(arr, arr.size, f"guess[{name!r}]")
            nodes[:, block_slice(self.layout, name)] = arr
        return nodes.ravel()
