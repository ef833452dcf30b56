"""Ipopt's per-iteration callback, as ``Iteration`` records handed to the caller's ``progress``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .solver import Solver


@dataclass(frozen=True)
class Iteration:
    """One Ipopt iteration as a ``progress`` callback sees it (elapsed: s since the solve began)."""

    iteration: int
    objective: float
    inf_pr: float
    inf_du: float
    mu: float
    elapsed: float


class Progress:
    """The C progress callback of one solve (contract 7): counts the iterations Ipopt reports
    (so a result can tell whether any ran) and passes each to the user's function, if any.

    The cffi callback object is kept alive by this context for the whole solve; an exception
    raised by the user's function stops the solve and is re-raised after it returns."""

    def __init__(self, solver: Solver, progress: Callable[[Iteration], object] | None) -> None:
        self._solver = solver
        self._progress = progress
        self._error: BaseException | None = None
        self._callback: Any = None
        self.reported = 0

    def __enter__(self) -> Progress:
        s = self._solver
        self._callback = s._ffi.callback(f"{s._prefix}_progress_fn", self._call)
        s._fn["set_progress"](s._handle, self._callback, s._ffi.NULL)
        return self

    def _call(self, _data: Any, it: Any) -> int:
        self.reported += 1
        if self._progress is None:
            return 1
        try:
            keep = self._progress(Iteration(int(it.iteration), float(it.objective), float(it.inf_pr),
                                            float(it.inf_du), float(it.mu), float(it.elapsed)))
        except BaseException as exc:  # re-raised by solve(), never into C
            self._error = exc
            return 0
        return 0 if keep is False or keep is np.False_ else 1

    def __exit__(self, *exc: object) -> None:
        s = self._solver
        s._fn["set_progress"](s._handle, s._ffi.NULL, s._ffi.NULL)

    def reraise(self) -> None:
        if self._error is not None:
            raise self._error
