"""A URDF file as absgen bodies and joints: parsing, refusals, fixed-link merging, frames.

``read_urdf`` reads one URDF (untrusted data: a regular file of at most ``MAX_URDF_BYTES``, no
DOCTYPE or entities, at most ``MAX_ELEMENTS`` XML elements and ``MAX_LINKS`` links; meshes and
every other file it names are never opened) with lxml, hands the same bytes to yourdfpy (the
optional ``urdf`` extra) and returns a :class:`UrdfRobot`: the moving links as bodies in the
spatial model format's plain data (``bodies``, ``joints``: the dicts a ``dimension: 3`` file
holds, so they pass every check a hand-written file does) and every link as a named frame on
the body that carries it.

The mapping (docs/urdf.md):

- a link's frame is its body frame; a moving joint's ``<origin xyz rpy>`` becomes the absgen
  joint's ``parent_point`` and ``orientation`` (R = Rz(y) Ry(p) Rx(r), URDF's fixed-axis rpy),
  its ``<axis>`` the joint's ``axis``, and ``child_point`` is the origin, so with every
  coordinate zero the child's frame is the URDF joint frame;
- ``<inertial>`` (mass, origin with rotation, full tensor) becomes the body's ``mass``, ``com``
  and the tensor turned into the body frame, R I Rᵀ;
- ``fixed`` joints are merged: the child's inertia joins its parent's (parallel-axis theorem,
  tensors turned into the parent's frame) and the child stays a frame on the parent, so a foot
  link can be a contact point;
- ``revolute``, ``continuous`` and ``prismatic`` joints keep their ``<limit>``: lower/upper as
  ``range`` (a revolute range is clamped to [−π, π], and one that covers it is dropped: 3D joint
  angles are read with atan2), ``effort`` > 0 as ``torque_limit`` and ``velocity`` > 0 (with an
  effort) as ``max_speed``;
- ``mimic``, ``planar`` and ``floating`` joints inside the tree, a link with two parents (a
  closed loop), several roots and a moving link without mass or inertia are refused, naming the
  joint or link and its line in the URDF.

A link has no length in a URDF, so each body gets a ``tip``: the farthest of its children's
joint origins and its fixed frames' origins (twice its COM if it has none), and a length |tip|,
at least ``MIN_LINK_LENGTH`` (``(0, 0, −MIN_LINK_LENGTH)`` when everything sits at its origin).
"""

from __future__ import annotations

import hashlib
import io
import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from absgen.runtime.files import FileTooLarge, NotARegularFile, read_regular_file

from .errors import ModelError, ModelProblem
from .joints import joint_types
from .names import RESERVED_NAMES, name_problem

MAX_URDF_BYTES = 8 * 1024 * 1024
"""Largest URDF read, bytes (ANYmal C's is 68 KiB)."""
MAX_ELEMENTS = 100_000
"""Most XML elements in one URDF."""
MAX_LINKS = 512
"""Most links (and as many joints) in one URDF; absgen's own limits on bodies apply after merging."""
MIN_LINK_LENGTH = 0.01
"""m: the shortest length a URDF link gets (the lever arm of ``subtree_length``, the plots)."""
_ONE_AXIS = {kind: next(t.name for t in joint_types(3).values() if not t.is_floating and len(t.coordinates) == 1
                        and t.coordinates[0].kind == kind) for kind in ("rotation", "translation")}
"""absgen's one-axis spatial joint type of each coordinate kind (from the joint table)."""
_BASE_TYPE = next(t.name for t in joint_types(3).values() if t.is_floating)
"""absgen's spatial type of the free base."""
MOVING = {"revolute": _ONE_AXIS["rotation"], "continuous": _ONE_AXIS["rotation"], "prismatic": _ONE_AXIS["translation"]}
"""URDF joint types (the URDF format's words) that become absgen joints, and the absgen type of each."""
REFUSED = {
    "planar": "a planar joint inside the tree is not supported (only the root may float: floating_base: true)",
    "floating": "a floating joint inside the tree is not supported (only the root may float: floating_base: true)",
}


@dataclass(frozen=True)
class Frame:
    """A URDF link as a frame on the absgen body that carries it (``body`` None: on the world):
    its origin ``point`` and rotation ``rotation`` (rows, body from link) in that body's frame."""

    body: str | None
    point: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class UrdfRobot:
    """A URDF read and mapped. bodies / joints: plain model-file data (``dimension: 3``), the
    joints in URDF order, parents first; frames: every link by its absgen name; names: URDF name →
    absgen name for links and joints that had to be renamed; lines: (kind, absgen name) → line
    in the URDF; root: the root link's absgen name; sha256 of the bytes read."""

    path: str
    robot_name: str
    bodies: dict[str, dict[str, Any]]
    joints: dict[str, dict[str, Any]]
    frames: dict[str, Frame]
    root: str
    sha256: str
    renamed: dict[str, str] = field(default_factory=dict)
    lines: dict[tuple[str, str], int] = field(default_factory=dict)
    fixed_joints: tuple[str, ...] = ()


def read_urdf(path: str | Path, floating_base: bool) -> UrdfRobot:
    """The URDF at ``path`` mapped to absgen bodies and joints (see the module docstring);
    ModelError naming the URDF file and line for anything refused."""
    source = str(path)
    try:
        data = read_regular_file(path, MAX_URDF_BYTES)
    except NotARegularFile:
        raise _error(source, None, "cannot read the URDF: it is not a regular file") from None
    except FileTooLarge:
        raise _error(source, None, f"the URDF is larger than {MAX_URDF_BYTES} bytes") from None
    except OSError as exc:
        raise _error(source, None, f"cannot read the URDF: {exc.strerror}") from None
    try:
        import lxml.etree  # noqa: F401 - yourdfpy's own XML library
        import yourdfpy  # noqa: F401
    except ImportError:
        raise _error(source, None, "reading a URDF needs yourdfpy: pip install 'absgen[urdf]'") from None
    root = _safe_xml(data, source)
    robot = _yourdfpy(data, source)
    return _map(robot, root, source, hashlib.sha256(data).hexdigest(), floating_base)


# --------------------------------------------------------------------------------------------
# Reading


def _safe_xml(data: bytes, source: str) -> Any:
    """The lxml root element, refusing DTDs and entities (no file or network access) and huge
    documents; used for line numbers and as the guard before yourdfpy sees the bytes."""
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                             remove_comments=True, remove_pis=True)
    try:
        tree = etree.parse(io.BytesIO(data), parser)
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if isinstance(exc.lineno, int) else None
        raise _error(source, line, f"not well-formed XML: {exc.msg}") from None
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        raise _error(source, 1, "a URDF with a DOCTYPE or entities is refused (absgen reads plain URDF only)")
    root = tree.getroot()
    for count, element in enumerate(root.iter(), start=1):
        if not isinstance(element.tag, str):
            raise _error(source, element.sourceline, "entity references are refused")
        if count > MAX_ELEMENTS:
            raise _error(source, element.sourceline, f"more than {MAX_ELEMENTS} XML elements")
    if root.tag != "robot":
        raise _error(source, root.sourceline, f"the root element is <{root.tag}>, expected <robot>")
    links = root.findall("link")
    if len(links) > MAX_LINKS or len(root.findall("joint")) > MAX_LINKS:
        raise _error(source, root.sourceline, f"more than {MAX_LINKS} links or joints")
    return root


def _yourdfpy(data: bytes, source: str) -> Any:
    """yourdfpy's model of the bytes, with no mesh, scene graph or other file loaded."""
    import yourdfpy

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return yourdfpy.URDF.load(io.BytesIO(data), build_scene_graph=False, build_collision_scene_graph=False,
                                      load_meshes=False, load_collision_meshes=False,
                                      filename_handler=_no_files).robot
        except Exception as exc:  # noqa: BLE001 - yourdfpy raises bare exceptions for malformed URDFs
            raise _error(source, None, f"yourdfpy cannot read the URDF: {exc}") from None


def _no_files(fname: str) -> str:
    """yourdfpy's filename handler: meshes are never read, so no name resolves to a file."""
    return ""


# --------------------------------------------------------------------------------------------
# Mapping


def _map(robot: Any, root: Any, source: str, sha256: str, floating_base: bool) -> UrdfRobot:
    """Names, tree, refusals, merging and the plain data of every body and joint."""
    link_lines = {e.get("name"): e.sourceline for e in root.findall("link")}
    joint_lines = {e.get("name"): e.sourceline for e in root.findall("joint")}
    links = {link.name: link for link in robot.links}
    rename, joint_names = _names(robot, source, link_lines, joint_lines)
    parent_joint: dict[str, Any] = {}
    for joint in robot.joints:
        where = joint_lines.get(joint.name)
        for end in (joint.parent, joint.child):
            if end not in links:
                raise _error(source, where, f"joint {joint.name}: link {end!r} is not defined")
        if joint.child in parent_joint:
            raise _error(source, where, f"joint {joint.name}: link {joint.child} already has parent joint "
                                        f"{parent_joint[joint.child].name}: a closed loop, which absgen refuses")
        if joint.mimic is not None:
            raise _error(source, where, f"joint {joint.name}: mimic joints are not supported (remove the <mimic> "
                                        f"element to make it an independent joint)")
        if joint.type in REFUSED:
            raise _error(source, where, f"joint {joint.name}: {REFUSED[joint.type]}")
        if joint.type not in MOVING and joint.type != "fixed":
            raise _error(source, where, f"joint {joint.name}: unknown joint type {joint.type!r}")
        parent_joint[joint.child] = joint
    _check_numbers(robot, source, link_lines, joint_lines)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        raise _error(source, None, f"expected one root link, found {len(roots)}: {', '.join(roots) or 'none'} "
                                   f"(a cycle of joints, or several trees)")
    children: dict[str, list[Any]] = {name: [] for name in links}
    for joint in robot.joints:
        children[joint.parent].append(joint)
    mapper = _Mapper(links, children, rename, joint_names, source, link_lines, joint_lines)
    mapper.walk(roots[0], floating_base)
    if len(mapper.seen) != len(links):
        raise _error(source, None, "some links are not reachable from the root (a cycle of joints)")
    bodies = {name: mapper.body_data(name) for name in mapper.bodies}
    lines = {**{("link", rename[n]): line for n, line in link_lines.items() if n in rename},
             **{("joint", joint_names[n]): line for n, line in joint_lines.items() if n in joint_names}}
    return UrdfRobot(path=source, robot_name=str(robot.name), bodies=bodies, joints=mapper.joints,
                     frames=mapper.frames, root=rename[roots[0]], sha256=sha256,
                     renamed={k: v for k, v in {**rename, **joint_names}.items() if k != v}, lines=lines,
                     fixed_joints=tuple(mapper.fixed))


class _Mapper:
    """One depth-first walk from the root: each link's owner body and pose in it, the merged
    inertias, and the absgen joints."""

    def __init__(self, links: dict[str, Any], children: dict[str, list[Any]], rename: dict[str, str],
                 joint_names: dict[str, str], source: str, link_lines: dict[str, int],
                 joint_lines: dict[str, int]) -> None:
        self.links, self.children, self.rename, self.source = links, children, rename, source
        self.joint_names = joint_names
        self.link_lines, self.joint_lines = link_lines, joint_lines
        self.frames: dict[str, Frame] = {}
        self.bodies: dict[str, list[tuple[float, np.ndarray, np.ndarray]]] = {}
        self.points: dict[str, list[np.ndarray]] = {}
        self.joints: dict[str, dict[str, Any]] = {}
        self.fixed: list[str] = []
        self.seen: set[str] = set()

    def walk(self, root: str, floating_base: bool) -> None:
        """Map the tree below ``root``: a body on a floating base, or welded to the world."""
        stack: list[tuple[str, str | None, np.ndarray]] = []
        if floating_base:
            name = self.rename[root]
            if name == "world":
                raise _error(self.source, self.link_lines.get(root), "the root link is called 'world': the URDF "
                                                                     "welds the robot to the world; use floating_base: false")
            self._new_body(name)
            taken = set(self.joint_names.values())
            base = next(n for n in ("base", "root", "floating_base", "base_joint") if n not in taken)
            self.joints[base] = {"type": _BASE_TYPE, "parent": "world", "child": name}
            stack.append((root, name, np.eye(4)))
        else:
            stack.append((root, None, np.eye(4)))
        while stack:
            link, owner, pose = stack.pop()
            self.seen.add(link)
            self._add_link(link, owner, pose)
            below = [self._joint(joint, owner, pose) for joint in self.children[link]]
            stack.extend(reversed(below))

    def _joint(self, joint: Any, owner: str | None, pose: np.ndarray) -> tuple[str, str | None, np.ndarray]:
        """The child link's (name, owner, pose in the owner's frame) after ``joint``, recording an
        absgen joint when it moves."""
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        placed = pose @ origin
        if joint.type == "fixed":
            self.fixed.append(self.joint_names[joint.name])
            return joint.child, owner, placed
        child = self.rename[joint.child]
        self._new_body(child)
        if owner is not None:
            self.points[owner].append(placed[:3, 3])
        self.joints[self.joint_names[joint.name]] = self._joint_data(joint, owner, placed)
        return joint.child, child, np.eye(4)

    def _joint_data(self, joint: Any, owner: str | None, placed: np.ndarray) -> dict[str, Any]:
        """The model-file entry of a moving joint."""
        where = self.joint_lines.get(joint.name)
        axis = np.array([1.0, 0.0, 0.0] if joint.axis is None else joint.axis, dtype=float)
        if not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-12:
            raise _error(self.source, where, f"joint {joint.name}: axis {axis.tolist()} is not a direction")
        kind = MOVING[joint.type]
        spec: dict[str, Any] = {
            "type": kind, "parent": "world" if owner is None else owner, "child": self.rename[joint.child],
            "parent_point": _vector(placed[:3, 3]), "child_point": [0.0, 0.0, 0.0],
            "orientation": {"matrix": [_vector(row) for row in _rotation(placed[:3, :3])]},
            "axis": _vector(axis / np.linalg.norm(axis)), "actuated": True,
        }
        limit = joint.limit
        if limit is not None and joint.type != "continuous":
            bounds = _range(kind, limit.lower, limit.upper)
            if bounds is not None:
                spec["range"] = bounds
        if limit is not None and limit.effort is not None and limit.effort > 0 and math.isfinite(limit.effort):
            spec["torque_limit"] = float(limit.effort)
            if limit.velocity is not None and limit.velocity > 0 and math.isfinite(limit.velocity):
                spec["max_speed"] = float(limit.velocity)
        return spec

    def _new_body(self, name: str) -> None:
        self.bodies[name] = []
        self.points[name] = []

    def _add_link(self, link: str, owner: str | None, pose: np.ndarray) -> None:
        """Record ``link`` as a frame on ``owner`` and its inertia in the owner's frame."""
        self.frames[self.rename[link]] = Frame(owner, tuple(_vector(pose[:3, 3])),  # type: ignore[arg-type]
                                               tuple(tuple(_vector(r)) for r in pose[:3, :3]))
        if owner is None:
            return
        if pose is not None and self.rename[link] != owner:
            self.points[owner].append(pose[:3, 3])
        inertial = self.links[link].inertial
        if inertial is None or inertial.mass is None or inertial.mass < 0:
            return  # a massless link's rotational inertia (Bolt's feet have one) still counts
        local = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
        placed = pose @ local
        tensor = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
        R = placed[:3, :3]
        self.bodies[owner].append((float(inertial.mass), placed[:3, 3], R @ tensor @ R.T))

    def body_data(self, name: str) -> dict[str, Any]:
        """The model-file entry of body ``name``: the merged mass, COM and tensor, and a tip."""
        parts = self.bodies[name]
        mass = sum(m for m, _, _ in parts)
        urdf_name = next(k for k, v in self.rename.items() if v == name)
        if mass <= 0:
            raise _error(self.source, self.link_lines.get(urdf_name),
                         f"link {urdf_name}: a moving link needs a mass > 0 (its own <inertial> or that of a "
                         f"link fixed to it); absgen cannot move a massless body")
        com = sum(m * c for m, c, _ in parts) / mass
        inertia = np.zeros((3, 3))
        for m, c, tensor in parts:
            d = c - com
            inertia += tensor + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
        inertia = 0.5 * (inertia + inertia.T)
        if np.linalg.eigvalsh(inertia)[0] <= 0:
            raise _error(self.source, self.link_lines.get(urdf_name),
                         f"link {urdf_name}: its inertia (with the links fixed to it) {inertia.round(12).tolist()} "
                         f"is not positive definite; absgen's spatial bodies need one")
        tip = self._tip(name, com)
        return {"mass": mass, "com": _vector(com), "inertia": [_vector(r) for r in inertia], "tip": _vector(tip)}

    def _tip(self, name: str, com: np.ndarray) -> np.ndarray:
        """The farthest child joint origin or fixed frame, else 2·COM, at least MIN_LINK_LENGTH long."""
        candidates = [p for p in self.points[name] if np.linalg.norm(p) > 0]
        if not candidates and np.linalg.norm(com) > 0:
            candidates = [2 * com]
        if not candidates:
            return np.array([0.0, 0.0, -MIN_LINK_LENGTH])
        tip = max(candidates, key=lambda p: float(np.linalg.norm(p)))
        length = float(np.linalg.norm(tip))
        return tip if length >= MIN_LINK_LENGTH else tip * (MIN_LINK_LENGTH / length)


def _check_numbers(robot: Any, source: str, link_lines: dict[str, int], joint_lines: dict[str, int]) -> None:
    """ModelError for a NaN anywhere, or an infinity outside a joint limit (where it means none)."""
    for link in robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        values = [inertial.mass or 0.0, *_flat(inertial.origin), *_flat(inertial.inertia)]
        if not all(math.isfinite(v) for v in values):
            raise _error(source, link_lines.get(link.name), f"link {link.name}: <inertial> holds a number that is "
                                                            f"not finite; give finite mass, origin and inertia")
    for joint in robot.joints:
        limit = joint.limit
        limits = [] if limit is None else [limit.lower, limit.upper, limit.effort, limit.velocity]
        if not all(math.isfinite(v) for v in [*_flat(joint.origin), *_flat(joint.axis)]) or \
                any(v is not None and math.isnan(v) for v in limits):
            raise _error(source, joint_lines.get(joint.name), f"joint {joint.name}: its origin, axis or limit holds a "
                                                              f"number that is not finite (or not a number)")


def _flat(values: Any) -> list[float]:
    return [] if values is None else [float(v) for v in np.asarray(values, dtype=float).ravel()]


def _range(kind: str, lower: float | None, upper: float | None) -> list[float] | None:
    """A URDF lower/upper as an absgen range: None without both or when lower ≥ upper (CAD
    exporters write lower = upper = 0 for "no limit"); a revolute one clamped to [−π, π] and
    dropped when it covers it."""
    if lower is None or upper is None or not (math.isfinite(lower) and math.isfinite(upper)) or lower >= upper:
        return None
    if kind == _ONE_AXIS["rotation"]:
        lower, upper = max(lower, -math.pi), min(upper, math.pi)
        if lower <= -math.pi and upper >= math.pi:
            return None
    return [float(lower), float(upper)]


def _rotation(matrix: np.ndarray) -> np.ndarray:
    """The nearest exact rotation (URDF rpy in floating point is orthonormal to ~1e-16)."""
    u, _, vt = np.linalg.svd(matrix)
    return u @ vt


def _vector(values: Any) -> list[float]:
    """Plain floats, with −0.0 and round-off below 1e-15 as exact zeros (stable model files)."""
    return [0.0 if abs(float(v)) < 1e-15 else float(v) for v in values]


_INVALID = re.compile(r"[^A-Za-z0-9]+")


def absgen_name(name: str) -> str:
    """A URDF name made an absgen name (``absgen.model.names``): runs of other characters become
    one underscore, leading and trailing ones go, a name starting with a digit gets ``n``, a
    keyword gets ``_urdf``, and a long one is cut to 48 characters."""
    text = _INVALID.sub("_", name).strip("_") or "unnamed"
    if not text[0].isalpha():
        text = "n" + text
    if text in RESERVED_NAMES:
        text += "_urdf"
    return text[:48].rstrip("_")


def _names(robot: Any, source: str, link_lines: dict[str, int],
           joint_lines: dict[str, int]) -> tuple[dict[str, str], dict[str, str]]:
    """URDF name → absgen name for every link, and for every joint; ModelError if two collide."""
    both: tuple[dict[str, str], dict[str, str]] = ({}, {})
    for kind, items, lines, rename in (("link", robot.links, link_lines, both[0]),
                                       ("joint", robot.joints, joint_lines, both[1])):
        taken: dict[str, str] = {}
        for item in items:
            new = absgen_name(item.name)
            if name_problem(new) is not None or new in taken:
                raise _error(source, lines.get(item.name), f"{kind} {item.name!r}: its absgen name {new!r} is "
                                                          f"{'taken by ' + repr(taken.get(new)) if new in taken else 'invalid'}")
            taken[new] = item.name
            rename[item.name] = new
    return both


def _error(source: str, line: int | None, message: str) -> ModelError:
    return ModelError([ModelProblem(source, line, "", message)])
