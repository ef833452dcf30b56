"""absgen.view.plot, Result.plot / Result.animate and `absgen plot`, checked on the matplotlib
objects (labels, legends, the plotted data, figure size) and on the GIF's frames, never on
snapshot pixels."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from absgen.build.pipeline import build
from absgen.cli.main import main
from absgen.model import load_model, parse_model
from absgen.view.plot import body_segments, joint_space_names, plot_result
from absgen.runtime import Result, load

from conftest import EXAMPLES

pytestmark = [pytest.mark.compile, pytest.mark.solve]


def run(*args: str) -> Any:
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


ACROBOT = (EXAMPLES / "pendulum2.yaml").read_text().replace(
    "    actuated: true         # a motor drives it; default true",
    "    actuated: false        # the acrobot: only the elbow has a motor").replace(
    "name: pendulum2 ", "name: acrobot2   ")


@pytest.fixture(scope="module")
def acrobot(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Result]:
    """A 2-link chain with an unactuated shoulder, solved (a few iterations are enough)."""
    model = parse_model(ACROBOT, source="acrobot2.yaml")
    assert [j.name for j in model.actuated_joints] == ["elbow"]
    report = build(model, "absolute", tmp_path_factory.mktemp("acro"), nodes=20)
    solver = load(report.path)
    solver.folder = report.path
    return solver, solver.solve(options={"max_iter": 30})


@pytest.fixture(scope="module")
def monoped(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Result]:
    """The monoped (floating base, one contact, time scaling) on 12 nodes, 15 iterations."""
    report = build(EXAMPLES / "monoped2d.yaml", "relative", tmp_path_factory.mktemp("mono"), nodes=12)
    solver = load(report.path)
    return solver, solver.solve(options={"max_iter": 15})


def legend_labels(ax: Any) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def line_by_label(ax: Any, label: str) -> Any:
    return next(line for line in ax.get_lines() if line.get_label() == label)


def test_torques_have_a_legend_by_joint_and_an_unactuated_joint_has_no_torque(acrobot) -> None:
    _, res = acrobot
    fig = plot_result(res)
    angles, torques = fig.axes
    assert angles.get_ylabel() == "joint angle [rad]" and torques.get_ylabel() == "joint torque [N·m]"
    assert torques.get_xlabel() == "time [s]"
    assert legend_labels(angles) == ["shoulder", "elbow"]
    assert legend_labels(torques) == ["elbow"]  # the shoulder is not actuated
    # the elbow's torque has the elbow's angle colour, so the two panels read together
    assert line_by_label(torques, "elbow").get_color() == line_by_label(angles, "elbow").get_color()
    np.testing.assert_allclose(line_by_label(angles, "elbow").get_ydata(), res.joint_angles[:, 1])
    np.testing.assert_allclose(line_by_label(torques, "elbow").get_ydata(), res["u"][:, 0])
    width, height = fig.get_size_inches()
    assert width * 100 >= 800 and height * 100 >= 450


@pytest.mark.slow
def test_legged_model_gets_base_and_contact_force_panels(monoped) -> None:
    _, res = monoped
    fig = plot_result(res)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["joint angle [rad]", "base position [m]", "joint torque [N·m]", "contact force [N]"]
    angles, base, torques, forces = fig.axes
    assert legend_labels(angles) == ["base.pitch", "hip", "knee"]
    assert legend_labels(base) == ["base.x", "base.z"]
    assert legend_labels(torques) == ["hip", "knee"]
    assert legend_labels(forces)[:2] == ["foot normal", "foot tangential"]
    weight = sum(b.mass for b in load_model(EXAMPLES / "monoped2d.yaml").bodies) * 9.81
    assert f"{weight:.3g} N" in legend_labels(forces)[2]
    np.testing.assert_allclose(line_by_label(forces, "foot normal").get_ydata(), weight * res["f_n"][:, 0])
    np.testing.assert_allclose(line_by_label(base, "base.x").get_ydata(), res["q"][:, 0])


def test_time_axis_follows_the_time_scaled_steps(monoped) -> None:
    _, res = monoped
    scaled = Result(**{**res.__dict__, "x": res.x.copy()})
    nodes = scaled.x.reshape(res.layout["N"], res.layout["nz"])
    s = next(b for b in res.layout["node"] if b["name"] == "s")
    nodes[:, s["offset"]] = np.linspace(0.8, 1.2, res.layout["N"])
    h = res.param("h")[0]
    expected = np.concatenate([[0.0], np.cumsum(h * np.linspace(0.8, 1.2, res.layout["N"])[1:])])
    t_plotted = plot_result(scaled).axes[0].get_lines()[0].get_xdata()
    np.testing.assert_allclose(t_plotted, expected)
    assert abs(t_plotted[-1] - h * (res.layout["N"] - 1)) > 1e-3  # not the nominal grid


def test_joint_space_names_are_the_same_in_both_formulations(monoped) -> None:
    solver, _ = monoped
    relative = joint_space_names(solver.layout)
    absolute = joint_space_names({**solver.layout, "formulation": "absolute",
                                  "coordinates": ["base.x", "base.z", "body", "thigh", "shank"]})
    assert relative == absolute == ("base.x", "base.z", "base.pitch", "hip", "knee")


def test_model_points_draw_the_trunk_through_its_centre_of_mass(monoped) -> None:
    solver, res = monoped
    model = load_model(EXAMPLES / "monoped2d.yaml")
    from_model = body_segments(res, model)
    from_solver = body_segments(res, solver)
    np.testing.assert_allclose(from_model[:, 1:], from_solver[:, 1:], atol=1e-12)  # legs agree
    # the trunk's com is 0.15 m along its +z axis from the hip; +z turned by pitch θ towards +x
    hip, pitch = res["q"][:, :2], res.joint_angles[:, 2]
    up = np.stack([np.sin(pitch), np.cos(pitch)], axis=1)
    np.testing.assert_allclose(from_model[:, 0, 0], hip, atol=1e-12)
    np.testing.assert_allclose(from_model[:, 0, 1], hip + 0.30 * up, atol=1e-12)
    np.testing.assert_allclose(from_solver[:, 0, 1], hip - 0.30 * up, atol=1e-12)  # the tip, −z


def gif_frames(path: Path) -> list[np.ndarray]:
    from PIL import Image, ImageSequence

    with Image.open(path) as im:
        return [np.asarray(frame.convert("RGB")) for frame in ImageSequence.Iterator(im)]


def test_animation_is_readable_size_one_frame_per_node_and_moves(acrobot, tmp_path: Path) -> None:
    solver, res = acrobot
    path = res.animate(solver, tmp_path / "acro.gif")
    frames = gif_frames(path)
    assert len(frames) == res.layout["N"]
    assert frames[0].shape == (450, 800, 3)
    assert all((f < 200).any() for f in frames)  # something dark drawn in every frame
    assert not np.array_equal(frames[0], frames[len(frames) // 2])  # the figure moves


def test_legged_animation_follows_the_robot(monoped, tmp_path: Path) -> None:
    from absgen.view.plot import _Panel, _new_figure, stick_motion

    solver, res = monoped
    motion = stick_motion(res, load_model(EXAMPLES / "monoped2d.yaml"))
    assert motion.ground == 0.0 and motion.trunk == 0
    fig = _new_figure(8, 4.5, layout=None)
    panel = _Panel(fig.subplots(), motion)
    last = len(motion.t) - 1
    panel.draw(last)
    assert panel.stamp.get_text() == f"t = {res.t[-1]:5.2f} s"
    lo, hi = panel.ax.get_xlim()
    trunk_x = motion.segments[last, 0, 0, 0]
    assert lo < trunk_x < hi


def test_result_plot_writes_a_png(acrobot, tmp_path: Path) -> None:
    _, res = acrobot
    fig = res.plot(tmp_path / "a.png")
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert fig.axes[-1].get_xlabel() == "time [s]"


@pytest.mark.slow
def test_plot_command_writes_png_and_gif(acrobot, tmp_path: Path) -> None:
    solver, res = acrobot
    saved = tmp_path / "acro.npz"
    res.save(saved)
    result = run("plot", str(saved))
    assert result.exit_code == 0, result.output
    assert (tmp_path / "acro.png").read_bytes()[:4] == b"\x89PNG"
    gif = tmp_path / "acro.gif"
    result = run("plot", str(saved), "--solver", str(solver.folder), "--animate", str(gif))
    assert result.exit_code == 0, result.output
    assert len(gif_frames(gif)) == res.layout["N"]
    (tmp_path / "acro.yaml").write_text(ACROBOT)
    result = run("plot", str(saved), "--model", str(tmp_path / "acro.yaml"), "--animate", str(gif))
    assert result.exit_code == 0, result.output
    assert len(gif_frames(gif)) == res.layout["N"]
    assert not list(tmp_path.glob(".*partial*"))  # nothing half-written left behind


def test_plot_command_user_errors(acrobot, monoped, tmp_path: Path) -> None:
    _, res = acrobot
    saved = tmp_path / "acro.npz"
    res.save(saved)
    result = run("plot", str(saved), "--animate", str(tmp_path / "x.gif"))
    assert result.exit_code == 1 and "--solver DIR" in result.output
    result = run("plot", str(saved), "--out", "/proc/nope/x.png")
    assert result.exit_code == 1 and "does not exist" in result.output
    result = run("plot", str(tmp_path / "missing.npz"))
    assert result.exit_code == 1 and "no such file" in result.output
    result = run("plot", str(saved), "--model", str(EXAMPLES / "monoped2d.yaml"),
                 "--animate", str(tmp_path / "x.gif"))
    assert result.exit_code == 1 and "solved for 'acrobot2'" in result.output
    assert not (tmp_path / "x.gif").exists()
    assert not (tmp_path / "acro.png").exists()  # refused as a whole: not even the trajectories
    assert not list(tmp_path.glob(".*partial*"))


@pytest.mark.parametrize("option", ["--out", "--filmstrip", "--animate"])
def test_plot_refuses_to_write_over_its_inputs(acrobot, tmp_path: Path, option: str) -> None:
    solver, res = acrobot
    saved = tmp_path / "acro.npz"
    res.save(saved)
    before = saved.read_bytes()
    for target in (saved, solver.folder / "layout.json"):
        result = run("plot", str(saved), "--solver", str(solver.folder), option, str(target))
        assert result.exit_code == 1, result.output
        assert f"{option} {target}:" in result.output and "which this command reads" in result.output
        assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    assert saved.read_bytes() == before and not (tmp_path / "acro.png").exists()
    link = tmp_path / "link.npz"
    link.symlink_to(saved)
    result = run("plot", str(link), "--out", str(saved))
    assert result.exit_code == 1 and "which this command reads" in result.output
    assert saved.read_bytes() == before


def test_a_figure_that_fails_while_being_written_leaves_no_file(acrobot, tmp_path: Path, monkeypatch) -> None:
    import matplotlib.figure

    _, res = acrobot
    real = matplotlib.figure.Figure.savefig

    def half(self, path, **kwargs):
        Path(path).write_bytes(b"\x89PNG half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", half)
    with pytest.raises(OSError):
        res.plot(tmp_path / "a.png")
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", real)
    assert list(tmp_path.iterdir()) == []


def test_plot_command_without_matplotlib_names_the_extra(acrobot, tmp_path: Path, monkeypatch) -> None:
    import sys

    _, res = acrobot
    res.save(tmp_path / "r.npz")
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    result = run("plot", str(tmp_path / "r.npz"))
    assert result.exit_code == 1
    assert "pip install '.[plot]'" in result.output


@pytest.mark.slow
def test_side_by_side_animation_keeps_the_readable_size(acrobot, tmp_path: Path) -> None:
    from absgen.view.plot import stick_motion, write_gif

    solver, res = acrobot
    motion = stick_motion(res, solver)
    frames = gif_frames(write_gif([motion, motion], tmp_path / "two.gif"))
    assert frames[0].shape == (450, 800, 3) and len(frames) == res.layout["N"]
