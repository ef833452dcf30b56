"""What the two solvers actually do: one solve per formulation, plotted and animated.

Both formulations are solved once from the solver's deterministic straight-line guess (joint
angles interpolated from the initial to the final state), so the picture is reproducible and
not one random start among many. Joint angles are shown in joint space for both (absolute
coordinates are mapped back through ``layout["joint_to_q"]``), so the curves are comparable.
The stick figure is drawn from ``Solver.kinematics`` (the compiled body-point function) and
written as an animated GIF with matplotlib's ``PillowWriter`` (Pillow ships with matplotlib).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from absgen.runtime import load


@dataclass(frozen=True)
class Motion:
    """One solve as trajectories. Sizes: N nodes, nj joints, nu actuators, np body points.

    t (N,) s; joint_angles (N × nj) rad; torques (N × nu) N·m; points (N × np × 2) world (x, z)
    of every body's origin and tip.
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

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: scalars, names and the plotted trajectories (not the body points)."""
        return {
            "formulation": self.formulation, "status": self.status_name, "success": self.success,
            "iterations": self.iterations, "objective": self.objective,
            "solve_time": self.solve_time, "t": self.t.tolist(),
            "joint_angles": self.joint_angles.tolist(), "torques": self.torques.tolist(),
            "joint_names": list(self.joint_names), "actuator_names": list(self.actuator_names),
        }


def solve_motion(folder: Path, options: Mapping[str, Any]) -> Motion:
    """Solve the compiled problem in ``folder`` once from the straight-line guess."""
    solver = load(folder)
    res = solver.solve(options=dict(options))
    lay = solver.layout
    to_q = np.array(lay["joint_to_q"], dtype=float).reshape(lay["nq"], -1)
    u_block = next(b for b in lay["node"] if b["name"] == "u")
    return Motion(
        formulation=solver.formulation, status_name=res.status_name, success=bool(res.success),
        iterations=int(res.iterations), objective=float(res.objective),
        solve_time=float(res.solve_time), t=res.t,
        joint_angles=np.linalg.solve(to_q, res["q"].T).T, torques=np.array(res["u"]),
        points=solver.kinematics(res["q"]), joint_names=_joint_space_names(lay),
        actuator_names=tuple(u_block["names"]),
    )


def _joint_space_names(layout: dict[str, Any]) -> tuple[str, ...]:
    """Names of the joint-space coordinates: the joints when each owns one, else q1 … qn."""
    if len(layout["joints"]) == layout["nq"]:
        return tuple(layout["joints"])
    return tuple(f"q{i + 1}" for i in range(layout["nq"]))


LINE_STYLES = {"absolute": "-", "relative": "--"}
"""One line style per formulation in every motion plot."""


def plot_trajectories(motions: Mapping[str, Motion], path: Path, dpi: int = 100) -> Path:
    """Joint angles (top) and torques (bottom) against time, both formulations on one axis."""
    from absgen.analysis.figures import new_figure, save

    fig = new_figure(7.0, 5.5)
    top, bottom = fig.subplots(2, 1, sharex=True)
    for form, m in motions.items():
        for j, name in enumerate(m.joint_names):
            top.plot(m.t, m.joint_angles[:, j], LINE_STYLES.get(form, "-"), color=f"C{j}",
                     label=f"{name} ({form})")
        for j, name in enumerate(m.actuator_names):
            bottom.plot(m.t, m.torques[:, j], LINE_STYLES.get(form, "-"), color=f"C{j}",
                        label=f"{name} ({form})")
    top.set_ylabel("joint angle [rad]")
    bottom.set_ylabel("torque [N·m]")
    bottom.set_xlabel("time [s]")
    top.legend(fontsize=7, ncol=2, loc="best")
    top.set_title("one solve per formulation from the straight-line guess "
                  "(solid: absolute, dashed: relative)", fontsize=9)
    return save(fig, path, dpi)


def write_animation(motions: Mapping[str, Motion], path: Path, fps: int = 20,
                    dpi: int = 60) -> Path:
    """An animated GIF of the stick figure, one panel per formulation, one frame per node.

    Frames go straight to a ``PillowWriter`` (one draw each, fixed layout), which is several
    times faster than ``FuncAnimation.save`` with a constrained layout.
    """
    from matplotlib.animation import PillowWriter

    from absgen.analysis.figures import new_figure

    fig = new_figure(3.2 * len(motions), 3.4, layout=None)
    axes = np.atleast_1d(fig.subplots(1, len(motions)))
    fig.subplots_adjust(left=0.08, right=0.97, bottom=0.08, top=0.9, wspace=0.25)
    lines = [_stick_axes(ax, form, m) for ax, (form, m) in zip(axes, motions.items())]
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi):
        for k in range(max(len(m.t) for m in motions.values())):
            for line, m in zip(lines, motions.values()):
                pts = m.points[min(k, len(m.t) - 1)]
                line.set_data(pts[:, 0], pts[:, 1])
            writer.grab_frame()
    return path


def _stick_axes(ax: Any, formulation: str, motion: Motion) -> Any:
    """Set up one panel (equal axes around the whole motion); return its stick-figure line."""
    pts = motion.points.reshape(-1, 2)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.1 * float(max(hi - lo)) or 0.5
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_title(f"{formulation} ({motion.status_name})", fontsize=8)
    ax.axhline(0.0, color="0.85", lw=0.8)
    (line,) = ax.plot([], [], "o-", color="C0" if formulation == "absolute" else "C1", lw=2, ms=3)
    return line
