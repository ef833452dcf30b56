"""Escaping filters: every string that reaches a generated file goes through one of these.

Each filter turns arbitrary text (quotes, backslashes, ``*/``, ``${x}``, ``;``, newlines, NUL,
lone surrogates from undecodable file names, any unicode) into something that cannot change the
syntax of the file it lands in, and returns it as ``markupsafe.Markup`` so the environment's
``finalize`` guard (see ``finalize``) can tell escaped text from raw text:

| filter | result | for |
|---|---|---|
| ``py_str`` | a double-quoted Python string literal that evaluates to the text | Python code |
| ``py_doc`` | the body of such a literal: safe inside a ``\"\"\"`` docstring | Python docstrings |
| ``c_str`` | a C string literal holding the text's UTF-8 bytes | C code |
| ``c_comment`` | one line without ``*/``, ``/*`` or ``??`` | inside ``/* */`` |
| ``cmake_str`` | a quoted CMake argument: one list element, no variable expansion | CMake code |
| ``cmake_comment`` | one line | after ``#`` in CMake |
| ``md`` | text with Markdown punctuation backslash-escaped, one line | Markdown text |
| ``md_code`` | a complete Markdown code span (backticks included), one line | Markdown |
| ``c_ident`` | the text itself if it is a C identifier, else ``ValueError`` | names, everywhere |

Identifiers (model and block names) are validated upstream; ``c_ident`` is the last line of
defence so a bad name can never reach C (or CMake, or Python) unescaped.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import jinja2
from markupsafe import Markup

from absgen.model.names import (
    C_KEYWORDS,  # the one list (C99 to C23) the name rule refuses
)

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_PLAIN = re.compile(r"[A-Za-z0-9_.,+\- {}]*\Z")
"""Raw (unfiltered) strings a template may print: identifiers, numbers, C initialiser lists."""


def display_text(text: str) -> str:
    """``text`` with undecodable file-name bytes (lone surrogates) spelled ``\\xff``.

    Path names on POSIX are bytes; Python decodes the non-UTF-8 ones with surrogateescape,
    which no UTF-8 file can hold. The original bytes are shown as backslash escapes instead.
    """
    try:
        raw = text.encode("utf-8", "surrogateescape")
    except UnicodeEncodeError:  # a surrogate that did not come from a file name
        raw = text.encode("utf-8", "backslashreplace")
    return raw.decode("utf-8", "backslashreplace")


def _char_escape(ch: str) -> str:
    code = ord(ch)
    if code < 0x100:
        return f"\\x{code:02x}"
    return f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def _visible(text: str, escape_backslash: bool = False) -> str:
    """One line of printable characters: each non-printable one (newlines, NUL, surrogates,
    line separators, ...) written as a Python-style ``\\x..``/``\\u..`` escape. Backslashes
    are doubled only where they are escapes themselves (Python literals)."""
    out = []
    for ch in text:
        if ch == "\\" and escape_backslash:
            out.append("\\\\")
        elif ch.isprintable():
            out.append(ch)
        else:
            out.append(_char_escape(ch))
    return "".join(out)


def py_doc(text: str) -> Markup:
    """The body of a double-quoted Python literal for ``text``; ``\"\"\"`` + it + ``\"\"\"`` is a
    docstring equal to ``text`` (quotes and backslashes escaped, so it can neither end early
    nor end in a stray quote)."""
    return Markup(_visible(str(text), escape_backslash=True).replace('"', '\\"'))


def py_str(text: str) -> Markup:
    """A Python string literal that evaluates to ``text``."""
    return Markup(f'"{py_doc(text)}"')


def _c_bytes(text: str) -> bytes:
    try:
        return text.encode("utf-8", "surrogateescape")
    except UnicodeEncodeError:
        return text.encode("utf-8", "surrogatepass")


def c_str(text: str) -> Markup:
    """A C string literal whose bytes are ``text`` in UTF-8 (file-name bytes kept as they were).

    Non-printable and non-ASCII bytes become three-digit octal escapes (hex escapes in C do
    not stop after two digits); ``?`` is escaped so no trigraph forms.
    """
    out = []
    for byte in _c_bytes(str(text)):
        ch = chr(byte)
        if ch in '\\"?':
            out.append("\\" + ch)
        elif 0x20 <= byte < 0x7F:
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return Markup('"' + "".join(out) + '"')


def c_comment(text: str) -> Markup:
    """``text`` safe inside a ``/* */`` comment: one line, no ``*/`` or ``/*``, no ``??``.
    (A backslash stays: with no newline after it, it cannot splice lines.)"""
    line = _visible(str(text)).replace("*/", "*\\/").replace("/*", "/\\*")
    return Markup(re.sub(r"\?(?=\?)", "?\\\\", line))  # every "??" becomes "?\?", also in "???"


def cmake_str(text: str) -> Markup:
    """A quoted CMake argument for ``text``: ``\\``, ``"``, ``$`` (no variable reference),
    ``;`` (stays one list element, CMake's ``\\;``) and newlines escaped. CMake strings cannot
    hold NUL and other control characters: they become visible ``\\x..`` text, escaped."""
    out = []
    for ch in str(text):
        if ch in '\\"$;':
            out.append("\\" + ch)
        elif ch in "\n\r\t":
            out.append({"\n": "\\n", "\r": "\\r", "\t": "\\t"}[ch])
        elif ch.isprintable():
            out.append(ch)
        else:
            out.append("\\" + _char_escape(ch))
    return Markup('"' + "".join(out) + '"')


def cmake_comment(text: str) -> Markup:
    """``text`` safe after ``#`` in CMake: one line (a newline would end the comment)."""
    return Markup(_visible(str(text)))


_MD_PUNCTUATION = re.compile(r"([\\`*_{}\[\]()#+\-.!|<>~&\"'=:^$%@])")


def md(text: str) -> Markup:
    """``text`` as literal Markdown text: one line, every ASCII punctuation mark escaped."""
    return Markup(_MD_PUNCTUATION.sub(r"\\\1", _visible(str(text))))


def md_code(text: str) -> Markup:
    """A Markdown code span showing ``text`` (one line): fenced with more backticks than the
    longest run inside it, padded with a space when it starts or ends with a backtick (or is
    empty: an empty span would print its backticks)."""
    line = _visible(str(text))
    longest = max((len(run) for run in re.findall(r"`+", line)), default=0)
    fence = "`" * (longest + 1)
    pad = " " if not line or line.startswith("`") or line.endswith("`") else ""
    return Markup(f"{fence}{pad}{line}{pad}{fence}")


def c_ident(text: str) -> Markup:
    """``text`` unchanged if it is an ASCII C identifier and not a C keyword; else ValueError."""
    if not isinstance(text, str) or not _IDENTIFIER.match(text) or text in C_KEYWORDS:
        raise ValueError(f"internal error: {text!r} is not a C identifier and must not reach "
                         "generated code (names are checked when the model is loaded)")
    return Markup(text)


FILTERS: dict[str, Callable[[str], Markup]] = {
    "py_str": py_str, "py_doc": py_doc, "c_str": c_str, "c_comment": c_comment,
    "cmake_str": cmake_str, "cmake_comment": cmake_comment, "md": md, "md_code": md_code,
    "c_ident": c_ident,
}


def finalize(value: Any) -> Any:
    """The environment's guard on every ``{{ ... }}``: escaped text (Markup), finite numbers,
    and plain strings of identifier/number characters pass; anything else is refused, so a
    string that skipped its filter (or a NaN, or None) can never reach a generated file."""
    if isinstance(value, (Markup, jinja2.Undefined)):  # Undefined: jinja's own rules apply
        return value
    if isinstance(value, bool) or value is None:
        raise ValueError(f"template printed {value!r}: render an explicit value instead")
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"template printed the non-finite number {value!r}")
        return value
    if isinstance(value, str) and _PLAIN.match(value):
        return value
    raise ValueError(f"template printed {value!r} unescaped: pipe it through one of the "
                     f"escaping filters ({', '.join(FILTERS)})")
