"""The picture of a sweep: objective, solve time and success over the grid (matplotlib).

One grid axis: three panels against the swept value: every solve's objective (dots, failed
solves hollow) and the best per point (the gait library, a line); solve time per solve and
its median; the fraction of seeds that converged. Two axes: the same three as colour maps of
the grid (best objective, median solve time, success fraction). More axes: against the point
number.

Axes are plain: no offset and no scientific multiplier (a sweep whose objectives agree to 1e-12
would otherwise show "+1.234" and ticks of rounding noise that read as a drop); the figure is
laid out by matplotlib's constrained layout, on its own Agg canvas (no pyplot state).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def plot_table(table: Any, path: str | Path | None = None) -> Any:
    """A matplotlib Figure of ``table`` (a SweepTable); also written as PNG to ``path`` if given."""
    from absgen.view.stick import _new_figure

    columns = _axis_columns(table)
    per_point = _per_point(table)
    if len(columns) == 2:
        fig = _two_axes(_new_figure(13, 4), table, columns, per_point)
    else:
        fig = _one_axis(_new_figure(7, 8), table, columns, per_point)
    fig.suptitle(f"sweep {table.out.name}: {len(table)} solves, {len(per_point['point'])} points")
    for ax in fig.axes:
        plain(ax)
    if path is not None:
        from absgen.view.stick import atomic_path

        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110)
    return fig


def plain(ax: Any) -> None:
    """No offset and no scientific notation on the linear axes of ``ax`` (a colour bar's too)."""
    for axis, scale in (("x", ax.get_xscale()), ("y", ax.get_yscale())):
        if scale == "linear":
            try:
                ax.ticklabel_format(axis=axis, style="plain", useOffset=False)
            except AttributeError:  # an axis whose ticks are not numbers (no ScalarFormatter)
                pass


MIN_SPAN = 0.01
"""The objective axis spans at least this share of the objectives' size: values that agree to
rounding noise draw a flat line, not a cliff."""


def at_least_span(ax: Any, values: list[float]) -> None:
    """Widen ``ax``'s y range around ``values`` to at least ``MIN_SPAN`` of their size."""
    lo, hi = min(values), max(values)
    need = MIN_SPAN * max(abs(lo), abs(hi))
    if 0 < hi - lo < need or (hi == lo and need > 0):
        centre = 0.5 * (lo + hi)
        ax.set_ylim(centre - need, centre + need)


def _axis_columns(table: Any) -> list[str]:
    """The grid columns that vary (a vector axis has several; the first stands for it)."""
    return [c for c in table.grid_columns if len({r.get(c) for r in table.rows}) > 1] or table.grid_columns[:1]


def _per_point(table: Any) -> dict[str, np.ndarray]:
    best = table.best()
    points = np.array([r["point"] for r in best])
    times, rate = [], []
    for p in points:
        rows = [r for r in table.rows if r["point"] == p]
        times.append(np.median([r["solve_time"] for r in rows]))
        rate.append(np.mean([bool(r["success"]) for r in rows]))
    objective = np.array([r["objective"] if r["success"] and r["objective"] is not None else np.nan for r in best],
                         dtype=float)
    return {"point": points, "best": objective, "time": np.array(times), "rate": np.array(rate), "rows": best}


def _one_axis(fig: Any, table: Any, columns: list[str], per_point: dict[str, np.ndarray]) -> Any:
    column = columns[0] if len(columns) == 1 else None
    label = column or "grid point"

    def where(row: Any) -> float:
        return float(row[column]) if column else float(row["point"])

    ax_obj, ax_time, ax_ok = fig.subplots(3, 1, sharex=True)
    ok = [r for r in table.rows if r["success"] and r["objective"] is not None]
    bad = [r for r in table.rows if not (r["success"] and r["objective"] is not None)]
    ax_obj.scatter([where(r) for r in ok], [r["objective"] for r in ok], s=14, alpha=0.6, label="converged")
    if bad:
        ax_obj.scatter([where(r) for r in bad if r["objective"] is not None],
                       [r["objective"] for r in bad if r["objective"] is not None], s=14,
                       facecolors="none", edgecolors="C3", label="not converged")
    xs = [where(r) for r in per_point["rows"]]
    ax_obj.plot(xs, per_point["best"], "k-", lw=1.2, label="best per point")
    ax_obj.set_ylabel("objective")
    values = [r["objective"] for r in table.rows if r["objective"] is not None]
    if values and min(values) > 0 and max(values) > 100 * min(values):
        ax_obj.set_yscale("log")
    elif values:
        at_least_span(ax_obj, values)
    ax_obj.legend(fontsize=8)
    ax_time.scatter([where(r) for r in table.rows], [1e3 * r["solve_time"] for r in table.rows], s=10, alpha=0.5)
    ax_time.plot(xs, 1e3 * per_point["time"], "k-", lw=1.0, label="median")
    ax_time.set_ylabel("solve time (ms)")
    ax_time.legend(fontsize=8)
    ax_ok.bar(xs, per_point["rate"], width=_bar_width(xs), color="C2")
    ax_ok.set_ylim(0, 1.05)
    ax_ok.set_ylabel("converged (fraction)")
    ax_ok.set_xlabel(label)
    return fig


def _bar_width(xs: list[float]) -> float:
    steps = np.diff(sorted(set(xs)))
    return 0.8 * float(steps.min()) if steps.size else 0.8


def _two_axes(fig: Any, table: Any, columns: list[str], per_point: dict[str, np.ndarray]) -> Any:
    first, second = columns
    a_values = sorted({r[first] for r in table.rows})
    b_values = sorted({r[second] for r in table.rows})
    axes = fig.subplots(1, 3)
    for ax, key, title in zip(axes, ("best", "time", "rate"),
                              ("best objective", "median solve time (s)", "converged (fraction)")):
        grid = np.full((len(a_values), len(b_values)), np.nan)
        for row, value in zip(per_point["rows"], per_point[key]):
            grid[a_values.index(row[first]), b_values.index(row[second])] = value
        limits = {"vmin": 0.0, "vmax": 1.0} if key == "rate" else {}
        image = ax.pcolormesh(b_values, a_values, grid, shading="nearest", **limits)
        fig.colorbar(image, ax=ax)
        ax.set_title(title)
        ax.set_xlabel(second)
        ax.set_ylabel(first)
    return fig
