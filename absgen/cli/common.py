"""What every absgen command shares: the consoles, the user-error exception, exit codes, and
the checks that turn a user mistake into a one-line message instead of a traceback.

``absgen.cli.main`` (check, build, solve, plot, schema) and ``absgen.cli.compare`` (compare)
both import from here; nothing here imports a command.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.markup import escape

EXIT_OK, EXIT_USER, EXIT_BUILD, EXIT_NOT_CONVERGED = 0, 1, 2, 3
"""Exit statuses of every command (each command's --help lists those it can return)."""


def _animated(stream: Any) -> bool | None:
    """Whether rich may animate (spinners, rewritten status lines) on ``stream``: only on a real
    terminal. A Jupyter kernel sets FORCE_COLOR=1, which rich takes for a terminal; without this,
    ``!absgen build`` in a notebook cell prints every spinner frame. None: rich decides."""
    try:
        return None if stream.isatty() else False
    except (AttributeError, ValueError):
        return False


err = Console(stderr=True, highlight=False, soft_wrap=True, force_interactive=_animated(sys.stderr))
out = Console(highlight=False, soft_wrap=True, force_interactive=_animated(sys.stdout))


class UsageProblem(click.ClickException):
    """A user error: printed as ``error: ...`` (message verbatim, no rich markup) with exit status 1."""

    exit_code = EXIT_USER

    def show(self, file: Any = None) -> None:
        err.print(f"[bold red]error:[/] {escape(self.format_message())}")


class AbsgenGroup(click.Group):
    """A click group whose usage errors (unknown option, bad integer, ...) exit with status 1,
    like every other user error, so that status 2 always means a failed build."""

    def make_context(self, *args: Any, **kwargs: Any) -> click.Context:
        try:
            return super().make_context(*args, **kwargs)
        except click.UsageError as exc:
            exc.exit_code = EXIT_USER
            raise

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:
            exc.exit_code = EXIT_USER
            raise


def error_text(exc: Exception) -> str:
    """The message of ``exc``; a KeyError's without the quotes its str() adds."""
    if isinstance(exc, KeyError) and len(exc.args) == 1 and isinstance(exc.args[0], str):
        return exc.args[0]
    return str(exc)


def print_model_error(exc: Any) -> None:
    """Every problem of a ModelError, one line each, verbatim (brackets and all)."""
    for problem in exc.problems:
        err.print(str(problem), markup=False)


@contextlib.contextmanager
def build_errors(what: str) -> Iterator[None]:
    """Inside: a build. A model too large for this machine (ModelError) becomes a user error
    naming ``what``; a failed compilation prints its reason and exits with EXIT_BUILD."""
    from absgen.build.pipeline import BuildError
    from absgen.model import ModelError

    try:
        yield
    except ModelError as exc:
        print_model_error(exc)
        raise UsageProblem(f"{what}: cannot build this model here; see the problem(s) above") from None
    except BuildError as exc:
        err.print(f"[bold red]build failed:[/] {escape(str(exc))}")
        sys.exit(EXIT_BUILD)


def load_model_file(path: str) -> Any:
    """The Model in ``path``, or a UsageProblem after printing every problem of the file."""
    from absgen.model import ModelError, load_model

    if Path(path).is_dir():
        raise UsageProblem(f"{path}: is a folder, expected a model file (.yaml)")
    try:
        return load_model(path)
    except ModelError as exc:
        print_model_error(exc)
        raise UsageProblem(f"{len(exc.problems)} problem(s) in {path}; fix them and run again") from None
    except FileNotFoundError:
        raise UsageProblem(f"{path}: no such file") from None


def recorded_model(result: Any, result_file: str, wanted_for: str, alternative: str = "") -> tuple[str, Any]:
    """(path, Model) of the model file ``result`` names (``Result.model_file``, recorded by
    ``absgen solve MODEL.yaml``), for a command run without --model, read once; a UsageProblem
    when it names none, or one
    that no longer exists or no longer describes the result's robot (its hash is not the
    layout's ``model_sha256``). ``wanted_for`` says what the model is needed for, ``alternative``
    another option that would do (" or --solver DIR")."""
    from absgen.model.digest import model_sha256

    path = getattr(result, "model_file", None)
    if path is None:
        raise UsageProblem(f"{result_file}: {wanted_for} needs the model: give --model MODEL.yaml{alternative} "
                           "(this result names no model file: it was solved from a folder or from Python)")
    if not Path(path).is_file():
        raise UsageProblem(f"{result_file}: was solved for {path}, which is no longer there; give --model "
                           f"MODEL.yaml{alternative}")
    model = load_model_file(path)
    recorded = result.layout.get("model_sha256")
    if recorded is not None and recorded != model_sha256(model):
        raise UsageProblem(f"{result_file}: was solved for {path}, whose bodies, joints or contacts have "
                           "changed since; give --model with the file it was solved for")
    err.print(f"model: {path} (the file {result_file} was solved for)", markup=False)
    return path, model


def check_writable_file(path: str | Path, what: str) -> Path:
    """``path`` as a Path if a file can be written there (checked before any long work), else a
    UsageProblem naming ``what`` (the option), the path and why."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise UsageProblem(f"{what} {p}: is a folder; give a file name, e.g. {p / 'result.npz'}")
    if not parent.is_dir():
        raise UsageProblem(f"{what} {p}: folder {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise UsageProblem(f"{what} {p}: not writable (permission denied); choose another place")
    return p


def refuse_unnamed_overwrite(path: Path, option: str, default: str) -> None:
    """The rule for an output the user did not name (``option``'s default, ``default`` saying
    what it is, e.g. ``RESULT.png``): it is never written over an existing file, which is
    refused before any work; naming the file (``option PATH``) replaces it, and the command
    says it replaced it (``replaced_or_wrote``)."""
    if path.exists():
        raise UsageProblem(f"{option} (default: {default}) {path}: exists, and this command writes a "
                           f"file over another only when it is named; give {option} {path} to replace "
                           "it, or another file")


def replaced_or_wrote(paths: Sequence[Path], existed: set[Path]) -> str:
    """``wrote a.png and b.gif`` / ``replaced a.png, wrote b.gif``: what a command did to each
    output (``existed``: those that were there before it ran)."""
    words = [f"{'replaced' if p in existed else 'wrote'} {p}" for p in paths]
    return ", ".join(words[:-1]) + (" and " if len(words) > 1 else "") + words[-1]


def refuse_inputs_as_outputs(outputs: Mapping[str, str | Path | None],
                             inputs: Mapping[str, str | Path | None],
                             folders: Mapping[str, str | Path | None] | None = None,
                             defaults: Mapping[str, str] | None = None) -> None:
    """A UsageProblem, before any work, when writing would destroy what the command reads or
    what it writes itself: an output file (``outputs``: option → path) that is an input (the
    same file, through links too) or an existing file inside an input folder, a folder the
    command replaces or writes into (``folders``) that is or holds an input, or two outputs
    sharing one file. ``defaults`` names an option's default (``--out (default: RESULT.png)``)
    so the message says which option to set. None entries are ignored."""
    given = {k: Path(v) for k, v in inputs.items() if v is not None}
    named = {k: f"{k} (default: {defaults[k]})" if defaults and k in defaults else k for k in outputs}
    seen: dict[str, Path] = {}
    for option, path in ((k, Path(v)) for k, v in outputs.items() if v is not None):
        for source, read in given.items():
            if _same_file(path, read) or (read.is_dir() and path.exists() and _inside(path, read)):
                where = "is" if _same_file(path, read) else "would replace a file inside"
                raise UsageProblem(f"{named[option]} {path}: {where} {source} {read}, which this "
                                   "command reads; write the output somewhere else")
        for other, earlier in seen.items():
            if _same_file(path, earlier):
                raise UsageProblem(f"{option} {path}: the same file as {named[other]}; give each "
                                   "output its own file")
        seen[option] = path
    for option, folder in ((k, Path(v)) for k, v in (folders or {}).items() if v is not None):
        for source, read in given.items():
            if _same_file(read, folder) or _inside(read, folder):
                raise UsageProblem(f"{option} {folder}: holds {source} {read}, which this command "
                                   "reads, and would be written over; choose another folder")


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file (or folder): the same inode when both exist (hard
    and symbolic links included), else the same resolved path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def _inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` lies inside ``folder`` (after resolving links)."""
    return path.resolve().is_relative_to(folder.resolve())


def write_atomically(path: Path, write: Any, what: str) -> None:
    """Call ``write(tmp)`` on a hidden file beside ``path``, then rename it onto ``path``: a
    failure leaves no half-written file. An OSError becomes a UsageProblem naming ``what``."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")  # suffix kept: PIL reads it
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise UsageProblem(f"{what} {path}: cannot write: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()


def write_all_atomically(writes: Sequence[tuple[Path, Any, str]]) -> None:
    """Each ``(path, write, what)``: ``write(tmp)`` on a hidden file beside ``path``; only when
    every one succeeded are they all renamed onto their paths, so a command that fails half-way
    (an OSError, or a ValueError from a drawing) leaves none of its outputs behind. An OSError
    becomes a UsageProblem naming ``what``; other exceptions pass through after the clean-up."""
    temporaries = [path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}") for path, _, _ in writes]
    try:
        for tmp, (path, write, what) in zip(temporaries, writes):
            try:
                write(tmp)
            except OSError as exc:
                raise UsageProblem(f"{what} {path}: cannot write: {exc.strerror or exc}") from None
        for tmp, (path, _, what) in zip(temporaries, writes):
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise UsageProblem(f"{what} {path}: cannot write: {exc.strerror or exc}") from None
    finally:
        for tmp in temporaries:
            tmp.unlink(missing_ok=True)


def load_result_file(path: str, what: str) -> Any:
    """A Result saved by ``absgen solve --save`` / ``Result.save``, or a UsageProblem saying why
    ``path`` (given as option or argument ``what``) is not one."""
    from absgen.runtime import Result, ResultFileError

    p = Path(path)
    if p.is_dir():
        raise UsageProblem(f"{what} {path}: is a folder, expected a result file (.npz) written by "
                           "`absgen solve --save`")
    try:
        return Result.load(p)
    except FileNotFoundError:
        raise UsageProblem(f"{what} {path}: no such file") from None
    except OSError as exc:
        raise UsageProblem(f"{what} {path}: cannot read: {exc.strerror or exc}") from None
    except ResultFileError as exc:  # names the file and the bad field
        raise UsageProblem(f"{what} {exc}") from None


def load_solver_folder(folder: str | Path) -> Any:
    """The Solver of a generated folder, or a UsageProblem: for a parent of generated folders
    (listing them), for a folder that is not generated, and for a damaged one."""
    from absgen.runtime import load

    path = Path(folder)
    if not (path / "layout.json").is_file():
        children = sorted(p.name for p in path.iterdir() if (p / "layout.json").is_file()) \
            if path.is_dir() else []
        if children:
            shown = ", ".join(children[:8]) + (", ..." if len(children) > 8 else "")
            raise UsageProblem(f"{folder}: holds generated folders ({shown}), it is not one "
                               f"itself; pass one of them, e.g. {path / children[0]}")
        raise UsageProblem(f"{folder}: not a generated absgen folder (no layout.json); build one "
                           "with `absgen build MODEL.yaml` or pass the model file")
    try:
        return load(path)
    except Exception as exc:  # a damaged folder can fail in json, the import, or cffi
        raise UsageProblem(f"{folder}: cannot load this generated folder ({type(exc).__name__}: "
                           f"{exc}); rebuild it with `absgen build MODEL.yaml --force`") from None


PLOT_INSTALL = "pip install 'absgen[plot]' (in a source checkout: pip install '.[plot]')"


def require_matplotlib(what: str) -> None:
    """A UsageProblem naming the plot extra when matplotlib is not installed."""
    try:
        import matplotlib  # noqa: F401  (the figures need it; absgen's core does not)
    except ImportError:
        raise UsageProblem(f"{what} with matplotlib, which is not installed: {PLOT_INSTALL}") from None
