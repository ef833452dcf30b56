"""Markdown for report.md: tables and the formatting of their cells.

Numbers are written for people: three significant digits, never e-notation, n/a for what was
not measured (``sig``, ``fmt``); counts, percentages and "x % fewer" have their own forms.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any


def md_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub-flavoured Markdown table; the first column left-aligned, the others right."""
    align = ["---"] + ["---:"] * (len(headers) - 1)
    lines = [headers, align, *[[fmt(v) for v in row] for row in rows]]
    return "\n".join("| " + " | ".join(str(v) for v in line) + " |" for line in lines)


def fmt(value: Any) -> str:
    """Numbers for people: ints as is, floats to 3 significant digits, None as n/a."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return sig(value)
    return str(value)


def sig(value: float | None, digits: int = 3) -> str:
    """``value`` rounded to ``digits`` significant digits, never in e-notation: 155.4 → "155",
    0.9266 → "0.927", 1234.5 → "1234", 1.0 → "1" (a timing's fourth digit is noise, an integer part is not
    dropped)."""
    if value is None or not math.isfinite(value):
        return "n/a"
    if float(value).is_integer():
        return str(int(value))
    decimals = max(digits - 1 - math.floor(math.log10(abs(value))), 0)
    return f"{value:.{decimals}f}"


def count(value: float) -> str:
    """A median of counts: whole, or .5 between two."""
    return "n/a" if math.isnan(value) else (f"{value:.0f}" if float(value).is_integer() else f"{value:.1f}")


def percent(value: float) -> str:
    """A share in percent to one decimal."""
    return "n/a" if value is None or math.isnan(value) else f"{value:.1f}"


def less(value: float | None, less: str, more: str) -> str:
    """A percentage in words: ``12.5 % fewer`` for 12.5, ``3.0 % more`` for −3."""
    if value is None:
        return f"n/a {less}"
    return f"{abs(value):.1f} % {less if value >= 0 else more}"
