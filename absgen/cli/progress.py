"""Live progress of a solve: iteration, objective, infeasibility and elapsed time.

``SolveProgress`` is the ``progress=`` callback of ``Solver.solve`` (contract: it receives an
``absgen.runtime.Iteration`` with iteration, objective, inf_pr, inf_du, mu, elapsed). On a
terminal it rewrites one rich status line; otherwise (piped, CI logs) it prints a plain line
at the first iteration and then at most once per ``interval`` seconds of solve time, so a
17-second solve is not 17 seconds of silence and a log is not flooded.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from rich.console import Console
from rich.markup import escape


def iteration_text(it: Any) -> str:
    """One line for people: ``iteration 12  objective 3.21e+01  inf_pr 4.0e-03  inf_du ...  1.3 s``."""
    return (f"iteration {it.iteration:4d}  objective {it.objective:.6g}  "
            f"inf_pr {it.inf_pr:.1e}  inf_du {it.inf_du:.1e}  {it.elapsed:.1f} s")


def compact_text(it: Any) -> str:
    """The live line, short enough for an 80-column terminal beside a label."""
    return (f"it {it.iteration}  obj {it.objective:.5g}  inf_pr {it.inf_pr:.1e}  "
            f"inf_du {it.inf_du:.1e}  {it.elapsed:.1f} s")


class SolveProgress:
    """Callable progress display for one solve labelled ``label`` (e.g. "pendulum4 (absolute)").

    live: rewrite a status line (a terminal); else print plain lines every ``interval`` s.
    Always returns True (never stops the solve).
    """

    def __init__(self, console: Console, label: str, live: bool, interval: float = 1.0) -> None:
        self.console = console
        self.label = label
        self.live = live
        self.interval = interval
        self.status: Any = None
        self.last: Any = None
        self._printed_at: float | None = None

    def __call__(self, it: Any) -> bool:
        self.last = it
        if self.live:
            if self.status is not None:
                self.status.update(f"{escape(self.label)}  {compact_text(it)}")
        elif (self._printed_at is None or it.elapsed < self._printed_at  # a new solve began
              or it.elapsed - self._printed_at >= self.interval):
            self._printed_at = it.elapsed
            self.console.print(f"{self.label}: {iteration_text(it)}", markup=False, highlight=False)
        return True

    def finish(self) -> None:
        """In plain mode, print the last iteration if it was not printed (the final state)."""
        if not self.live and self.last is not None and self._printed_at != self.last.elapsed:
            self.console.print(f"{self.label}: {iteration_text(self.last)}", markup=False,
                               highlight=False)


@contextmanager
def solve_display(console: Console, label: str, quiet: bool,
                  live: bool | None = None) -> Iterator[SolveProgress | None]:
    """The progress callback for one solve (None when ``quiet``), with its status line open.

    live defaults to whether ``console`` is a terminal.
    """
    if quiet:
        yield None
        return
    show = SolveProgress(console, label, console.is_terminal if live is None else live)
    if show.live:
        with console.status(f"solving {escape(label)}") as status:
            show.status = status
            yield show
    else:
        console.print(f"solving {label}", markup=False, highlight=False)
        yield show
        show.finish()
