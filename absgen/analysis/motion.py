"""What the two solvers actually do: one solve per formulation, plotted and animated.

Both formulations are solved once from the solver's deterministic straight-line guess (joint
angles interpolated from the initial to the final state), so the picture is reproducible and
not one random start among many. Joint angles are shown in joint space for both (absolute
coordinates are mapped back through the solver's compiled ``joints_of_q``), so the curves are comparable.
The stick figure is drawn by ``absgen.view.plot`` (the same animation as ``absgen plot``): body
points from the model (a floating trunk through its centre of mass) or, without the model,
from ``Solver.kinematics``; written as an animated GIF with matplotlib's ``PillowWriter``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from absgen.analysis.audits import AuditSummary
from absgen.view.plot import joint_space_names, stick_motion
from absgen.runtime import load


@dataclass(frozen=True)
class Motion:
    """One solve as trajectories. Sizes: N nodes, nj joints, nu actuators, np body points.

    t (N,) s; joint_angles (N × nj) rad; torques (N × nu) N·m; points (N × np × d) world (x, z)
    — (x, y, z) for a spatial model — of every body's origin and tip (np = 2·nbodies); trunk:
    the floating base's body index; ground: the ground height (None without contacts);
    contacts (N × ncontact × d) m and forces (N × ncontact × d) N, weight m·g₀ N: the feet and
    their forces, when the body points came from the model.
    """

    formulation: str
    status_name: str
    success: bool
    iterations: int
    objective: float
    solve_time: float
    t: np.ndarray
    joint_angles: np.ndarray
    torques: np.ndarray
    points: np.ndarray
    joint_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    trunk: int | None = None
    ground: float | None = None
    name: str = ""
    contacts: np.ndarray | None = None
    forces: np.ndarray | None = None
    weight: float | None = None
    audit: AuditSummary | None = None
    """The physics audit of this solve (None when not audited)."""
    styles: tuple[Any, ...] | None = None
    """Per body its colour, line style and leg (``absgen.view.legs``; None: the formulation's
    colour for every body)."""

    @property
    def dimension(self) -> int:
        """2 (planar: x, z) or 3 (spatial: x, y, z)."""
        return int(self.points.shape[-1])

    @property
    def base_coordinates(self) -> int:
        """How many leading joint coordinates are the floating base's translations (0 without)."""
        return 0 if self.trunk is None else self.dimension

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: scalars, names and the plotted trajectories (not the body points)."""
        return {
            "formulation": self.formulation, "status": self.status_name, "success": self.success,
            "iterations": self.iterations, "objective": self.objective,
            "solve_time": self.solve_time, "t": self.t.tolist(),
            "joint_angles": self.joint_angles.tolist(), "torques": self.torques.tolist(),
            "joint_names": list(self.joint_names), "actuator_names": list(self.actuator_names),
            "audit": None if self.audit is None else self.audit.as_dict(),
        }


def solve_motion(folder: Path, options: Mapping[str, Any], model: Any = None, audit: bool = True,
                 progress: Any = None) -> Motion:
    """Solve the compiled problem in ``folder`` once from the straight-line guess (and audit it
    unless ``audit`` is False); body points from ``model`` when given, else the solver's; points,
    trunk and ground as ``absgen plot`` animates them (``absgen.view.plot.stick_motion``).
    ``progress`` is the solve's progress callback (``Solver.solve(progress=...)``)."""
    solver = load(folder)
    res = solver.solve(options=dict(options), progress=progress)
    lay = solver.layout
    u_block = next(b for b in lay["node"] if b["name"] == "u")
    stick = stick_motion(res, model if model is not None else solver)
    return Motion(
        formulation=solver.formulation, status_name=res.status_name, success=bool(res.success),
        iterations=int(res.iterations), objective=float(res.objective),
        solve_time=float(res.solve_time), t=res.t,
        joint_angles=res.joint_angles, torques=np.array(res["u"]),
        points=stick.segments.reshape(len(res.t), -1, stick.dimension),
        joint_names=joint_space_names(lay), actuator_names=actuator_names(u_block),
        trunk=stick.trunk, ground=stick.ground, name=solver.name, contacts=stick.contacts,
        forces=stick.forces, weight=stick.weight,
        audit=AuditSummary.of(res.audit()) if audit else None,
        styles=stick.styles if any(s.group for s in stick.styles or ()) else None,
    )


def actuator_names(block: Mapping[str, Any]) -> tuple[str, ...]:
    """The u block's entry names, or u1 … when the layout does not name every entry."""
    names = list(block.get("names") or ())
    return tuple(names) if len(names) == block["size"] else tuple(f"u{j + 1}" for j in range(block["size"]))


LINE_STYLES = {"absolute": "-", "relative": "--"}
"""One line style per formulation in every motion plot."""


def plot_trajectories(motions: Mapping[str, Motion], path: Path, dpi: int = 100) -> Path:
    """Joint angles, the floating base's position (if any: x, z in the plane, x, y, z in space)
    and torques against time, both formulations on one axis each (solid: absolute, dashed:
    relative), one colour per coordinate."""
    from absgen.analysis.canvas import new_figure, save

    floating = any(m.trunk is not None for m in motions.values())
    fig = new_figure(8.0, 7.5 if floating else 5.5)
    axes = fig.subplots(3 if floating else 2, 1, sharex=True)
    top, bottom = axes[0], axes[-1]
    for form, m in motions.items():
        style = LINE_STYLES.get(form, "-")
        n_base = m.base_coordinates
        colour = {name: f"C{j % 10}" for j, name in enumerate(m.joint_names[n_base:])}
        for j, name in enumerate(m.joint_names):
            ax, c = (axes[1], "0.2") if j < n_base else (top, colour[name])
            ax.plot(m.t, m.joint_angles[:, j], style, color=c, label=f"{name} ({form})")
        for j, name in enumerate(m.actuator_names):
            bottom.plot(m.t, m.torques[:, j], style, color=colour.get(name, f"C{j}"),
                        label=f"{name} ({form})")
    top.set_ylabel("joint angle [rad]")
    if floating:
        axes[1].set_ylabel("base position [m]")
    bottom.set_ylabel("joint torque [N·m]")
    bottom.set_xlabel("time [s]")
    for ax in axes:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    top.set_title("one solve per formulation from the straight-line guess "
                  "(solid: absolute, dashed: relative)", fontsize=9)
    return save(fig, path, dpi)


def write_animation(motions: Mapping[str, Motion], path: Path, fps: int | None = None) -> Path:
    """An animated GIF of the stick figure, one panel per formulation, one frame per node
    (``absgen.view.plot.write_gif``: ground, time stamp, ≈ 800 pixels wide; 3D axes for a spatial
    model)."""
    from absgen.view.plot import write_gif

    return write_gif(stick_panels(motions), path, fps)


def stick_panels(motions: Mapping[str, Motion]) -> list[Any]:
    """One ``absgen.view.plot.StickMotion`` per formulation (absolute blue, relative orange; a
    robot with several legs in its leg colours, ``absgen.view.legs``)."""
    from absgen.view.plot import StickMotion

    return [StickMotion(t=m.t, segments=m.points.reshape(len(m.t), -1, 2, m.dimension), trunk=m.trunk,
                        ground=m.ground, title=f"{form} ({m.status_name})",
                        colour="C0" if form == "absolute" else "C1", contacts=m.contacts,
                        forces=m.forces, weight=m.weight, styles=m.styles)
            for form, m in motions.items()]


def write_filmstrip(motions: Mapping[str, Motion], path: Path, dpi: int = 100) -> Path:
    """The static filmstrip of both solutions side by side (``absgen.view.plot.filmstrip_figure``:
    poses overlaid, the earliest faintest)."""
    from absgen.analysis.canvas import save
    from absgen.view.plot import filmstrip_figure

    return save(filmstrip_figure(stick_panels(motions)), path, dpi)
