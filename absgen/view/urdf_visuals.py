"""A URDF robot's own visual shapes on its absgen bodies, for the browser viewer.

A model read from a URDF (``robot: {urdf: ...}``, ``absgen.model.robot_file``) keeps only the
URDF's file name and SHA-256 (``Model.inputs``). ``with_urdf_visuals(scene, model)`` finds the
URDF again from the model file (``Model.source``, its ``robot.urdf`` and ``package_path``),
checks it is the very file the model was built from (the same SHA-256; otherwise the scene keeps
its cylinders), maps every link to the body that carries it with absgen's own URDF reading
(``absgen.model.urdf``: fixed links merged, each link a frame on its body) and puts each
``<visual>`` there: a ``<mesh>`` (STL, OBJ, DAE: read with trimesh, which yourdfpy brings; its
triangles are sent as they are, ``scale`` applied; textures are not read, so a page never loads a
file), ``<box>``, ``<cylinder>`` (URDF: along z; three.js: along y) or ``<sphere>``, coloured by
the body's side as the cylinders are. A body whose visuals cannot all be read keeps its cylinder
(each such problem is in ``scene.info["visual_problems"]``); the contact spheres stay. Meshes are
data from anywhere: only regular files of at most ``MAX_MESH_BYTES`` each, ``MAX_TOTAL_BYTES`` in
all, are read.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from absgen.view import scene as scenes

MAX_MESH_BYTES = 32 * 1024 * 1024
"""Largest mesh file read."""
MAX_TOTAL_BYTES = 128 * 1024 * 1024
"""Most mesh bytes read for one robot (ANYmal C's visuals are 8 MB of COLLADA)."""
_TO_Y = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
"""Turns three.js's cylinder (along y) onto the URDF's (along z)."""


def urdf_of(model: Any) -> tuple[Path, dict[str, Any]] | None:
    """(the URDF file, the model file's ``robot`` section) of a model read from a URDF, when it
    is still the file the model was built from; else None."""
    if not model.inputs or not model.source:
        return None
    from absgen.model.reading import plain, read_model_file, read_yaml
    from absgen.model.robot_file import resolve

    source = Path(model.source)
    try:
        data = plain(read_yaml(read_model_file(source), str(source)))
    except Exception:  # noqa: BLE001 - the model file moved or changed: no meshes, cylinders instead
        return None
    robot = data.get("robot") if isinstance(data, dict) else None
    if not isinstance(robot, dict) or "urdf" not in robot:
        return None
    path, _ = resolve(str(robot["urdf"]), [str(p) for p in robot.get("package_path", [])], source.parent)
    if path is None or not path.is_file():
        return None
    _, sha256 = model.inputs[0]
    if hashlib.sha256(path.read_bytes()).hexdigest() != sha256:
        return None
    return path, robot


def with_urdf_visuals(scene: scenes.Scene, model: Any) -> scenes.Scene:
    """``scene`` with a URDF model's visuals in place of its bodies' cylinders (unchanged for
    any other model)."""
    found = urdf_of(model)
    if found is None:
        return scene
    path, robot = found
    import yourdfpy

    from absgen.model.urdf import read_urdf

    mapped = read_urdf(path, bool(robot.get("floating_base", False)))
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, build_collision_scene_graph=False,
                              load_meshes=False, load_collision_meshes=False)
    index = {name: b for b, name in enumerate(scene.bodies)}
    colours = {s.body: s.colour for s in scene.shapes if s.name == "link"}
    package_path = [str(p) for p in robot.get("package_path", [])]
    shapes: dict[int, list[scenes.Shape]] = {}
    failed: set[int] = set()
    problems: list[str] = []
    budget = [MAX_TOTAL_BYTES]
    for link_name, link in urdf.link_map.items():
        frame = mapped.frames.get(mapped.renamed.get(link_name, link_name))
        if frame is None or frame.body is None or frame.body not in index:
            continue
        body = index[frame.body]
        on_body = np.eye(4)
        on_body[:3, :3], on_body[:3, 3] = np.array(frame.rotation), frame.point
        for k, visual in enumerate(link.visuals):
            pose = on_body @ (np.eye(4) if visual.origin is None else np.asarray(visual.origin, dtype=float))
            try:
                shape = _shape(visual.geometry, pose, body, colours.get(body, scenes.MIDDLE),
                               f"visual_{link_name}_{k}", path.parent, package_path, budget)
            except (OSError, ValueError) as exc:
                problems.append(f"link {link_name}: {exc}")
                failed.add(body)
                continue
            if shape is not None:
                shapes.setdefault(body, []).append(shape)
    drawn = {b for b in shapes if b not in failed}
    kept = [s for s in scene.shapes if s.body not in drawn or s.name.startswith("contact_")]
    out = scenes.replace_shapes(scene, kept + [s for b in sorted(drawn) for s in shapes[b]])
    out.info["visual_problems"] = problems
    out.info["meshes"] = sum(len(shapes[b]) for b in drawn)
    return out


def _shape(geometry: Any, pose: np.ndarray, body: int, colour: int, name: str, folder: Path,
           package_path: list[str], budget: list[int]) -> scenes.Shape | None:
    """The Shape of one URDF ``<geometry>`` (None for an empty one)."""
    if geometry is None:
        return None
    if geometry.box is not None:
        return scenes.Shape(body, "box", tuple(float(v) for v in geometry.box.size), pose, colour, name)
    if geometry.cylinder is not None:
        size = (float(geometry.cylinder.length), float(geometry.cylinder.radius))
        return scenes.Shape(body, "cylinder", size, pose @ _TO_Y, colour, name)
    if geometry.sphere is not None:
        return scenes.Shape(body, "sphere", (float(geometry.sphere.radius),), pose, colour, name)
    if geometry.mesh is None:
        return None
    vertices, faces = read_mesh(str(geometry.mesh.filename), folder, package_path, budget)
    scale = geometry.mesh.scale
    scale = (1.0, 1.0, 1.0) if scale is None else tuple(float(v) for v in np.broadcast_to(scale, 3))
    return scenes.Shape(body, "mesh", (), pose, colour, name, mesh=(vertices, faces),  # type: ignore[arg-type]
                        mesh_format="triangles", scale=scale)  # type: ignore[arg-type]


def read_mesh(uri: str, folder: Path, package_path: list[str], budget: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(vertices float32 V × 3, faces uint32 F × 3) of the mesh file ``uri`` (relative to the
    URDF's ``folder``, or package://), read with trimesh; ValueError / OSError saying why not."""
    import trimesh

    from absgen.model.robot_file import resolve

    path, why = resolve(uri, package_path, folder)
    if path is None:
        raise ValueError(why)
    size = path.stat().st_size
    if not path.is_file() or size > MAX_MESH_BYTES or size > budget[0]:
        raise ValueError(f"{path}: not a regular file of at most {min(MAX_MESH_BYTES, budget[0])} bytes")
    budget[0] -= size
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False, skip_materials=True)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many kinds for a bad file
        raise ValueError(f"{path}: trimesh cannot read it ({type(exc).__name__}: {exc})") from None
    vertices, faces = np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.uint32)
    if vertices.ndim != 2 or len(faces) == 0 or not np.all(np.isfinite(vertices)):
        raise ValueError(f"{path}: no triangles")
    return vertices, faces
