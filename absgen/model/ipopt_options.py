"""A task's default Ipopt options (``task.ipopt``), checked against a real Ipopt when the model loads.

The schema admits names of the right shape and values of the right type; whether Ipopt knows the
name, and whether the value is of its type and inside its range, only Ipopt can say. The Ipopt
asked is the one in the casadi wheel, the one ``absgen build`` links by default: its own option
documentation, printed by a throwaway one-variable problem, read by the same parser and checked by
the same rule (``absgen.runtime.checked_option``) as the options given when solving, and besides
by the allow-list of options a model file may carry (``absgen.runtime.MODEL_FILE_OPTIONS``: a model
file is data, so no option of it names a file, loads a library or turns on a debugging mode). So a misspelt
``mu_stratgy`` is refused with its file, line and a suggestion before anything is built, and every
value leaves here with the type the option takes (an integer given for a real option becomes a
float), which is what the C driver's typed setters need.

Only models that set ``task.ipopt`` pay for the check (about 0.5 s, once per process).
"""

from __future__ import annotations

import functools
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import Issue

_PRINT_DOCUMENTATION = {
    "print_options_documentation": "yes", "print_options_mode": "doxygen",
    "print_advanced_options": "yes", "file_print_level": 3, "print_level": 0, "sb": "yes", "max_iter": 0,
}


@functools.cache
def casadi_ipopt_options() -> dict[str, dict[str, Any]] | None:
    """The option table of the casadi wheel's Ipopt (``absgen.runtime.option_table``), read once;
    None if it could not be read (then names are left to the check at solve time)."""
    # the solve-time reader's parser: one reading of Ipopt's text
    from absgen.runtime import option_table
    try:
        import casadi as ca
    except ImportError:
        return None
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "ipopt_options.txt")
        x = ca.SX.sym("x")
        try:
            probe = ca.nlpsol("ipopt_options", "ipopt", {"x": x, "f": x * x},
                              {"print_time": False, "ipopt": {**_PRINT_DOCUMENTATION, "output_file": path}})
            probe(x0=1.0)
            text = Path(path).read_text(errors="replace")
        except (RuntimeError, OSError):
            return None
    return option_table(text)


def checked_task_options(options: tuple[tuple[str, Any], ...]
                         ) -> tuple[tuple[tuple[str, str | int | float], ...], list[Issue]]:
    """(the options with each value of its option's type, issues): one issue per option the
    Ipopt does not take, or a model file may not set (``absgen.runtime.MODEL_FILE_OPTIONS``:
    no file, library or debugging option), at field ``task.ipopt.<name>``."""
    if not options:
        return (), []
    from absgen.runtime.options import checked_model_option  # the rule options given when solving meet, and the allow-list
    table = casadi_ipopt_options()
    checked: list[tuple[str, str | int | float]] = []
    issues: list[Issue] = []
    for name, value in options:
        try:
            _, _, typed = checked_model_option(name, value, table)
        except (TypeError, ValueError) as exc:
            issues.append((("task", "ipopt", name), _without_prefix(str(exc), name)))
            continue
        checked.append((name, typed))
    return tuple(checked), issues


def _without_prefix(message: str, name: str) -> str:
    """checked_option's message without its leading ``option 'name': `` (the field path says it)."""
    prefix = f"option {name!r}: "
    return message.removeprefix(prefix)


def iter_kinds(options: tuple[tuple[str, str | int | float], ...]) -> Iterator[tuple[str, str, str | int | float]]:
    """(name, "str" | "int" | "num", value) of checked options, the kind from the value's type."""
    for name, value in options:
        kind = "str" if isinstance(value, str) else "int" if isinstance(value, int) else "num"
        yield name, kind, value
