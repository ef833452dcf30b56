"""The one rule for names that become C or Python identifiers.

The model name is the prefix of every generated C symbol and part of the Python module name;
body, joint (actuator) and contact names become CasADi symbol names, layout.json keys and
README table entries. CasADi rejects double, leading and trailing underscores, so the rule is
stricter than C's: ASCII words of letters and digits joined by single underscores, starting with
a letter, short enough for any linker, and never a C or Python keyword.

``name_problem`` says what is wrong (or None); ``check_name`` raises ValueError. The schema's
pattern (``NAME_PATTERN``) expresses the same rule for editors; the loader, ``build(name=...)``
and the CLI's ``--name`` all call these functions, so the rule lives in one place.
"""

from __future__ import annotations

import keyword
import re

MAX_NAME_LENGTH = 48
"""At most this many characters (C identifiers are significant to 63; room for prefixes)."""

NAME_PATTERN = "^[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*$"
"""The rule's shape as an ECMA/JSON Schema pattern (length and keywords are checked apart)."""

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*")

C_KEYWORDS = frozenset(
    ["auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void", "volatile", "while", "_Alignas", "_Alignof", "_Atomic", "_Bool", "_Complex", "_Generic", "_Imaginary", "_Noreturn", "_Static_assert", "_Thread_local", "alignas", "alignof", "bool", "constexpr", "false", "nullptr", "static_assert", "thread_local", "true", "typeof", "typeof_unqual", "_BitInt", "_Decimal32", "_Decimal64", "_Decimal128"]
)
RESERVED_NAMES = C_KEYWORDS | frozenset(keyword.kwlist)
"""C (C23) and Python keywords: never valid names."""

NAME_RULE = (
    f"a name of ASCII letters and digits in words joined by single underscores, starting with a "
    f"letter, at most {MAX_NAME_LENGTH} characters, not a C or Python keyword (e.g. 'pendulum4', "
    f"'left_knee')"
)
"""The rule in one sentence, for messages and docs."""


def name_problem(name: object) -> str | None:
    """None if ``name`` is a valid name, else "expected <NAME_RULE>, got <repr>" (with a hint
    saying which part of the rule it breaks)."""
    reason = _broken_part(name)
    if reason is None:
        return None
    shown = repr(name) if len(repr(name)) <= 60 else repr(name)[:57] + "..."
    return f"expected {NAME_RULE}, got {shown} ({reason})"


def check_name(name: object, what: str = "name") -> str:
    """``name`` itself if it is valid; otherwise ``ValueError(f"{what}: {name_problem(name)}")``."""
    problem = name_problem(name)
    if problem is not None or not isinstance(name, str):
        raise ValueError(f"{what}: {problem}")
    return name


def _broken_part(name: object) -> str | None:
    """Which part of the rule ``name`` breaks, or None if it keeps all of it."""
    if not isinstance(name, str):
        return f"not text but {type(name).__name__}"
    if len(name) > MAX_NAME_LENGTH:
        return f"{len(name)} characters"
    if not name.isascii():
        return "not ASCII"
    if _NAME.fullmatch(name) is None:
        return _shape_hint(name)
    if name in RESERVED_NAMES:
        return "a C or Python keyword"
    return None


def _shape_hint(name: str) -> str:
    """A short reason for a name of the wrong shape (ASCII, length already checked)."""
    if not name:
        return "empty"
    if not name[0].isalpha():
        return "does not start with a letter"
    if "__" in name or name.endswith("_"):
        return "double or trailing underscore"
    return "characters other than letters, digits and single underscores"
