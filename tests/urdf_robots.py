"""The URDFs of the PyPI package example-robot-data, located through importlib.metadata (never
copied into this repository), and a model file naming one of them.

``robot_path(name)`` is None when the package (or that robot) is not installed, so tests skip.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

ROBOTS = {
    "solo12": "solo_description/robots/solo12.urdf",
    "a1": "a1_description/urdf/a1.urdf",
    "go1": "go1_description/urdf/go1.urdf",
    "go2": "go2_description/urdf/go2.urdf",
    "anymal_b": "anymal_b_simple_description/robots/anymal.urdf",
    "anymal_c": "anymal_c_simple_description/urdf/anymal.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "laikago": "laikago_description/urdf/laikago.urdf",
    "bolt": "bolt_description/robots/bolt.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_continuous": "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "double_pendulum_simple": "double_pendulum_description/urdf/double_pendulum_simple.urdf",
}
"""Robot → its URDF under the package's share/example-robot-data/robots."""
FEET = {
    "solo12": ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"),
    "a1": ("FL_foot", "FR_foot", "RL_foot", "RR_foot"),
    "go1": ("FL_foot", "FR_foot", "RL_foot", "RR_foot"),
    "go2": ("FL_foot", "FR_foot", "RL_foot", "RR_foot"),
    "anymal_b": ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"),
    "anymal_c": ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"),
    "hyq": ("lf_foot", "rf_foot", "lh_foot", "rh_foot"),
    "laikago": ("FL_foot", "FR_foot", "RL_foot", "RR_foot"),
    "bolt": ("FL_FOOT", "FR_FOOT"),
    "double_pendulum": ("link2",),
    "double_pendulum_continuous": ("link2",),
    "double_pendulum_simple": ("link3",),
}
"""The links used as contact points (the feet; a pendulum's last link)."""
FLOATING = {name: not name.startswith("double_pendulum") for name in ROBOTS}
SHARE = "cmeel.prefix/share/example-robot-data/robots"


def robots_folder() -> Path | None:
    """The installed robots folder, or None without example-robot-data."""
    try:
        distribution = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    for entry in distribution.files or ():
        text = str(entry)
        if text.startswith(SHARE + "/"):
            located = Path(str(distribution.locate_file(entry)))
            return located.parents[len(Path(text).parts) - len(Path(SHARE).parts) - 1]
    return None


def robot_path(name: str) -> Path | None:
    """The URDF of robot ``name``, or None when it is not installed."""
    folder = robots_folder()
    if folder is None:
        return None
    path = folder / ROBOTS[name]
    return path if path.is_file() else None


def model_text(name: str, formulation: str = "relative", contacts: tuple[str, ...] | None = None,
               nodes: int = 10) -> str:
    """A model file naming robot ``name``'s URDF (absolute path) with its feet as contacts and a
    drop from rest, every joint coordinate 0 (the base 1 m up) or hanging (fixed base)."""
    path = robot_path(name)
    feet = FEET[name] if contacts is None else contacts
    lines = [f"name: {name}", f"formulation: {formulation}",
             f"robot: {{urdf: '{path}', floating_base: {str(FLOATING[name]).lower()}}}", "contacts:"]
    lines += [f"  c{i}: {{link: {link}}}" for i, link in enumerate(feet)]
    lines += ["task:", f"  nodes: {nodes}", "  time_step: 0.05", "  initial: {q: free, v: rest}",
              "  final: {q: free, v: free}"]
    return "\n".join(lines) + "\n"
