"""The runtime: what a solver folder carries, with numpy and cffi only (docs/architecture.md).

``load(folder)`` gives a :class:`Solver`; ``Solver.solve`` gives a :class:`Result`. A generated
folder holds a copy of these modules, so it imports without absgen installed.
"""

from absgen.runtime.solver import DamagedFolderError, Iteration, Result, Solver, Start, load

__all__ = ["DamagedFolderError", "Iteration", "Result", "Solver", "Start", "load"]
