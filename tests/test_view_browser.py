"""``absgen view``'s page in a real browser: headless Chromium (tests/chromium.py, the DevTools
protocol on a pipe) opens the self-contained HTML of a drop test from a file, the page is
seeked to two times, and each is photographed with the robot shown and hidden.

- Drawn: the pixels that change when the robot is hidden (the robot's own pixels, whatever the
  background gradient and ground look like) number at least MIN_PIXELS, and at least
  INSIDE_SHARE of them lie inside the box where this file's pinhole projection (three.js's
  perspective camera rebuilt here from the page's camera position, target and field of view)
  puts the robot's body points at that time, padded by the thickest body's drawn radius.
- Moved: from in flight to landed the robot's pixels move down the picture by at least
  MIN_DROP_PIXELS, as the projection says they should, and the two masks differ.
- Clean: the page logged no error (no exception, console.error or failed load), and its time
  label shows the time it was seeked to.

The drop is the spatial monoped's (examples/monoped3d.yaml) on a coarse mesh, 10 nodes over its
0.7 s (the file's 30 nodes take four times as long to solve), solved by CasADi's nlpsol as in
tests/test_examples3d.py (≈ 5 s); the browser renders with SwiftShader (software WebGL, 10–30 s
on this machine for loading the page and four screenshots). Skipped where no Chromium is
installed (Debian: apt-get install -y chromium).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from chromium import Browser, find_chromium

pytest.importorskip("meshcat", reason="the browser viewer needs meshcat (pip install '.[view]')")
from PIL import Image

from absgen.model import parse_model
from absgen.nlp.transcription import transcribe
from absgen.view import browser, scene

pytestmark = pytest.mark.slow
EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "monoped3d.yaml"
NODES = 10
WIDTH, HEIGHT = 960, 600
MIN_PIXELS = 1500
"""The robot covers far more than this at 960 × 600 (measured about 9,000 to 12,000)."""
INSIDE_SHARE = 0.98
MIN_DROP_PIXELS = 40
CHANGED = 24
"""A pixel is the robot's when its R + G + B changes by more than this as the robot is hidden."""


@pytest.fixture(scope="module")
def drop() -> tuple:
    """(model, result) of the drop test on NODES nodes over the file's 0.7 s."""
    from test_examples3d import nlpsol_result

    text = EXAMPLE.read_text().replace("nodes: 30", f"nodes: {NODES}")
    text = text.replace("time_step: 0.02413793103448276", f"time_step: {0.7 / (NODES - 1)!r}")
    model = parse_model(text, str(EXAMPLE), base=EXAMPLE.parent)
    result = nlpsol_result(transcribe(model, "absolute"))
    assert result.status_name == "Solve_Succeeded"
    return model, result


def project(points: np.ndarray, drawn: scene.Scene) -> np.ndarray:
    """Pixel (column, row) of world points (… × 3) in a WIDTH × HEIGHT picture from the page's
    camera: three.js looks from the eye at the target with +y up, its coordinates (x, z, −y) of
    the world's, vertical field of view CAMERA_FOV."""
    def three(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        return np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)

    eye, target = three(drawn.camera), three(drawn.target)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = three(points) - eye
    depth = d @ forward
    half = np.tan(np.radians(scene.CAMERA_FOV) / 2)
    x = (d @ right) / (depth * half * WIDTH / HEIGHT)
    y = (d @ up) / (depth * half)
    return np.stack([(x + 1) / 2 * WIDTH, (1 - y) / 2 * HEIGHT], axis=-1)


def expected_box(drawn: scene.Scene, model, sample: int) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) pixel corners around the robot's body origins, tips and feet at ``sample``."""
    poses = drawn.poses[sample]
    tips = np.array([b.tip for b in model.bodies], dtype=float)
    points = np.concatenate([poses[:, :3, 3], np.einsum("bij,bj->bi", poses[:, :3, :3], tips) + poses[:, :3, 3],
                             drawn.feet[sample]])
    pixels = project(points, drawn)
    thickest = max(s.size[-1] for s in drawn.shapes if s.kind in ("cylinder", "sphere"))
    distance = float(np.linalg.norm(drawn.camera - drawn.target))
    pad = 1.5 * thickest / (distance * np.tan(np.radians(scene.CAMERA_FOV) / 2)) * HEIGHT / 2 + 6
    return pixels.min(axis=0) - pad, pixels.max(axis=0) + pad


def robot_pixels(shown: bytes, hidden: bytes) -> np.ndarray:
    """(row, column) of every pixel that changes when the robot is hidden."""
    a = np.asarray(Image.open(io.BytesIO(shown)).convert("RGB"), dtype=int)
    b = np.asarray(Image.open(io.BytesIO(hidden)).convert("RGB"), dtype=int)
    assert a.shape == (HEIGHT, WIDTH, 3)
    return np.argwhere(np.abs(a - b).sum(axis=-1) > CHANGED)


def test_the_drop_is_drawn_and_moves_in_chromium(drop: tuple, tmp_path: Path) -> None:
    executable = find_chromium()
    if executable is None:
        pytest.skip("no Chromium here: the browser test needs Debian's chromium package "
                    "(apt-get install -y chromium; .ci/run installs it)")
    model, result = drop
    drawn = scene.build_scene(result, model)
    assert not drawn.follow                     # a drop: the camera stays where the projection has it
    page = tmp_path / "drop.html"
    browser.view_result(result, model, page, open_browser=False)
    times = (0.1, float(result.t[-1]))          # in flight; landed
    masks, boxes, centres = [], [], []
    with Browser(executable, WIDTH, HEIGHT) as chrome:
        chrome.open(page.as_uri(), "window.absgen && window.absgen.ready")
        for t in times:
            chrome.evaluate(f"absgen.seek({t})")
            chrome.frames()
            shown = chrome.screenshot()
            assert chrome.evaluate("document.getElementById('absgen-time').textContent").startswith(f"t = {t:.3f} s")
            chrome.evaluate("absgen.showRobot(false)")
            chrome.frames()
            hidden = chrome.screenshot()
            chrome.evaluate("absgen.showRobot(true)")
            (tmp_path / f"t{t:.3f}.png").write_bytes(shown)
            masks.append(robot_pixels(shown, hidden))
            sample = int(np.argmin(abs(drawn.t - t)))
            boxes.append(expected_box(drawn, model, sample))
            centres.append(project(drawn.poses[sample, :, :3, 3], drawn).mean(axis=0))
        errors = chrome.errors()
    assert errors == [], errors
    for t, mask, (lo, hi) in zip(times, masks, boxes):
        assert len(mask) >= MIN_PIXELS, f"t = {t}: only {len(mask)} robot pixels (screenshots in {tmp_path})"
        inside = np.all((mask[:, ::-1] >= lo) & (mask[:, ::-1] <= hi), axis=1)
        assert inside.mean() >= INSIDE_SHARE, (f"t = {t}: {inside.mean():.3f} of the robot's pixels inside "
                                               f"its expected box {lo.round()}–{hi.round()} ({tmp_path})")
    drop_pixels = masks[1][:, 0].mean() - masks[0][:, 0].mean()
    assert centres[1][1] - centres[0][1] >= MIN_DROP_PIXELS        # the projection: it falls on screen
    assert drop_pixels >= MIN_DROP_PIXELS, f"the robot moved {drop_pixels:.0f} px down ({tmp_path})"
    first = {tuple(p) for p in masks[0]}
    assert len(first.symmetric_difference(map(tuple, masks[1]))) > 0.5 * len(first)
