"""absgen: fast trajectory-optimisation solvers in C from a YAML robot model.

Pipeline (one direction, one module per stage)::

    model/ → physics/ → nlp/ → codegen/ → build/ → runtime/   (docs/architecture.md)

``absgen.load(folder)`` needs only numpy and cffi; the rest (``build``, ``load_model``,
``transcribe``, ``derive``) imports casadi on first use. ``absgen.sweep(folder, grid, seeds)``
(``absgen.sweep.run``: many solves, docs/sweeps.md) is imported on first use, and Dask and
pyarrow only when a sweep uses them. ``absgen.consistency`` (the module
``absgen.analysis.consistency``: ``absgen.consistency.consistency(res)``) is imported on first use too.
"""

from __future__ import annotations

from typing import Any

from absgen._version import __version__
from absgen.runtime import (
    DamagedFolderError,
    Iteration,
    MeshTooLargeError,
    Result,
    ResultFileError,
    Solver,
    Start,
    load,
)

__all__ = ["DamagedFolderError", "Iteration", "MeshTooLargeError", "Result", "ResultFileError", "Solver",
           "Start", "__version__", "build", "consistency", "derive", "load", "load_model", "sweep",
           "transcribe"]

_LAZY: dict[str, tuple[str, str | None]] = {
    "build": ("absgen.build.pipeline", "build"),
    "consistency": ("absgen.analysis.consistency", None),
    "derive": ("absgen.physics.dynamics", "derive"),
    "load_model": ("absgen.model", "load_model"),
    "sweep": ("absgen.sweep.run", "sweep"),
    "transcribe": ("absgen.nlp.transcription", "transcribe"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        imported = importlib.import_module(module)
        value = imported if attr is None else getattr(imported, attr)
        # Importing the submodule absgen.build.pipeline binds the package attribute "build" to that
        # module; bind it to the function again, once, so that a second call still calls it.
        globals()[name] = value
        return value
    raise AttributeError(f"module 'absgen' has no attribute {name!r}")
