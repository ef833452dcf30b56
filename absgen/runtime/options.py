"""Ipopt options: absgen's defaults, the linked Ipopt's own option table (read once from its
documentation), and the check every option meets before Ipopt sees it (name, type, range).
"""

from __future__ import annotations

import difflib
import math
import os
import re
import tempfile
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .values import describe

if TYPE_CHECKING:
    from .solver import Solver


DEFAULT_OPTIONS: dict[str, Any] = {"print_level": 0, "sb": "yes"}
"""Ipopt options applied unless the caller overrides them: quiet by default."""


WARM_START_OPTIONS: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
}
"""Ipopt options for a start from a previous result's primal and dual solution."""


SPATIAL_OPTIONS: dict[str, Any] = {"mu_strategy": "adaptive"}
"""Ipopt options of a cold start of a spatial model (layout dimension 3), under the task's and the
caller's. absgen.nlp.layout records them in layout.json "ipopt" "cold_start", which the C driver and
this module apply; this constant is read directly only for a layout without that entry. Ipopt's
default monotone barrier took 1331 iterations (absolute) or failed in restoration (relative) on
the spatial monoped's drop test from the straight-line guess; the adaptive barrier update takes
about 100 in either (docs/benchmarks.md, "Spatial monoped"). 2D models keep the monotone
default, on which their recorded results rest."""


_OPTION_TABLES: dict[str, dict[str, dict[str, Any]] | None] = {}


_OPTION_LOCK = threading.Lock()


_INT_MAX = 2**31 - 1


def ipopt_options(solver: Solver) -> dict[str, dict[str, Any]] | None:
    """name → {"type": "real" | "integer" | "string", "lower", "upper", strict bounds, "values"}
    of the linked Ipopt, read once per process from its own documentation (printed to a
    temporary file by a throwaway handle, nothing on the console). None if that failed."""
    with _OPTION_LOCK:
        if solver._prefix not in _OPTION_TABLES:
            _OPTION_TABLES[solver._prefix] = _read_option_table(solver)
        return _OPTION_TABLES[solver._prefix]


def _read_option_table(solver: Solver) -> dict[str, dict[str, Any]] | None:
    fn, ffi = solver._fn, solver._ffi
    handle = ffi.gc(fn["create"](), fn["free"])
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "ipopt_options.txt")
        settings = [("print_options_documentation", "yes"), ("print_options_mode", "doxygen"),
                    ("print_advanced_options", "yes"), ("output_file", path), ("sb", "yes")]
        for key, value in settings:
            fn["set_option_str"](handle, key.encode(), value.encode())
        for key, value in (("print_level", 0), ("file_print_level", 3), ("max_iter", 0)):
            fn["set_option_int"](handle, key.encode(), value)
        fn["set_option_num"](handle, b"constr_mult_init_max", 0.0)
        fn["solve"](handle, ffi.NULL, ffi.NULL, ffi.NULL)
        try:
            text = Path(path).read_text(errors="replace")
        except OSError:
            return None
    return option_table(text)


def option_table(documentation: str) -> dict[str, dict[str, Any]] | None:
    """The option table (as _ipopt_options) of an Ipopt's doxygen-formatted option
    documentation, with the options it leaves undocumented; None if it lists too few options
    to be a real documentation (a failed or truncated read)."""
    table = _parse_option_documentation(documentation)
    return {**_UNDOCUMENTED_OPTIONS, **table} if len(table) > 50 else None


_YES_NO = {"type": "string", "values": ["yes", "no"], "lower": None, "upper": None,
           "strict_lower": False, "strict_upper": False}


_UNDOCUMENTED_OPTIONS: dict[str, dict[str, Any]] = {
    "sb": _YES_NO, "suppress_all_output": _YES_NO, "magic_steps": _YES_NO, "wsmp_iterative": _YES_NO,
    "adaptive_mu_safeguard_factor": {"type": "real", "lower": 0.0, "upper": None,
                                     "strict_lower": False, "strict_upper": False},
}
"""Options Ipopt 3.14 registers in its "Undocumented" category, which its documentation (and so
the table read from it) leaves out."""


_RANGE = re.compile(r"valid range for this (real|integer) option is (.*?) and its default")


_BOUND = re.compile(r"^(?:(\S+) (<|&le;) )?[A-Za-z0-9_]+(?: (<|&le;) (\S+))?$")


def _parse_option_documentation(text: str) -> dict[str, dict[str, Any]]:
    """Option entries of Ipopt's doxygen-formatted option documentation."""
    table: dict[str, dict[str, Any]] = {}
    for chunk in text.split("\\anchor OPT_")[1:]:
        name = chunk.split(None, 1)[0]
        entry: dict[str, Any] = {"lower": None, "upper": None, "strict_lower": False, "strict_upper": False}
        kind = re.search(r"for this (real|integer|string) option", chunk)
        if kind is None:
            continue
        entry["type"] = kind.group(1)
        found = _RANGE.search(chunk)
        if found and found.group(2) != "unrestricted":
            bound = _BOUND.match(found.group(2).strip())
            if bound:
                lo, op_lo, op_hi, hi = bound.groups()
                entry.update(lower=_number(lo), upper=_number(hi),
                             strict_lower=op_lo == "<", strict_upper=op_hi == "<")
        if entry["type"] == "string":
            listed = chunk.split("Possible values:", 1)[1] if "Possible values:" in chunk else ""
            inline = listed.split("\n", 1)[0].strip()  # "yes, no" for boolean options
            values = ([v.strip() for v in inline.split(",")] if inline
                      else re.findall(r"^ - ([^:\s]+):", listed, re.MULTILINE))
            entry["values"] = None if not values or "*" in values else [v.lower() for v in values]
        table[name] = entry
    return table


def _number(text: str | None) -> float | None:
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def checked_option(key: Any, value: Any, table: Mapping[str, Mapping[str, Any]] | None) -> tuple[str, str, Any]:
    """(key, "str" | "int" | "num", value) for one option, or a TypeError / ValueError saying why not."""
    if not isinstance(key, str):
        raise TypeError(f"options: keys must be Ipopt option names (str), got {describe(key)}")
    if not key or "\0" in key or not key.isascii():
        raise ValueError(f"options: {key!r} is not an Ipopt option name (ASCII, no NUL characters)")
    entry = table.get(key) if table is not None else None
    if table is not None and entry is None:
        close = difflib.get_close_matches(key, list(table), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise ValueError(f"option {key!r}: not an option of the linked Ipopt{hint}")
    kind = entry["type"] if entry else None
    if isinstance(value, (bool, np.bool_)):
        if kind not in (None, "string") or (entry and entry.get("values") and "yes" not in entry["values"]):
            raise TypeError(f"option {key!r}: True/False stand for 'yes'/'no', which this "
                            f"{kind} option does not take; got {value!r}")
        value = "yes" if value else "no"
    if isinstance(value, str):
        return key, "str", _checked_string(key, value, entry)
    if not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"option {key!r}: expected a str, int, float or bool, got {describe(value)}")
    if kind == "string":
        raise TypeError(f"option {key!r}: expected a string ({_allowed_text(entry)}), got {describe(value)}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"option {key!r}: expected a finite number, got {number}")
    if kind == "integer" or (kind is None and isinstance(value, (int, np.integer))):
        if number != math.floor(number) or abs(number) > _INT_MAX:
            raise ValueError(f"option {key!r}: expected an integer (32-bit), got {value!r}")
        _check_option_range(key, number, entry)
        return key, "int", int(number)
    _check_option_range(key, number, entry)
    return key, "num", number


def _checked_string(key: str, value: str, entry: Mapping[str, Any] | None) -> str:
    if "\0" in value:
        raise ValueError(f"option {key!r}: value contains a NUL character: {value!r}")
    if entry is not None and entry["type"] != "string":
        raise TypeError(f"option {key!r}: expected a number ({entry['type']}), got the string {value!r}")
    allowed = entry.get("values") if entry else None
    if allowed and value.lower() not in allowed:
        raise ValueError(f"option {key!r}: expected one of {', '.join(allowed)}, got {value!r}")
    return value


def _allowed_text(entry: Mapping[str, Any] | None) -> str:
    values = entry.get("values") if entry else None
    return "one of " + ", ".join(values) if values else "any text"


def _check_option_range(key: str, number: float, entry: Mapping[str, Any] | None) -> None:
    if entry is None:
        return
    lo, hi = entry["lower"], entry["upper"]
    below = lo is not None and (number <= lo if entry["strict_lower"] else number < lo)
    above = hi is not None and (number >= hi if entry["strict_upper"] else number > hi)
    if below or above:
        text = " ".join(filter(None, [
            None if lo is None else f"{lo:g} {'<' if entry['strict_lower'] else '<='}", key,
            None if hi is None else f"{'<' if entry['strict_upper'] else '<='} {hi:g}"]))
        raise ValueError(f"option {key!r}: expected {text}, got {number:g}")
