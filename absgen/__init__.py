"""absgen: fast trajectory-optimisation solvers in C from a YAML robot model.

Pipeline (one direction, one module per stage)::

    model/ → coordinates → dynamics → collocation, problem → codegen → build → runtime

``absgen.load(folder)`` needs only numpy and cffi; the rest (``build``, ``load_model``,
``transcribe``, ``derive``) imports casadi on first use.
"""

from __future__ import annotations

from typing import Any

from absgen.runtime import Result, Solver, load

__version__ = "0.1.0"

__all__ = ["Result", "Solver", "__version__", "build", "derive", "load", "load_model", "transcribe"]

_LAZY = {
    "build": ("absgen.build", "build"),
    "derive": ("absgen.dynamics", "derive"),
    "load_model": ("absgen.model", "load_model"),
    "transcribe": ("absgen.problem", "transcribe"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'absgen' has no attribute {name!r}")
