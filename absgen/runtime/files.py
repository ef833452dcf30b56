"""Reading a file that someone handed over (a model file, a result file): a regular file only,
opened without blocking, never more than a limit. The callers phrase the refusal in their terms."""

from __future__ import annotations

import os
import stat
from pathlib import Path


class NotARegularFile(Exception):
    """The path is a folder, a FIFO, a device or a socket: ``mode`` is its st_mode."""

    def __init__(self, mode: int) -> None:
        super().__init__(mode)
        self.mode = mode


class FileTooLarge(Exception):
    """The file holds more than the limit: ``size`` is its st_size, or None when it grew while read."""

    def __init__(self, size: int | None) -> None:
        super().__init__(size)
        self.size = size


def read_regular_file(path: str | Path, limit: int) -> bytes:
    """The bytes of ``path``, at most ``limit`` of them. Opened non-blocking and checked with fstat
    on that descriptor (no window between check and read), so a FIFO or a device never blocks;
    NotARegularFile or FileTooLarge otherwise, and OSError (missing, no permission) passes."""
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    fd = os.open(path, flags)
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise NotARegularFile(info.st_mode)
        if info.st_size > limit:
            raise FileTooLarge(info.st_size)
        chunks, left = [], limit + 1
        while left > 0 and (chunk := os.read(fd, min(left, 1 << 20))):
            chunks.append(chunk)
            left -= len(chunk)
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > limit:
        raise FileTooLarge(None)
    return data
