"""A model file that names a URDF: ``robot: {urdf: ..., floating_base: ..., package_path: [...]}``.

``expand_robot`` turns such a file's plain data into an ordinary ``dimension: 3`` model file's
(bodies and joints from the URDF, ``absgen.model.urdf``), so the loader then checks and builds it
like any other. What the YAML adds (docs/urdf.md):

- ``joints.<name>``: overrides of a URDF joint's ``actuated``, ``torque_limit``, ``range`` and
  ``max_speed`` (``null`` removes the URDF's value); the floating base (``base``) takes ``range``;
- ``contacts.<name>``: ``link`` (any URDF link, fixed links included: they are frames on the body
  that carries them) with an optional ``point`` offset in that link's frame and ``friction``;
  ``body`` with ``point`` names an absgen body as in any 3D file;
- ``name``, ``formulation``, ``gravity``, ``task`` as in any file; ``dimension`` is 3 or absent,
  and ``bodies`` is refused (they come from the URDF).

Paths are relative to the model file's folder. ``package://NAME/REST`` is looked up as
``DIR/NAME/REST`` in each ``package_path`` folder in turn, then in the folders of the
``ROS_PACKAGE_PATH`` environment variable and in ``cmeel.prefix/share`` of every site-packages
folder (where pip installs example-robot-data: ``package://example-robot-data/robots/...``);
only the one URDF named is opened.
"""

from __future__ import annotations

import copy
import math
import os
import site
import sysconfig
from pathlib import Path
from typing import Any

from .errors import Issue
from .joints import joint_type
from .urdf import UrdfRobot, read_urdf

ROBOT_FIELDS = ("urdf", "floating_base", "package_path")
OVERRIDE_FIELDS = ("actuated", "torque_limit", "range", "max_speed")
"""The fields of ``joints.<name>`` a robot file may set on a URDF joint."""
TOP_LEVEL = ("name", "dimension", "formulation", "gravity", "robot", "joints", "contacts", "task")
MAX_PACKAGE_PATH = 32


def expand_robot(data: dict[str, Any], source: str, base: Path) -> tuple[dict[str, Any], UrdfRobot | None,
                                                                          list[Issue]]:
    """(the file as an ordinary 3D model file's data, the URDF read, problems in the YAML).

    ``base`` is the folder paths are relative to. A problem in the URDF itself raises the URDF's
    ModelError (its file and line); problems in the YAML come back as issues, with the data
    unexpanded when the URDF could not be named."""
    issues: list[Issue] = []
    robot = data["robot"]
    for key in data:
        if key not in TOP_LEVEL:
            hint = " (a robot file takes its bodies from the URDF)" if key == "bodies" else ""
            issues.append(((key,), (f"unknown field {key!r} in a model file with 'robot'{hint}; allowed: "
                                    f"{', '.join(TOP_LEVEL)}")))
    if data.get("dimension", 3) != 3:
        issues.append((("dimension",), "a URDF model is spatial: dimension must be 3 (or left out)"))
    if not isinstance(robot, dict):
        return data, None, [*issues, (("robot",), ("expected a mapping {urdf: path, floating_base: bool, "
                                                   "package_path: [folders]}"))]
    issues += _robot_issues(robot)
    if issues:
        return data, None, issues
    path, problem = resolve(str(robot["urdf"]), [str(p) for p in robot.get("package_path", [])], base)
    if path is None:
        return data, None, [(("robot", "urdf"), problem)]
    urdf = read_urdf(path, bool(robot.get("floating_base", False)))
    expanded = {k: copy.deepcopy(v) for k, v in data.items() if k not in ("robot", "joints", "contacts")}
    expanded["dimension"] = 3
    expanded["bodies"] = urdf.bodies
    joints, joint_issues = _joints(urdf, data.get("joints", {}))
    contacts, contact_issues = _contacts(urdf, data.get("contacts", {}))
    expanded["joints"] = joints
    if contacts:
        expanded["contacts"] = contacts
    return expanded, urdf, [*joint_issues, *contact_issues]


def _robot_issues(robot: dict[str, Any]) -> list[Issue]:
    issues: list[Issue] = []
    for key in robot:
        if key not in ROBOT_FIELDS:
            issues.append((("robot", key), f"unknown field {key!r}; allowed: {', '.join(ROBOT_FIELDS)}"))
    if not isinstance(robot.get("urdf"), str) or not robot.get("urdf"):
        issues.append((("robot", "urdf"), "expected the URDF's path (relative to this file) or a package:// URI"))
    if "floating_base" in robot and not isinstance(robot["floating_base"], bool):
        issues.append((("robot", "floating_base"), "expected true (the root link floats) or false (welded to the world)"))
    folders = robot.get("package_path", [])
    if not isinstance(folders, list) or not all(isinstance(p, str) and p for p in folders) \
            or len(folders) > MAX_PACKAGE_PATH:
        issues.append((("robot", "package_path"), (f"expected a list of at most {MAX_PACKAGE_PATH} folders "
                                                   f"(relative to this file) holding ROS packages")))
    return issues


def resolve(uri: str, package_path: list[str], base: Path) -> tuple[Path | None, str]:
    """(the file ``uri`` names, "") or (None, why not): a path relative to ``base``, or
    ``package://NAME/REST`` found as DIR/NAME/REST in the first ``package_path`` folder
    (relative to ``base``) that has it. No '..' is allowed inside a package URI."""
    uri = uri.removeprefix("file://")
    if not uri.startswith("package://"):
        return base / Path(uri).expanduser(), ""
    rest = uri[len("package://"):]
    parts = rest.split("/")
    if len(parts) < 2 or any(p in ("", ".", "..") for p in parts):
        return None, f"{uri!r}: expected package://PACKAGE/PATH without '..'"
    folders = [base / Path(folder).expanduser() for folder in package_path] + default_package_path()
    tried = []
    for folder in folders:
        candidate = folder / Path(*parts)
        tried.append(str(candidate))
        if candidate.is_file():
            return candidate, ""
    return None, (f"{uri!r}: package {parts[0]!r} has no such file in robot.package_path, ROS_PACKAGE_PATH or "
                  f"an installed cmeel.prefix/share (tried {', '.join(tried) or 'nothing'}); add its folder to "
                  f"robot.package_path")


def default_package_path() -> list[Path]:
    """The folders searched after ``robot.package_path``: ROS_PACKAGE_PATH's, then every
    site-packages folder's ``cmeel.prefix/share`` that exists (pip-installed robot packages)."""
    folders = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    sites = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()]
    for folder in dict.fromkeys(sites):
        share = Path(folder) / "cmeel.prefix" / "share"
        if share.is_dir():
            folders.append(share)
    return folders


def _joints(urdf: UrdfRobot, overrides: Any) -> tuple[dict[str, dict[str, Any]], list[Issue]]:
    """The URDF's joints with the file's overrides applied (null removes a field)."""
    joints = copy.deepcopy(urdf.joints)
    if not isinstance(overrides, dict):
        return joints, [(("joints",), ("expected a mapping: URDF joint name -> {actuated, torque_limit, range, "
                                       "max_speed}"))]
    issues: list[Issue] = []
    by_urdf_name = {**{v: v for v in joints}, **{k: v for k, v in urdf.renamed.items() if v in joints}}
    for name, spec in overrides.items():
        target = by_urdf_name.get(name)
        if target is None:
            fixed = " (a fixed joint: it has no coordinate)" if name in urdf.fixed_joints else ""
            issues.append((("joints", name), (f"no moving joint {name!r} in the URDF{fixed}; its joints: "
                                              f"{', '.join(joints)}")))
            continue
        if not isinstance(spec, dict):
            issues.append((("joints", name), f"expected a mapping of {', '.join(OVERRIDE_FIELDS)}"))
            continue
        entry = joints[target]
        allowed = ("range",) if joint_type(entry["type"], 3).is_floating else OVERRIDE_FIELDS
        for key, value in spec.items():
            if key not in allowed:
                issues.append((("joints", name, key), (f"a URDF joint takes only {', '.join(allowed)} here; "
                                                       f"the rest comes from the URDF")))
            elif value is None:
                entry.pop(key, None)
            else:
                entry[key] = copy.deepcopy(value)
        if not entry.get("actuated", True):
            entry.pop("torque_limit", None)
            entry.pop("max_speed", None)
    return joints, issues


def _contacts(urdf: UrdfRobot, contacts: Any) -> tuple[dict[str, dict[str, Any]], list[Issue]]:
    """Contacts with ``link`` made ``body`` + ``point`` in that body's frame."""
    if not isinstance(contacts, dict):
        return {}, [(("contacts",), "expected a mapping: contact name -> {link, point, friction}")]
    out: dict[str, dict[str, Any]] = {}
    issues: list[Issue] = []
    frames = {**urdf.frames, **{k: urdf.frames[v] for k, v in urdf.renamed.items() if v in urdf.frames}}
    for name, spec in contacts.items():
        if not isinstance(spec, dict) or "link" not in spec:
            out[name] = copy.deepcopy(spec)
            continue
        spec = dict(spec)
        link = spec.pop("link")
        if "body" in spec:
            issues.append((("contacts", name, "body"), "give either link (a URDF link) or body, not both"))
        frame = frames.get(link) if isinstance(link, str) else None
        if frame is None:
            issues.append((("contacts", name, "link"), (f"no link {link!r} in the URDF; its links: "
                                                        f"{', '.join(urdf.frames)}")))
            continue
        if frame.body is None:
            issues.append((("contacts", name, "link"), f"link {link} is welded to the world (floating_base: false)"))
            continue
        offset = spec.get("point", [0.0, 0.0, 0.0])
        if not (isinstance(offset, list) and len(offset) == 3 and all(_is_number(x) for x in offset)):
            issues.append((("contacts", name, "point"), "expected [x, y, z], m, in the link's frame"))
            continue
        spec["body"] = frame.body
        spec["point"] = [frame.point[i] + sum(frame.rotation[i][k] * float(offset[k]) for k in range(3))
                         for i in range(3)]
        out[name] = spec
    return out, issues


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
