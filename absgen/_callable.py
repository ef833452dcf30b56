"""Packages that are also the function they are named for: ``absgen.build(...)``, ``absgen.sweep(...)``.

``absgen.build`` is both the package API's function and a package of the pipeline. Python's import
system binds the attribute ``absgen.build`` to the package whenever any of its modules is imported
by name first (``from absgen.build.pipeline import BuildReport``), so the package itself must be
callable as its function, or ``absgen.build(...)`` would fail after such an import.
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from typing import Any


def make_callable(package: str, function: Callable[..., Any]) -> None:
    """Make the module ``package`` callable as ``function``."""

    class _CallablePackage(types.ModuleType):
        __doc__ = sys.modules[package].__doc__

        def __call__(self, *args: Any, **kwargs: Any) -> Any:
            return function(*args, **kwargs)

    sys.modules[package].__class__ = _CallablePackage
