"""``absgen urdf ROBOT.urdf``: a starting model file that names the URDF and lists what it holds.

The file written loads as it is (``absgen check``); it names the URDF by a path relative to
the file, or as ``package://...`` when the URDF lies in a folder searched by default
(``absgen.model.robot_file.default_package_path``: ROS_PACKAGE_PATH, pip-installed cmeel packages
such as example-robot-data), so the file works in any environment that has the package: the URDF's moving links become bodies, its
fixed links frames (usable as contacts with ``link:``), and the task is a drop test from rest,
the lowest link origin 0.1 m above the ground for a floating robot. Every link and joint is
listed in comments, with the joint limits read, for the user to edit (docs/urdf.md).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import click
import numpy as np

from absgen.cli.common import (
    UsageProblem,
    out,
    print_model_error,
    refuse_inputs_as_outputs,
    write_atomically,
)
from absgen.model.types import FORMULATIONS

DROP_CLEARANCE = 0.1
"""m between the ground and the lowest link origin at the start of the written drop test."""


@click.command("urdf")
@click.argument("urdf", type=click.Path(dir_okay=False))
@click.option("--contacts", default="", metavar="LINK,...",
              help="Links (fixed links too, e.g. the feet) that touch the ground, comma-separated.")
@click.option("--out", "out_path", type=click.Path(dir_okay=False), default=None,
              help="Model file to write (default: print it).")
@click.option("--name", default=None, help="The model's name (default: the URDF's robot name).")
@click.option("--fixed-base", is_flag=True, help="Weld the root link to the world (default: it floats).")
@click.option("--formulation", type=click.Choice(list(FORMULATIONS)), default="relative",
              show_default=True, help="The formulation the file names (a URDF model is spatial, so any of them).")
def urdf_command(urdf: str, contacts: str, out_path: str | None, name: str | None, fixed_base: bool,
                 formulation: str) -> None:
    """Write a model file for URDF: its bodies and joints from the URDF, CONTACTS as contacts,
    a drop test as the task; every link and joint listed for editing (docs/urdf.md). Exit status
    0, or 1 for an unreadable or refused URDF or output."""
    from absgen.model import ModelError
    from absgen.model.names import name_problem
    from absgen.model.urdf import absgen_name, read_urdf

    if Path(urdf).is_dir():
        raise UsageProblem(f"{urdf}: is a folder, expected a URDF file")
    if out_path is not None:
        refuse_inputs_as_outputs({"--out": out_path}, {"URDF": urdf})
    try:
        robot = read_urdf(urdf, not fixed_base)
    except ModelError as exc:
        print_model_error(exc)
        raise UsageProblem(f"{urdf}: cannot be read as a model; see the problem(s) above") from None
    model_name = name if name is not None else absgen_name(robot.robot_name)
    problem = name_problem(model_name)
    if problem is not None:
        raise UsageProblem(f"--name: {problem}")
    links = [c.strip() for c in contacts.split(",") if c.strip()]
    known = {**{k: k for k in robot.frames}, **{k: v for k, v in robot.renamed.items() if v in robot.frames}}
    for link in links:
        if link not in known:
            raise UsageProblem(f"--contacts: no link {link!r} in {urdf}; its links: {', '.join(robot.frames)}")
        if robot.frames[known[link]].body is None:
            raise UsageProblem(f"--contacts: link {link} is welded to the world (--fixed-base)")
    where = Path(out_path).resolve().parent if out_path is not None else None
    text = model_text(robot, model_name, [known[c] for c in links], formulation, where)
    if out_path is None:
        sys.stdout.write(text)
        return
    write_atomically(Path(out_path), lambda tmp: Path(tmp).write_text(text, encoding="utf-8"), "--out")
    out.print(f"wrote {out_path} ({len(robot.bodies)} bodies, {len(robot.joints)} joints, {len(links)} contacts); "
              f"check it with: absgen check {out_path}", markup=False)


def model_text(robot, name: str, contacts: list[str], formulation: str, folder: Path | None) -> str:
    """The model file's text (see the module docstring)."""
    from absgen.model.robot_file import default_package_path

    path = Path(robot.path).resolve()
    shown = os.path.relpath(path, folder) if folder is not None else str(path)
    if Path(shown).parts[:3] == ("..",) * 3:  # far away (another tree): absolute
        shown = str(path)
    for share in default_package_path():  # an installed package (example-robot-data): portable
        if path.is_relative_to(share.resolve()):
            shown = "package://" + path.relative_to(share.resolve()).as_posix()
            break
    floating = any(j["type"] == "floating" for j in robot.joints.values())
    n = sum(6 if j["type"] == "floating" else 1 for j in robot.joints.values())
    lines = [f"# Written by `absgen urdf` from {path.name} (robot {robot.robot_name!r}); edit it, see docs/urdf.md.",
             "# Bodies are the URDF's moving links; fixed links are frames on them, usable as contacts (link: NAME).",
             "#", "# Links (body or frame on a body):"]
    for frame_name, frame in robot.frames.items():
        kind = "body" if frame_name in robot.bodies else f"frame on {frame.body or 'world'}"
        lines.append(f"#   {frame_name}: {kind}")
    lines.append("# Joints (absgen coordinate order may differ; `absgen check` prints the model):")
    for joint_name, spec in robot.joints.items():
        lines.append(f"#   {joint_name}: {_joint_summary(spec)}")
    for fixed in robot.fixed_joints:
        lines.append(f"#   {fixed}: fixed (merged)")
    lines += ["", f"name: {name}", "dimension: 3", f"formulation: {formulation}", "robot:",
              f"  urdf: {_quoted(shown)}", f"  floating_base: {'true' if floating else 'false'}", "",
              "# Override a URDF joint's limits here (null removes one), e.g.:",
              "# joints:", f"#   {_first_moving(robot)}: {{torque_limit: 10.0, max_speed: null}}", ""]
    if contacts:
        lines.append("contacts:")
        used: set[str] = set()
        for link in contacts:
            key = _contact_name(link, used)
            lines.append(f"  {key}: {{link: {link}, point: [0, 0, 0], friction: 1.0}}")
        lines.append("")
    height = _drop_height(robot) if floating else None
    q = [0.0] * n
    if height is not None:
        q[2] = height
    lines += ["task:", "  nodes: 20", "  time_step: 0.05",
              f"  initial: {{q: [{', '.join(_number(x) for x in q)}], v: rest}}" +
              (f"   # at rest, lowest link origin {DROP_CLEARANCE} m up" if floating else ""),
              "  final: {q: free, v: free}"]
    if floating:
        lines.append(f"  final_bounds: {{joints: {{base.z: [{_number(max(height / 2, 0.01))}, .inf]}}}}"
                     "   # the base still up at the end")
    return "\n".join(lines) + "\n"


def _joint_summary(spec: dict) -> str:
    if spec["type"] == "floating":
        return "floating base (6 coordinates: x, y, z, yaw, roll, pitch)"
    parts = [f"{spec['type']} {spec['parent']} -> {spec['child']}, axis {spec['axis']}"]
    if "range" in spec:
        parts.append(f"range {spec['range']}")
    if "torque_limit" in spec:
        parts.append(f"torque_limit {spec['torque_limit']}")
    if "max_speed" in spec:
        parts.append(f"max_speed {spec['max_speed']}")
    return ", ".join(parts)


def _first_moving(robot) -> str:
    return next((n for n, s in robot.joints.items() if s["type"] != "floating"), "JOINT")


def _contact_name(link: str, used: set[str]) -> str:
    """A contact name from the link's (``foot_fl`` stays, ``FL_FOOT`` becomes ``fl_foot``)."""
    base = link.lower()
    key, k = base, 2
    while key in used:
        key, k = f"{base}_{k}", k + 1
    used.add(key)
    return key


def _drop_height(robot) -> float:
    """The base height putting the lowest link origin DROP_CLEARANCE above the ground, every
    coordinate zero (bodies placed by their joints, frames on them)."""
    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for spec in robot.joints.values():
        if spec["type"] == "floating":
            poses[spec["child"]] = (np.eye(3), np.zeros(3))
            continue
        if spec["parent"] == "world":
            continue
        R, p = poses[spec["parent"]]
        poses[spec["child"]] = (R @ np.array(spec["orientation"]["matrix"]), p + R @ np.array(spec["parent_point"]))
    lowest = min((poses[f.body][1] + poses[f.body][0] @ np.array(f.point))[2]
                 for f in robot.frames.values() if f.body in poses)
    return round(DROP_CLEARANCE - float(lowest), 6)


def _number(x: float) -> str:
    return "0" if x == 0 else repr(float(x)) if math.isfinite(x) else ".inf"


def _quoted(text: str) -> str:
    return "'" + text.replace("'", "''") + "'"
