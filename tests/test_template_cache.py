"""The compiled-template cache (absgen.codegen.template_cache): the same bytes with it, without
it, and with a damaged one; a warm cache compiles no template; a cache that cannot exist is off."""

from __future__ import annotations

from pathlib import Path

import jinja2
import pytest

from absgen.codegen import generate as codegen
from absgen.codegen import template_cache
from absgen.model import chain_model
from absgen.nlp.transcription import transcribe


def _rendered(monkeypatch: pytest.MonkeyPatch, cache: str) -> dict[str, bytes]:
    """Every generated file of a small model, rendered by a new environment with ``cache``."""
    monkeypatch.setenv(template_cache.TEMPLATE_CACHE_ENV, cache)
    codegen._environment.cache_clear()
    try:
        return codegen.generated_files(transcribe(chain_model(2, nodes=4), "relative", name="p2"))
    finally:
        codegen._environment.cache_clear()


def _compiles(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The names of the templates jinja2 compiles from here on."""
    names: list[str] = []
    original = jinja2.Environment.compile

    def counting(self, source, name=None, filename=None, raw=False, defer_init=False):
        names.append(str(name))
        return original(self, source, name, filename, raw, defer_init)

    monkeypatch.setattr(jinja2.Environment, "compile", counting)
    return names


def test_cached_templates_give_the_same_files_and_compile_nothing_when_warm(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    uncached = _rendered(monkeypatch, "0")
    compiled = _compiles(monkeypatch)
    cold = _rendered(monkeypatch, str(tmp_path / "cache"))
    assert cold == uncached
    assert len(compiled) >= len(codegen.TEMPLATES)  # each one compiled (and an included one too)
    assert len(list((tmp_path / "cache").iterdir())) == len(compiled)
    compiled.clear()
    warm = _rendered(monkeypatch, str(tmp_path / "cache"))
    assert warm == uncached and compiled == []


def test_a_damaged_cache_is_compiled_anew(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    uncached = _rendered(monkeypatch, "0")
    _rendered(monkeypatch, str(tmp_path))
    entries = list(tmp_path.iterdir())
    assert entries
    for i, entry in enumerate(entries):  # truncated, garbage, empty
        entry.write_bytes([entry.read_bytes()[:40], b"\x00garbage" * 7, b""][i % 3])
    compiled = _compiles(monkeypatch)
    assert _rendered(monkeypatch, str(tmp_path)) == uncached
    assert len(compiled) == len(entries)


def test_a_cache_folder_that_cannot_exist_turns_the_cache_off(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv(template_cache.TEMPLATE_CACHE_ENV, str(blocker / "cache"))
    assert template_cache.template_cache() is None
    for off in ("0", "", " "):
        monkeypatch.setenv(template_cache.TEMPLATE_CACHE_ENV, off)
        assert template_cache.template_cache() is None
    monkeypatch.delenv(template_cache.TEMPLATE_CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    cache = template_cache.template_cache()
    assert isinstance(cache, jinja2.FileSystemBytecodeCache)
    assert (tmp_path / "xdg" / "absgen" / "templates").is_dir()
