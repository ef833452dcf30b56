"""Pass 1 of loading a model: file bytes → YAML tree, with every cost bounded.

A model file is small (the examples are 1–3 KiB), so the reader refuses, with a one-problem
:class:`~absgen.model.errors.ModelError` instead of hanging or running out of memory:

- anything but a regular file (a FIFO would block forever, ``/dev/zero`` never ends): checked with
  ``fstat`` on a descriptor opened non-blocking, so there is no window between check and read;
- more than ``MAX_FILE_BYTES`` (1 MiB), and text that is not UTF-8;
- more than ``MAX_YAML_NODES`` YAML nodes, where an alias counts as every node of what it
  refers to (so nine levels of ``&a [*b, *b, ...]`` — 9⁹ nodes from a few hundred bytes — stop
  at once), and an alias used inside its own anchor (an infinite structure);
- nesting deeper than ``MAX_NESTING`` (also through aliases; deep nesting otherwise ends in a
  RecursionError), and more than ``MAX_ALIASES`` aliases in all.

The limits are counted while ruamel composes the document, before any Python object is built.
"""

from __future__ import annotations

import re
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.composer import Composer
from ruamel.yaml.error import YAMLError
from ruamel.yaml.events import (
    AliasEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceStartEvent,
)

from absgen.runtime.files import FileTooLarge, NotARegularFile, read_regular_file

from .errors import ModelError, ModelProblem

MAX_FILE_BYTES = 1024 * 1024
"""Largest model file read, bytes (1 MiB; a 64-link model is about 10 KiB)."""
MAX_YAML_NODES = 20_000
"""Most YAML nodes (mappings, lists, keys and values) in one file, aliases expanded."""
MAX_NESTING = 32
"""Deepest nesting of mappings and lists (a model needs 5: task.initial.q[0])."""
MAX_ALIASES = 200
"""Most ``*alias`` uses in one file."""
MAX_DIGITS = 1000
"""Most digits of an integer written in a model file (a model needs a handful). Python refuses to
read one of more than 4300 decimal digits (a ValueError deep inside the YAML reader); a longer one
is refused here, with its line, before it is read."""
_INTEGER = re.compile(r"[-+]?[0-9_]+")


class _LimitExceeded(Exception):
    """Raised inside the composer when the document breaks a limit; carries line and message."""

    def __init__(self, line: int | None, message: str) -> None:
        super().__init__(message)
        self.line, self.message = line, message


def read_model_file(path: str | Path) -> str:
    """The text of the model file at ``path``: a regular file, at most MAX_FILE_BYTES, UTF-8."""
    source = str(path)
    try:
        data = read_regular_file(path, MAX_FILE_BYTES)
    except NotARegularFile as exc:
        raise _file_error(source, f"cannot read model file: it is {_kind(exc.mode)}, not a regular file") from None
    except FileTooLarge:
        raise _file_error(source, _too_large_message()) from None
    except OSError as exc:
        raise _file_error(source, f"cannot read model file: {exc.strerror}") from None
    return _decode(data, source)


def read_yaml(text: str, source: str) -> Any:
    """Parse ``text`` keeping line numbers (ruamel round-trip mode); a syntax error or a broken
    limit becomes a one-problem ModelError."""
    if len(text) > MAX_FILE_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_FILE_BYTES:
        raise _file_error(source, _too_large_message())
    yaml = YAML(typ="rt")
    yaml.Composer = _BoundedComposer
    try:
        return yaml.load(text)
    except _LimitExceeded as exc:
        raise ModelError([ModelProblem(source, exc.line, "", exc.message)]) from None
    except YAMLError as exc:
        raise ModelError([_yaml_problem(exc, source)]) from None


def plain(node: Any) -> Any:
    """The ruamel tree as plain dict/list/str/int/float/bool: what jsonschema and the builder expect
    (ruamel's scalar subclasses would otherwise leak into the Model). The tree's size and depth
    are bounded by the reader, so the recursion is too."""
    if isinstance(node, Mapping):
        return {key: plain(value) for key, value in node.items()}
    if isinstance(node, list):
        return [plain(value) for value in node]
    for kind in (bool, int, float, str):
        if isinstance(node, kind):
            return kind(node)
    return node


class _BoundedComposer(Composer):  # type: ignore[misc]
    """ruamel's composer, counting nodes (an alias as its anchor's whole size), nesting depth
    (an alias as its anchor's depth) and aliases, and stopping at the first broken limit."""

    def __init__(self, loader: Any = None) -> None:
        super().__init__(loader)
        self._nodes = 0
        self._aliases = 0
        self._level = 0
        self._deepest = 0
        self._open_anchors: list[str] = []
        self._anchor_size: dict[str, tuple[int, int]] = {}  # anchor -> (nodes, depth)

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.parser.peek_event()
        line = event.start_mark.line + 1 if event.start_mark is not None else None
        if isinstance(event, AliasEvent):
            self._use_alias(event.anchor, line)
            return super().compose_node(parent, index)
        self._count(1, self._level + 1, line)
        if isinstance(event, ScalarEvent):
            _check_digits(event, line)
        anchor = event.anchor
        if anchor is None or not isinstance(event, (MappingStartEvent, SequenceStartEvent)):
            if anchor is not None:
                self._anchor_size[anchor] = (1, 1)
            return self._descend(parent, index)
        start_nodes, outer_deepest = self._nodes, self._deepest
        self._deepest = self._level + 1
        self._open_anchors.append(anchor)
        node = self._descend(parent, index)
        self._open_anchors.pop()
        self._anchor_size[anchor] = (self._nodes - start_nodes + 1, self._deepest - self._level)
        self._deepest = max(outer_deepest, self._deepest)
        return node

    def _descend(self, parent: Any, index: Any) -> Any:
        self._level += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._level -= 1

    def _use_alias(self, anchor: str, line: int | None) -> None:
        """Count ``*anchor`` as every node it stands for; refuse one inside its own anchor."""
        self._aliases += 1
        if self._aliases > MAX_ALIASES:
            raise _LimitExceeded(line, f"too many aliases: more than {MAX_ALIASES} '*name' uses "
                                 "(write the values out, or use fewer aliases)")
        if anchor in self._open_anchors:
            raise _LimitExceeded(line, f"the alias *{anchor} is used inside its own anchor &{anchor} "
                                 "(a structure that contains itself is not a model)")
        nodes, depth = self._anchor_size.get(anchor, (1, 1))  # unknown: ruamel reports it
        self._count(nodes, self._level + depth, line)

    def _count(self, nodes: int, depth: int, line: int | None) -> None:
        self._nodes += nodes
        self._deepest = max(self._deepest, depth)
        if self._nodes > MAX_YAML_NODES:
            raise _LimitExceeded(line, f"too many YAML nodes: more than {MAX_YAML_NODES} values, "
                                 "keys and lists, counting what aliases expand to (a model needs a "
                                 "few hundred; is an alias repeated inside another?)")
        if depth > MAX_NESTING:
            raise _LimitExceeded(line, f"nested too deeply: more than {MAX_NESTING} levels of "
                                 "mappings and lists (a model needs 5)")


def _check_digits(event: ScalarEvent, line: int | None) -> None:
    """Refuse a plain integer of more than MAX_DIGITS digits (which the reader cannot convert)."""
    value = event.value
    if event.style is None and len(value) > MAX_DIGITS and _INTEGER.fullmatch(value):
        digits = len(value.lstrip("+-").replace("_", ""))
        if digits > MAX_DIGITS:
            raise _LimitExceeded(line, f"an integer of {digits} digits: a model file's integers have "
                                 f"at most {MAX_DIGITS} (write a smaller number)")


def _yaml_problem(exc: YAMLError, source: str) -> ModelProblem:
    """Turn ruamel's syntax error (problem + optional context, with marks) into a ModelProblem."""
    mark = getattr(exc, "problem_mark", None)
    message = f"invalid YAML: {getattr(exc, 'problem', None) or exc}"
    context, context_mark = getattr(exc, "context", None), getattr(exc, "context_mark", None)
    if context and context_mark is not None:
        message += f" ({context} at line {context_mark.line + 1})"
    return ModelProblem(source, mark.line + 1 if mark is not None else None, "", message)


def _decode(data: bytes, source: str) -> str:
    """``data`` as UTF-8 text, or a ModelError naming the line of the first bad byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        message = (f"cannot read model file: it is not UTF-8 text (byte 0x{data[exc.start]:02x}); "
                   "save it as UTF-8")
        raise ModelError([ModelProblem(source, line, "", message)]) from None


def _kind(mode: int) -> str:
    """'a directory', 'a FIFO (named pipe)', ... for a file mode that is not a regular file."""
    kinds = [(stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
             (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
             (stat.S_ISSOCK, "a socket")]
    return next((word for test, word in kinds if test(mode)), "not a regular file")


def _too_large_message() -> str:
    return (f"the model file is larger than {MAX_FILE_BYTES} bytes ({MAX_FILE_BYTES // 1024} KiB); "
            "a model file is a few KiB (is this the right file?)")


def _file_error(source: str, message: str) -> ModelError:
    return ModelError([ModelProblem(source, None, "", message)])
