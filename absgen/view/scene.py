"""What the browser viewer draws, as plain numbers: every body's shapes and world pose per
sample, the feet and their contact forces, the ground and a camera (``absgen.view.browser`` turns
a ``Scene`` into Meshcat commands and one HTML page).

Poses come from the model's own kinematics (``absgen.physics.coordinates``, as the filmstrips'
points in ``absgen.view.stick`` do), at the nodes and between them: playback samples the motion
at ``SAMPLE_RATE`` and interpolates q per interval by the cubic Hermite polynomial through the
two nodes' q and q̇ = v (the states the collocation holds at both ends), so bodies move on
curves rather than jumping from node to node; contact forces are linear between nodes. The
nodes themselves are always samples, so a seek to a node's time shows that node exactly.

Shapes: every body a cylinder from its origin (parent joint) to its ``Body.tip`` whose radius
is the one its inertia says (r = √(2 I_axis / m), the uniform cylinder's, so a model file's
``radius`` comes back), never thinner than ``MIN_RADIUS_SHARE`` of the robot's size so a thin
leg stays visible; a sphere at every joint and foot. Bodies are coloured by side: left (y > 0 in
the trunk's frame, at the first node) warm, right cool, the floating trunk grey, the midline (and
every other body of a planar or fixed-base model) sea green. A model read from a URDF gets its links' visual meshes instead where they
can be read (``absgen.view.urdf_visuals``).

Force arrows follow ``absgen.view.plot3d``: a force of one body weight m·g₀ is
``ARROW_PER_WEIGHT`` of the view box's longest side, none longer than ``ARROW_MAX`` of it. The
view box is the whole motion's, or for a robot that travels (a sprint) the box of its own poses
carried along with its trunk, which the camera then follows over the ground.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from absgen.view.plot3d import ARROW_MAX, ARROW_PER_WEIGHT, view_box
from absgen.view.stick import contact_force_vectors

SAMPLE_RATE = 60.0
"""Samples per second of motion for playback (every node is a sample too)."""
MIN_RADIUS_SHARE = 0.012
"""Thinnest body drawn, as a share of the view box's longest side."""
TRUNK, LEFT, RIGHT, MIDDLE = 0x8c8c96, 0xe8743b, 0x2f7fd1, 0x5f9e8f
"""Colours (RGB): a floating trunk, bodies on the trunk's left (warm) and right (cool), bodies on
its midline and every body of a fixed-base or planar model."""
JOINT_COLOUR, FOOT_COLOUR, ARROW_COLOUR, GROUND_COLOUR = 0x303030, 0x8e44ad, 0xd62728, 0xd6d6cc
CAMERA_AZIMUTH, CAMERA_ELEVATION = -60.0, 20.0
"""Where the camera starts (degrees, as ``absgen.view.plot3d``: from the robot's front left)."""
CAMERA_FOV = 50.0
"""The camera's vertical field of view, degrees."""
FOLLOW_SHARE = 0.5
"""The camera follows a floating trunk whose way over the ground is longer than this share of the
box of the robot's own poses (a sprint; not a drop), framing that box instead of the whole way."""


@dataclass(frozen=True)
class Shape:
    """One drawn solid fixed to a body: ``kind`` "cylinder" (size: length, radius; along the
    shape frame's y, centred, as three.js draws it), "sphere" (radius,) or "mesh" (``mesh``:
    the file's bytes, ``mesh_format`` "stl" / "obj" / "dae", ``scale`` per axis); ``pose`` is
    the 4 × 4 shape frame in the body frame."""

    body: int
    kind: str
    size: tuple[float, ...]
    pose: np.ndarray
    colour: int
    name: str
    mesh: bytes | None = None
    mesh_format: str | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Scene:
    """A motion ready to draw: sample times t (S,) s, every body's world pose per sample
    (S × nb × 4 × 4), the shapes on the bodies, the feet (S × nc × 3, m) and their world forces
    (S × nc × 3, N) or None, the ground height (None: no contacts), the box of the whole motion
    (lo, hi), the size things are drawn to (the longest side of the box the camera frames: the
    whole motion's, or the robot's own when it travels), the arrow scale (m per N), the camera
    (position and target, world, m) and whether it follows the trunk over the ground."""

    name: str
    title: str
    t: np.ndarray
    node_t: np.ndarray
    bodies: tuple[str, ...]
    poses: np.ndarray
    shapes: tuple[Shape, ...]
    feet: np.ndarray | None
    forces: np.ndarray | None
    weight: float
    ground: float | None
    lo: np.ndarray
    hi: np.ndarray
    size: float
    metres_per_newton: float
    camera: np.ndarray
    target: np.ndarray
    follow: bool
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0

    def arrow(self, sample: int, contact: int) -> np.ndarray:
        """The drawn arrow (3,) of a contact at a sample, m: the force scaled, capped in length."""
        assert self.forces is not None
        vector = self.metres_per_newton * self.forces[sample, contact]
        longest = ARROW_MAX * self.size
        length = float(np.linalg.norm(vector))
        return vector * (longest / length) if length > longest else vector


def pose_function(model: Any, formulation: str) -> Any:
    """A CasADi Function q → (every body's [R | origin] side by side, 3 × 4·nb; every contact
    point, 3 × nc), from the model's kinematics in ``formulation``."""
    import casadi as ca

    from absgen.physics.coordinates import build_coordinates

    coords = build_coordinates(model, formulation)
    blocks = [ca.horzcat(coords.frames[b.name].rotation, coords.frames[b.name].origin) for b in model.bodies]
    feet = [coords.frames[c.body].point(c.point) for c in model.contacts]
    return ca.Function("poses", [coords.q], [ca.horzcat(*blocks), ca.horzcat(*feet) if feet else ca.DM(3, 0)])


def body_poses(model: Any, formulation: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(every body's world pose per row of q, K × nb × 4 × 4; every contact point, K × nc × 3)."""
    fn = pose_function(model, formulation)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    mapped = fn.map(q.shape[0])
    blocks, feet = (np.asarray(v) for v in mapped(q.T))
    nb = len(model.bodies)
    poses = np.zeros((q.shape[0], nb, 4, 4))
    poses[..., 3, 3] = 1.0
    poses[..., :3, :] = blocks.reshape(3, q.shape[0], nb, 4).transpose(1, 2, 0, 3)
    return poses, feet.reshape(3, q.shape[0], -1).transpose(1, 2, 0)


def sample_times(t: np.ndarray, rate: float = SAMPLE_RATE) -> np.ndarray:
    """Every node time and enough between them for ``rate`` samples per second (sorted)."""
    t = np.asarray(t, dtype=float)
    extra = [np.linspace(a, b, max(int(np.ceil((b - a) * rate)), 1) + 1)[1:-1] for a, b in itertools.pairwise(t)]
    return np.unique(np.concatenate([t, *extra])) if len(t) > 1 else t.copy()


def hermite(t: np.ndarray, q: np.ndarray, v: np.ndarray, times: np.ndarray) -> np.ndarray:
    """q at ``times`` by the cubic Hermite polynomial of each interval through both ends' q and v."""
    k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    h = t[k + 1] - t[k]
    s = np.where(h > 0, (times - t[k]) / np.where(h > 0, h, 1.0), 0.0)[:, None]
    h = h[:, None]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * q[k] + h10 * h * v[k] + h01 * q[k + 1] + h11 * h * v[k + 1]


def linear(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """``values`` (N × …) linear in time between nodes, at ``times``."""
    flat = values.reshape(len(t), -1)
    out = np.stack([np.interp(times, t, column) for column in flat.T], axis=-1)
    return out.reshape(len(times), *values.shape[1:])


def body_radius(body: Any, size: float) -> float:
    """The radius of the uniform cylinder with the body's mass and axial moment (about its
    origin → tip direction), at least ``MIN_RADIUS_SHARE`` · size, at most half its length."""
    tip = np.asarray(body.tip, dtype=float)
    length = float(np.linalg.norm(tip))
    axis = tip / length if length > 0 else np.array([0.0, 0.0, -1.0])
    axial = float(axis @ np.asarray(body.inertia_matrix) @ axis)
    radius = float(np.sqrt(max(2.0 * axial / body.mass, 0.0)))
    return float(min(max(radius, MIN_RADIUS_SHARE * size), 0.5 * max(length, 1e-3)))


def cylinder_pose(tip: np.ndarray) -> np.ndarray:
    """The shape frame of a cylinder from the origin to ``tip``: centred on tip/2 with its y
    axis along the tip."""
    length = float(np.linalg.norm(tip))
    pose = np.eye(4)
    pose[:3, 3] = 0.5 * tip
    if length > 0:
        pose[:3, :3] = rotation_onto_y(tip / length)
    return pose


def rotation_onto_y(direction: np.ndarray) -> np.ndarray:
    """A rotation whose y column is the unit vector ``direction``."""
    y = np.asarray(direction, dtype=float)
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def body_colours(model: Any, poses: np.ndarray) -> list[int]:
    """Per body: the floating trunk grey, the others warm on the trunk's left (y > 0 in its
    frame at the first node), cool on its right, sea green on its midline (every body but the
    trunk of a planar model); every body of a model without a floating base sea green."""
    if model.floating_base is None:
        return [MIDDLE] * len(model.bodies)
    if model.dimension == 2:
        return [TRUNK] + [MIDDLE] * (len(model.bodies) - 1)
    trunk = poses[0, 0]
    colours = []
    for b, body in enumerate(model.bodies):
        if b == 0:
            colours.append(TRUNK)
            continue
        centre = poses[0, b, :3, :3] @ np.asarray(body.com) + poses[0, b, :3, 3]
        y = float(trunk[:3, :3].T @ (centre - trunk[:3, 3]) @ np.array([0.0, 1.0, 0.0]))
        colours.append(LEFT if y > 1e-6 else RIGHT if y < -1e-6 else MIDDLE)
    return colours


def model_shapes(model: Any, poses: np.ndarray, size: float) -> list[Shape]:
    """A cylinder per body from origin to tip, a sphere per joint (at each child's origin) and
    per contact point."""
    colours = body_colours(model, poses)
    index = {b.name: i for i, b in enumerate(model.bodies)}
    shapes = []
    for b, body in enumerate(model.bodies):
        tip = np.asarray(body.tip, dtype=float)
        radius = body_radius(body, size)
        shapes.append(Shape(b, "cylinder", (float(np.linalg.norm(tip)), radius), cylinder_pose(tip),
                            colours[b], "link"))
        if b > 0 or model.floating_base is None:  # a floating trunk's origin is no joint
            shapes.append(Shape(b, "sphere", (min(1.3 * radius, 2.0 * MIN_RADIUS_SHARE * size),), np.eye(4),
                                JOINT_COLOUR, "joint"))
    shapes += contact_shapes(model, index, size)
    return shapes


def contact_shapes(model: Any, index: dict[str, int], size: float) -> list[Shape]:
    """A sphere at every contact point, on its body."""
    shapes = []
    for contact in model.contacts:
        pose = np.eye(4)
        pose[:3, 3] = contact.point
        shapes.append(Shape(index[contact.body], "sphere", (1.7 * MIN_RADIUS_SHARE * size,), pose,
                            FOOT_COLOUR, f"contact_{contact.name}"))
    return shapes


def camera(lo: np.ndarray, hi: np.ndarray, planar: bool) -> tuple[np.ndarray, np.ndarray]:
    """(position, target) of a camera that sees the whole box: from the front left and 20°
    above (a planar motion from −y, square on to its plane), at the distance where the box's
    bounding sphere fills the field of view."""
    target = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    distance = 1.0 * radius / np.sin(np.radians(0.5 * CAMERA_FOV))
    azimuth, elevation = (np.radians(-90.0), np.radians(8.0)) if planar else \
        (np.radians(CAMERA_AZIMUTH), np.radians(CAMERA_ELEVATION))
    direction = np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                          np.sin(elevation)])
    return target + distance * direction, target


def build_scene(result: Any, model: Any, rate: float = SAMPLE_RATE) -> Scene:
    """The ``Scene`` of ``result``, solved for ``model`` (the same model: bodies and coordinates
    must match the result's layout)."""
    lay = result.layout
    names = tuple(b.name for b in model.bodies)
    if list(names) != list(lay.get("bodies", names)) or lay.get("model", model.name) != model.name:
        raise ValueError(f"the model {model.name!r} (bodies {', '.join(names)}) is not the one this result "
                         f"was solved for ({lay.get('model')!r}, bodies {', '.join(lay.get('bodies', []))}); "
                         f"give the model file of this result")
    formulation = lay["formulation"]
    node_t = np.asarray(result.t, dtype=float)
    times = sample_times(node_t, rate)
    q, v = np.asarray(result["q"], dtype=float), np.asarray(result["v"], dtype=float)
    q_s = hermite(node_t, q, v, times) if len(node_t) > 1 else q
    poses, feet = body_poses(model, formulation, q_s)
    ground = None
    if lay.get("contacts"):
        has_height = any(p["name"] == "ground_height" for p in lay["params"])
        ground = float(result.param("ground_height")[0]) if has_height else 0.0
    tips = np.einsum("sbij,bj->sbi", poses[..., :3, :3], np.array([b.tip for b in model.bodies], dtype=float))
    points = np.concatenate([poses[..., :3, 3], tips + poses[..., :3, 3]], axis=1)      # S × 2 nb × 3
    lo, hi = view_box(points, ground)
    travel = poses[:, 0, :3, 3] - poses[0, 0, :3, 3]
    travel[:, 2] = 0.0                                  # the trunk's way over the ground
    near_lo, near_hi = view_box(points - travel[:, None, :], ground)
    follow = model.floating_base is not None and \
        float(np.abs(travel).max()) > FOLLOW_SHARE * float((near_hi - near_lo).max())
    view_lo, view_hi = (near_lo, near_hi) if follow else (lo, hi)
    size = float((view_hi - view_lo).max())
    forces = None
    weight = float(lay.get("force_scale") or 0.0)
    if model.contacts:
        node_forces = contact_force_vectors(result, model.dimension)
        if node_forces is not None and model.dimension == 2:  # (x, z) → (x, 0, z)
            node_forces = np.insert(node_forces, 1, 0.0, axis=-1)
        forces = None if node_forces is None else linear(node_t, node_forces, times)
    per_newton = ARROW_PER_WEIGHT * size / weight if weight > 0 else 0.0
    shapes = model_shapes(model, poses, size)
    eye, target = camera(view_lo, view_hi, model.dimension == 2)
    title = f"{lay.get('name', model.name)} ({formulation}): {result.status_name}"
    return Scene(name=str(lay.get("name", model.name)), title=title, t=times, node_t=node_t, bodies=names,
                 poses=poses, shapes=tuple(shapes), feet=feet if model.contacts else None, forces=forces,
                 weight=weight, ground=ground, lo=lo, hi=hi, size=size, metres_per_newton=per_newton, camera=eye,
                 target=target, follow=follow, info={"dimension": model.dimension, "nodes": len(node_t)})


def replace_shapes(scene: Scene, shapes: list[Shape]) -> Scene:
    """The scene with other shapes (a URDF's meshes)."""
    import dataclasses

    return dataclasses.replace(scene, shapes=tuple(shapes))
