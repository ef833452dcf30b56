"""The model's hash: a SHA-256 of the robot a model file describes, whatever its task.

``model_sha256(model)`` hashes the canonical JSON of the model's name, dimension, gravity,
bodies, joints and contacts (every number as Python writes it, exactly), plus the SHA-256 of
every file it was read from besides the model file (``Model.inputs``: a URDF). It leaves out the
task (nodes, step, boundary states, weights, scheme), the default formulation and the file's
path: those are the problem's, not the robot's, and a build may override them. layout.json
records it as ``model_sha256``, so a result carries the hash of the robot it moved, and
``absgen export`` writes it into its sidecar.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

from .types import Model

HASHED_FIELDS = ("name", "dimension", "gravity", "bodies", "joints", "contacts", "inputs")
"""The Model fields the hash covers (see the module docstring for what it leaves out)."""


def model_sha256(model: Model) -> str:
    """The hex SHA-256 of the robot of ``model`` (``HASHED_FIELDS``, canonical JSON)."""
    data = {name: _plain(getattr(model, name)) for name in HASHED_FIELDS}
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _plain(value: Any) -> Any:
    """Dataclasses, tuples and lists as JSON-ready dicts and lists; anything else as it is
    (a type json cannot write raises TypeError: a new field must be given a plain form here)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value
