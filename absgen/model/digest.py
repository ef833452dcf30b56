"""The model's hash: a SHA-256 of the robot a model file describes, whatever its task.

``model_sha256(model)`` hashes the canonical JSON of the model's name, dimension, gravity,
bodies, joints and contacts (every number as Python writes it, exactly), plus the SHA-256 of
every file it was read from besides the model file (``Model.inputs``: a URDF). It leaves out the
task (nodes, step, boundary states, weights, scheme), the default formulation and the file's
path: those are the problem's, not the robot's, and a build may override them. A field added
later (``LATER_FIELDS``) enters only where it is not its default. layout.json
records it as ``model_sha256``, so a result carries the hash of the robot it moved, and
``absgen export`` writes it into its sidecar.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

from .joints import DEFAULT_EULER
from .types import Model

HASHED_FIELDS = ("name", "dimension", "gravity", "bodies", "joints", "contacts", "inputs")
"""The Model fields the hash covers (see the module docstring for what it leaves out)."""


LATER_FIELDS: dict[str, Any] = {"euler": DEFAULT_EULER}
"""Fields added after robots' hashes were recorded (stored results, golden layouts), by their
default: a field enters the hash only where it differs from it, so every robot that does not use
it keeps its hash (a body's ``euler``, issue 19)."""


def model_sha256(model: Model) -> str:
    """The hex SHA-256 of the robot of ``model`` (``HASHED_FIELDS``, canonical JSON)."""
    data = {name: _plain(getattr(model, name)) for name in HASHED_FIELDS}
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _plain(value: Any) -> Any:
    """Dataclasses, tuples and lists as JSON-ready dicts and lists; anything else as it is
    (a type json cannot write raises TypeError: a new field must be given a plain form here)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not (f.name in LATER_FIELDS and getattr(value, f.name) == LATER_FIELDS[f.name])}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value
