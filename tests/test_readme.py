"""The README is a test: its blocks run top to bottom on a fresh copy of the repository.

A reader copies each ``sh`` block into a shell and each ``python`` block into ``.venv/bin/python``,
in order, without activating the virtual environment. This test does exactly that, on a copy of
the tracked files in a temporary folder, with no virtual environment on PATH. The one block it
skips is the test command itself (it is what runs this test); that block must be `.ci/run`'s
command, character for character.

The commands in docs/ are held to the same conventions without being run (some take minutes):
every command names the venv's programs by path, and every ``absgen`` option they use exists.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import click
import pytest

from readme_blocks import REPO, Block, ci_command, commands, runnable

README = REPO / "README.md"
DOCS = sorted((REPO / "docs").glob("*.md"))
VENV_PROGRAMS = ("absgen", "python", "python3", "pip", "pytest")
"""Programs that a command must call through ``.venv/bin/`` (``python3 -m venv`` excepted)."""


def test_readme_test_command_is_what_ci_runs() -> None:
    sh = [b.code.strip() for b in runnable(README) if b.language == "sh"]
    assert ci_command() in sh, f".ci/run runs {ci_command()!r}, which is not a README block"


@pytest.mark.parametrize("doc", [README, *DOCS], ids=lambda p: p.name)
def test_commands_call_the_venv_by_path(doc: Path) -> None:
    """No command assumes an activated venv: `absgen`, `python`, `pip` appear as `.venv/bin/…`."""
    bare = []
    for block in runnable(doc):
        if block.language != "sh":
            continue
        for argv in commands(block):
            program = argv[0]
            if program == "python3" and argv[1:3] == ["-m", "venv"]:
                continue
            if program in VENV_PROGRAMS:
                bare.append(f"{block.where}: {' '.join(argv)}")
    assert not bare, "commands that need an activated venv:\n" + "\n".join(bare)


def _absgen_invocations(doc: Path) -> list[tuple[Block, list[str]]]:
    return [(block, argv[1:]) for block in runnable(doc) if block.language == "sh"
            for argv in commands(block) if Path(argv[0]).name == "absgen"]


def _unknown_options(args: list[str]) -> list[str]:
    """Options in ``absgen ARGS`` that the command does not define (or an unknown command)."""
    from absgen.cli.main import main

    if not args:
        return []
    command = main.commands.get(args[0]) if isinstance(main, click.Group) else None
    if command is None:
        return [f"unknown command {args[0]!r}"]
    known = {opt for param in command.params for opt in (*param.opts, *param.secondary_opts)}
    known |= {"-h", "--help"}
    return [a.split("=")[0] for a in args[1:] if a.startswith("-") and a.split("=")[0] not in known]


@pytest.mark.parametrize("doc", [README, *DOCS], ids=lambda p: p.name)
def test_documented_absgen_options_exist(doc: Path) -> None:
    wrong = [f"{block.where}: absgen {' '.join(args)}: {', '.join(bad)}"
             for block, args in _absgen_invocations(doc) if (bad := _unknown_options(args))]
    assert not wrong, "documented options the CLI does not have:\n" + "\n".join(wrong)


def _runs_the_tests(block: Block) -> bool:
    """True for a block that runs this test suite (``python -m pytest``)."""
    return block.language == "sh" and any(args[1:3] == ["-m", "pytest"] for args in commands(block))


def test_the_quick_tier_is_shown() -> None:
    """The README shows the quick tier: the test command with ``-m "not slow"``."""
    quick = [b for b in runnable(README) if _runs_the_tests(b) and "not slow" in b.code]
    assert quick, "README: show the quick test command (pytest -m 'not slow')"


def _fresh_copy(dest: Path) -> Path:
    """The repository's tracked files (a fresh clone's content) copied into ``dest``."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            cwd=REPO, capture_output=True, check=True).stdout.split(b"\0")
    for name in filter(None, listed):
        src = REPO / os.fsdecode(name)
        if src.is_file():
            target = dest / os.fsdecode(name)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)
    return dest


def _reader_environment() -> dict[str, str]:
    """The environment of a reader who has not activated any virtual environment."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME") and not k.startswith("PYTEST")}
    venv_bin = str(Path(sys.executable).parent)
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if p and Path(p) != Path(venv_bin) and "venv" not in p)
    env["MPLBACKEND"] = "Agg"
    return env


def _run_block(block: Block, cwd: Path, env: dict[str, str], index: int) -> None:
    if block.language == "sh":
        argv = ["bash", "-euo", "pipefail", "-c", block.code]
    else:
        script = cwd / f".readme_block_{index}.py"
        script.write_text(block.code)
        argv = [str(cwd / ".venv" / "bin" / "python"), str(script)]
    proc = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=1500,
                          stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        pytest.fail(f"README block at {block.where} exited with {proc.returncode}:\n{block.code}\n"
                    f"--- stdout (tail)\n{proc.stdout[-6000:]}\n--- stderr (tail)\n{proc.stderr[-6000:]}")


@pytest.mark.slow
@pytest.mark.readme
@pytest.mark.skipif(shutil.which("git") is None, reason="git is needed to list the tracked files")
def test_readme_runs_top_to_bottom(tmp_path: Path) -> None:
    """Every README block, in order, on a fresh copy, as written (the test commands excepted: the
    suite does not run itself; .ci/run runs the full one, and the quick one is its subset)."""
    copy = _fresh_copy(tmp_path / "absgen")
    env = _reader_environment()
    ran = 0
    for index, block in enumerate(runnable(README)):
        if block.code.strip() == ci_command() or _runs_the_tests(block):
            continue
        _run_block(block, copy, env, index)
        ran += 1
    assert ran >= 3, "the README should show the main command, Python use and C use"
