"""The comparison figures, drawn with matplotlib's Agg canvas (no display, no pyplot state).

- ``operation_counts``: seed fig. 3.1 style — operations per dynamics term and per compiled
  kernel, absolute beside relative;
- ``coriolis_spy``: seed fig. 3.2 style — one row per coordinate (link), absolute beside
  relative, the numerically non-zero Hessian entries black and the structural-only (identically
  zero) ones light grey, with a legend saying so; for more than ``PAIRED_MAX`` coordinates or
  unequal sizes (3D) a grid of panels per formulation;
- ``contact_spy``: seed fig. 3.3 style — per contact, J_L and the Hessian of the contact height,
  absolute beside relative, labelled; only for models with contacts. Spatial (or large) models
  get the whole contact Jacobian, every contact's x, y, z rows stacked, columns named by
  coordinate, absolute above relative;
- ``problem_sizes``: variables, constraints and Jacobian / Hessian non-zeros of the NLP;
- ``solve_times``: seed fig. 3.5 style — circle = median, bar = interquartile range, faint dots =
  individual solves, per formulation; ``sweep_times`` the same per n of a sweep.

Every function writes one PNG (``canvas.save``) and returns its path; ``canvas.DPI`` keeps files
small.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from absgen.analysis.canvas import new_figure, plain_log_labels, save
from absgen.analysis.comparison import SweepRow
from absgen.analysis.counts import OpCount
from absgen.analysis.sizes import ProblemSize
from absgen.analysis.sparsity import ContactPattern, HessianPattern, Pattern
from absgen.analysis.timing import SolveRecord, TimingStats
from absgen.model.types import FORMULATIONS, PAIR

COLORS = {"absolute": "C0", "relative": "C1", "maximal": "C2"}
ORDER = PAIR
"""The chapter's two formulations: the spy figures pair them; the bar and timing figures draw
every formulation the run measured (``_order``: maximal too with ``absgen compare -f all``)."""
SPY_COLORS = ListedColormap(["white", "0.8", "black"])
"""Spy plot values: 0 zero, 1 structural but identically zero, 2 numerically non-zero."""


def _order(values: Mapping[str, Any]) -> tuple[str, ...]:
    """The formulations ``values`` has, in ``FORMULATIONS`` order."""
    return tuple(f for f in FORMULATIONS if f in values)


def _grouped_bars(ax: Any, labels: Sequence[str], values: Mapping[str, Sequence[float | None]],
                  ylabel: str) -> None:
    """Bars per label, one per formulation side by side, each annotated with its value."""
    x = np.arange(len(labels))
    order = _order(values)
    width = 0.38 if len(order) == 2 else 0.8 / len(order)
    for k, form in enumerate(order):
        heights = [v if v is not None else 0 for v in values[form]]
        bars = ax.bar(x + (k - (len(order) - 1) / 2) * width, heights, width, color=COLORS[form], label=form)
        texts = ["n/a" if v is None else f"{v:g}" for v in values[form]]
        ax.bar_label(bars, texts, fontsize=7, padding=1)
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylabel(ylabel)
    ax.margins(y=0.15)
    ax.legend(fontsize=8)


def operation_counts(terms: Mapping[str, list[OpCount]], kernels: Mapping[str, list[OpCount]],
                     path: Path) -> Path:
    """Fig. 3.1 style: operations of M, C q̇, G, B, φ, … (left) and of the dynamics kernel (right)."""
    fig = new_figure(9.0, 3.6)
    left, right = fig.subplots(1, 2, width_ratios=[7, 3])
    _grouped_bars(left, [c.key for c in terms["absolute"]],
                  {f: [c.operations for c in terms[f]] for f in _order(terms)}, "operations (CSE'd SX)")
    left.set_title("dynamics terms", fontsize=9)
    _grouped_bars(right, [c.key.split(".")[1] for c in kernels["absolute"]],
                  {f: [c.operations for c in kernels[f]] for f in _order(kernels)}, "operations")
    right.set_title("compiled dynamics kernel", fontsize=9)
    return save(fig, path)


def _spy_image(pattern: Pattern) -> np.ndarray:
    """0 / 1 / 2 image of a Hessian pattern (see ``SPY_COLORS``)."""
    return pattern.structural.astype(int) + pattern.numeric.astype(int)


def math_label(name: str) -> str:
    """``q3`` → ``$q_{3}$`` and ``q̇3`` → ``$\\dot{q}_{3}$`` (the combining dot has no glyph)."""
    dotted = "\u0307" in name
    base, index = name.replace("\u0307", "")[0], name.replace("\u0307", "")[1:]
    return f"$\\dot{{{base}}}_{{{index}}}$" if dotted else f"${base}_{{{index}}}$"


def spy_legend(fig: Figure) -> None:
    """What black, grey and white mean in every spy panel, once per figure (at the bottom)."""
    from matplotlib.patches import Patch

    handles = [Patch(facecolor="black", edgecolor="0.5", label="numerically non-zero"),
               Patch(facecolor="0.8", edgecolor="0.5",
                     label="structural only (identically zero)"),
               Patch(facecolor="white", edgecolor="0.5", label="zero")]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=7, frameon=False)


PAIRED_MAX = 6
"""Up to this many rows of C q̇ (the same number in both formulations) the Coriolis figure pairs
absolute and relative row by row; beyond it (or when the sizes differ, as in 3D) each
formulation gets its own grid of panels."""
LABELLED_MAX = 16
"""Spy panels label every row and column up to this many; beyond it only the q | q̇ halves (or
nothing), which stay readable for nq ≈ 12–40."""


def coriolis_spy(patterns: Mapping[str, list[HessianPattern]],
                 names: Sequence[str] | Mapping[str, Sequence[str]], path: Path,
                 coordinates: Mapping[str, Sequence[str]] | None = None) -> Path:
    """Fig. 3.2 style: ∇²_(q,q̇) (C q̇)_i per row i of C q̇, absolute beside relative.

    names: the labels of z = (q, q̇) (``sparsity.variable_names``), one list for both
    formulations or one per formulation. coordinates: formulation → the names of q (row i of
    C q̇ belongs to coordinate i); without them rows are called "link i" (true for a fixed-base
    chain only). Small models of equal size get one row of panels per coordinate, absolute
    (left) beside relative (right); larger or unequal ones (3D) a grid per formulation.
    """
    labels = {f: list(names[f]) if isinstance(names, Mapping) else list(names) for f in ORDER}
    n = {f: len(patterns[f]) for f in ORDER}
    if n["absolute"] == n["relative"] <= PAIRED_MAX:
        return _paired_coriolis(patterns, labels, path, coordinates)
    return _grid_coriolis(patterns, labels, path, coordinates)


def _row_title(form: str, i: int, coordinates: Mapping[str, Sequence[str]] | None) -> str:
    """``q3 = base.pitch`` (with coordinates) or ``link 3``."""
    return f"q{i + 1} = {coordinates[form][i]}" if coordinates else f"link {i + 1}"


def _paired_coriolis(patterns: Mapping[str, list[HessianPattern]], names: Mapping[str, list[str]],
                     path: Path, coordinates: Mapping[str, Sequence[str]] | None) -> Path:
    """One row per coordinate, absolute (left) beside relative (right), every tick labelled."""
    n = len(patterns["absolute"])
    fig = new_figure(5.0, 2.2 * n + 0.8)
    axes = np.atleast_2d(fig.subplots(n, 2))
    for col, form in enumerate(ORDER):
        labels = [math_label(v) for v in names[form]]
        for i, pat in enumerate(patterns[form]):
            ax = axes[i, col]
            ax.imshow(_spy_image(pat), cmap=SPY_COLORS, vmin=0, vmax=2, interpolation="nearest")
            ax.set_xticks(range(len(labels)), labels, fontsize=6)
            ax.set_yticks(range(len(labels)), labels, fontsize=6)
            ax.set_title(f"{form}, {_row_title(form, i, coordinates)}: {pat.nnz_numeric} nz "
                         f"({pat.nnz_structural} structural)", fontsize=7)
    spy_legend(fig)
    return save(fig, path)


def grid_shape(count: int) -> tuple[int, int]:
    """(rows, columns) of a grid of ``count`` panels: 6 columns, 8 beyond 24 panels."""
    columns = min(count, 8 if count > 24 else 6)
    return -(-count // columns), columns


def _halves(ax: Any, nq: int, labels: Sequence[str]) -> None:
    """Ticks of a (q, q̇) Hessian panel: every label when small, else the q | q̇ halves split by
    a thin line."""
    if 2 * nq <= LABELLED_MAX:
        ticks = [math_label(v) for v in labels]
        ax.set_xticks(range(2 * nq), ticks, fontsize=5)
        ax.set_yticks(range(2 * nq), ticks, fontsize=5)
        return
    middle = [(nq - 1) / 2, nq + (nq - 1) / 2]
    ax.set_xticks(middle, ["$q$", "$\\dot{q}$"], fontsize=7)
    ax.set_yticks(middle, ["$q$", "$\\dot{q}$"], fontsize=7)
    for line in (ax.axhline, ax.axvline):
        line(nq - 0.5, color="C0", lw=0.5, alpha=0.6)


def _grid_coriolis(patterns: Mapping[str, list[HessianPattern]], names: Mapping[str, list[str]],
                   path: Path, coordinates: Mapping[str, Sequence[str]] | None) -> Path:
    """A grid of panels per formulation (absolute above relative), each titled by its
    coordinate and its numeric non-zeros; the section title gives the totals."""
    shapes = {f: grid_shape(len(patterns[f])) for f in ORDER}
    columns = max(c for _, c in shapes.values())
    rows = [shapes[f][0] for f in ORDER]
    fig = new_figure(1.55 * columns + 0.4, 1.6 * sum(rows) + 1.0)
    sections = fig.subfigures(2, 1, height_ratios=rows)
    for section, form in zip(sections, ORDER):
        pats = patterns[form]
        nq = len(pats)
        r = shapes[form][0]
        axes = np.atleast_2d(section.subplots(r, columns, squeeze=False))
        for k, ax in enumerate(axes.flat):
            if k >= nq:
                ax.set_visible(False)
                continue
            ax.imshow(_spy_image(pats[k]), cmap=SPY_COLORS, vmin=0, vmax=2, interpolation="nearest")
            _halves(ax, nq, names[form])
            ax.set_title(f"{_row_title(form, k, coordinates)}: {pats[k].nnz_numeric} nz", fontsize=6)
        total = sum(p.nnz_numeric for p in pats)
        section.suptitle(f"{form}: ∇²(C q̇)_i w.r.t. (q, q̇), {2 * nq} × {2 * nq} per row i of C q̇; "
                         f"{total} numeric non-zeros in all ({sum(p.nnz_structural for p in pats)} "
                         "structural)", fontsize=8)
    spy_legend(fig)
    return save(fig, path)


def _spy(ax: Any, pattern: Pattern, title: str, rows: Sequence[str], cols: Sequence[str]) -> None:
    """One labelled spy panel (contact figures): black numeric, grey structural."""
    ax.imshow(_spy_image(pattern), cmap=SPY_COLORS, vmin=0, vmax=2, interpolation="nearest")
    ax.set_xticks(range(len(cols)), cols, fontsize=6)
    ax.set_yticks(range(len(rows)), rows, fontsize=6)
    ax.set_title(f"{title}: {pattern.nnz_numeric} nz", fontsize=7)
    cell_grid(ax, pattern.numeric.shape)


def cell_grid(ax: Any, shape: tuple[int, ...]) -> None:
    """Thin light lines between the cells of a spy panel, so entries can be counted."""
    ax.set_xticks(np.arange(shape[1] + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(shape[0] + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="0.65", lw=0.3)
    ax.tick_params(which="minor", length=0)


def contact_spy(patterns: Mapping[str, list[ContactPattern]], path: Path,
                coordinates: Mapping[str, Sequence[str]] | None = None) -> Path:
    """Fig. 3.3 style: the contact Jacobian J_L and ∇²_q z_c per contact, absolute beside or
    above relative.

    Planar models with few coordinates: one row per contact, J_L (rows x, z; columns q) and
    ∇²z_c of each formulation, tick labels q1 … qn (each formulation's own coordinates, listed
    in the title). Spatial models (three rows per contact) or more than ``LABELLED_MAX``
    coordinates: ``_stacked_contact_spy``.
    """
    first = patterns["absolute"][0].jacobian.numeric
    nq = max(p[0].jacobian.numeric.shape[1] for p in patterns.values())
    if first.shape[0] == 3 or nq > LABELLED_MAX:
        return _stacked_contact_spy(patterns, path, coordinates)
    n = len(patterns["absolute"])
    fig = new_figure(8.0, 2.3 * n + 0.9)
    axes = np.atleast_2d(fig.subplots(n, 4))
    for i, (a, r) in enumerate(zip(patterns["absolute"], patterns["relative"])):
        for col, (form, p) in enumerate((("absolute", a), ("relative", r))):
            q = [math_label(f"q{j + 1}") for j in range(p.jacobian.numeric.shape[1])]
            _spy(axes[i, col], p.jacobian, f"{a.name}, {form}: J_L", ["$x_c$", "$z_c$"], q)
            _spy(axes[i, 2 + col], p.height_hessian, f"{a.name}, {form}: ∇²z_c", q, q)
    if coordinates:
        fig.suptitle("\n".join(f"{form}: q = ({', '.join(coordinates[form])})" for form in ORDER),
                     fontsize=7)
    spy_legend(fig)
    return save(fig, path)


CELL_MAX = 0.32
"""Largest spy cell drawn, inches (a small J_L would otherwise fill the page)."""


def stacked_jacobian(contacts: Sequence[ContactPattern]) -> tuple[Pattern, list[str]]:
    """All contacts' J_L stacked (rows: contact by contact, its world axes) and the row labels
    ``<contact> x`` …: the whole contact Jacobian of the model, seed fig. 3.3's picture."""
    structural = np.vstack([c.jacobian.structural for c in contacts])
    numeric = np.vstack([c.jacobian.numeric for c in contacts])
    axes = ("x", "y", "z") if contacts[0].jacobian.numeric.shape[0] == 3 else ("x", "z")
    return Pattern(structural, numeric), [f"{c.name} {a}" for c in contacts for a in axes]


def _stacked_contact_spy(patterns: Mapping[str, list[ContactPattern]], path: Path,
                         coordinates: Mapping[str, Sequence[str]] | None) -> Path:
    """Spatial / large models: per formulation the stacked J_L (columns named by coordinate),
    absolute above relative; below, ∇²z_c per contact (columns) and formulation (rows)."""
    width = 10.0
    nq = {f: patterns[f][0].jacobian.numeric.shape[1] for f in ORDER}
    rows = sum(p.jacobian.numeric.shape[0] for p in patterns["absolute"])
    cell = min(CELL_MAX, (width - 1.6) / max(nq.values()))
    n_contacts = len(patterns["absolute"])
    square = min(2.4, (width - 0.5) / n_contacts - 0.4)
    top_height = 2 * (cell * rows + 1.3)
    fig = new_figure(width, top_height + 2 * (square + 0.5) + 0.6)
    top, bottom = fig.subfigures(2, 1, height_ratios=[top_height, 2 * (square + 0.5)])
    for ax, form in zip(top.subplots(2, 1), ORDER):
        stacked, labels = stacked_jacobian(patterns[form])
        names = list(coordinates[form]) if coordinates else [f"q{j + 1}" for j in range(nq[form])]
        _spy(ax, stacked, f"{form}: contact Jacobian J_L ({len(labels)} × {nq[form]})", labels, names)
        ax.tick_params(axis="x", labelrotation=90)
        for k in range(1, n_contacts):  # a thin line between contacts
            ax.axhline(k * len(labels) / n_contacts - 0.5, color="C0", lw=0.5, alpha=0.6)
    hess = np.atleast_2d(bottom.subplots(2, n_contacts, squeeze=False))
    for row, form in enumerate(ORDER):
        for col, contact in enumerate(patterns[form]):
            ax = hess[row, col]
            pattern = contact.height_hessian
            names = list(coordinates[form]) if coordinates else [f"q{j + 1}" for j in range(nq[form])]
            _spy(ax, pattern, "", names, names)
            if nq[form] > LABELLED_MAX:
                ax.set_xticks([])
                ax.set_yticks([])
            ax.tick_params(axis="both", labelsize=5)
            ax.tick_params(axis="x", labelrotation=90)
            ax.set_title(f"{contact.name}, {form}: ∇²z_c ({nq[form]} × {nq[form]}): "
                         f"{pattern.nnz_numeric} nz", fontsize=7)
    spy_legend(fig)
    return save(fig, path)


def problem_sizes(sizes: Mapping[str, ProblemSize], path: Path) -> Path:
    """Variables, constraints and Jacobian / Hessian non-zeros (totals) per formulation."""
    fig = new_figure(6.0, 3.4)
    ax = fig.subplots()
    keys = ["variables", "constraints", "nnz_jac", "nnz_hess"]
    _grouped_bars(ax, keys, {f: [sizes[f].totals()[k] for k in keys] for f in _order(sizes)}, "count")
    ax.set_title(f"NLP size, N = {sizes['absolute'].N} nodes", fontsize=9)
    return save(fig, path)


def _median_iqr(ax: Any, x: float, stats: Any, color: str, label: str | None) -> None:
    """Circle at the median, vertical bar over the interquartile range."""
    ax.errorbar([x], [stats.median], yerr=[[stats.median - stats.q1], [stats.q3 - stats.median]],
                fmt="o", color=color, capsize=4, ms=7, label=label)


def solve_times(stats: Mapping[str, TimingStats], records: Sequence[SolveRecord],
                path: Path) -> Path:
    """Fig. 3.5 style: solve time and iterations, circle = median, bar = IQR, dots = solves."""
    fig = new_figure(6.4, 3.4)
    axes = fig.subplots(1, 2)
    jitter = np.random.default_rng(0)
    order = _order(stats)
    for k, form in enumerate(order):
        ok = [r for r in records if r.formulation == form and r.success]
        for ax, attr in zip(axes, ("solve_time", "iterations")):
            ax.plot(k + 0.15 + jitter.uniform(-0.05, 0.05, len(ok)), [getattr(r, attr) for r in ok],
                    ".", color=COLORS[form], alpha=0.35)
            _median_iqr(ax, k, getattr(stats[form], attr), COLORS[form], None)
    for ax, label in zip(axes, ("solve time [s]", "iterations")):
        ax.set_xticks(range(len(order)), [f"{f}\n{stats[f].successes}/{stats[f].solves} ok"
                                          for f in order], fontsize=8)
        ax.set_ylabel(label)
        ax.set_xlim(-0.5, len(order) - 0.5)
    fig.suptitle("random starts: circle = median, bar = IQR, dots = single solves", fontsize=9)
    return save(fig, path)


def sweep_times(points: Sequence[SweepRow], path: Path) -> Path:
    """Against n: solve time, time per iteration and the share of the solve spent in function
    evaluations (the part fewer operations can shrink); circle = median, bar = IQR."""
    fig = new_figure(10.5, 3.4)
    axes = fig.subplots(1, 3)
    panels = (("solve_time", 1.0, "solve time [s]", True),
              ("time_per_iteration", 1e3, "time per iteration [ms]", True),
              ("eval_fraction", 100.0, "% of solve in function evaluations", False))
    for k, form in enumerate(ORDER):
        for j, p in enumerate(points):
            for ax, (attr, scale, _, _) in zip(axes, panels):
                q = getattr(p.stats[form], attr)
                scaled = type(q)(scale * q.median, scale * q.q1, scale * q.q3)
                _median_iqr(ax, p.n + (k - 0.5) * 0.2, scaled, COLORS[form], form if j == 0 else None)
    for ax, (_, _, label, log) in zip(axes, panels):
        if log:
            ax.set_yscale("log")
            plain_log_labels(ax.yaxis)
        ax.set_xlabel("links n")
        ax.set_ylabel(label)
        ax.set_xticks([p.n for p in points])
        ax.legend(fontsize=8)
    fig.suptitle("n-link chain sweep: circle = median, bar = IQR over converged solves", fontsize=9)
    return save(fig, path)
