"""The stick figure of a motion: body points and an animated GIF.

``animate_result(result, source, path)`` writes a GIF (matplotlib's PillowWriter; Pillow comes
with matplotlib) of about 800 × 450 pixels with the ground, a time stamp and every body as a
segment from its origin (parent joint) to its tip (``Body.tip``). ``source`` gives the body points:

- a loaded ``Solver`` of the same problem (its compiled ``kinematics``), or
- a ``Model`` (points computed here from the model, and a floating base's trunk without a
  ``tip_point`` drawn as the rod through its centre of mass, i.e. where its mass is: a trunk
  whose legs hang from its origin, like examples/monoped2d.yaml's, has its mass above the hip,
  not along −z), or
- an array (N × 2·nbodies × d) of world points, origin and tip per body: (x, z) for a planar
  model, (x, y, z) for a spatial one.

A planar motion is drawn in a 2D axis (x, z) that follows a travelling robot; a spatial one in
an mplot3d axis (``absgen.view.plot3d``) with the ground plane and, with a Model source, the contact
points and their force arrows. The still "filmstrip" of several poses is
``absgen.view.filmstrip``. A legged robot's legs are drawn in their colours and styles
(``absgen.view.legs``: left warm, right cool, front solid, hind dashed), with a legend below the
panels. The GIF is laid out by matplotlib's constrained layout once, then frozen so frames do
not jitter. Whether a result is spatial is read from its layout (``layout_dimension``).

matplotlib is the ``plot`` extra; it is imported only inside the functions.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from absgen.view.legs import BodyStyle, legend_columns, legend_handles, motion_styles

GIF_SIZE = (8.0, 4.5)
"""Inches of the GIF at ``GIF_DPI``: 800 × 450 pixels."""
GIF_DPI = 100

PLANAR_BASIS = {"directions": [[1.0], [-1.0]], "labels": ["+x", "-x"], "blocks": ["f_pos", "f_neg"]}
"""The friction basis of a layout written before layout.json carried ``friction_basis``."""



@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A hidden temporary file beside ``path`` (same folder, same suffix, so matplotlib and PIL
    pick the format) to write in the block; it replaces ``path`` when the block ends and is
    removed when it raises, so a figure on disk is always whole (never half a PNG or GIF)."""
    target = Path(path)
    tmp = target.with_name(f".{target.stem}.{os.getpid()}.partial{target.suffix}")
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def _new_figure(width: float, height: float, layout: str | None = "constrained") -> Any:
    """A Figure on its own Agg canvas, independent of any pyplot backend."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout=layout)
    FigureCanvasAgg(fig)
    return fig


# --------------------------------------------------------------------------------------------
# Body points


def layout_dimension(layout: dict[str, Any]) -> int:
    """2 (planar) or 3 (spatial) for a layout: its ``dimension`` key, else read from its
    contents (a friction basis in the x–y plane, or a coordinate named like a spatial one:
    ``<base>.y`` or an Euler angle ``.yaw`` / ``.roll``); 2 when nothing says spatial."""
    if layout.get("dimension") in (2, 3):
        return int(layout["dimension"])
    basis = layout.get("friction_basis") or {}
    if basis.get("directions") and len(basis["directions"][0]) == 2:
        return 3
    names = [*layout.get("coordinates", ()), *layout.get("joint_coordinates", ())]
    return 3 if any(n.endswith((".yaw", ".roll", ".y")) for n in names) else 2


def _rows(dimension: int) -> list[int]:
    """The world rows drawn: x, z in the plane, x, y, z in space."""
    return [0, 1, 2] if dimension == 3 else [0, 2]


def model_points(model: Any, formulation: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(points, centres): world (x, z) — (x, y, z) for a spatial model — of every body's origin
    and tip (N × 2·nb × d) and of every body's centre of mass (N × nb × d), from the model's
    own kinematics."""
    points, centres, _ = model_kinematics(model, formulation, q)
    return points, centres


def model_kinematics(model: Any, formulation: str, q: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``model_points`` and the world contact points (N × ncontact × d), from the model."""
    import casadi as ca

    from absgen.physics.coordinates import build_coordinates

    coords = build_coordinates(model, formulation)
    rows = _rows(model.dimension)
    pts, coms = [], []
    for body in model.bodies:
        frame = coords.frames[body.name]
        pts += [frame.origin[rows], frame.point(body.tip)[rows]]
        coms.append(frame.point(body.com)[rows])
    feet = [coords.frames[c.body].point(c.point)[rows] for c in model.contacts]
    fn = ca.Function("points", [coords.q], [ca.horzcat(*pts), ca.horzcat(*coms),
                                            ca.horzcat(*feet) if feet else ca.DM(len(rows), 0)])
    q = np.atleast_2d(q)
    values = [[np.array(v).T.reshape(-1, len(rows)) for v in fn(row)] for row in q]
    return tuple(np.array([v[i] for v in values]) for i in range(3))  # type: ignore[return-value]


def _source_dimension(source: Any, result: Any) -> int:
    """The dimension the body points of ``source`` have (a Model's, a solver's layout's, an
    array's last axis)."""
    if hasattr(source, "kinematics"):
        return layout_dimension(source.layout)
    if hasattr(source, "bodies"):
        return int(source.dimension)
    shape = np.shape(source)
    return int(shape[-1]) if shape and shape[-1] in (2, 3) else layout_dimension(result.layout)


def body_segments(result: Any, source: Any) -> np.ndarray:
    """Per node, one (start, end) world segment per body: (N × nb × 2 × d), d = 2 (x, z) for a
    planar model, 3 (x, y, z) for a spatial one.

    See the module docstring for ``source``. With a Model, a floating base's trunk without a
    ``tip_point`` is the rod from its origin through its centre of mass to twice that distance.
    """
    q = result["q"]
    nb = len(result.layout["bodies"])
    d = _source_dimension(source, result)
    if hasattr(source, "kinematics"):
        if source.layout.get("formulation") != result.layout.get("formulation") or \
                source.layout["nq"] != result.layout["nq"]:
            raise ValueError(f"the solver ({source.layout.get('name')}, {source.layout.get('formulation')}) "
                             f"is not the one of this result ({result.layout.get('name')}, "
                             f"{result.layout.get('formulation')})")
        points = source.kinematics(q)
    elif hasattr(source, "bodies"):
        points, coms = model_points(source, result.layout["formulation"], q)
        if result.layout.get("floating_base") and source.bodies[0].tip_point is None:
            points = points.copy()
            points[:, 1] = 2 * coms[:, 0] - points[:, 0]
    else:
        points = np.asarray(source, dtype=float)
    axes = "x, y, z" if d == 3 else "x, z"
    if points.shape != (q.shape[0], 2 * nb, d):
        raise ValueError(f"body points: expected shape {(q.shape[0], 2 * nb, d)} (nodes × "
                         f"origin and tip of {nb} bodies × {axes}), got {points.shape}")
    return points.reshape(q.shape[0], nb, 2, d)


def contact_force_vectors(result: Any, dimension: int) -> np.ndarray | None:
    """World contact forces per node and contact (N × nc × d), N: the normal m·g₀ f_n along +z
    and the tangential m·g₀ Σ_k f_k d_k of the layout's friction basis; None without contacts."""
    lay = result.layout
    if not lay.get("contacts"):
        return None
    basis = lay.get("friction_basis") or PLANAR_BASIS
    directions = np.asarray(basis["directions"], dtype=float)             # K × dt
    forces = np.stack([result[b] for b in basis["blocks"]], axis=-1)      # N × nc × K
    scale = float(lay["force_scale"])
    tangent = scale * forces @ directions                                 # N × nc × dt
    normal = scale * result["f_n"][..., None]                            # N × nc × 1
    out = np.zeros((*normal.shape[:2], dimension))
    out[..., : dimension - 1] = tangent[..., : dimension - 1]
    out[..., -1:] = normal
    return out


# --------------------------------------------------------------------------------------------
# Animation


@dataclass(frozen=True)
class StickMotion:
    """What one animation panel shows: t (N,) s, segments (N × nb × 2 × d) m (d = 2: x, z;
    d = 3: x, y, z), the index of the trunk (drawn thick, None for a fixed base), the ground
    height (None: no contacts, no ground drawn) and a title. Spatial panels also draw contacts
    (N × nc × 3, m) and their world forces (N × nc × 3, N) when given, scaled by the body weight
    m·g₀ (N)."""

    t: np.ndarray
    segments: np.ndarray
    trunk: int | None
    ground: float | None
    title: str
    colour: str = "C0"
    contacts: np.ndarray | None = None
    forces: np.ndarray | None = None
    weight: float | None = None
    styles: tuple[BodyStyle, ...] | None = None
    """Per body its colour, line style and leg (``absgen.view.legs``); None: every body in
    ``colour``."""

    @property
    def dimension(self) -> int:
        """2 for a planar motion (x, z), 3 for a spatial one (x, y, z)."""
        return int(self.segments.shape[-1])

    def body_style(self, b: int) -> BodyStyle:
        """How body ``b`` is drawn."""
        return self.styles[b] if self.styles is not None else BodyStyle(self.colour)

    def legend_handles(self) -> list[Any]:
        """The legend's lines, one per leg and the trunk (none for a robot in one colour)."""
        return legend_handles(self.styles) if self.styles is not None else []


def stick_motion(result: Any, source: Any, colour: str = "C0") -> StickMotion:
    """The animation panel of ``result`` with body points from ``source``; contact points (and
    forces, when the result has them) come with a Model source, which knows where they are. The
    legs of a legged robot are told apart by colour and style (``absgen.view.legs``)."""
    lay = result.layout
    ground = None
    if lay.get("contacts"):
        has_height = any(p["name"] == "ground_height" for p in lay["params"])
        ground = float(result.param("ground_height")[0]) if has_height else 0.0
    segments = body_segments(result, source)
    d = segments.shape[-1]
    contacts = forces = weight = None
    if lay.get("contacts") and hasattr(source, "bodies") and not hasattr(source, "kinematics"):
        contacts = model_kinematics(source, lay["formulation"], result["q"])[2]
        forces = contact_force_vectors(result, d)
        weight = float(lay["force_scale"])
    trunk = 0 if lay.get("floating_base") else None
    return StickMotion(t=np.asarray(result.t), segments=segments, trunk=trunk, ground=ground,
                       title=f"{lay.get('name', '?')} ({lay.get('formulation', '?')}): "
                             f"{result.status_name}", colour=colour,
                       contacts=contacts, forces=forces, weight=weight,
                       styles=motion_styles(result, segments, trunk, colour))


def animate_result(result: Any, solver_or_points: Any, path: str | Path,
                   fps: int | None = None) -> Path:
    """Write the stick-figure GIF of ``result`` to ``path`` (one frame per node, real time)."""
    return write_gif([stick_motion(result, solver_or_points)], Path(path), fps)


def real_time_fps(t: np.ndarray) -> int:
    """Frames per second that play one frame per node in about the motion's real duration."""
    duration = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    return int(np.clip(round((len(t) - 1) / duration), 5, 50)) if duration > 0 else 10


def panels_for(fig: Any, motions: Sequence[StickMotion]) -> list[Any]:
    """One animated panel per motion side by side: a 2D axis (``_Panel``) for a planar motion,
    an mplot3d axis (``absgen.view.plot3d.Panel3D``) for a spatial one."""
    from absgen.view.plot3d import Panel3D

    panels: list[Any] = []
    for i, m in enumerate(motions):
        if m.dimension == 3:
            panels.append(Panel3D(fig.add_subplot(1, len(motions), i + 1, projection="3d"), m))
        else:
            panels.append(_Panel(fig.add_subplot(1, len(motions), i + 1), m))
    return panels


def write_gif(motions: Sequence[StickMotion], path: Path, fps: int | None = None) -> Path:
    """An animated GIF, one panel per motion side by side (≈ 800 × 450 pixels in all)."""
    from matplotlib.animation import PillowWriter

    width, height = GIF_SIZE
    fig = _new_figure(width, height)
    panels = panels_for(fig, motions)
    handles = next((h for h in (m.legend_handles() for m in motions) if h), [])
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=legend_columns(handles), fontsize=7,
                   frameon=False)
    for panel in panels:
        panel.draw(len(panel.m.t) - 1)  # the widest time stamp, for the layout
    fig.draw_without_rendering()
    fig.set_layout_engine("none")  # the constrained layout, frozen: frames must not jitter
    for panel in panels:
        if isinstance(panel, _Panel):
            panel.fit()
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = PillowWriter(fps=fps or real_time_fps(motions[0].t))
    with atomic_path(path) as tmp, writer.saving(fig, str(tmp), GIF_DPI):
        for k in range(max(len(m.t) for m in motions)):
            for panel in panels:
                panel.draw(k)
            writer.grab_frame()
    return path


class _Panel:
    """One animated axis: ground, segments, time stamp; the view follows a travelling robot."""

    def __init__(self, ax: Any, motion: StickMotion) -> None:
        self.ax, self.m = ax, motion
        pts = motion.segments.reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        if motion.ground is not None:
            lo[1], hi[1] = min(lo[1], motion.ground), max(hi[1], motion.ground)
        pad = 0.15 * float(hi[1] - lo[1]) + 0.1
        self.lo, self.hi, self.pad = lo, hi, pad
        self.z_range = (lo[1] - pad, hi[1] + pad)
        self.fit()
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        ax.set_title(motion.title, fontsize=10)
        if motion.ground is not None:
            ax.axhline(motion.ground, color="0.35", lw=1.5, zorder=1)
            marks = np.arange(np.floor(lo[0]) - 2 * self.half, hi[0] + 2 * self.half, 0.25)
            ax.vlines(marks, motion.ground - 0.04 * (self.z_range[1] - self.z_range[0]),
                      motion.ground, color="0.6", lw=0.8)
        else:  # a fixed base: mark the pivot
            pivot = motion.segments[0, 0, 0]
            ax.plot([pivot[0]], [pivot[1]], "^", color="0.3", ms=10, zorder=2)
        self.lines = [ax.plot([], [], motion.body_style(b).dash, solid_capstyle="round",
                              color=motion.body_style(b).colour, lw=6 if b == motion.trunk else 3,
                              zorder=3)[0]
                      for b in range(motion.segments.shape[1])]
        self.joints = ax.plot([], [], "o", color="0.15", ms=4, zorder=4)[0]
        self.stamp = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top", fontsize=10,
                             family="monospace")

    def fit(self) -> None:
        """The x range from the axis's shape (call again once the layout has placed it): the
        whole motion when it fits at equal scales, else a window that follows the trunk."""
        lo, hi, pad, ax = self.lo, self.hi, self.pad, self.ax
        box = ax.get_position()
        fig_w, fig_h = ax.figure.get_size_inches()
        aspect = (box.width * fig_w) / (box.height * fig_h)
        self.half = max(0.5 * aspect * (self.z_range[1] - self.z_range[0]), 0.5 * (hi[0] - lo[0]) + pad
                        if hi[0] - lo[0] < 3.0 * (hi[1] - lo[1]) else 0.0)
        self.follow = (hi[0] - lo[0]) + 2 * pad > 2 * self.half
        ax.set_xlim(0.5 * (lo[0] + hi[0]) - self.half, 0.5 * (lo[0] + hi[0]) + self.half)
        ax.set_ylim(*self.z_range)

    def draw(self, k: int) -> None:
        k = min(k, len(self.m.t) - 1)
        seg = self.m.segments[k]
        for line, (start, end) in zip(self.lines, seg):
            line.set_data([start[0], end[0]], [start[1], end[1]])
        ends = seg.reshape(-1, 2)
        self.joints.set_data(ends[:, 0], ends[:, 1])
        self.stamp.set_text(f"t = {self.m.t[k]:5.2f} s")
        if self.follow:
            centre = float(seg[self.m.trunk or 0, 0, 0])
            self.ax.set_xlim(centre - self.half, centre + self.half)
