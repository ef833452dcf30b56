"""The immutable model: what a YAML file describes, after validation.

Every later stage (coordinates, dynamics, problem, codegen) reads these frozen dataclasses and
never changes them. Geometry is stored in 3D even for planar models: a 2D model lives in the
x–z plane (z up, gravity along −z, planar angles about +y), so a point written ``[x, z]`` in a
2D file is stored as ``(x, 0, z)``. That keeps every 2D model a valid 3D model.

Body-frame convention: a link's body frame has its origin at the joint to its parent and the
link extends along the body's −z axis, so a chain with all angles zero hangs straight down.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

Vec3 = tuple[float, float, float]

WORLD = "world"
"""Name of the fixed world frame, usable as a joint parent."""

Formulation = Literal["absolute", "relative"]
FORMULATIONS: tuple[str, ...] = ("absolute", "relative")

JointType = Literal["revolute"]
JOINT_TYPES: tuple[str, ...] = ("revolute",)


@dataclass(frozen=True)
class Body:
    """A rigid link.

    mass: kg, > 0. length: m, > 0 (distance from the parent joint to the tip along −z).
    com: centre of mass in the body frame, m (default: (0, 0, −length/2)).
    inertia: principal moments (Ixx, Iyy, Izz) about the centre of mass, kg·m²
    (default: a uniform thin rod, (m l²/12, m l²/12, 0)). Planar models use Iyy only.
    """

    name: str
    mass: float
    length: float
    com: Vec3
    inertia: Vec3

    @property
    def tip(self) -> Vec3:
        """The far end of the link in the body frame, where children attach by default."""
        return (0.0, 0.0, -self.length)


@dataclass(frozen=True)
class Joint:
    """A joint between a parent (a body or the world) and a child body.

    parent_point: attachment on the parent, in the parent's frame (world frame if the parent is
    the world). child_point: attachment on the child, in the child's frame.
    torque_limit: |u| ≤ torque_limit (N·m) for an actuated joint; None means unbounded.
    range: (lower, upper) bounds on the joint angle (rad), or None.
    """

    name: str
    type: JointType
    parent: str
    child: str
    parent_point: Vec3
    child_point: Vec3
    actuated: bool
    torque_limit: float | None
    range: tuple[float, float] | None


@dataclass(frozen=True)
class State:
    """A joint-space state: joint angles q (rad) and joint rates v (rad/s), one per joint."""

    q: tuple[float, ...]
    v: tuple[float, ...]


@dataclass(frozen=True)
class Task:
    """The trajectory-optimisation task.

    nodes: number of collocation nodes N (≥ 2). time_step: h in seconds, so the motion lasts
    (N − 1)·h. initial / final: joint-space boundary states. effort_weight: weight of
    h·Σ‖u‖² in the objective.
    """

    nodes: int
    time_step: float
    initial: State
    final: State
    effort_weight: float = 1.0


@dataclass(frozen=True)
class Model:
    """A validated multibody model with its task.

    joints are in topological order (every parent before its children); joint i owns the
    i-th generalised coordinate in both formulations.
    """

    name: str
    dimension: int
    formulation: Formulation
    gravity: float
    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    task: Task
    source: str | None = field(default=None, compare=False)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def actuated_joints(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.joints if j.actuated)

    def body(self, name: str) -> Body:
        """The body called ``name``; KeyError if there is none."""
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)

    def joint_of(self, body_name: str) -> Joint:
        """The joint whose child is ``body_name``."""
        for j in self.joints:
            if j.child == body_name:
                return j
        raise KeyError(body_name)
