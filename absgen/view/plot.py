"""Pictures of one solve: trajectories against time (here) and the stick figure (``absgen.view.stick``
and ``absgen.view.filmstrip``, re-exported: ``animate_result``, ``stick_motion``, ``write_gif``,
``filmstrip``, ``body_segments``).

``plot_result(result, path=None)`` draws, against the real node times ``Result.t`` (time-scaled
steps included): joint angles [rad] (through the result's solver; a loaded absolute result
without one shows its world angles, labelled so); the floating base's position [m] on its own
axis (x, z in the plane; x, y, z in space) and a spatial base's yaw, roll and pitch on another;
joint torques [N·m] with a legend by actuated coordinate, each in the colour and line style of
its coordinate (one colour per joint, one style per axis: hip.roll solid, hip.pitch dashed; an
unactuated joint has no torque line); constraint torques [N·m] when the result has them (node
block ``Tc``), each named by what it holds, ``knee: about x`` (the layout's
``constraint_meanings``; a layout without them keeps the row names ``<joint>.<k>``); and, for
legged models, the normal and tangential contact force of every contact [N] (the tangential
magnitude in space) beside the body weight m·g₀.

Laid out by matplotlib's constrained layout: the legends beside the panels (in several columns
beyond ``LEGEND_ROWS`` entries), plain y axes (no offset), and nothing clipped. A result loaded
without its solver shows its world angles, labelled ``world angle [rad]``, with a panel title
saying how to get joint angles.

matplotlib is the ``plot`` extra; it is imported only inside the functions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from absgen.view.filmstrip import filmstrip, filmstrip_figure, filmstrip_nodes  # noqa: F401
from absgen.view.stick import (  # noqa: F401
    GIF_DPI,
    GIF_SIZE,
    PLANAR_BASIS,
    StickMotion,
    _new_figure,
    _Panel,
    animate_result,
    atomic_path,
    body_segments,
    contact_force_vectors,
    layout_dimension,
    model_kinematics,
    model_points,
    real_time_fps,
    stick_motion,
    write_gif,
)

FIGSIZE_WIDTH = 8.0
"""Inches; figures are drawn at 100 dpi (800 pixels wide)."""


# --------------------------------------------------------------------------------------------
# What is plotted, from the result alone


def joint_space_names(layout: dict[str, Any]) -> tuple[str, ...]:
    """Names of ``Result.joint_angles``' columns: the joint-space coordinates.

    From the layout's ``joint_coordinates`` when it has them, the relative coordinates for the
    relative formulation; for the absolute formulation they are rebuilt from the joints: a planar
    floating base gives ``<base>.x, <base>.z, <base>.pitch`` and a revolute joint its own name; a
    spatial floating base ``<base>.x, y, z, yaw, roll, pitch`` and the rest the actuated
    coordinates' names (``u``), when those are all of them. Else ``q1 … q<nj>``.
    """
    nj = layout["nj"]
    given = layout.get("joint_coordinates")
    if given and len(given) == nj:
        return tuple(given)
    if layout.get("formulation") == "relative" and len(layout.get("coordinates", ())) == nj:
        return tuple(layout["coordinates"])
    joints = list(layout["joints"])
    axes = BASE_AXES[layout_dimension(layout)]
    base: list[str] = []
    if layout.get("floating_base") and joints:
        head = joints.pop(0)
        base = [f"{head}.{a}" for a in axes]
    if layout_dimension(layout) == 3:
        rest = [n for n in _names(layout, "u") if n is not None]
        names = (*base, *rest)
    else:
        names = (*base, *joints)
    return names if len(names) == nj else tuple(f"q{i + 1}" for i in range(nj))


BASE_AXES = {2: ("x", "z", "pitch"), 3: ("x", "y", "z", "yaw", "roll", "pitch")}
"""A floating base's coordinates, by dimension: translations first, then its angles."""


def _names(layout: dict[str, Any], block: str) -> list[str | None]:
    """The entry names of node block ``block`` (None for each entry when they are missing or
    do not match its size, e.g. a layout older than per-coordinate names)."""
    found = next((b for b in layout["node"] if b["name"] == block), None)
    if found is None:
        return []
    names = list(found.get("names") or ())
    return names if len(names) == found["size"] else [None] * found["size"]


@dataclass(frozen=True)
class Trajectories:
    """One solve as plotted. N nodes; t (N,) s; angles (N × na) rad; base (N × nt) m or None
    (nt = 2 translations in the plane, 3 in space); base_angles (N × 3) rad or None (a spatial
    floating base's yaw, roll, pitch; a planar base's pitch stays with the angles); torques
    (N × nu) N·m; constraint torques (N × nc) N·m or None; normal / tangential (N × ncontact) N;
    weight m·g₀ in N (contacts only)."""

    t: np.ndarray
    angle_names: tuple[str, ...]
    angles: np.ndarray
    base_names: tuple[str, ...]
    base: np.ndarray | None
    actuator_names: tuple[str, ...]
    torques: np.ndarray
    contact_names: tuple[str, ...]
    normal: np.ndarray | None
    tangential: np.ndarray | None
    weight: float | None
    angle_label: str = "joint angle [rad]"
    base_angle_names: tuple[str, ...] = ()
    base_angles: np.ndarray | None = None
    constraint_names: tuple[str, ...] = ()
    constraint_torques: np.ndarray | None = None


def trajectories(result: Any) -> Trajectories:
    """Split a Result into angles, base position (and a spatial base's angles), torques,
    constraint torques and contact forces (SI units)."""
    lay = result.layout
    if getattr(result, "solver", None) is not None or lay.get("joints_are_q"):
        names, joint, label = joint_space_names(lay), result.joint_angles, "joint angle [rad]"
    else:  # a loaded result without its solver has no joint-space map: its own coordinates
        names, joint, label = tuple(lay["coordinates"]), result["q"], WORLD_ANGLES
    spatial = layout_dimension(lay) == 3
    n_base = (3 if spatial else 2) if lay.get("floating_base") else 0
    n_turn = 3 if spatial and n_base else 0  # a spatial base's angles get their own panel
    u_names = tuple(n if n is not None else f"u{j + 1}" for j, n in enumerate(_names(lay, "u")))
    tc = _names(lay, "Tc")
    meanings = lay.get("constraint_meanings") or ()
    if len(meanings) == len(tc):  # what each one holds: "knee: about x"
        tc = list(meanings)
    contacts = tuple(lay.get("contacts") or ())
    normal = tangential = weight = None
    if contacts:
        weight = float(lay["force_scale"])
        normal = weight * result["f_n"]
        tangential = tangential_force(result)
    rest = slice(n_base + n_turn, None)
    return Trajectories(
        t=np.asarray(result.t), angle_names=names[rest], angles=joint[:, rest],
        base_names=names[:n_base], base=joint[:, :n_base] if n_base else None,
        actuator_names=u_names, torques=np.asarray(result["u"]),
        contact_names=contacts, normal=normal, tangential=tangential, weight=weight, angle_label=label,
        base_angle_names=names[n_base:n_base + n_turn],
        base_angles=joint[:, n_base:n_base + n_turn] if n_turn else None,
        constraint_names=tuple(n if n is not None else f"Tc{j + 1}" for j, n in enumerate(tc)),
        constraint_torques=np.asarray(result["Tc"]) if tc else None)


WORLD_ANGLES = "world angle [rad]"
"""The angle panel's label for a result loaded without its solver (its own coordinates)."""
WORLD_ANGLES_NOTE = "world angles of the bodies: give the solver (--solver DIR) for joint angles"
"""That panel's title: why they are not joint angles, and how to get those."""
LEGEND_ROWS = 9
"""Legend entries per column beside a panel; more go into further columns."""

LINE_STYLES = ("-", "--", ":", "-.")
"""Line style of a joint's first, second, … coordinate (or constraint torque)."""


def line_styles(names: Sequence[str], joints: Sequence[str]) -> dict[str, tuple[str, str]]:
    """name → (colour, line style): one colour per joint (a coordinate ``<joint>.<axis>``, a
    constraint torque ``<joint>: about <axis>`` or ``<joint>.<k>`` belongs to ``<joint>``; any
    other name is its own group), and the joint's coordinates told apart by style in order
    (solid, dashed, dotted, dash-dotted)."""
    groups: dict[str, list[str]] = {}
    for name in names:
        head = name.split(": ", 1)[0] if ": " in name else name.rsplit(".", 1)[0]
        groups.setdefault(head if head != name and head in joints else name, []).append(name)
    return {name: (f"C{g % 10}", LINE_STYLES[k % len(LINE_STYLES)])
            for g, members in enumerate(groups.values()) for k, name in enumerate(members)}


def tangential_force(result: Any) -> np.ndarray:
    """Tangential contact force per node and contact (N × nc), N: m·g₀ Σ_k f_k d_k from the
    layout's friction basis; its x component in the plane, its magnitude in space."""
    lay = result.layout
    basis = lay.get("friction_basis") or PLANAR_BASIS
    directions = np.asarray(basis["directions"], dtype=float)             # K × dt
    forces = np.stack([result[b] for b in basis["blocks"]], axis=-1)      # N × nc × K
    vector = float(lay["force_scale"]) * forces @ directions              # N × nc × dt
    return vector[..., 0] if directions.shape[1] == 1 else np.linalg.norm(vector, axis=-1)


def plot_result(result: Any, path: str | Path | None = None) -> Any:
    """The trajectories of ``result`` as a matplotlib Figure; written as PNG when ``path`` is given.

    Panels (top to bottom): joint angles, base position (floating base only; x, z in the plane,
    x, y, z in space), base angles (a spatial floating base's yaw, roll, pitch), torques,
    constraint torques (when the result has any: absolute spatial joints), contact forces
    (contacts only); time on the shared x-axis. A joint's coordinates share its colour and
    differ by line style (hip.roll solid, hip.pitch dashed); its torques and constraint torques
    wear the same colours.
    """
    tr = trajectories(result)
    joints = list(result.layout.get("joints", ()))
    style = line_styles([*tr.angle_names, *[n for n in tr.actuator_names if n not in tr.angle_names]], joints)
    panels = ["angles", *(["base"] if tr.base is not None else []),
              *(["base_angles"] if tr.base_angles is not None else []), "torques",
              *(["constraints"] if tr.constraint_torques is not None else []),
              *(["forces"] if tr.normal is not None else [])]
    fig = _new_figure(FIGSIZE_WIDTH, 1.0 + 2.1 * len(panels))
    axes = dict(zip(panels, np.atleast_1d(fig.subplots(len(panels), 1, sharex=True))))
    _lines(axes["angles"], tr.t, tr.angle_names, tr.angles, style)
    axes["angles"].set_ylabel(tr.angle_label)
    if tr.angle_label == WORLD_ANGLES:
        axes["angles"].set_title(WORLD_ANGLES_NOTE, fontsize=8, loc="left")
    if tr.base is not None:
        for j, (name, dash) in enumerate(zip(tr.base_names, LINE_STYLES)):
            axes["base"].plot(tr.t, tr.base[:, j], dash, color="0.2", label=name)
        axes["base"].set_ylabel("base position [m]")
    if tr.base_angles is not None:
        for j, (name, dash) in enumerate(zip(tr.base_angle_names, LINE_STYLES)):
            axes["base_angles"].plot(tr.t, tr.base_angles[:, j], dash, color="0.35", label=name)
        axes["base_angles"].set_ylabel("base angle [rad]")
    _lines(axes["torques"], tr.t, tr.actuator_names, tr.torques, style)
    axes["torques"].set_ylabel("joint torque [N·m]")
    if tr.constraint_torques is not None:
        _lines(axes["constraints"], tr.t, tr.constraint_names, tr.constraint_torques,
               line_styles(tr.constraint_names, joints))
        axes["constraints"].set_ylabel("constraint torque [N·m]")
    if tr.normal is not None:
        _contact_panel(axes["forces"], tr)
    for ax in axes.values():
        ax.grid(True, lw=0.4, alpha=0.5)
        plain_y(ax)
        entries = len(ax.get_legend_handles_labels()[1])
        ax.legend(fontsize=7 if entries > LEGEND_ROWS else 8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  borderaxespad=0, ncol=-(-entries // LEGEND_ROWS))
    axes[panels[-1]].set_xlabel("time [s]")
    lay = result.layout
    fig.suptitle(f"{lay.get('name', '?')} ({lay.get('formulation', '?')}): {result.status_name}, "
                 f"objective {result.objective:.4g}, {result.iterations} iterations", fontsize=10)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=100, format="png")
    return fig


MIN_SPAN = 1e-3
"""Every panel's y range is at least this wide (rad, m, N·m or N): values smaller than that
(rounding noise, a base that does not turn) draw flat instead of filling the panel."""


def plain_y(ax: Any) -> None:
    """Plain y tick labels (no offset, no ×10ⁿ multiplier) over at least ``MIN_SPAN``."""
    lo, hi = ax.get_ylim()
    if hi - lo < MIN_SPAN:
        centre = 0.5 * (lo + hi)
        ax.set_ylim(centre - 0.5 * MIN_SPAN, centre + 0.5 * MIN_SPAN)
    ax.ticklabel_format(axis="y", style="plain", useOffset=False)


def _lines(ax: Any, t: np.ndarray, names: Sequence[str], values: np.ndarray,
           style: dict[str, tuple[str, str]]) -> None:
    """One line per column of ``values``, labelled by name, in its (colour, style)."""
    for j, name in enumerate(names):
        colour, dash = style.get(name, (f"C{j % 10}", "-"))
        ax.plot(t, values[:, j], dash, color=colour, label=name)


def _contact_panel(ax: Any, tr: Trajectories) -> None:
    """Normal (solid) and tangential (dashed; its magnitude in space) force per contact, and
    the weight for scale."""
    for i, name in enumerate(tr.contact_names):
        ax.plot(tr.t, tr.normal[:, i], "-", color=f"C{(i + 6) % 10}", label=f"{name} normal")
        ax.plot(tr.t, tr.tangential[:, i], "--", color=f"C{(i + 6) % 10}", label=f"{name} tangential")
    ax.axhline(tr.weight, color="0.5", lw=0.8, ls=":", label=f"weight m·g₀ = {tr.weight:.3g} N")
    ax.set_ylabel("contact force [N]")


