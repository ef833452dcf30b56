"""jinja2's compiled templates, kept between processes.

Compiling the ten templates took 0.23 s of every build (docs/benchmarks.md, "First build and
rebuilds"), each time the same. This cache keeps them as Python keeps compiled modules in
__pycache__: in ``$ABSGEN_TEMPLATE_CACHE`` (default ``$XDG_CACHE_HOME/absgen/templates`` or
``~/.cache/absgen/templates``; "0" or "" turns it off). The generated files are the same bytes
with and without it.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import jinja2
import jinja2.bccache

TEMPLATE_CACHE_ENV = "ABSGEN_TEMPLATE_CACHE"
"""The folder of jinja2's compiled templates (default ``$XDG_CACHE_HOME/absgen/templates`` or
``~/.cache/absgen/templates``; "0" or "" turns the cache off)."""


class _TemplateCache(jinja2.FileSystemBytecodeCache):
    """jinja2's file cache, which checks each entry against its template's source (an edited
    template is compiled anew), made to skip an entry it cannot read or write instead of failing
    the build."""

    def load_bytecode(self, bucket: jinja2.bccache.Bucket) -> None:
        try:
            super().load_bytecode(bucket)
        except Exception:  # noqa: BLE001 - unreadable or damaged (pickle and marshal fail many ways)
            bucket.reset()

    def dump_bytecode(self, bucket: jinja2.bccache.Bucket) -> None:
        with contextlib.suppress(OSError):
            super().dump_bytecode(bucket)


def template_cache() -> jinja2.BytecodeCache | None:
    """The compiled-template cache (TEMPLATE_CACHE_ENV), its folder created if needed; None when
    off or not writable."""
    chosen = os.environ.get(TEMPLATE_CACHE_ENV)
    if chosen is not None and chosen.strip() in ("", "0"):
        return None
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = Path(chosen) if chosen is not None else base / "absgen" / "templates"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return _TemplateCache(str(folder)) if os.access(folder, os.W_OK) else None
