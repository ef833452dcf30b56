"""The spatial (dimension 3) stick figure: matplotlib's mplot3d axes for ``absgen.view.plot``.

``Panel3D`` is one animated 3D axis: every body a segment from its origin (parent joint) to its
``Body.tip`` (the rows of ``Dynamics.body_points``), a translucent ground plane with grid lines at
the ground height, the contact points and their force arrows (when the panel has them), a time
stamp, and a fixed view box that contains the whole motion with equal scales on x, y and z (the
box's aspect is the motion's own extent, each side at least ``MIN_SIDE_SHARE`` of the longest so
a motion in a plane does not become a sheet). The camera looks from ``ELEVATION`` above the
ground and ``AZIMUTH`` around z (matplotlib's convention: −60° looks at the robot's front-left
when it faces +x).

``draw_poses`` draws several poses of one motion overlaid in one axis, older ones fainter: the
static "filmstrip" of ``absgen.view.plot.filmstrip``.

Force arrows: a force of one body weight m·g₀ is drawn ``ARROW_PER_WEIGHT`` of the view box's
longest side long, and no arrow longer than ``ARROW_MAX`` of it (a landing impact would leave the
box otherwise). matplotlib is imported only inside the functions, as in ``absgen.view.plot``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

ELEVATION = 20.0
"""Camera elevation above the x–y plane, degrees."""
AZIMUTH = -60.0
"""Camera azimuth about +z, degrees."""
MIN_SIDE_SHARE = 0.35
"""No side of the view box is shorter than this share of its longest side."""
ARROW_PER_WEIGHT = 0.25
"""Length of the arrow of a force m·g₀, as a share of the view box's longest side."""
ARROW_MAX = 0.6
"""Longest force arrow drawn, as a share of the view box's longest side."""
BOX_ZOOM = 0.85
"""The 3D box's size in its axis (matplotlib's default 1 lets the z label reach past the axis,
where the constrained layout does not see it, and off the figure)."""


def view_box(points: np.ndarray, ground: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) corners (3,) of a box around every point (… × 3) and the ground height, padded
    by 10 % of the longest side (at least 0.1 m), every side at least ``MIN_SIDE_SHARE`` of the
    longest; the box is what the axes show with equal scales."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if ground is not None:
        lo[2], hi[2] = min(lo[2], ground), max(hi[2], ground)
    pad = max(0.1 * float((hi - lo).max()), 0.1)
    lo, hi = lo - pad, hi + pad
    side = np.maximum(hi - lo, MIN_SIDE_SHARE * float((hi - lo).max()))
    centre = 0.5 * (lo + hi)
    return centre - 0.5 * side, centre + 0.5 * side


def setup_axes(ax: Any, lo: np.ndarray, hi: np.ndarray, title: str) -> None:
    """Limits, equal-scale box aspect, camera, labels and title of one 3D axis."""
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo), zoom=BOX_ZOOM)
    ax.view_init(elev=ELEVATION, azim=AZIMUTH)
    ax.set_xlabel("x [m]", fontsize=8, labelpad=-2)
    ax.set_ylabel("y [m]", fontsize=8, labelpad=-2)
    ax.set_zlabel("z [m]", fontsize=8, labelpad=-2)
    ax.tick_params(labelsize=6, pad=0)
    from matplotlib.ticker import MaxNLocator

    for axis, side in zip((ax.xaxis, ax.yaxis, ax.zaxis), hi - lo):  # a short side gets few ticks
        axis.set_major_locator(MaxNLocator(nbins=max(2, min(5, round(6 * side / float((hi - lo).max()))))))
    ax.set_title(title, fontsize=10)


def draw_ground(ax: Any, lo: np.ndarray, hi: np.ndarray, height: float) -> Any:
    """A translucent ground patch over the box's x–y extent at ``height``, with grid lines
    every 0.25 m (0.5 m on a box longer than 4 m); returns the patch."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    corners = [(lo[0], lo[1], height), (hi[0], lo[1], height), (hi[0], hi[1], height),
               (lo[0], hi[1], height)]
    patch = Poly3DCollection([corners], facecolor="0.6", edgecolor="0.45", alpha=0.25, zorder=0)
    ax.add_collection3d(patch)
    step = 0.5 if float((hi - lo)[:2].max()) > 4.0 else 0.25
    for x in np.arange(np.ceil(lo[0] / step) * step, hi[0], step):
        ax.plot([x, x], [lo[1], hi[1]], [height, height], color="0.55", lw=0.5, alpha=0.6)
    for y in np.arange(np.ceil(lo[1] / step) * step, hi[1], step):
        ax.plot([lo[0], hi[0]], [y, y], [height, height], color="0.55", lw=0.5, alpha=0.6)
    return patch


class Panel3D:
    """One animated 3D axis of a ``StickMotion`` (``absgen.view.plot``): bodies, ground, contacts,
    force arrows, time stamp; the box is fixed over the whole motion."""

    def __init__(self, ax: Any, motion: Any) -> None:
        self.ax, self.m = ax, motion
        self.lo, self.hi = view_box(motion.segments, motion.ground)
        setup_axes(ax, self.lo, self.hi, motion.title)
        self.ground = draw_ground(ax, self.lo, self.hi, motion.ground) if motion.ground is not None else None
        if motion.ground is None:  # a fixed base: mark the pivot
            pivot = motion.segments[0, 0, 0]
            ax.plot([pivot[0]], [pivot[1]], [pivot[2]], "^", color="0.3", ms=8)
        self.lines = [ax.plot([], [], [], motion.body_style(b).dash, solid_capstyle="round",
                              color=motion.body_style(b).colour, lw=5 if b == motion.trunk else 2.5)[0]
                      for b in range(motion.segments.shape[1])]
        self.joints = ax.plot([], [], [], "o", color="0.15", ms=3, linestyle="none")[0]
        n_contacts = 0 if motion.contacts is None else motion.contacts.shape[1]
        self.feet = ax.plot([], [], [], "s", color="C3", ms=4, linestyle="none")[0] if n_contacts else None
        self.arrows = [ax.plot([], [], [], "-", color="C3", lw=1.8)[0]
                       for _ in range(n_contacts if motion.forces is not None else 0)]
        self.newton = self.arrow_scale()
        self.stamp = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, va="top", fontsize=10,
                               family="monospace")
        if self.arrows:
            ax.text2D(0.02, 0.02, f"arrow {ARROW_PER_WEIGHT * float((self.hi - self.lo).max()):.2f} m "
                      f"= m·g₀ = {motion.weight:.3g} N", transform=ax.transAxes, fontsize=7, color="C3")

    def arrow_scale(self) -> float:
        """Metres of arrow per newton (0 without forces)."""
        if not self.arrows or not motion_weight(self.m):
            return 0.0
        return ARROW_PER_WEIGHT * float((self.hi - self.lo).max()) / motion_weight(self.m)

    def arrow_tips(self, k: int) -> np.ndarray:
        """World tips (nc × 3) of node k's force arrows, from the contact points."""
        start = self.m.contacts[k]
        vector = self.newton * self.m.forces[k]
        longest = ARROW_MAX * float((self.hi - self.lo).max())
        length = np.linalg.norm(vector, axis=1, keepdims=True)
        vector = np.where(length > longest, vector * longest / np.maximum(length, 1e-300), vector)
        return start + vector

    def draw(self, k: int) -> None:
        """Show node k (the last node for k past the motion's end)."""
        k = min(k, len(self.m.t) - 1)
        seg = self.m.segments[k]
        for line, (start, end) in zip(self.lines, seg):
            line.set_data_3d([start[0], end[0]], [start[1], end[1]], [start[2], end[2]])
        ends = seg.reshape(-1, 3)
        self.joints.set_data_3d(ends[:, 0], ends[:, 1], ends[:, 2])
        if self.feet is not None:
            feet = self.m.contacts[k]
            self.feet.set_data_3d(feet[:, 0], feet[:, 1], feet[:, 2])
        if self.arrows:
            for line, start, tip in zip(self.arrows, self.m.contacts[k], self.arrow_tips(k)):
                line.set_data_3d([start[0], tip[0]], [start[1], tip[1]], [start[2], tip[2]])
        self.stamp.set_text(f"t = {self.m.t[k]:5.2f} s")


def motion_weight(motion: Any) -> float:
    """The motion's body weight m·g₀ in N (0 when unknown)."""
    return float(motion.weight or 0.0)


def draw_poses(ax: Any, motion: Any, nodes: Sequence[int]) -> list[Any]:
    """Poses of ``motion`` at ``nodes`` overlaid in one 3D axis, the earliest faintest (alpha
    0.15 → 1), each body in its colour and style (``StickMotion.body_style``); returns the body
    lines, pose by pose (len(nodes) × nb); pose j's lines have the gid ``pose j``. The time
    labels are added by ``absgen.view.filmstrip.label_times`` once the axis is laid out."""
    lo, hi = view_box(motion.segments[list(nodes)], motion.ground)
    setup_axes(ax, lo, hi, motion.title)
    if motion.ground is not None:
        draw_ground(ax, lo, hi, motion.ground)
    drawn = []
    for j, k in enumerate(nodes):
        alpha = 0.15 + 0.85 * (j / max(len(nodes) - 1, 1))
        seg = motion.segments[k]
        drawn.append([ax.plot(*np.transpose(s), motion.body_style(b).dash, color=motion.body_style(b).colour,
                              alpha=alpha, lw=4 if b == motion.trunk else 2, gid=f"pose {j}")[0]
                      for b, s in enumerate(seg)])
    return drawn
