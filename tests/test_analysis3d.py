"""`absgen compare`'s measurements and figures on a spatial model: the monoped of test_plot3d
(floating base, Hooke's hip at the body's middle, rotary knee about y, one foot), whose counts
are derived here by hand from its kinematics.

World angles are ZXY (yaw about z, roll about x, pitch about y): a body point p lands at
R_z(yaw) R_x(roll) R_y(pitch) p, whose height does not depend on yaw. So in absolute coordinates
the foot's x and y depend on the base translation and on all three angles of every body (the
hip hangs 0.2 m along the body's +x, so the body's angles move it), its z on base.z and on each
body's roll and pitch only; and ∇²z_c is block-diagonal, one full 2 × 2 (roll, pitch) block per
body. In relative coordinates every angle moves the foot, except that the base's yaw leaves its
height alone.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_plot3d import absolute_motion, joint_motion, result_of, spatial_monoped

from absgen.analysis import canvas, comparison, counts, figures, motion, report, sizes, sparsity
from absgen.cli import compare as command
from absgen.physics.dynamics import derive
from absgen.view.plot import stick_motion
from absgen.nlp.transcription import transcribe

pytest.importorskip("matplotlib")

ABSOLUTE = ["base.x", "base.y", "base.z", "body.yaw", "body.roll", "body.pitch", "thigh.yaw",
            "thigh.roll", "thigh.pitch", "shank.yaw", "shank.roll", "shank.pitch"]
RELATIVE = ["base.x", "base.y", "base.z", "base.yaw", "base.roll", "base.pitch", "hip.roll",
            "hip.pitch", "knee"]


@pytest.fixture(scope="module")
def dyn() -> dict[str, Any]:
    return {f: derive(spatial_monoped(f), f) for f in ("absolute", "relative")}


def hand_jacobian(names: list[str], height_free: set[str]) -> np.ndarray:
    """J_L's pattern (3 × nq) by the rule of the module docstring: x and y rows depend on their
    own base translation and every angle; z on base.z and every angle not in ``height_free``."""
    angles = [n for n in names if not n.startswith("base.") or n.split(".")[1] in ("yaw", "roll", "pitch")]
    rows = []
    for axis in "xyz":
        depends = {f"base.{axis}", *(a for a in angles if axis != "z" or a not in height_free)}
        rows.append([n in depends for n in names])
    return np.array(rows)


def test_the_coordinates_are_the_ones_counted_here(dyn) -> None:
    assert list(dyn["absolute"].coords.names) == ABSOLUTE
    assert list(dyn["relative"].coords.names) == RELATIVE


def test_contact_jacobian_of_the_foot_by_hand(dyn) -> None:
    """3 × nq; absolute: x, y rows 1 + 9, z row 1 + 6 (no yaw) = 27 non-zeros; relative: x, y
    rows 1 + 6, z row 1 + 5 (no base yaw) = 20."""
    found = {f: sparsity.contact_patterns(d) for f, d in dyn.items()}
    a, r = found["absolute"][0], found["relative"][0]
    assert a.name == r.name == "foot"
    yaws = {n for n in ABSOLUTE if n.endswith(".yaw")}
    expected = {"absolute": hand_jacobian(ABSOLUTE, yaws), "relative": hand_jacobian(RELATIVE, {"base.yaw"})}
    assert expected["absolute"].sum() == 27 and expected["relative"].sum() == 20
    for form, pattern in (("absolute", a), ("relative", r)):
        assert pattern.jacobian.structural.shape == (3, len(expected[form][0]))
        np.testing.assert_array_equal(pattern.jacobian.structural, expected[form])
        np.testing.assert_array_equal(pattern.jacobian.numeric, expected[form])


def test_foot_height_hessian_is_block_diagonal_in_world_angles(dyn) -> None:
    """Absolute: three full 2 × 2 (roll, pitch) blocks = 12 non-zeros; relative: the full 5 × 5
    block of base roll, base pitch, hip roll, hip pitch and knee = 25."""
    a = sparsity.contact_patterns(dyn["absolute"])[0].height_hessian.numeric
    r = sparsity.contact_patterns(dyn["relative"])[0].height_hessian.numeric
    expected = np.zeros((12, 12), dtype=bool)
    for body in ("body", "thigh", "shank"):
        idx = [ABSOLUTE.index(f"{body}.roll"), ABSOLUTE.index(f"{body}.pitch")]
        expected[np.ix_(idx, idx)] = True
    np.testing.assert_array_equal(a, expected)
    expected = np.zeros((9, 9), dtype=bool)
    expected[4:, 4:] = True
    np.testing.assert_array_equal(r, expected)


def test_operation_counts_apply_the_spatial_terms(dyn) -> None:
    """φ and J_c exist in absolute coordinates (1 Hooke's row + 2 rotary rows) and do not apply in
    relative ones; J_L is counted in both."""
    assert dyn["absolute"].phi.numel() == 3 and dyn["relative"].phi.numel() == 0
    terms = {f: {c.key: c for c in counts.term_counts(d)} for f, d in dyn.items()}
    assert terms["absolute"]["phi"].operations > 0 and terms["absolute"]["Jc"].operations > 0
    assert terms["relative"]["phi"].operations is None
    assert "by construction" in terms["relative"]["phi"].note
    assert all(terms[f]["JL"].operations > 0 for f in terms)
    assert counts.contact_jacobian(dyn["absolute"]).shape == (3, 12)


def test_coriolis_hessians_have_one_2nq_square_per_coordinate(dyn) -> None:
    for d in dyn.values():
        found = sparsity.coriolis_hessians(d, points=2)
        assert len(found) == d.nq
        assert all(p.structural.shape == (2 * d.nq, 2 * d.nq) for p in found)
        assert all(not (p.numeric & ~p.structural).any() for p in found)


def test_node_variables_grow_by_the_seeds_counts() -> None:
    """Seed §3.2.2 / issue 9: in absolute coordinates a Hooke's joint adds 4 variables per node
    (one angle, its rate and acceleration, one constraint torque) and a rotary joint 8: 12 for
    the monoped, and 3 constraint rows per node."""
    size = {f: sizes.problem_size(transcribe(spatial_monoped(f), f, 4), points=1) for f in ("absolute", "relative")}
    assert size["absolute"].nz - size["relative"].nz == 4 + 8
    assert size["absolute"].per_node()["variables"] == size["absolute"].nz


def _captured_figure(monkeypatch, draw) -> Any:
    captured = {}

    def keep(fig, path, dpi=canvas.DPI):
        captured["fig"] = fig
        return path

    monkeypatch.setattr(figures, "save", keep)
    monkeypatch.setattr(canvas, "save", keep)  # motion's figures save through canvas
    draw()
    return captured["fig"]


def test_coriolis_spy_grids_unequal_sizes(dyn, monkeypatch) -> None:
    """12 rows of C q̇ in absolute, 9 in relative: one panel per row in a grid per formulation,
    each titled by its coordinate; the q | q̇ halves instead of 24 crowded tick labels."""
    hessians = {f: sparsity.coriolis_hessians(d, points=1) for f, d in dyn.items()}
    names = {f: sparsity.variable_names(d) for f, d in dyn.items()}
    coords = {f: list(d.coords.names) for f, d in dyn.items()}
    fig = _captured_figure(monkeypatch, lambda: figures.coriolis_spy(hessians, names, Path("x.png"), coords))
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert len(shown) == 12 + 9
    titles = [ax.get_title() for ax in shown]
    assert titles[0].startswith("q1 = base.x:") and titles[3].startswith("q4 = body.yaw:")
    assert titles[12 + 3].startswith("q4 = base.yaw:")
    assert [t.get_text() for t in shown[0].get_xticklabels()] == ["$q$", "$\\dot{q}$"]
    assert shown[0].get_images()[0].get_array().shape == (24, 24)


def test_contact_spy_stacks_the_spatial_jacobian_with_named_columns(dyn, monkeypatch) -> None:
    patterns = {f: sparsity.contact_patterns(d) for f, d in dyn.items()}
    coords = {f: list(d.coords.names) for f, d in dyn.items()}
    fig = _captured_figure(monkeypatch, lambda: figures.contact_spy(patterns, Path("x.png"), coords))
    jac = next(ax for ax in fig.axes if ax.get_title().startswith("absolute: contact Jacobian"))
    assert jac.get_title() == "absolute: contact Jacobian J_L (3 × 12): 27 nz"
    assert [t.get_text() for t in jac.get_yticklabels()] == ["foot x", "foot y", "foot z"]
    assert [t.get_text() for t in jac.get_xticklabels()] == ABSOLUTE
    image = jac.get_images()[0].get_array()
    np.testing.assert_array_equal(image == 2, patterns["absolute"][0].jacobian.numeric)
    titles = [ax.get_title() for ax in fig.axes]
    assert "foot, relative: ∇²z_c (9 × 9): 25 nz" in titles
    assert "foot, absolute: ∇²z_c (12 × 12): 12 nz" in titles


@pytest.mark.slow
def test_symbolic_compare_of_a_spatial_model_writes_its_report(tmp_path: Path) -> None:
    """The --skip-solve comparison of a Model built in Python: every figure, per-formulation
    tables of the Coriolis rows, the 3D caveat, the contact numbers counted above."""
    options = command._run_options(2, 1, 4, None, 8, None, True)
    from rich.progress import Progress

    with Progress(disable=True) as bar:
        c = command.measure_symbolic(spatial_monoped("absolute", 4), options, bar)
    c.run["versions"] = comparison.versions(None)
    c.figures = command.draw_figures(c, tmp_path)
    report.write_report(c, tmp_path)
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["model"]["dimension"] == 3
    assert data["coriolis_hessians"]["variables"]["absolute"][12] == "q̇1"
    assert [len(data["coriolis_hessians"][f]) for f in ("absolute", "relative")] == [12, 9]
    assert [data["contacts"][f][0]["jacobian"]["nnz_numeric"] for f in ("absolute", "relative")] == [27, 20]
    assert data["sizes"]["absolute"]["nz"] - data["sizes"]["relative"]["nz"] == 12
    assert sorted(data["figures"]) == ["contact_spy", "coriolis_spy", "operation_counts", "problem_sizes"]
    text = (tmp_path / "report.md").read_text()
    assert "Absolute (12 coordinates, Hessians 24 × 24)" in text
    assert "Relative (9 coordinates, Hessians 18 × 18)" in text
    assert "| q4: body.yaw |" in text and "In 3D the absolute formulation" in text
    assert "x, y and z rows" in text
    for rel in data["figures"].values():
        assert (tmp_path / rel).read_bytes()[:4] == b"\x89PNG"


def spatial_motions() -> dict[str, motion.Motion]:
    """The hand-made motion of test_plot3d in both formulations, as compare's Motion records."""
    out = {}
    for form in ("absolute", "relative"):
        model = spatial_monoped(form)
        q = joint_motion()
        res = result_of(model, absolute_motion(model, q) if form == "absolute" else q, normal=0.3)
        stick = stick_motion(res, model)
        out[form] = motion.Motion(
            formulation=form, status_name="Solve_Succeeded", success=True, iterations=0, objective=0.0,
            solve_time=0.0, t=res.t, joint_angles=q, torques=np.zeros((len(q), 3)),
            points=stick.segments.reshape(len(q), -1, 3), joint_names=tuple(RELATIVE),
            actuator_names=("hip.roll", "hip.pitch", "knee"), trunk=0, ground=0.0,
            contacts=stick.contacts, forces=stick.forces, weight=stick.weight)
    return out


@pytest.mark.slow
def test_compare_motion_pictures_of_a_spatial_model(tmp_path: Path, monkeypatch) -> None:
    from PIL import Image

    motions = spatial_motions()
    assert motions["absolute"].base_coordinates == 3
    gif = motion.write_animation(motions, tmp_path / "motion.gif")
    with Image.open(gif) as im:
        assert im.size == (800, 450) and im.n_frames == len(motions["absolute"].t)
    assert motion.write_filmstrip(motions, tmp_path / "strip.png").read_bytes()[:4] == b"\x89PNG"
    fig = _captured_figure(monkeypatch, lambda: motion.plot_trajectories(motions, Path("t.png")))
    base = fig.axes[1]
    assert base.get_ylabel() == "base position [m]"
    assert [line.get_label() for line in base.get_lines()][:3] == [
        "base.x (absolute)", "base.y (absolute)", "base.z (absolute)"]
