"""The spatial stick figure, filmstrip and trajectory plots of absgen.view.plot, on a spatial monoped
built in Python (issue 9's: a 5 kg body 0.4 m along +x, thigh and shank 0.25 m, a Hooke's hip and
a rotary knee, one foot contact) moved by hand-made joint trajectories.

What matplotlib is handed is checked against an independent path: every drawn segment's ends
against ``Dynamics.body_points`` at the same q (the compiled kernel's expression), the feet
against the contact points of the dynamics, the arrows against the force blocks; the GIF against
its size and against frames that change (the motion is visible)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest
from test_spatial_dynamics import absolute_state

from absgen.physics.dynamics import derive
from absgen.nlp.kernels import kernel_functions
from absgen.nlp.layout import layout_of
from absgen.model import WORLD, Body, Contact, Joint, Model, State, Task
from absgen.nlp.transcription import transcribe
from absgen.runtime import Result

pytest.importorskip("matplotlib")

NODES = 8


def cylinder(name: str, mass: float, length: float, radius: float, along: str = "z") -> Body:
    """A uniform cylinder hanging along −z from its origin, or lying along +x (a trunk, whose
    tip is then (length, 0, 0))."""
    axial, transverse = 0.5 * mass * radius ** 2, mass * (3 * radius ** 2 + length ** 2) / 12
    if along == "x":
        return Body(name, mass, length, (length / 2, 0.0, 0.0), (axial, transverse, transverse),
                    tip_point=(length, 0.0, 0.0))
    return Body(name, mass, length, (0.0, 0.0, -length / 2), (transverse, transverse, axial))


def spatial_monoped(formulation: str = "relative", nodes: int = NODES) -> Model:
    """Issue 9's monoped: body 5 kg × 0.4 m along +x, the hip at its middle (0.2, 0, 0), thigh
    0.6 kg and shank 0.4 kg × 0.25 m hanging along −z, a Hooke's hip, a rotary knee about y, the
    foot at the shank's tip. Relative q (9): base x, y, z, yaw, roll, pitch, hip roll, hip pitch,
    knee; absolute q (12): base x, y, z and every body's world yaw, roll, pitch."""
    bodies = (cylinder("body", 5.0, 0.4, 0.2, "x"), cylinder("thigh", 0.6, 0.25, 0.01),
              cylinder("shank", 0.4, 0.25, 0.01))
    joints = (Joint("base", "floating", WORLD, "body", (0, 0, 0), (0, 0, 0), False, None, None, dimension=3),
              Joint("hip", "hooke", "body", "thigh", (0.2, 0, 0), (0, 0, 0), True, 100.0, None, dimension=3),
              Joint("knee", "revolute", "thigh", "shank", (0, 0, -0.25), (0, 0, 0), True, 100.0, None,
                    dimension=3))
    rest, free = State((0.0,) * 9, (0.0,) * 9), State((None,) * 9, (None,) * 9)
    return Model("monoped3d", 3, formulation, 9.81, bodies, joints, Task(nodes, 0.05, rest, free),
                 (Contact("foot", "shank", (0.0, 0.0, -0.25), 1.0),))


def joint_motion(nodes: int = NODES) -> np.ndarray:
    """A hand-made relative trajectory (nodes × 9): the base drifts forward, sideways and down
    while it yaws; the hip swings in roll and pitch; the knee bends."""
    s = np.linspace(0.0, 1.0, nodes)[:, None]
    start = np.array([0.0, 0.0, 0.8, 0.0, 0.05, 0.0, 0.0, -0.3, 0.2])
    end = np.array([0.3, 0.1, 0.6, 0.6, -0.05, 0.1, 0.3, 0.5, 1.0])
    return start + s * (end - start)


def result_of(model: Model, q: np.ndarray, normal: float = 0.0) -> Result:
    """A Result of ``model``'s transcribed problem (its real layout) whose nodes hold ``q`` and,
    in the contact blocks, a normal force ``normal`` and friction along the first direction."""
    problem = transcribe(model, model.formulation, len(q))
    layout = layout_of(problem, kernel_functions(problem))
    nodes = np.zeros((layout["N"], layout["nz"]))
    blocks = {b["name"]: b for b in layout["node"]}
    nodes[:, blocks["q"]["offset"]:blocks["q"]["offset"] + layout["nq"]] = q
    if "s" in blocks:  # time scaling: the nominal steps
        nodes[:, blocks["s"]["offset"]] = 1.0
    nodes[:, blocks["f_n"]["offset"]] = normal
    first = layout["friction_basis"]["blocks"][0]
    nodes[:, blocks[first]["offset"]] = 0.5 * normal
    params = np.concatenate([p["default"] for p in layout["params"]])
    return Result(layout=layout, x=nodes.ravel(), g=np.zeros(layout["n_g"]), lam_g=np.zeros(layout["n_g"]),
                  lam_x=np.zeros(layout["n_x"]), params=params, status=0, status_name="Solve_Succeeded",
                  iterations=0, objective=0.0, constr_viol=0.0, dual_inf=0.0, solve_time=0.0, eval_time=0.0)


def absolute_motion(model: Model, q_rel: np.ndarray) -> np.ndarray:
    """The same motion in absolute coordinates: every body's world ZXY angles."""
    return np.array([absolute_state(model, row, np.zeros_like(row))[0] for row in q_rel])


@pytest.fixture(scope="module", params=["relative", "absolute"])
def moving(request: Any) -> tuple[Model, Result, Any]:
    """(model, result, dynamics) of the hand-made motion in one formulation."""
    form = request.param
    model = spatial_monoped(form)
    q = joint_motion()
    if form == "absolute":
        q = absolute_motion(model, q)
    return model, result_of(model, q, normal=0.4), derive(model, form)


def dynamics_points(dyn: Any, q: np.ndarray) -> np.ndarray:
    """Dynamics.body_points at every row of q: (N × 2·nb × 3)."""
    f = dyn.body_points()
    return np.array([np.array(f(row)).T for row in q])


def test_the_layout_reads_as_spatial(moving) -> None:
    from absgen.view.plot import layout_dimension

    _, res, _ = moving
    assert layout_dimension(res.layout) == 3
    assert layout_dimension({"coordinates": ["base.x", "base.z", "base.pitch", "hip"]}) == 2
    assert layout_dimension({"dimension": 3, "coordinates": ["a"]}) == 3


def test_segments_from_the_model_are_the_dynamics_body_points(moving) -> None:
    from absgen.view.plot import body_segments

    model, res, dyn = moving
    segments = body_segments(res, model)
    assert segments.shape == (NODES, 3, 2, 3)
    np.testing.assert_allclose(segments.reshape(NODES, 6, 3), dynamics_points(dyn, res["q"]), atol=1e-12)
    # the trunk is drawn along its tip_point (+x of the body), 0.4 m long: not through −z
    np.testing.assert_allclose(np.linalg.norm(segments[:, 0, 1] - segments[:, 0, 0], axis=1), 0.4)


def test_animation_frames_draw_the_body_points_feet_and_forces(moving) -> None:
    """What the 3D panel hands to matplotlib at every node: the segments' ends are
    Dynamics.body_points, the foot marker the contact point, the arrow starts at the foot and
    points along the force (0.4 weight up, 0.2 weight along +x)."""
    from absgen.view.plot import _new_figure, stick_motion
    from absgen.view.plot3d import ARROW_PER_WEIGHT, Panel3D

    model, res, dyn = moving
    motion = stick_motion(res, model)
    assert motion.dimension == 3 and motion.trunk == 0 and motion.ground == 0.0
    fig = _new_figure(8, 4.5, layout=None)
    panel = Panel3D(fig.add_subplot(projection="3d"), motion)
    expected = dynamics_points(dyn, res["q"])
    foot = ca.Function("foot", [dyn.q], [dyn.contact_position])
    feet = np.array([foot(row).full().ravel() for row in res["q"]])
    side = float((panel.hi - panel.lo).max())
    for k in range(NODES):
        panel.draw(k)
        drawn = np.array([np.array(line.get_data_3d()).T for line in panel.lines])  # nb × 2 × 3
        np.testing.assert_allclose(drawn.reshape(6, 3), expected[k], atol=1e-12)
        np.testing.assert_allclose(np.array(panel.feet.get_data_3d()).T[0], feet[k], atol=1e-12)
        arrow = np.array(panel.arrows[0].get_data_3d()).T
        np.testing.assert_allclose(arrow[0], feet[k], atol=1e-12)
        np.testing.assert_allclose(arrow[1] - arrow[0], ARROW_PER_WEIGHT * side * np.array([0.2, 0.0, 0.4]),
                                   atol=1e-12)
        assert panel.stamp.get_text() == f"t = {res.t[k]:5.2f} s"


def test_the_view_box_holds_the_whole_motion_with_equal_scales(moving) -> None:
    from absgen.view.plot import _new_figure, stick_motion
    from absgen.view.plot3d import AZIMUTH, ELEVATION, MIN_SIDE_SHARE, Panel3D

    model, res, _ = moving
    motion = stick_motion(res, model)
    panel = Panel3D(_new_figure(8, 4.5, layout=None).add_subplot(projection="3d"), motion)
    ax = panel.ax
    lo = np.array([ax.get_xlim()[0], ax.get_ylim()[0], ax.get_zlim()[0]])
    hi = np.array([ax.get_xlim()[1], ax.get_ylim()[1], ax.get_zlim()[1]])
    points = motion.segments.reshape(-1, 3)
    assert (points >= lo).all() and (points <= hi).all() and lo[2] <= 0.0  # the ground too
    aspect = np.array(ax.get_box_aspect())
    np.testing.assert_allclose(aspect / aspect.max(), (hi - lo) / (hi - lo).max(), rtol=1e-9)  # equal scales
    assert ((hi - lo) >= MIN_SIDE_SHARE * (hi - lo).max() - 1e-12).all()
    assert (ax.elev, ax.azim) == (ELEVATION, AZIMUTH)
    assert panel.ground is not None  # the translucent ground patch


def gif_frames(path: Path) -> list[np.ndarray]:
    from PIL import Image, ImageSequence

    with Image.open(path) as im:
        return [np.asarray(frame.convert("RGB")) for frame in ImageSequence.Iterator(im)]


@pytest.mark.slow
def test_the_3d_gif_is_800_by_450_one_frame_per_node_and_moves(moving, tmp_path: Path) -> None:
    model, res, _ = moving
    frames = gif_frames(res.animate(model, tmp_path / "mono3d.gif"))
    assert len(frames) == NODES
    assert all(f.shape == (450, 800, 3) for f in frames)
    assert all((f < 120).any() for f in frames)  # something dark drawn in every frame
    assert not np.array_equal(frames[0], frames[-1])  # the motion is visible
    assert not np.array_equal(frames[0], frames[NODES // 2])


@pytest.mark.slow
def test_the_3d_gif_from_body_points_without_a_model(moving, tmp_path: Path) -> None:
    """An array of points (N × 2·nb × 3) is enough: no contacts then, only the bodies."""
    from absgen.view.plot import stick_motion, write_gif

    _, res, dyn = moving
    motion = stick_motion(res, dynamics_points(dyn, res["q"]))
    assert motion.dimension == 3 and motion.contacts is None
    frames = gif_frames(write_gif([motion, motion], tmp_path / "two.gif"))
    assert frames[0].shape == (450, 800, 3) and len(frames) == NODES


def test_a_wrongly_shaped_point_array_is_refused(moving) -> None:
    from absgen.view.plot import body_segments

    _, res, _ = moving
    with pytest.raises(ValueError, match=r"x, y, z"):
        body_segments(res, np.zeros((NODES, 5, 3)))


def test_filmstrip_overlays_fading_poses_at_spread_nodes(moving, tmp_path: Path) -> None:
    from absgen.view.plot import filmstrip, filmstrip_nodes

    model, res, dyn = moving
    assert filmstrip_nodes(NODES, 4) == [0, 2, 5, 7] and filmstrip_nodes(3, 6) == [0, 1, 2]
    fig = filmstrip(res, model, tmp_path / "strip.png", poses=4)
    assert (tmp_path / "strip.png").read_bytes()[:4] == b"\x89PNG"
    ax = fig.axes[0]
    assert ax.name == "3d"
    bodies = [line for line in ax.get_lines() if (line.get_gid() or "").startswith("pose ")]
    assert len(bodies) == 4 * 3  # 4 poses × 3 bodies
    alphas = [line.get_alpha() for line in bodies[::3]]
    assert alphas == sorted(alphas) and alphas[0] < 0.3 and alphas[-1] == 1.0  # older poses fainter
    expected = dynamics_points(dyn, res["q"])
    for pose, k in enumerate([0, 2, 5, 7]):
        drawn = np.array([np.array(line.get_data_3d()).T for line in bodies[3 * pose:3 * pose + 3]])
        np.testing.assert_allclose(drawn.reshape(6, 3), expected[k], atol=1e-12)
    labels = [t.get_text() for t in ax.texts]
    assert labels == [f"{res.t[k]:.2f} s" for k in (0, 2, 5, 7)]


# --------------------------------------------------------------------------------------------
# plot_result for spatial results


def named(res: Result, block: str, names: list[str]) -> Result:
    """``res`` with the entries of node block ``block`` renamed (as the 3D problem names them:
    u by actuated coordinate, Tc ``<joint>.<k>``)."""
    layout = {**res.layout, "node": [{**b, "names": names} if b["name"] == block else b
                                     for b in res.layout["node"]]}
    return Result(**{**res.__dict__, "layout": layout})


def legend_labels(ax: Any) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def line_by_label(ax: Any, label: str) -> Any:
    return next(line for line in ax.get_lines() if line.get_label() == label)


def test_spatial_trajectories_group_coordinates_by_joint() -> None:
    from absgen.view.plot import plot_result

    model = spatial_monoped("relative")
    q = joint_motion()
    res = named(result_of(model, q, normal=0.4), "u", ["hip.roll", "hip.pitch", "knee"])
    fig = plot_result(res)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "joint angle [rad]", "base position [m]", "base angle [rad]", "joint torque [N·m]",
        "contact force [N]"]
    angles, base, turn, torques, forces = fig.axes
    assert legend_labels(angles) == ["hip.roll", "hip.pitch", "knee"]
    assert legend_labels(base) == ["base.x", "base.y", "base.z"]
    assert legend_labels(turn) == ["base.yaw", "base.roll", "base.pitch"]
    np.testing.assert_allclose(line_by_label(base, "base.y").get_ydata(), q[:, 1])
    np.testing.assert_allclose(line_by_label(turn, "base.yaw").get_ydata(), q[:, 3])
    np.testing.assert_allclose(line_by_label(angles, "hip.pitch").get_ydata(), q[:, 7])
    roll, pitch, knee = (line_by_label(angles, n) for n in ("hip.roll", "hip.pitch", "knee"))
    assert roll.get_color() == pitch.get_color() != knee.get_color()  # one colour per joint
    assert roll.get_linestyle() != pitch.get_linestyle()               # told apart by style
    for name in ("hip.roll", "hip.pitch", "knee"):  # a torque wears its coordinate's colour and style
        t, a = line_by_label(torques, name), line_by_label(angles, name)
        assert (t.get_color(), t.get_linestyle()) == (a.get_color(), a.get_linestyle())
    # the foot: normal 0.4 weight, tangential |0.5 · 0.4 weight · d_1| = 0.2 weight
    weight = sum(b.mass for b in model.bodies) * 9.81
    np.testing.assert_allclose(line_by_label(forces, "foot normal").get_ydata(), 0.4 * weight)
    np.testing.assert_allclose(line_by_label(forces, "foot tangential").get_ydata(), 0.2 * weight)


def test_absolute_spatial_result_shows_constraint_torques_by_joint_and_axis() -> None:
    from absgen.view.plot import plot_result

    model = spatial_monoped("absolute")
    res = result_of(model, absolute_motion(model, joint_motion()))
    names = ["hip.0", "knee.0", "knee.1"]
    res = named(res, "Tc", names)
    nodes = res.x.reshape(res.layout["N"], res.layout["nz"])
    tc = next(b for b in res.layout["node"] if b["name"] == "Tc")
    nodes[:, tc["offset"]:tc["offset"] + 3] = [1.0, 2.0, 3.0]
    fig = plot_result(res)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels[0].startswith("world angle [rad]")  # no solver to map to joint space
    assert "constraint torque [N·m]" in labels and "base angle [rad]" in labels
    constraints = fig.axes[labels.index("constraint torque [N·m]")]
    # named by what they hold: the Hooke hip (roll about x, then pitch about y) is kept from
    # turning about z, the knee (about y) about x and z (checked against the rows themselves
    # in test_figures_readable.py)
    assert legend_labels(constraints) == ["hip: about z", "knee: about x", "knee: about z"]
    k0, k1 = line_by_label(constraints, "knee: about x"), line_by_label(constraints, "knee: about z")
    assert k0.get_color() == k1.get_color() != line_by_label(constraints, "hip: about z").get_color()
    np.testing.assert_allclose(k1.get_ydata(), 3.0)
    # a layout written before the meanings were stored keeps the row names
    old = Result(**{**res.__dict__, "layout": {k: v for k, v in res.layout.items() if k != "constraint_meanings"}})
    fig = plot_result(old)
    assert legend_labels(fig.axes[labels.index("constraint torque [N·m]")]) == names
    base = fig.axes[1]
    assert legend_labels(base) == ["base.x", "base.y", "base.z"]
    # the world angles of the three bodies (9) after the base translations
    assert len(legend_labels(fig.axes[0])) + len(legend_labels(fig.axes[2])) == 9


def test_spatial_joint_space_names_of_an_absolute_layout() -> None:
    """Rebuilt from the floating base and the actuated coordinates' names (u), which are the
    rest of joint space for the monoped; q1 … when they are not all of it."""
    from absgen.view.plot import joint_space_names

    model = spatial_monoped("absolute")
    res = named(result_of(model, absolute_motion(model, joint_motion())), "u", ["hip.roll", "hip.pitch", "knee"])
    assert joint_space_names(res.layout) == (
        "base.x", "base.y", "base.z", "base.yaw", "base.roll", "base.pitch", "hip.roll", "hip.pitch", "knee")
    assert joint_space_names({**res.layout, "nj": 10})[0] == "q1"
    given = [f"c{i}" for i in range(9)]
    assert joint_space_names({**res.layout, "joint_coordinates": given}) == tuple(given)


def test_plot_command_writes_a_filmstrip(tmp_path: Path) -> None:
    """`absgen plot --filmstrip` (here for the planar monoped file) writes the still, and refuses
    without the body geometry or onto the file of another output."""
    from click.testing import CliRunner
    from conftest import EXAMPLES

    from absgen.cli.main import main
    from absgen.model import load_model

    model = load_model(EXAMPLES / "monoped2d.yaml")
    s = np.linspace(0, 1, NODES)[:, None]
    q = np.array([0.0, 0.6, 0.0, 0.3, -0.6]) + s * np.array([0.4, 0.0, 0.1, -0.3, 0.6])
    saved = tmp_path / "hop.npz"
    result_of(model, q).save(saved)
    strip = tmp_path / "poses.png"
    run = CliRunner().invoke(main, ["plot", str(saved), "--model", str(EXAMPLES / "monoped2d.yaml"),
                                    "--filmstrip", str(strip)], catch_exceptions=False)
    assert run.exit_code == 0, run.output
    # only what was asked: the still, not the trajectories beside the result
    assert strip.read_bytes()[:4] == b"\x89PNG" and not (tmp_path / "hop.png").exists()
    assert f"wrote {strip}" in run.output
    run = CliRunner().invoke(main, ["plot", str(saved), "--filmstrip", str(tmp_path / "x.png")])
    assert run.exit_code == 1 and "--filmstrip needs the model" in run.output and "--solver DIR" in run.output
    assert not (tmp_path / "x.png").exists()
    # the still and the trajectories may not share a file: refused, nothing written
    run = CliRunner().invoke(main, ["plot", str(saved), "--model", str(EXAMPLES / "monoped2d.yaml"),
                                    "--out", str(tmp_path / "both.png"), "--filmstrip", str(tmp_path / "both.png")])
    assert run.exit_code == 1 and "the same file as --out" in run.output
    assert not (tmp_path / "both.png").exists()


def test_plot_never_writes_over_a_file_it_was_not_told_to(tmp_path: Path) -> None:
    """The default RESULT.png is written only when absent; a named output is replaced, and the
    message says so."""
    from click.testing import CliRunner
    from conftest import EXAMPLES

    from absgen.cli.main import main
    from absgen.model import load_model

    model = load_model(EXAMPLES / "monoped2d.yaml")
    s = np.linspace(0, 1, NODES)[:, None]
    q = np.array([0.0, 0.6, 0.0, 0.3, -0.6]) + s * np.array([0.4, 0.0, 0.1, -0.3, 0.6])
    saved, png = tmp_path / "hop.npz", tmp_path / "hop.png"
    result_of(model, q).save(saved)
    png.write_bytes(b"mine")
    run = CliRunner().invoke(main, ["plot", str(saved)])
    assert run.exit_code == 1 and "exists" in run.output and f"--out {png}" in run.output
    assert png.read_bytes() == b"mine"
    strip = tmp_path / "poses.png"
    run = CliRunner().invoke(main, ["plot", str(saved), "--model", str(EXAMPLES / "monoped2d.yaml"),
                                    "--filmstrip", str(strip)])
    assert run.exit_code == 0 and png.read_bytes() == b"mine"  # --filmstrip leaves the PNG alone
    run = CliRunner().invoke(main, ["plot", str(saved), "--out", str(png)])
    assert run.exit_code == 0 and f"replaced {png}" in run.output
    assert png.read_bytes()[:4] == b"\x89PNG"


class KinematicsStub:
    """A stand-in for a loaded Solver of a spatial problem: its layout and a ``kinematics`` that
    returns (rows × 2·nb × 3) points, as Solver.kinematics must for a layout with dimension 3."""

    def __init__(self, layout: dict[str, Any], dyn: Any, columns: int = 3) -> None:
        self.layout, self.dyn, self.columns = {**layout, "dimension": 3}, dyn, columns

    def kinematics(self, q: np.ndarray) -> np.ndarray:
        return dynamics_points(self.dyn, q)[..., :self.columns]


def test_a_solvers_spatial_kinematics_place_the_bodies(moving) -> None:
    from absgen.view.plot import body_segments, stick_motion

    _, res, dyn = moving
    segments = body_segments(res, KinematicsStub(res.layout, dyn))
    np.testing.assert_allclose(segments.reshape(NODES, 6, 3), dynamics_points(dyn, res["q"]), atol=1e-12)
    assert stick_motion(res, KinematicsStub(res.layout, dyn)).contacts is None  # feet need the model
    with pytest.raises(ValueError, match=r"x, y, z"):  # a planar-shaped answer is refused
        body_segments(res, KinematicsStub(res.layout, dyn, columns=2))
