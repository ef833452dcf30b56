"""The 3D viewer in the browser: a ``Scene`` (``absgen.view.scene``) as one self-contained HTML
page drawn by Meshcat (three.js), the ``view`` extra.

``page(scene)`` is the HTML: Meshcat's viewer script (``main.min.js`` of the installed
``meshcat`` package) inlined, then the scene as Meshcat's own commands (``set_object``,
``set_transform``, ``set_animation``, msgpack-encoded as Meshcat's server sends them, here
base64 text in the page, decoded in order when it loads), then a small script of absgen's: the
camera, a bar with play/pause, a time slider and the time, and a legend. No server, no network:
the file opens offline in any browser with WebGL (mail it, put it in a supplement).

Every body is a group whose pose is animated (three.js keyframes: position linear, orientation
slerped between samples at ``scene.SAMPLE_RATE``); its shapes are fixed children. Each force
arrow is a group at its foot, turned onto the force and scaled along it. The ground is a thin
slab at the ground height with grid lines every 0.25 m (Meshcat's own grid and axes are hidden).

Page parameters (the part of the address after ``?``, for scripts and tests): ``t=SECONDS``
starts paused at that time; ``hide=robot`` draws everything but the robot (bodies, feet and
arrows); ``ui=0`` hides absgen's bar and Meshcat's controls. ``window.absgen.seek(t)``,
``.play()``, ``.pause()``, ``.time()`` and ``.showRobot(bool)`` drive it from a console; ``window.absgen.ready`` is
true once the scene is built.

``View`` wraps a page for Python: ``save(path)``, ``open()`` (the default browser, through a
temporary file) and ``_repr_html_`` (an iframe, so ``Result.view(model)`` shows inline in
Jupyter). meshcat is imported only inside the functions.
"""

from __future__ import annotations

import base64
import html
import json
import os
import re
import sys
import tempfile
import webbrowser
from pathlib import Path
from typing import Any

import numpy as np

from absgen.physics.evaluate import check_model_of, recorded_model
from absgen.view import scene as scenes

VIEW_INSTALL = "pip install 'absgen[view]' (in a source checkout: pip install '.[view]')"
ROOT = "/meshcat/absgen"
ARROW_RADIUS_SHARE = 0.009
"""Force-arrow shaft radius, as a share of the view box's longest side."""
GROUND_MARGIN = 10.0
"""m of ground slab beyond the motion's box on every side."""
GRID_STEP, GRID_STEP_LARGE, GRID_MARGIN = 0.25, 0.5, 3.0
"""Grid spacing (m; the large one for a motion longer than 4 m) and its reach beyond the box (m)."""
GRID_WIDTH_SHARE, GRID_COLOUR = 0.002, 0xa4a49a
"""Grid line width as a share of the box's longest side, and its colour."""


class ViewerMissing(ImportError):
    """meshcat (the ``view`` extra) is not installed."""


def _meshcat() -> tuple[Any, Any, Any]:
    """(meshcat.geometry, meshcat.commands, umsgpack), or ViewerMissing naming the extra."""
    try:
        import umsgpack
        from meshcat import commands, geometry
    except ImportError:
        raise ViewerMissing(f"the browser viewer needs meshcat, which is not installed: {VIEW_INSTALL}") from None
    return geometry, commands, umsgpack


def viewer_script() -> str:
    """The text of Meshcat's viewer bundle (three.js, its controls and loaders), from the
    installed package."""
    import meshcat

    return (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


def _quaternion(R: np.ndarray) -> list[float]:
    """three.js quaternion [x, y, z, w] of rotation matrix ``R`` (Shepperd's method)."""
    m = np.asarray(R, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i], q[j], q[k] = 0.25 * s, (m[j, i] + m[i, j]) / s, (m[k, i] + m[i, k]) / s
    return [float(v) for v in q]


def _unwound(quaternions: list[list[float]]) -> list[list[float]]:
    """Each quaternion's sign chosen nearest the one before, so slerp takes the short way."""
    out: list[list[float]] = []
    for q in quaternions:
        if out and float(np.dot(out[-1], q)) < 0:
            q = [-v for v in q]
        out.append(q)
    return out


def _geometry(geom: Any, shape: scenes.Shape) -> Any:
    """The Meshcat geometry of a shape."""
    if shape.kind == "cylinder":
        return geom.Cylinder(shape.size[0], shape.size[1])
    if shape.kind == "sphere":
        return geom.Sphere(shape.size[0])
    if shape.kind == "box":
        return geom.Box(list(shape.size))
    if shape.kind == "mesh" and shape.mesh_format == "triangles":
        vertices, faces = shape.mesh  # type: ignore[misc]
        return geom.TriangularMeshGeometry(vertices, faces)
    raise ValueError(f"unknown shape kind {shape.kind!r}")


def _material(geom: Any, colour: int, opacity: float = 1.0) -> Any:
    return geom.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1.0)


def _track(name: str, kind: str, times: np.ndarray, values: list[list[float]]) -> dict[str, Any]:
    return {"name": f".{name}", "type": kind,
            "keys": [{"time": float(t), "value": v} for t, v in zip(times, values)]}


def scene_commands(scene: scenes.Scene) -> list[dict[str, Any]]:
    """Meshcat's commands (lowered, as its server would send them) that build ``scene``."""
    geom, cmd, _ = _meshcat()
    path = __import__("meshcat.path", fromlist=["Path"]).Path

    def at(*parts: str) -> Any:
        return path(tuple(f"{ROOT}/{'/'.join(parts)}".strip("/").split("/")))

    out: list[dict[str, Any]] = []
    size = scene.size
    for shape in scene.shapes:
        where = at("robot", "bodies", scene.bodies[shape.body], shape.name)
        out.append(cmd.SetObject(_geometry(geom, shape), _material(geom, shape.colour), where).lower())
        pose = shape.pose.copy()
        if shape.kind == "mesh":
            pose[:3, :3] = pose[:3, :3] @ np.diag(shape.scale)
        out.append(cmd.SetTransform(pose, where).lower())
    if scene.ground is not None:
        span = np.maximum(scene.hi[:2] - scene.lo[:2] + 2 * GROUND_MARGIN, 2 * GROUND_MARGIN)
        centre = 0.5 * (scene.hi[:2] + scene.lo[:2])
        slab = 0.01 * size
        ground = geom.MeshBasicMaterial(color=scenes.GROUND_COLOUR)
        out.append(cmd.SetObject(geom.Box([float(span[0]), float(span[1]), slab]), ground, at("ground")).lower())
        out.append(cmd.SetTransform(_translation([centre[0], centre[1], scene.ground - 0.5 * slab - 2e-3 * size]),
                                    at("ground")).lower())
        vertices, faces = grid_lines(scene.lo, scene.hi, scene.ground + 1e-3 * size, size)
        out.append(cmd.SetObject(geom.TriangularMeshGeometry(vertices, faces),
                                 geom.MeshBasicMaterial(color=GRID_COLOUR), at("grid")).lower())
    for meshcat_own in ("Grid", "Axes"):  # a 20 m grid at z = 0 and the world axes: ours instead
        out.append(cmd.SetProperty("visible", False, path((meshcat_own,))).lower())
    animations = [{"path": at("robot", "bodies", name).lower(), "clip": {
        "fps": 1.0, "name": "default", "tracks": [
            _track("position", "vector3", scene.t, [list(map(float, p)) for p in scene.poses[:, b, :3, 3]]),
            _track("quaternion", "quaternion", scene.t,
                   _unwound([_quaternion(R) for R in scene.poses[:, b, :3, :3]]))]}}
        for b, name in enumerate(scene.bodies)]
    if scene.feet is not None and scene.forces is not None and scene.metres_per_newton > 0:
        out += _arrow_objects(scene, geom, cmd, at, size)
        animations += _arrow_animations(scene, at)
    out.append({"type": "set_animation", "animations": animations,
                "options": {"play": True, "repetitions": 1}, "path": ""})
    return out


def grid_lines(lo: np.ndarray, hi: np.ndarray, height: float, size: float) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, faces) of grid lines on the ground as thin flat strips, every ``GRID_STEP``
    (``GRID_STEP_LARGE`` on a box longer than 4 m) over the box and ``GRID_MARGIN`` m around it."""
    step = GRID_STEP_LARGE if size > 4.0 else GRID_STEP
    a, b = lo[:2] - GRID_MARGIN, hi[:2] + GRID_MARGIN
    half = 0.5 * GRID_WIDTH_SHARE * size
    quads = []
    for axis in (0, 1):
        other = 1 - axis
        for c in np.arange(np.ceil(a[axis] / step) * step, b[axis] + 1e-9, step):
            corners = np.zeros((4, 3))
            corners[:, 2] = height
            corners[:, axis] = [c - half, c + half, c + half, c - half]
            corners[:, other] = [a[other], a[other], b[other], b[other]]
            quads.append(corners)
    vertices = np.concatenate(quads) if quads else np.zeros((0, 3))
    base = 4 * np.arange(len(quads))[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]]) if quads else np.zeros((0, 3), dtype=int)
    return vertices, faces


def _translation(p: Any) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = p
    return m


def _arrow_objects(scene: scenes.Scene, geom: Any, cmd: Any, at: Any, size: float) -> list[dict[str, Any]]:
    """Per contact a unit arrow along +y (a shaft and a cone head) in a group that the
    animation turns and stretches; drawn without depth test, so a leg never hides it."""
    out = []
    radius = ARROW_RADIUS_SHARE * size
    material = geom.MeshLambertMaterial(color=scenes.ARROW_COLOUR, opacity=0.9, transparent=True,
                                        depthTest=False)  # drawn over the legs they run along
    for c in range(scene.feet.shape[1]):  # type: ignore[union-attr]
        shaft, head = at("robot", "forces", f"f{c}", "shaft"), at("robot", "forces", f"f{c}", "head")
        out.append(cmd.SetObject(geom.Cylinder(0.8, radius), material, shaft).lower())
        out.append(cmd.SetTransform(_translation([0.0, 0.4, 0.0]), shaft).lower())
        out.append(cmd.SetObject(geom.Cylinder(0.2, radiusTop=0.0, radiusBottom=2.5 * radius), material, head).lower())
        out.append(cmd.SetTransform(_translation([0.0, 0.9, 0.0]), head).lower())
    return out


def _arrow_animations(scene: scenes.Scene, at: Any) -> list[dict[str, Any]]:
    """Each arrow's position (its foot), orientation (+y onto the force) and length (y scale;
    a vanishing force is a vanishing arrow, never a zero scale three.js cannot invert)."""
    clips = []
    for c in range(scene.feet.shape[1]):  # type: ignore[union-attr]
        turns, scales = [], []
        for k in range(len(scene.t)):
            vector = scene.arrow(k, c)
            length = float(np.linalg.norm(vector))
            direction = vector / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])
            turns.append(_quaternion(scenes.rotation_onto_y(direction)))
            scales.append([1.0, max(length, 1e-5), 1.0] if length > 1e-4 else [1e-5, 1e-5, 1e-5])
        feet = [list(map(float, p)) for p in scene.feet[:, c]]  # type: ignore[index]
        clips.append({"path": at("robot", "forces", f"f{c}").lower(), "clip": {
            "fps": 1.0, "name": "default", "tracks": [
                _track("position", "vector3", scene.t, feet),
                _track("quaternion", "quaternion", scene.t, _unwound(turns)),
                _track("scale", "vector3", scene.t, scales)]}})
    return clips


def _settings(scene: scenes.Scene) -> dict[str, Any]:
    """What absgen's script in the page needs: camera (three.js coordinates: x, z, −y of the
    world), duration, node times, title and legend."""
    def three(p: np.ndarray) -> list[float]:
        return [float(p[0]), float(p[2]), float(-p[1])]

    legend = []
    colours = {s.colour for s in scene.shapes}
    midline = "midline" if any(s.colour == scenes.TRUNK for s in scene.shapes) else "bodies"
    for colour, label in ((scenes.TRUNK, "trunk"), (scenes.LEFT, "left side"), (scenes.RIGHT, "right side"),
                          (scenes.MIDDLE, midline), (scenes.FOOT_COLOUR, "contact points")):
        if colour in colours:
            legend.append([f"#{colour:06x}", label])
    if scene.forces is not None and scene.metres_per_newton > 0:
        arrow = scenes.ARROW_PER_WEIGHT * scene.size
        legend.append([f"#{scenes.ARROW_COLOUR:06x}",
                       f"contact force: {arrow:.2f} m = body weight m·g₀ = {scene.weight:.3g} N"])
    return {"camera": three(scene.camera), "target": three(scene.target), "fov": scenes.CAMERA_FOV,
            "duration": scene.duration, "nodes": [float(t) for t in scene.node_t], "title": scene.title,
            "legend": legend, "root": ROOT,
            "follow": f"{ROOT}/robot/bodies/{scene.bodies[0]}" if scene.follow else None}


def page(scene: scenes.Scene) -> str:
    """The self-contained HTML page of ``scene``."""
    _, _, umsgpack = _meshcat()
    blobs = [base64.b64encode(umsgpack.packb(c)).decode("ascii") for c in scene_commands(scene)]
    script = viewer_script().replace("</script", "<\\/script")
    with open(Path(__file__).with_name("browser_page.html"), encoding="utf-8") as f:
        template = f.read()
    values = {"TITLE": html.escape(scene.title), "MESHCAT": script, "COMMANDS": json.dumps(blobs),
              "SETTINGS": json.dumps(_settings(scene)).replace("</", "<\\/")}
    return re.sub(r"\{\{(TITLE|MESHCAT|COMMANDS|SETTINGS)\}\}", lambda m: values[m.group(1)], template)


class View:
    """One page of the browser viewer: ``save(path)``, ``open()``, and inline in Jupyter;
    ``info`` says what the scene holds (``meshes`` drawn from a URDF, ``visual_problems``)."""

    def __init__(self, text: str, title: str, info: dict[str, Any] | None = None) -> None:
        self.html, self.title, self.info = text, title, dict(info or {})
        self.opened = False

    def save(self, path: str | Path) -> Path:
        """Write the page to ``path`` (whole or not at all) and return the path."""
        target = Path(path)
        tmp = target.with_name(f".{target.stem}.{os.getpid()}.partial{target.suffix}")
        try:
            tmp.write_text(self.html, encoding="utf-8")
            os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)
        return target

    def open(self) -> Path:
        """Show the page in the default web browser, through a file in the temporary folder
        (kept: the browser reads it after this returns); returns the file. ``opened`` says
        whether a browser was found (none on a machine without a display)."""
        handle, name = tempfile.mkstemp(prefix="absgen-view-", suffix=".html")
        os.close(handle)
        path = self.save(name)
        self.opened = bool(webbrowser.open(path.as_uri()))
        return path

    def _repr_html_(self) -> str:
        return (f'<iframe srcdoc="{html.escape(self.html, quote=True)}" title="{html.escape(self.title)}" '
                'style="width: 100%; height: 480px; border: none"></iframe>')


def in_notebook() -> bool:
    """Whether Python runs in a Jupyter kernel (where a returned View shows inline)."""
    shell = sys.modules.get("IPython")
    try:
        return bool(shell and shell.get_ipython() and "IPKernelApp" in shell.get_ipython().config)
    except Exception:  # noqa: BLE001 - any odd IPython state means: not a notebook
        return False


def view_result(result: Any, model: Any = None, html_path: str | Path | None = None,
                open_browser: bool | None = None, meshes: bool = True) -> View:
    """The View of ``result`` solved for ``model`` (None: the model file the result records,
    ``Result.model_file``); written to ``html_path`` when given; opened in the browser when
    ``open_browser`` (default: when nothing is written and not in Jupyter). ``meshes``: a URDF
    model's visual meshes (else every model's cylinders). ValueError when ``model`` is not the
    robot the result moved (``check_model_of``: its name, coordinates, contacts and hash)."""
    _meshcat()
    if model is None:
        model = recorded_model(result)
    check_model_of(model, result.layout, "model")
    scene = scenes.build_scene(result, model)
    if meshes:
        from absgen.view.urdf_visuals import with_urdf_visuals

        scene = with_urdf_visuals(scene, model)
    shown = View(page(scene), scene.title, scene.info)
    if html_path is not None:
        shown.save(html_path)
    if open_browser if open_browser is not None else (html_path is None and not in_notebook()):
        where = shown.open()
        if not shown.opened:
            print(f"no web browser to open here; the page is {where}", file=sys.stderr)
    return shown
