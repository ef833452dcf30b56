#!/usr/bin/env python3
"""Size and write time of ``absgen view``'s self-contained page for saved results, and (with
``--screenshot``) a picture of it from headless Chromium, as docs/viewer.md shows.

For every RESULT=MODEL pair: the time of ``absgen.view.browser.view_result`` (the scene: poses at
60 samples per second through the model's kinematics, the URDF's meshes where there are some,
Meshcat's commands, the page), its parts split out (scene, commands, page text, write), median of
``--repeats``, and the page's size in bytes, of which Meshcat's viewer bundle is the fixed part.

    .venv/bin/absgen solve examples/quadruped3d.yaml --save quadruped3d_drop.npz
    .venv/bin/python benchmarks/bench_view.py quadruped3d_drop.npz=examples/quadruped3d.yaml \\
        --screenshot docs/figures/quadruped3d_drop_view.png --at 0.3

The screenshot uses tests/chromium.py (Chromium over the DevTools pipe, software WebGL).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def measure(result_file: str, model_file: str, repeats: int) -> dict[str, float]:
    from absgen.model import load_model
    from absgen.runtime import Result
    from absgen.view import browser, scene, urdf_visuals

    result, model = Result.load(result_file), load_model(model_file)
    parts: dict[str, list[float]] = {k: [] for k in ("scene", "meshes", "page", "write", "total")}
    size = 0
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(repeats):
            t0 = time.perf_counter()
            drawn = scene.build_scene(result, model)
            t1 = time.perf_counter()
            drawn = urdf_visuals.with_urdf_visuals(drawn, model)
            t2 = time.perf_counter()
            text = browser.page(drawn)
            t3 = time.perf_counter()
            path = browser.View(text, drawn.title).save(Path(folder) / "page.html")
            t4 = time.perf_counter()
            size = path.stat().st_size
            for key, value in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0)):
                parts[key].append(value)
    bundle = len(browser.viewer_script().encode())
    return {**{k: statistics.median(v) for k, v in parts.items()}, "bytes": size, "bundle": bundle,
            "samples": len(drawn.t), "nodes": len(drawn.node_t), "shapes": len(drawn.shapes)}


def screenshot(result_file: str, model_file: str, out: str, at: float, size: tuple[int, int]) -> None:
    sys.path.insert(0, str(REPO / "tests"))
    from chromium import Browser, find_chromium

    from absgen.model import load_model
    from absgen.runtime import Result
    from absgen.view import browser

    executable = find_chromium()
    if executable is None:
        raise SystemExit("no Chromium: apt-get install -y chromium")
    with tempfile.TemporaryDirectory() as folder:
        page = Path(folder) / "page.html"
        browser.view_result(Result.load(result_file), load_model(model_file), page, open_browser=False)
        with Browser(executable, *size) as chrome:
            chrome.open(page.as_uri(), "window.absgen && window.absgen.ready")
            chrome.evaluate(f"absgen.seek({at})")
            chrome.frames()
            Path(out).write_bytes(chrome.screenshot())
            errors = chrome.errors()
    print(f"wrote {out} (t = {at} s); page errors: {errors or 'none'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("pairs", nargs="+", metavar="RESULT.npz=MODEL.yaml")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--screenshot", metavar="FILE.png", help="picture of the first pair's page")
    parser.add_argument("--at", type=float, default=0.0, help="time of the picture, s")
    parser.add_argument("--size", default="960x600", help="picture size, WIDTHxHEIGHT pixels")
    args = parser.parse_args()
    print("| result | nodes | samples | shapes | page (MB) | of it Meshcat's bundle (MB) | scene (s) | meshes (s) "
          "| commands + page (s) | write (s) | total (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for pair in args.pairs:
        result_file, model_file = pair.split("=", 1)
        m = measure(result_file, model_file, args.repeats)
        print(f"| {Path(result_file).name} | {m['nodes']} | {m['samples']} | {m['shapes']} | {m['bytes'] / 1e6:.2f} "
              f"| {m['bundle'] / 1e6:.2f} | {m['scene']:.2f} | {m['meshes']:.2f} | {m['page']:.2f} "
              f"| {m['write']:.3f} | {m['total']:.2f} |")
    if args.screenshot:
        result_file, model_file = args.pairs[0].split("=", 1)
        width, height = (int(v) for v in args.size.split("x"))
        screenshot(result_file, model_file, args.screenshot, args.at, (width, height))


if __name__ == "__main__":
    main()
