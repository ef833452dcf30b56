"""n-link pendulum swing-up models, for the benchmark and the tests.

``chain_yaml(n)`` writes the model as ordinary model-file YAML (so it exercises exactly the path a
user's file takes), and ``chain_model(n)`` loads it. The chain hangs straight down at rest (all
angles zero) and must end upright at rest: the first joint turns by pi, the others stay straight.
Bodies are ``link1..linkn``, joints ``j1..jn`` (``j1`` attaches ``link1`` to the world, ``ji``
attaches ``linki`` to the tip of ``link(i-1)``); every joint is actuated.
"""

from __future__ import annotations

import io
import math
from typing import Any

from ruamel.yaml import YAML

from .loader import parse_model
from .types import WORLD, Model


def chain_yaml(n: int, *, mass: float = 1.0, length: float = 0.5, nodes: int = 40,
               time_step: float = 0.05, formulation: str = "absolute",
               torque_limit: float | None = None) -> str:
    """YAML text of the ``pendulum{n}`` swing-up: n equal links of ``mass`` kg and ``length`` m.

    torque_limit, if given, is the task-wide limit on every joint (N·m); None means unbounded.
    Raises ValueError for n < 1 (a programming error, not a model-file mistake).
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ValueError(f"chain_yaml: n must be an integer >= 1, got {n!r}")
    document = {
        "name": f"pendulum{n}",
        "dimension": 2,
        "formulation": formulation,
        "gravity": 9.81,
        "bodies": {f"link{i}": _body(mass, length) for i in range(1, n + 1)},
        "joints": {f"j{i}": _joint(i) for i in range(1, n + 1)},
        "task": _task(n, nodes, time_step, torque_limit),
    }
    return f"# {n}-link pendulum swing-up, written by absgen.model.chain_yaml\n{_dump(document)}"


def chain_model(n: int, **kwargs: Any) -> Model:
    """The model of ``chain_yaml(n, **kwargs)``."""
    return parse_model(chain_yaml(n, **kwargs), source=f"<chain {n}>")


def _body(mass: float, length: float) -> dict[str, Any]:
    """A uniform link: com and inertia are left to the format's defaults (mid-link, thin rod)."""
    return {"mass": float(mass), "length": float(length)}


def _joint(i: int) -> dict[str, Any]:
    """Joint i: link i hangs from the world (i = 1) or from the tip of link i-1 (the default)."""
    return {"parent": WORLD if i == 1 else f"link{i - 1}", "child": f"link{i}"}


def _task(n: int, nodes: int, time_step: float, torque_limit: float | None) -> dict[str, Any]:
    """Hanging at rest -> upright at rest, with the task-wide torque limit if there is one."""
    task: dict[str, Any] = {"nodes": nodes, "time_step": float(time_step)}
    if torque_limit is not None:
        task["torque_limit"] = float(torque_limit)
    task["initial"] = {"q": [0.0] * n, "v": [0.0] * n}
    task["final"] = {"q": [math.pi] + [0.0] * (n - 1), "v": [0.0] * n}
    return task


def _dump(document: dict[str, Any]) -> str:
    """Block style for sections, flow style for leaves (``q: [0.0, 0.0]``), keys in given order."""
    yaml = YAML(typ="rt")
    yaml.default_flow_style = None
    out = io.StringIO()
    yaml.dump(document, out)
    return out.getvalue()
