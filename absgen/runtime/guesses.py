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
                     spread: float = 0.5) -> np.ndarray:
        """A seeded random start: the straight-line guess with every joint coordinate perturbed
        by N(0, spread²) at interior nodes (rad for angles, m for a floating base's x and z, so
        a start may put the base below the ground; the solver restores feasibility), rates and
        accelerations differentiated from them (backward differences, as the collocation does),
        torques zero. Where the joint-space map is linear (the plane, and every relative
        formulation) the perturbation reaches q through the Jacobian of ``q_of_joints``; where it
        is not (an absolute spatial model, layout ``guess_in_joint_space``) every node's perturbed
        joint coordinates go through ``q_of_joints`` itself, so every posture is the relative
        start's exactly and satisfies the joint constraints φ(q) = 0, and the constraint torques
        T_c are the least-squares balance of each point's dynamics rows within their bounds
        (``carry.fill_constraint_torques``). Each body's world angles are the map's own, roll in
        [−π/2, π/2] and yaw and pitch in (−π, π]: where the relative start turns a body beyond
        roll ±π/2 (or an angle past ±π) the triple is the other representation of that rotation,
        not a continuation of the previous node's. Measured on the monoped drop test against the
        alternatives (docs/benchmarks.md, "Drop tests from ten seeds, issue 19"): continuing
        each triple through roll ±π/2 converged from 4 of 10 seeds, unwrapping yaw and pitch by
        2π from 2, the map's own angles from 7. Same seed, same joint-space postures, in either
        formulation."""
        lay = self.layout
        p = self.param_vector(params)
        N, h = lay["N"], self._step(p)
        nodes = self._straight_line(p).reshape(N, lay["nz"])
        q = nodes[:, block_slice(lay, "q")]
        noise = np.random.default_rng(seed).normal(0.0, spread, size=(N, lay["nj"]))
        noise[[0, -1]] = 0.0
        exact = bool(lay.get("guess_in_joint_space")) and not lay.get("joints_are_q")
        if exact:
            q = self.q_of_joints(self.joints_of_q(q) + noise)
        else:
            q = q + apply_maps(self.joint_jacobian(self.joints_of_q(q)), noise)
        spacing = point_spacing(lay)
        dt = h if spacing is None else h * spacing[:, None]
        if lay.get("mesh") is not None:  # each point's own interval step
            dt = np.repeat(_mesh.layout_steps(lay, h), _mesh.stride_of(lay))[:, None]
            dt = dt if spacing is None else dt * spacing[:, None]
        v = np.vstack([nodes[:1, block_slice(lay, "v")], np.diff(q, axis=0) / dt])
        a = np.vstack([np.zeros((1, q.shape[1])), np.diff(v, axis=0) / dt])
        nodes[:, block_slice(lay, "q")], nodes[:, block_slice(lay, "v")], nodes[:, block_slice(lay, "a")] = q, v, a
        if exact and has_block(lay, "Tc"):
            fill_constraint_torques(self, nodes, p)
        return nodes.ravel()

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
