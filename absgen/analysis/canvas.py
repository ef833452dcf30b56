"""The canvas every comparison figure is drawn on: a matplotlib Figure on its own Agg canvas,
written as a small PNG.

Shared by ``figures`` (the measurement figures) and ``motion`` (the trajectories and filmstrip),
so neither imports the other for it. No pyplot state and no display are involved.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter

DPI = 100
"""Resolution of every PNG: keeps the files small."""


def new_figure(width: float, height: float, layout: str | None = "constrained") -> Figure:
    """A Figure on its own Agg canvas (inches), so nothing depends on the pyplot backend."""
    fig = Figure(figsize=(width, height), layout=layout)
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: Path, dpi: int = DPI) -> Path:
    """Write ``fig`` as PNG to ``path`` (parents created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, format="png")
    return path


def plain_log_labels(axis: Any) -> None:
    """Tick labels of a log ``axis`` as plain numbers (``0.5``, ``2``, ``40``) instead of
    ``5×10⁻¹``: matplotlib still chooses which ticks get a label."""
    for minor in (False, True):
        chosen = axis.get_minor_formatter() if minor else axis.get_major_formatter()
        plain = FuncFormatter(lambda v, pos, chosen=chosen: f"{v:g}" if chosen(v, pos) else "")
        (axis.set_minor_formatter if minor else axis.set_major_formatter)(plain)
