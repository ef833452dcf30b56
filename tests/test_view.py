"""The browser viewer without a browser (tests/test_view_browser.py opens the page in Chromium):
the poses it draws against this file's own kinematics, its interpolation against a cubic, the
page's self-containment, and ``absgen view``'s refusals.

- Poses: the spatial monoped (examples/monoped3d.yaml) on a made-up motion (every coordinate
  moving, the page needs no optimum for this), each body's world rotation and the foot at every
  node against tests/test_examples3d.py's ZXY matrices and two-link foot (rotations written
  apart from absgen's); a planar model in the plane y = 0.
- Between nodes: q follows the cubic Hermite polynomial, which reproduces a cubic motion
  exactly (q = t³ with v = 3t²) and passes through every node.
- Shapes: the trunk's radius read back from its inertia is the model file's 0.05 m; a force of
  one body weight is drawn a quarter of the view box's longest side.
- The page: no element loads anything (no src, href or url() to fetch), every command decodes
  to a Meshcat command, every body is animated.
"""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from test_examples3d import foot, rotations

from absgen.cli.main import main
from absgen.model import load_model, parse_model
from absgen.nlp.kernels import kernel_functions
from absgen.nlp.layout import layout_of
from absgen.nlp.transcription import transcribe
from absgen.runtime import Result

pytest.importorskip("meshcat", reason="the browser viewer needs meshcat (pip install '.[view]')")

from absgen.view import browser, scene

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
NODES = 8


def made_up_result(model, formulation: str, q: np.ndarray, v: np.ndarray, f_n: float = 0.0) -> Result:
    """A Result on the problem's own layout whose q and v are given (N × nq) and every contact
    pushes with ``f_n`` body weights; the rest zero. Not an optimum: the viewer draws any motion."""
    problem = transcribe(model, formulation, nodes=q.shape[0])
    nodes = np.zeros((problem.N, problem.nz))
    nodes[:, problem.node_block("q").slice] = q
    nodes[:, problem.node_block("v").slice] = v
    if model.contacts:
        nodes[:, problem.node_block("f_n").slice] = f_n
    if any(b.name == "s" for b in problem.node):
        nodes[:, problem.node_block("s").slice] = 1.0
    layout = layout_of(problem, kernel_functions(problem))
    return Result(layout=layout, x=nodes.ravel(), g=np.zeros(layout["n_g"]), lam_g=np.zeros(layout["n_g"]),
                  lam_x=np.zeros(layout["n_x"]), params=problem.param_defaults(), status=0,
                  status_name="made up", iterations=0, objective=0.0, constr_viol=0.0, dual_inf=0.0,
                  solve_time=0.0, eval_time=0.0)


@pytest.fixture(scope="module")
def monoped() -> tuple:
    model = load_model(EXAMPLES / "monoped3d.yaml")
    k = np.linspace(0.0, 1.0, NODES)[:, None]
    rng = np.random.default_rng(3)
    q = 0.3 * np.sin(np.pi * k * rng.uniform(0.5, 2.0, 12) + rng.uniform(0, 3, 12))
    q[:, 2] += 1.0                       # the trunk 1 m up
    v = np.gradient(q, axis=0) / 0.05
    return model, made_up_result(model, "absolute", q, v, f_n=1.0), q


def test_poses_at_the_nodes_are_this_files_kinematics(monoped: tuple) -> None:
    model, result, q = monoped
    drawn = scene.build_scene(result, model)
    at_nodes = [int(np.argmin(abs(drawn.t - t))) for t in result.t]
    assert np.allclose(drawn.t[at_nodes], result.t, atol=0, rtol=0)   # every node is a sample
    names = [b.name for b in model.bodies]
    for k, sample in enumerate(at_nodes):
        R = rotations(q[k], "absolute")
        for body, rotation in R.items():
            assert np.allclose(drawn.poses[sample, names.index(body), :3, :3], rotation, atol=1e-12)
        assert np.allclose(drawn.poses[sample, 0, :3, 3], q[k, :3], atol=1e-12)
        assert np.allclose(drawn.feet[sample, 0], foot(q[k], R), atol=1e-12)


def test_between_nodes_a_cubic_is_followed_exactly() -> None:
    t = np.array([0.0, 0.3, 0.5, 1.1])
    q = np.stack([t**3, 2 - t**3], axis=1)
    v = np.stack([3 * t**2, -3 * t**2], axis=1)
    times = scene.sample_times(t, 20.0)
    assert set(t) <= set(times) and np.all(np.diff(times) <= 1 / 20 + 1e-12)
    assert np.allclose(scene.hermite(t, q, v, times), np.stack([times**3, 2 - times**3], axis=1), atol=1e-12)


def test_shapes_and_arrows_are_to_scale(monoped: tuple) -> None:
    model, result, _ = monoped
    drawn = scene.build_scene(result, model)
    trunk = next(s for s in drawn.shapes if s.body == 0 and s.kind == "cylinder")
    assert trunk.size == pytest.approx((0.4 / 2, 0.05))   # tip [0.2, 0, 0]; radius: 0.05 in the file
    weight = 6.0 * 9.81                                     # 5 + 0.6 + 0.4 kg
    side = drawn.size                                        # the framed box's longest side
    assert drawn.weight == pytest.approx(weight)
    assert np.linalg.norm(drawn.arrow(0, 0)) == pytest.approx(0.25 * side)   # f_n = 1 body weight


def test_planar_models_draw_in_the_plane() -> None:
    model = load_model(EXAMPLES / "monoped2d.yaml")
    k = np.linspace(0.0, 1.0, NODES)[:, None]
    q = np.hstack([k, 0.6 + 0.1 * k, 0.2 * k, 0.4 * k, -0.8 * k])
    drawn = scene.build_scene(made_up_result(model, model.formulation, q, np.gradient(q, axis=0)), model)
    assert np.allclose(drawn.poses[..., 1, 3], 0.0) and np.allclose(drawn.feet[..., 1], 0.0)
    assert drawn.camera[1] < drawn.target[1]                # looking at the plane from −y
    assert np.allclose(drawn.poses[0, 0, :3, 3], [0.0, 0.0, 0.6])
    assert drawn.follow and drawn.size < 0.7 * float((drawn.hi - drawn.lo).max())   # 1 m run: it follows


def test_the_page_loads_nothing_and_animates_every_body(monoped: tuple) -> None:
    import umsgpack

    model, result, _ = monoped
    text = browser.view_result(result, model, open_browser=False).html
    ours = re.sub(r"<script>.*?</script>", "", text, count=1, flags=re.DOTALL)   # all but Meshcat's bundle
    assert not re.search(r"<(script|link|img|iframe)[^>]*(src|href)\s*=", text)
    assert "http" not in ours and "url(" not in ours
    blobs = json.loads(re.search(r"var commands = (\[.*?\]);", text).group(1))
    commands = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    assert {c["type"] for c in commands} == {"set_object", "set_transform", "set_property", "set_animation"}
    animated = {a["path"].split("/")[-1] for c in commands if c["type"] == "set_animation" for a in c["animations"]}
    assert animated == {b.name for b in model.bodies} | {"f0"}


def test_view_command_refuses_and_writes(monoped: tuple, tmp_path: Path) -> None:
    _, result, _ = monoped
    saved = tmp_path / "drop.npz"
    result.save(saved)
    runner = CliRunner()
    model_file = str(EXAMPLES / "monoped3d.yaml")
    page = tmp_path / "drop.html"
    help_text = runner.invoke(main, ["view", "--help"]).output
    assert "--html" in help_text and "Examples:" in help_text and "--force" in help_text
    missing = runner.invoke(main, ["view", str(saved), "--html", str(page)])
    assert missing.exit_code == 1 and "--model" in missing.output and not page.exists()
    wrong = runner.invoke(main, ["view", str(saved), "--model", str(EXAMPLES / "monoped2d.yaml"), "--html", str(page)])
    assert wrong.exit_code == 1 and "solved for 'monoped3d'" in wrong.output and not page.exists()
    ok = runner.invoke(main, ["view", str(saved), "--model", model_file, "--html", str(page)])
    assert ok.exit_code == 0, ok.output
    assert page.read_text().startswith("<!DOCTYPE html>") and "monoped3d" in page.read_text()
    page.write_text("mine")
    again = runner.invoke(main, ["view", str(saved), "--model", model_file, "--html", str(page)])
    assert again.exit_code == 1 and "--force" in again.output and page.read_text() == "mine"
    forced = runner.invoke(main, ["view", str(saved), "--model", model_file, "--html", str(page), "--force"])
    assert forced.exit_code == 0 and page.read_text() != "mine"
    onto_input = runner.invoke(main, ["view", str(saved), "--model", model_file, "--html", str(saved), "--force"])
    assert onto_input.exit_code == 1 and saved.stat().st_size > 1000


def test_view_reads_the_model_file_the_result_records_only_while_it_is_that_robot(
        monoped: tuple, tmp_path: Path) -> None:
    """`absgen solve MODEL.yaml --save` records MODEL.yaml (Result.model_file): view finds the
    shapes there without --model, and refuses the file once its robot changed or it is gone."""
    _, result, _ = monoped
    copy = tmp_path / "monoped3d.yaml"
    copy.write_text((EXAMPLES / "monoped3d.yaml").read_text())
    result.model_file = str(copy)
    saved, page = tmp_path / "drop.npz", tmp_path / "drop.html"
    result.save(saved)
    runner = CliRunner()
    ok = runner.invoke(main, ["view", str(saved), "--html", str(page)])
    assert ok.exit_code == 0, ok.output
    assert str(copy) in ok.output and "monoped3d" in page.read_text()
    text = copy.read_text()
    heavier = text.replace("mass: 5.0", "mass: 5.5", 1)
    assert heavier != text
    copy.write_text(heavier)
    changed = runner.invoke(main, ["view", str(saved), "--html", str(page), "--force"])
    assert changed.exit_code == 1 and "changed since" in changed.output
    copy.unlink()
    gone = runner.invoke(main, ["view", str(saved), "--html", str(page), "--force"])
    assert gone.exit_code == 1 and "no longer there" in gone.output and "--model" in gone.output


def test_result_view_writes_a_page_and_shows_inline(monoped: tuple, tmp_path: Path) -> None:
    model, result, _ = monoped
    shown = result.view(model, tmp_path / "r.html")
    assert (tmp_path / "r.html").read_text(encoding="utf-8") == shown.html
    assert shown._repr_html_().startswith("<iframe srcdoc=")


def test_a_model_of_other_bodies_is_refused(monoped: tuple) -> None:
    _, result, _ = monoped
    other = parse_model((EXAMPLES / "monoped3d.yaml").read_text().replace("shank", "calf"), "other.yaml")
    with pytest.raises(ValueError, match="not the one this result was solved for"):
        scene.build_scene(result, other)


class Recorded:
    """The little of a Result that ``scene.build_scene`` reads, for a model whose layout is
    costly to make (a URDF robot's kernels take half a minute): q, v and times, no contacts."""

    status_name = "made up"

    def __init__(self, model, q: np.ndarray, dt: float) -> None:
        self.layout = {"name": model.name, "model": model.name, "formulation": "relative", "contacts": [],
                       "params": [], "bodies": [b.name for b in model.bodies], "force_scale": model.force_scale}
        self.t = dt * np.arange(q.shape[0])
        self.blocks = {"q": q, "v": np.gradient(q, dt, axis=0)}

    def __getitem__(self, name: str) -> np.ndarray:
        return self.blocks[name]


def test_urdf_meshes_sit_where_yourdfpy_puts_the_links() -> None:
    """Solo-12 (example-robot-data): every body drawn with its URDF meshes, and each visual's
    world pose at a bent posture equal to yourdfpy's forward kinematics of the URDF itself."""
    pytest.importorskip("yourdfpy")
    import yourdfpy

    from absgen.model import ModelError
    from absgen.view.urdf_visuals import urdf_of, with_urdf_visuals

    try:
        model = load_model(EXAMPLES / "urdf" / "solo12_drop.yaml")
    except ModelError as exc:
        pytest.skip(f"Solo-12's URDF comes from example-robot-data (the test extra): {exc}")
    angles = np.random.default_rng(5).uniform(-0.8, 0.8, 12)
    q = np.tile(np.concatenate([np.zeros(6), angles]), (2, 1))
    drawn = with_urdf_visuals(scene.build_scene(Recorded(model, q, 0.1), model), model)
    meshes = [s for s in drawn.shapes if s.kind == "mesh"]
    assert drawn.info["visual_problems"] == []
    assert {s.body for s in meshes} == set(range(len(model.bodies)))     # every body has its meshes
    assert not [s for s in drawn.shapes if s.name == "link"]             # and no cylinder left
    path, _ = urdf_of(model)
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False,
                              load_collision_meshes=False)
    coordinates = [c for c in model.coordinate_names if not c.startswith("base.")]
    urdf.update_cfg({name: float(a) for name, a in zip(coordinates, angles)})
    checked = 0
    for shape in meshes:
        link, k = shape.name.removeprefix("visual_").rsplit("_", 1)
        visual = urdf.link_map[link].visuals[int(k)]
        expected = urdf.get_transform(link, urdf.base_link) @ np.asarray(visual.origin)
        assert np.allclose(drawn.poses[0, shape.body] @ shape.pose, expected, atol=1e-9), link
        checked += 1
    assert checked == len(meshes) >= 13


def test_without_html_the_page_goes_to_the_browser(monoped: tuple, tmp_path: Path, monkeypatch) -> None:
    """No --html: a page in the temporary folder handed to the web browser (here a stand-in
    that records the address, then one that finds no browser, as on a machine without display)."""
    import webbrowser

    _, result, _ = monoped
    saved = tmp_path / "drop.npz"
    result.save(saved)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    opened: list[str] = []
    monkeypatch.setattr(webbrowser, "open", lambda url: opened.append(url) or True)
    args = ["view", str(saved), "--model", str(EXAMPLES / "monoped3d.yaml")]
    shown = CliRunner().invoke(main, args)
    assert shown.exit_code == 0 and "opened" in shown.output and len(opened) == 1
    assert Path(opened[0].removeprefix("file://")).read_text().startswith("<!DOCTYPE html>")
    monkeypatch.setattr(webbrowser, "open", lambda url: False)
    headless = CliRunner().invoke(main, args)
    assert headless.exit_code == 0 and "no web browser" in headless.output and "--html" in headless.output


def test_without_meshcat_the_extra_is_named(monoped: tuple, tmp_path: Path, monkeypatch) -> None:
    _, result, _ = monoped
    saved = tmp_path / "drop.npz"
    result.save(saved)
    monkeypatch.setitem(__import__("sys").modules, "meshcat", None)   # import meshcat fails
    refused = CliRunner().invoke(main, ["view", str(saved), "--model", str(EXAMPLES / "monoped3d.yaml")])
    assert refused.exit_code == 1 and "pip install 'absgen[view]'" in refused.output
    with pytest.raises(ImportError, match=r"absgen\[view\]"):
        result.view(load_model(EXAMPLES / "monoped3d.yaml"), tmp_path / "r.html")
    assert not (tmp_path / "r.html").exists()
