"""Sweeps: many solves of one compiled folder over a grid of parameters and seeds (docs/sweeps.md).

- ``grid``: the grid file and its limits;
- ``execute``: one solve in a worker process;
- ``run``: ``sweep(folder, grid, seeds)`` — the scheduler (local processes or Dask);
- ``store``: rows written as they finish, resumable;
- ``table``: the results table; ``plot``: its figures.

``absgen.sweep(...)`` is this package called as its function (``absgen._callable``).
"""

from absgen._callable import make_callable
from absgen.sweep.run import sweep

__all__ = ["sweep"]

make_callable(__name__, sweep)
