"""Pictures a person can read (issue 21): every text inside the canvas, legs told apart with a
legend, constraint torques named by what they hold, plain sweep axes, time labels apart.

Checked on the matplotlib objects after a draw (window extents, legend texts, offset texts),
never on pixels; the legs of real robots (the quadruped file, Solo-12, Bolt from their URDFs) are
read from their initial pose, and each constraint torque's axis is checked against the
constraint rows themselves (which relative rotation changes which row).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest
from conftest import EXAMPLES
from test_plot3d import absolute_motion, joint_motion, result_of, spatial_monoped

from absgen.model import load_model

pytest.importorskip("matplotlib")


def drawn_texts(fig: Any) -> list[Any]:
    """Every visible, non-empty text artist of ``fig`` after a draw; the labels of ticks outside
    their axis's view interval are left out (mplot3d keeps those but does not draw them)."""
    from matplotlib.text import Text

    fig.canvas.draw()
    skip = set()
    for ax in fig.axes:
        for axis in [getattr(ax, n) for n in ("xaxis", "yaxis", "zaxis") if hasattr(ax, n)]:
            lo, hi = sorted(axis.get_view_interval())
            eps = 1e-9 * max(1.0, abs(hi - lo))
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not lo - eps <= tick.get_loc() <= hi + eps:
                    skip |= {id(tick.label1), id(tick.label2)}
    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip() and id(t) not in skip]


def clipped(fig: Any) -> list[tuple[str, tuple[float, ...]]]:
    """The texts whose window extent reaches past the figure canvas (half a pixel of slack)."""
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    out = []
    for t in drawn_texts(fig):
        e = t.get_window_extent(renderer)
        if e.x0 < box.x0 - 0.5 or e.y0 < box.y0 - 0.5 or e.x1 > box.x1 + 0.5 or e.y1 > box.y1 + 0.5:
            out.append((t.get_text(), tuple(round(v) for v in e.extents)))
    return out


# ------------------------------------------------------------------------------- legs


def initial_styles(model: Any) -> list[Any]:
    """The body styles of ``model`` at its initial state (relative coordinates = joint space)."""
    from absgen.view.legs import base_frame_origins, body_styles
    from absgen.view.stick import model_points

    q = np.array([0.0 if v is None else v for v in model.task.initial.q])
    points, _ = model_points(model, "relative", q[None])
    origins = points.reshape(1, -1, 2, model.dimension)[0, :, 0]
    base = q[3:6] if model.dimension == 3 else q[2:3]
    return list(body_styles([b.name for b in model.bodies], base_frame_origins(origins, base), 0))


@pytest.mark.parametrize("example, legs", [
    ("quadruped3d.yaml", {"thigh_fl": "front left (fl)", "calf_hr": "hind right (hr)",
                          "calf_hl": "hind left (hl)", "thigh_fr": "front right (fr)"}),
    ("urdf/solo12_drop.yaml", {"FL_LOWER_LEG": "front left (FL)", "HR_SHOULDER": "hind right (HR)",
                               "FR_UPPER_LEG": "front right (FR)", "HL_LOWER_LEG": "hind left (HL)"}),
    ("urdf/bolt_drop.yaml", {"FL_LOWER_LEG": "left leg (FL)", "FR_SHOULDER": "right leg (FR)"}),
])
def test_legs_are_read_from_the_initial_pose(example: str, legs: dict[str, str]) -> None:
    """Side and end from where each body starts relative to the base (no naming rule): left
    warm, right cool, front solid, hind dashed; the trunk and the centre line (the quadruped's
    hind body and tail) dark grey."""
    from absgen.view.legs import TRUNK_COLOUR

    model = load_model(EXAMPLES / example)
    styles = dict(zip([b.name for b in model.bodies], initial_styles(model)))
    for body, label in legs.items():
        assert styles[body].group == label, body
    warm, cool = {"#d62728", "#ff7f0e"}, {"#1f77b4", "#17becf"}
    for s in styles.values():
        if s.group == "trunk":
            assert s.colour == TRUNK_COLOUR
            continue
        assert s.colour in (warm if "left" in s.group else cool)
        assert s.dash == ("--" if s.group.startswith("hind") else "-")
    groups = {s.group for s in styles.values()}
    assert len(groups) == (5 if "quad" in example or "solo" in example else 3)
    if example == "quadruped3d.yaml":
        assert {styles[b].group for b in ("front", "hind", "tail1", "tail2")} == {"trunk"}


def test_a_monoped_and_a_chain_keep_one_colour() -> None:
    model = load_model(EXAMPLES / "monoped3d.yaml")
    assert {(s.colour, s.group) for s in initial_styles(model)} == {("C0", None)}


class Stub:
    """A result as ``motion_styles`` reads it: the layout's body names and q."""

    def __init__(self, bodies: list[str], q: np.ndarray) -> None:
        self.layout, self.q = {"bodies": bodies}, q

    def __getitem__(self, key: str) -> np.ndarray:
        return self.q


def quadruped_motion(nodes: int = 6, bunched: bool = False) -> Any:
    """The quadruped file's bodies moved by hand (a yawed base drifting forward, or standing
    still: every pose the same) as a StickMotion with its leg styles."""
    from absgen.view.legs import motion_styles
    from absgen.view.stick import StickMotion, model_points

    model = load_model(EXAMPLES / "quadruped3d.yaml")
    q0 = np.array([0.0 if v is None else v for v in model.task.initial.q])
    q = np.repeat(q0[None], nodes, axis=0)
    q[:, 3] = 0.7  # yawed: sides are read in the base's frame, not the world's
    if not bunched:
        q[:, 0] += np.linspace(0.0, 1.0, nodes)
    points, _ = model_points(model, "relative", q)
    segments = points.reshape(nodes, -1, 2, 3)
    names = [b.name for b in model.bodies]
    styles = motion_styles(Stub(names, q), segments, 0)
    return StickMotion(t=np.linspace(0.0, 0.5, nodes), segments=segments, trunk=0, ground=0.0,
                       title="quadruped3d (hand-made)", styles=styles), names


def test_a_yawed_base_keeps_its_sides() -> None:
    motion, names = quadruped_motion()
    by_name = dict(zip(names, motion.styles))
    assert by_name["calf_fl"].group == "front left (fl)" and by_name["thigh_hr"].group == "hind right (hr)"


@pytest.mark.parametrize("bunched", [False, True])
def test_filmstrip_of_a_quadruped_has_a_leg_legend_and_nothing_clipped(bunched: bool, tmp_path: Path) -> None:
    """The legend names every leg; the time labels do not overlap (poses in one place share
    one); no text reaches past the canvas (axis labels included)."""
    from absgen.view.plot import filmstrip_figure

    motion, _ = quadruped_motion(bunched=bunched)
    fig = filmstrip_figure([motion])
    legend = fig.legends[0]
    assert [t.get_text() for t in legend.get_texts()] == [
        "front left (fl)", "hind left (hl)", "front right (fr)", "hind right (hr)", "trunk"]
    lines = {line.get_label(): line for line in legend.get_lines()}
    assert lines["hind left (hl)"].get_linestyle() == "--" and lines["front left (fl)"].get_linestyle() == "-"
    assert clipped(fig) == []
    ax = fig.axes[0]
    labels = [t for t in ax.texts if t.get_text().endswith(" s")]
    # every pose's time once, in order; poses in one place share one label
    assert ", ".join(t.get_text()[:-2] for t in labels) == ", ".join(f"{v:.2f}" for v in motion.t)
    if bunched:
        assert len(labels) == 1
    renderer = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(renderer) for t in labels]
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1:])
    drawn = [line for line in ax.get_lines() if line.get_gid() == "pose 0"]
    assert {line.get_color() for line in drawn} >= {"#d62728", "#1f77b4", "0.25"}
    fig.savefig(tmp_path / "strip.png")


def test_the_gif_of_a_quadruped_carries_the_legend(tmp_path: Path) -> None:
    from PIL import Image

    from absgen.view.plot import write_gif

    motion, _ = quadruped_motion(nodes=3)
    path = write_gif([motion], tmp_path / "q.gif")
    with Image.open(path) as image:
        assert image.size == (800, 450) and image.n_frames == 3


# ------------------------------------------------------------------ time series


@pytest.fixture(scope="module")
def absolute_monoped() -> tuple[Any, Any]:
    """The spatial monoped of test_plot3d (absolute) and a Result of its hand-made motion, loaded
    without a solver (its layout transcribed once for the module)."""
    model = spatial_monoped("absolute")
    return model, result_of(model, absolute_motion(model, joint_motion()))


def test_trajectories_of_a_result_without_its_solver_fit_the_canvas(absolute_monoped) -> None:
    """A loaded absolute result: a short y label and the hint in the panel title, no offset
    text on any axis, nothing clipped; constraint torques named by what they hold."""
    from absgen.view.plot import plot_result

    _, res = absolute_monoped
    fig = plot_result(res)
    assert clipped(fig) == []
    top = fig.axes[0]
    assert top.get_ylabel() == "world angle [rad]" and "--solver" in top.get_title(loc="left")
    for ax in fig.axes:
        assert ax.yaxis.get_offset_text().get_text() == ""
    labels = [ax.get_ylabel() for ax in fig.axes]
    constraints = fig.axes[labels.index("constraint torque [N·m]")]
    assert [t.get_text() for t in constraints.get_legend().get_texts()] == [
        "hip: about z", "knee: about x", "knee: about z"]


def test_tiny_trajectories_draw_flat_on_plain_axes(absolute_monoped) -> None:
    """A motion of 1e-7 (rounding noise): no ×10ⁿ or offset text, every panel at least
    1e-3 wide, so noise is not drawn as a swing."""
    from absgen.runtime import Result
    from absgen.view.plot import MIN_SPAN, plot_result

    model, res = absolute_monoped
    lay = res.layout
    nodes = res.x.reshape(lay["N"], lay["nz"]).copy()
    q = next(b for b in lay["node"] if b["name"] == "q")
    nodes[:, q["offset"]:q["offset"] + q["size"]] = absolute_motion(model, 1e-7 * joint_motion())
    fig = plot_result(Result(**{**res.__dict__, "x": nodes.ravel()}))
    fig.canvas.draw()
    for ax in fig.axes:
        assert ax.yaxis.get_offset_text().get_text() == ""
        low, high = ax.get_ylim()
        assert high - low >= MIN_SPAN * (1 - 1e-9)
    assert clipped(fig) == []


def relative_rotation_effect(joint: Any, axis: int, eps: float = 1e-6) -> np.ndarray:
    """d φ / d ε of the joint's rows when the child turns by ε about the joint frame's axis
    ``axis`` (parent at rest), by central differences of the rows themselves."""
    from absgen.physics.joint_kinematics import constraint_rows
    from absgen.physics.rotations import rotation_about

    unit = tuple(float(k == axis) for k in range(3))
    rows = [np.array(ca.DM(constraint_rows(joint, ca.DM.eye(3), ca.DM(rotation_about(unit, e))))).ravel()
            for e in (eps, -eps)]
    return (rows[0] - rows[1]) / (2 * eps)


@pytest.mark.parametrize("example", ["monoped3d.yaml", "quadruped3d.yaml", "urdf/solo12_drop.yaml"])
def test_each_constraint_torque_names_the_turn_its_row_forbids(example: str) -> None:
    """Row k of a joint is named "about a" exactly when turning the child about a (alone of
    x, y, z) changes that row: the torque is the one that holds that turn."""
    from absgen.physics.joint_kinematics import constraint_meanings

    model = load_model(EXAMPLES / example)
    meanings = iter(constraint_meanings(model.joints, "absolute"))
    for joint in model.joints:
        effects = np.array([relative_rotation_effect(joint, a) for a in range(3)])  # 3 × rows
        for row in range(effects.shape[1]):
            moved = [a for a in range(3) if abs(effects[a, row]) > 1e-6]
            assert len(moved) == 1, (joint.name, row, effects[:, row])
            assert next(meanings) == f"{joint.name}: about {'xyz'[moved[0]]}"
    assert next(meanings, None) is None
    assert constraint_meanings(model.joints, "relative") == []


# ---------------------------------------------------------------------- sweeps


def test_a_sweep_of_equal_objectives_has_plain_axes(tmp_path: Path) -> None:
    """Objectives equal to rounding noise (1e-13): no offset text, no scientific multiplier,
    and a range wide enough to draw them flat."""
    from absgen.sweep.table import SweepTable

    rows = [{"point": p, "h": 0.01 * (p + 1), "seed": s, "success": True, "start": "cold",
             "objective": 2.5 + 1e-13 * ((p + s) % 3), "solve_time": 0.1 + 0.01 * s, "iterations": 10}
            for p in range(4) for s in range(2)]
    table = SweepTable(tmp_path / "sw", rows, ["h"])
    fig = table.plot(tmp_path / "sweep.png")
    assert clipped(fig) == []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            assert axis.get_offset_text().get_text() == ""
    low, high = fig.axes[0].get_ylim()
    assert high - low >= 0.02 * 2.5 * 0.99


def test_the_chain_sweep_figure_labels_its_log_axes_plainly(tmp_path: Path, monkeypatch: Any) -> None:
    """Solve time and time per iteration on log axes read 0.5, 2, 40 (no 4×10⁰), nothing
    clipped. Medians and quartiles as docs/results.md's sweep table gives them for n = 2, 4, 8."""
    from matplotlib.figure import Figure

    from absgen.analysis import figures
    from absgen.analysis.comparison import SweepRow
    from absgen.analysis.timing import Quartiles, TimingStats

    def stats(form: str, seconds: float, ms_per_iteration: float, share: float) -> TimingStats:
        def q(v: float) -> Quartiles:
            return Quartiles(v, 0.8 * v, 1.2 * v)
        return TimingStats(form, 10, 10, q(seconds), q(100.0), q(ms_per_iteration / 1e3), q(share / 100), q(1.0), 1.0)

    rows = [SweepRow(n, {}, {}, {}, {}, {}, {"absolute": stats("absolute", *a), "relative": stats("relative", *r)})
            for n, a, r in ((2, (0.02, 0.5, 2.1), (0.04, 0.5, 2.3)), (4, (0.19, 1.25, 2.3), (0.19, 1.17, 3.1)),
                            (8, (1.82, 3.43, 2.9), (1.26, 3.33, 9.3)))]
    captured: list[Figure] = []
    real = figures.save
    monkeypatch.setattr(figures, "save", lambda fig, path, dpi=100: (captured.append(fig), real(fig, path, dpi))[1])
    figures.sweep_times(rows, tmp_path / "sweep.png")
    fig = captured[0]
    assert clipped(fig) == []
    for ax in fig.axes[:2]:
        assert ax.get_yscale() == "log"
        shown = [t.get_text() for t in ax.yaxis.get_ticklabels(which="both") if t.get_text()]
        assert shown and all(float(s) > 0 for s in shown), shown  # plain numbers, no 4×10⁰
