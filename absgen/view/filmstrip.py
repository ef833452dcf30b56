"""The filmstrip: several poses of a motion overlaid in one still, the earliest faintest.

``filmstrip_figure(motions)`` draws one panel per ``StickMotion`` side by side (a 2D axis for a
planar motion, an mplot3d axis for a spatial one), its poses at ``filmstrip_nodes``; each pose
labelled with its time just above its trunk. Poses bunched up (as after a landing) share one
label listing their times; labels that still overlap are moved up until none does (in display
space, after the constrained layout has placed the axes). Legs wear their colours and styles (``absgen.view.legs``)
and a legend below the panels names them. ``filmstrip(result, source, path)`` is the one-result
form used by ``absgen plot --filmstrip``.

matplotlib is the ``plot`` extra; it is imported only inside the functions.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from absgen.view.legs import legend_columns
from absgen.view.stick import StickMotion, _new_figure, atomic_path, stick_motion

FILMSTRIP_POSES = 6
"""Poses a filmstrip shows by default."""
LABEL_GAP = 1.5
"""Points between two time labels moved apart."""


def filmstrip_nodes(n_nodes: int, poses: int = FILMSTRIP_POSES) -> list[int]:
    """``poses`` node indices spread evenly from the first to the last node (fewer for a short
    motion, never a node twice)."""
    return sorted({int(np.rint(k)) for k in np.linspace(0, n_nodes - 1, min(poses, n_nodes))})


def pose_alpha(j: int, count: int) -> float:
    """Opacity of pose ``j`` of ``count``: 0.15 for the first, 1 for the last."""
    return 0.15 + 0.85 * (j / max(count - 1, 1))


def filmstrip_figure(motions: Sequence[StickMotion], poses: int = FILMSTRIP_POSES) -> Any:
    """A static Figure: per motion (side by side) its poses at ``filmstrip_nodes`` overlaid in one
    axis, the earliest faintest, each labelled with its time (3D axes for a spatial motion), and
    a legend of the legs below when the robot has several."""
    from absgen.view.plot3d import draw_poses

    fig = _new_figure(max(5.0, 5.0 * len(motions)), 4.8)
    panels = []
    for i, m in enumerate(motions):
        nodes = filmstrip_nodes(len(m.t), poses)
        if m.dimension == 3:
            ax = fig.add_subplot(1, len(motions), i + 1, projection="3d")
            draw_poses(ax, m, nodes)
        else:
            ax = fig.add_subplot(1, len(motions), i + 1)
            _draw_planar_poses(ax, m, nodes)
        panels.append((ax, m, nodes))
    handles = next((h for h in (m.legend_handles() for m in motions) if h), [])
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=legend_columns(handles), fontsize=8,
                   frameon=False)
    label_times(fig, panels)
    return fig


def _draw_planar_poses(ax: Any, motion: StickMotion, nodes: Sequence[int]) -> None:
    """The planar filmstrip panel: poses overlaid with fading, the ground."""
    for j, k in enumerate(nodes):
        alpha = pose_alpha(j, len(nodes))
        for b, (start, end) in enumerate(motion.segments[k]):
            style = motion.body_style(b)
            ax.plot([start[0], end[0]], [start[1], end[1]], style.dash, color=style.colour, alpha=alpha,
                    lw=5 if b == motion.trunk else 2.5, solid_capstyle="round", gid=f"pose {j}")
    if motion.ground is not None:
        ax.axhline(motion.ground, color="0.35", lw=1.5, zorder=1)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(motion.title, fontsize=10)


def top_point(motion: StickMotion, k: int) -> np.ndarray:
    """Where pose ``k``'s time label goes: over the middle of its trunk, at the trunk's higher
    end's height (a fixed base: its highest body point)."""
    if motion.trunk is None:
        points = motion.segments[k].reshape(-1, motion.dimension)
        return points[int(np.argmax(points[:, -1]))]
    ends = motion.segments[k, motion.trunk]
    middle = ends.mean(axis=0)
    middle[-1] = ends[:, -1].max()
    return middle


def label_times(fig: Any, panels: Sequence[tuple[Any, StickMotion, Sequence[int]]]) -> list[Any]:
    """Each pose's time (``0.25 s``) just above its trunk (``top_point``), in the pose's fading.
    Poses in one place (bunched up, as after a landing) share one label listing their times in
    order (``0.42, 0.63, 0.84 s``, at the first one's place: ``merge_labels``); labels that
    still overlap are moved up (``spread_labels``). Returns the labels left."""
    fig.draw_without_rendering()  # places the axes and sets each 3D axis's projection
    groups = []
    for ax, m, nodes in panels:
        group = []
        for j, k in enumerate(nodes):
            xy = _projected(ax, top_point(m, k))
            label = ax.annotate(f"{m.t[k]:.2f} s", xy, xytext=(0, 3), textcoords="offset points",
                                ha="center", va="bottom", fontsize=7, color="0.2",
                                alpha=max(pose_alpha(j, len(nodes)), 0.55), annotation_clip=False)
            label.times = [f"{m.t[k]:.2f}"]
            group.append(label)
        groups.append(group)
    fig.draw_without_rendering()
    groups = [merge_labels(group, fig.canvas.get_renderer()) for group in groups]
    for _ in range(2):  # the labels can move the layout, which can bring them together again
        fig.draw_without_rendering()
        renderer = fig.canvas.get_renderer()
        for group in groups:
            spread_labels(group, renderer, fig.dpi)
    return [label for group in groups for label in group]


def merge_labels(labels: Sequence[Any], renderer: Any) -> list[Any]:
    """Fold each time label (in time order) whose pose stands where an earlier label's does
    (anchors closer than two label heights on the canvas) into that label: one label
    ``t1, t2, … s`` per bunch of poses, as opaque as its latest pose; returns those left."""
    kept: list[Any] = []
    for label in labels:
        label.update_positions(renderer)
        box = label.get_window_extent(renderer)
        here = label.axes.transData.transform(label.xy)
        home = next((k for k in kept if np.hypot(*(k.axes.transData.transform(k.xy) - here)) < 2 * box.height),
                    None)
        if home is None:
            kept.append(label)
            continue
        home.times += label.times
        home.set_text(", ".join(home.times) + " s")
        home.set_alpha(label.get_alpha())
        label.remove()
    return kept


def _projected(ax: Any, point: np.ndarray) -> tuple[float, float]:
    """A 2D axis's data point, or a 3D point projected into its axis's 2D data coordinates
    (valid once the axis has been drawn: the projection ``ax.M`` is set then)."""
    if len(point) == 2:
        return float(point[0]), float(point[1])
    from mpl_toolkits.mplot3d import proj3d

    x, y, _ = proj3d.proj_transform(*point, ax.M)
    return float(x), float(y)


def spread_labels(labels: Sequence[Any], renderer: Any, dpi: float) -> None:
    """Move each annotation (in order) up, by its offset, until its box overlaps no earlier one
    (boxes padded by ``LABEL_GAP`` points)."""
    gap = LABEL_GAP * dpi / 72.0
    placed: list[Any] = []
    for label in labels:
        for _ in range(4 * len(labels) + 4):
            label.update_positions(renderer)  # the extent follows a changed offset only then
            box = label.get_window_extent(renderer)
            hit = next((p for p in placed if box.overlaps(p)), None)
            if hit is None:
                break
            dx, dy = label.xyann
            label.xyann = (dx, dy + (hit.y1 - box.y0 + 0.5) * 72.0 / dpi)
        placed.append(label.get_window_extent(renderer).expanded(1.0, 1.0).padded(gap))


def filmstrip(result: Any, source: Any, path: str | Path | None = None,
              poses: int = FILMSTRIP_POSES) -> Any:
    """The filmstrip Figure of ``result`` (``source`` as for ``animate_result``); written as PNG
    when ``path`` is given."""
    fig = filmstrip_figure([stick_motion(result, source)], poses)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=100, format="png")
    return fig
