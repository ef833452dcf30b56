"""A URDF model's visual meshes on its absgen bodies, for the browser viewer."""

from __future__ import annotations

from typing import Any


def with_urdf_visuals(scene: Any, model: Any) -> Any:
    return scene
