"""The table a sweep returns: one row per task, the best solve per point, and a picture of it.

Rows are plain dicts with the columns of ``absgen.sweep.store`` (task, point, seed, start, the
grid's parameter columns, status, objective, iterations, times, violations, the audit's verdict
and worst errors, warm_from, worker, solution). ``best()`` picks, for every grid point, the successful solve of lowest objective
across seeds: a gait library when the grid is a target speed or distance.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np


class SweepTable:
    """Rows of one sweep (sorted by task) and the folder ``out`` holding their solutions."""

    def __init__(self, out: Path, rows: list[dict[str, Any]], grid_columns: Sequence[str]) -> None:
        self.out = Path(out)
        self.rows = rows
        self.grid_columns = list(grid_columns)

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.rows)

    def column(self, name: str) -> np.ndarray:
        """One column as an array (None, e.g. a missing seed or a NaN objective, → NaN or None)."""
        if self.rows and name not in self.rows[0]:
            raise KeyError(f"no column {name!r} (columns: {', '.join(self.rows[0])})")
        values = [r.get(name) for r in self.rows]
        if all(v is None or isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            return np.array([math.nan if v is None else v for v in values], dtype=float)
        return np.array(values, dtype=object)

    def to_arrow(self) -> Any:
        """The table as a pyarrow Table (needs pyarrow: the dask extra)."""
        import pyarrow as pa

        return pa.Table.from_pylist(self.rows)

    def best(self) -> list[dict[str, Any]]:
        """Per grid point, the successful row of lowest objective (seeds and starts pooled); a point
        without a success gives its row of lowest constraint violation, with success False."""
        by_point: dict[int, list[dict[str, Any]]] = {}
        for r in self.rows:
            by_point.setdefault(int(r["point"]), []).append(r)
        return [min(rows, key=_rank) for _, rows in sorted(by_point.items())]

    def load(self, row: dict[str, Any], solver: Any = None) -> Any:
        """The Result of ``row`` (read from its .npz); ``solver`` attaches its problem's solver."""
        from absgen.runtime import Result

        return Result.load(self.out / row["solution"], solver=solver)

    def summary(self) -> str:
        """A few lines for people: counts, success rate, iterations and times."""
        if not self.rows:
            return "no solves"
        ok = sum(bool(r["success"]) for r in self.rows)
        its = self.column("iterations")
        times = self.column("solve_time")
        lines = [(f"{len(self.rows)} solves, {ok} converged ({100 * ok / len(self.rows):.0f} %); "
                  f"iterations median {np.median(its):.0f}; solve time median {1e3 * np.median(times):.1f} ms, "
                  f"total {np.sum(times):.2f} s")]
        warm = [r for r in self.rows if r["start"] == "warm"]
        if warm:
            cold = [r for r in self.rows if r["start"] != "warm"]
            text = f"continuation: {len(warm)} warm starts, {np.mean([r['iterations'] for r in warm]):.1f} iterations each"
            if cold:
                text += f" (cold starts in this sweep: {np.mean([r['iterations'] for r in cold]):.1f})"
            lines.append(text)
        audited = [r for r in self.rows if r.get("audit") is not None and r["success"]]
        if audited:
            passed = sum(r["audit"] == "PASS" for r in audited)
            worst = [r["audit_position_error"] for r in audited if r.get("audit_position_error") is not None]
            energy = [r["audit_energy_percent"] for r in audited if r.get("audit_energy_percent") is not None]
            lines.append(f"audit of the converged solves: {passed}/{len(audited)} PASS; worst position error "
                         f"median {np.median(worst) if worst else math.nan:.3g}, worst energy error median "
                         f"{np.median(energy) if energy else math.nan:.3g} % of the energy scale")
        return "\n".join(lines)

    def plot(self, path: str | Path | None = None) -> Any:
        """Objective, solve time and success over the grid (matplotlib Figure; PNG at ``path``)."""
        from absgen.sweep.plot import plot_table

        return plot_table(self, path)


def _rank(row: dict[str, Any]) -> tuple[bool, float]:
    objective = row.get("objective")
    if row["success"] and objective is not None:
        return (False, float(objective))
    viol = row.get("constr_viol")
    return (True, math.inf if viol is None else float(viol))


def iterations_saved(cold: SweepTable, warm: SweepTable) -> dict[str, float]:
    """Iterations a continuation sweep (``warm``) saved against a cold sweep of the same grid and
    seeds (``cold``): totals over the tasks both have, and how many converged in each."""
    by_task = {r["task"]: r for r in cold.rows}
    pairs = [(by_task[r["task"]], r) for r in warm.rows if r["task"] in by_task]
    if not pairs:
        raise ValueError("the two sweeps have no task in common (same grid and seeds?)")
    cold_its = sum(int(c["iterations"]) for c, _ in pairs)
    warm_its = sum(int(w["iterations"]) for _, w in pairs)
    return {"tasks": len(pairs), "cold_iterations": cold_its, "warm_iterations": warm_its,
            "saved": cold_its - warm_its, "saved_fraction": (cold_its - warm_its) / cold_its if cold_its else 0.0,
            "cold_converged": sum(bool(c["success"]) for c, _ in pairs),
            "warm_converged": sum(bool(w["success"]) for _, w in pairs),
            "cold_solve_time": sum(float(c["solve_time"]) for c, _ in pairs),
            "warm_solve_time": sum(float(w["solve_time"]) for _, w in pairs)}
