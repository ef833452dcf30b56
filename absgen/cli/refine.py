"""``absgen solve --refine TOL``: refine the mesh of a solve and print the rounds as a table.

The loop itself is absgen.nlp.refine; this module checks the command-line values before anything
is built or solved, prints a line per round as it finishes (stderr) and the round table (stdout).
"""

from __future__ import annotations

import math
from typing import Any

from rich import box
from rich.table import Table

from absgen.cli.common import UsageProblem, err, error_text, out


def check_refine_tol(tol: float | None) -> None:
    """--refine TOL must be a finite number > 0 (click's float accepts nan and inf)."""
    if tol is not None and (not math.isfinite(tol) or tol <= 0):
        raise UsageProblem(f"--refine: expected a finite tolerance > 0 (m or rad, e.g. 1e-3), got {tol}")


def refine_and_report(solver: Any, res: Any, tol: float, rounds: int, uniform: bool,
                      options: dict[str, Any], quiet: bool) -> tuple[Any, Any]:
    """Refine ``res`` (absgen.nlp.refine.refine), print the rounds; (final solver, final result)."""
    from absgen.nlp.refine import COLUMNS, cell, refine

    if not hasattr(solver, "with_mesh"):
        raise UsageProblem(f"--refine: {solver.name} was built before meshes could change at run "
                           "time; rebuild its folder (absgen build)")

    def line(r: Any) -> None:
        if not quiet:
            err.print(f"{solver.name}: refinement round {r.round}: {r.intervals} intervals, objective "
                      f"{r.objective:.6g}, worst position error {r.position_error:.3g}, {r.failing} "
                      f"failing, {'PASS' if r.passed else 'FAIL'}", markup=False)

    try:
        report = refine(solver, res, tol, rounds=rounds, uniform=uniform, options=options, on_round=line)
    except (KeyError, ValueError, TypeError) as exc:
        raise UsageProblem(f"--refine: {error_text(exc)}") from None
    columns = [c for c in COLUMNS if c[0] != "round_time"]        # fits 80 columns; the summary has the total
    table = Table(title=f"mesh refinement of {solver.name} ({solver.formulation})", box=box.SIMPLE_HEAD,
                  show_edge=False, padding=0)
    for key, heading, _ in columns:
        table.add_column(heading, justify="left" if key == "passed" else "right", no_wrap=True)
    for r in report.rounds:
        table.add_row(*[cell(r, key, fmt) for key, _, fmt in columns])
    out.print(table)
    out.print(report.summary(), markup=False)
    lines = report.audit.short()
    err.print(f"audit of {solver.name}: {lines[0]}\n  " + "\n  ".join(lines[1:]), markup=False)
    return report.solver, report.result
