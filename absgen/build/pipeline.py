"""Model → compiled ``<out>/<name>/``, never leaving a half-written folder behind.

Stages (each timed): derive (dynamics and per-node kernels), generate (CasADi C, templates,
layout), compile (the cffi extension). Everything is written into a hidden staging folder
beside the target and swapped into place atomically only once compiled (absgen.build.staging), under
a per-target lock, so a failed, interrupted or killed build leaves the previous
``<out>/<name>/`` (if any) exactly as it was, and the next build removes what a killed one left.
A folder whose recorded content hash and file hashes match the new build is reused without
recompiling. File-system failures (full disk, read-only or unwritable ``--out``) become a
BuildError naming the cause and the path.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import errno
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from absgen._version import __version__
from absgen.codegen import generate as codegen
from absgen.nlp import schemes
from absgen.build import staging
from absgen.build.errors import BuildError
from absgen.model import Model, load_model
from absgen.model.limits import check_size
from absgen.model.names import check_name
from absgen.nlp.problem import Problem
from absgen.nlp.transcription import transcribe
from absgen.build.staging import new_staging_folder as staging_folder
from absgen.build.staging import replace_folder

__all__ = ["BuildError", "BuildReport", "build", "is_up_to_date", "replace_folder", "staging_folder"]

BUILD_RECORD = "build.json"


@dataclass
class BuildReport:
    """What a build made: where, whether it was reused, and how long each stage took (s).

    replaced: the formulation of the previous build in that folder when this build replaced
    one of another formulation (the folder's meaning changed under its users), else None.
    """

    path: Path
    name: str
    formulation: str
    reused: bool
    timings: dict[str, float] = field(default_factory=dict)
    sizes: dict[str, int] = field(default_factory=dict)
    replaced: str | None = None


Progress = Callable[[str], None]


def _points(model: Model, nodes: int | None) -> int | None:
    """The NLP nodes (collocation points) of ``nodes`` mesh nodes under the model's scheme, for
    the size check; ``nodes`` itself for implicit Euler (one point per mesh node)."""
    sch = schemes.scheme(model.task.collocation)
    if sch.stride == 1:
        return nodes
    return sch.points(model.task.nodes if nodes is None else nodes)


def _quiet(_: str) -> None:
    pass


@contextlib.contextmanager
def _timed(timings: dict[str, float], stage: str, progress: Progress) -> Iterator[None]:
    progress(stage)
    start = time.perf_counter()
    yield
    timings[stage] = time.perf_counter() - start


def build(model: Model | str | Path, formulation: str | None = None, out: str | Path = "generated",
          nodes: int | None = None, name: str | None = None, progress: Progress = _quiet,
          force: bool = False, bundle: bool = False, scheme: str | None = None) -> BuildReport:
    """Derive, generate and compile ``model`` into ``out/<name>/``.

    model: a Model or the path of a model file. formulation, nodes and name default to the
    model file's; a name given here must follow absgen.model.names (ValueError before any work),
    and a model too large for this machine at those nodes is refused (ModelError, from
    absgen.model.limits.check_size) before deriving.
    progress is called with each stage's name as it starts, and during the compile stage with
    ``"compile <done>/<total>"`` as each C file compiles (from a helper thread). bundle: copy Ipopt and the libraries
    it links into the folder so it runs without casadi (see absgen.build.bundle); a bundled and an
    unbundled build of the same files are different builds. scheme: the collocation scheme
    (absgen.nlp.schemes; default the model file's ``task.collocation``), recorded in build.json; its
    layout.json differs, so a build with another scheme is never reused. Raises BuildError when
    compiling or writing fails, saying why.
    """
    if name is not None:
        check_name(name, "name")
    if not isinstance(model, Model):
        model = load_model(model)
    if scheme is not None:
        model = dataclasses.replace(model, task=dataclasses.replace(model.task, collocation=schemes.scheme(scheme).name))
    check_size(model, _points(model, nodes), formulation)  # ModelError before deriving if it cannot fit
    timings: dict[str, float] = {}
    with _timed(timings, "derive", progress):
        problem = transcribe(model, formulation, nodes, name)
    with _timed(timings, "generate", progress):
        files = codegen.generated_files(problem)
    digest = codegen.content_hash(files)
    out = Path(out)
    target = out / problem.name
    sizes = {n: len(b) for n, b in files.items()}
    reused = BuildReport(target, problem.name, problem.formulation, True, timings, sizes)
    with disk_errors(out):
        created = _make_folder(out)
        try:
            with _locked(target, lambda: not force and is_up_to_date(target, digest, bundle)) as locked:
                if not locked:  # read-only out, and the build there is already this one
                    return reused
                staging.clean_leftovers(target)
                if not force and is_up_to_date(target, digest, bundle):
                    return reused
                previous = recorded_formulation(target)
                with _timed(timings, "compile", progress), _compile_progress(progress):
                    _build_into(target, files, digest, problem, bundle)
        except BaseException:
            if created:
                with contextlib.suppress(OSError):
                    out.rmdir()  # only if still empty: nothing of ours is left in it
            raise
    replaced = previous if previous not in (None, problem.formulation) else None
    return BuildReport(target, problem.name, problem.formulation, False, timings, sizes, replaced)


_NOT_WRITABLE = (errno.EROFS, errno.EACCES, errno.EPERM)


@contextlib.contextmanager
def _locked(target: Path, reusable: Callable[[], bool]) -> Iterator[bool]:
    """Hold ``target``'s build lock (yield True). If the lock cannot be created because the
    folder is not writable and the build there is already up to date (``reusable()``), yield
    False instead: reusing a read-only build needs no lock and no write."""
    with contextlib.ExitStack() as stack:
        try:
            stack.enter_context(staging.target_lock(target))
        except OSError as exc:
            if exc.errno in _NOT_WRITABLE and reusable():
                yield False
                return
            raise
        yield True


def _make_folder(out: Path) -> bool:
    """Create ``out`` (and its parents) if needed; True if this call created ``out``."""
    if out.is_dir():
        return False
    out.mkdir(parents=True, exist_ok=True)
    return True


@contextlib.contextmanager
def disk_errors(out: Path) -> Iterator[None]:
    """Turn an OSError from writing into ``out`` into a BuildError naming its real cause."""
    try:
        yield
    except OSError as exc:
        raise BuildError(describe_os_error(exc, out)) from exc


def describe_os_error(exc: OSError, out: Path) -> str:
    """One sentence for a failed write: the cause (by errno), the path, and what to do.

    A path inside absgen's own hidden staging or lock files is shown as ``out`` itself."""
    path = _shown_path(exc.filename, out)
    untouched = "the previous build, if any, is untouched"
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        elsewhere = not _is_inside(Path(path), out)  # e.g. the compiler's files in TMPDIR
        fix = "set TMPDIR to a folder with room" if elsewhere else "choose another folder with --out"
        return (f"no space left on {path} (disk full or quota exceeded): free space or {fix}; "
                f"{untouched}")
    if exc.errno == errno.EROFS:
        return f"cannot write {path}: read-only file system; choose another folder with --out"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return (f"cannot write {path}: permission denied; choose a folder you may write with "
                f"--out or change its permissions; {untouched}")
    if exc.errno in (errno.ENOTDIR, errno.EEXIST):
        return (f"cannot create the folder {path}: a file is in the way (expected a folder); "
                "choose another folder with --out")
    if exc.errno == errno.ENAMETOOLONG:
        return f"cannot write {path}: file name too long; choose a shorter --out or --name"
    return f"cannot write {path}: {exc.strerror or exc}; {untouched}"


def _is_inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
    except (ValueError, OSError):
        return False
    return True


def _shown_path(filename: object, out: Path) -> str:
    if not filename:
        return str(out)
    path = Path(os.fsdecode(filename)) if isinstance(filename, (str, bytes)) else Path(str(filename))
    try:
        inside = path.relative_to(out)
    except ValueError:
        return str(path)
    return str(out) if any(part.startswith(".absgen-") for part in inside.parts) else str(path)


def is_up_to_date(target: Path, digest: str, bundle: bool = False) -> bool:
    """True when ``target`` was built from exactly these files, bundled as asked, and every file
    it recorded, the compiled module included, is still there with the recorded SHA-256 (files
    added later, such as ``__pycache__`` or a CMake build folder, do not matter)."""
    recorded = read_record(target)
    if recorded is None or bool(recorded.get("bundled", False)) != bundle:
        return False
    module = recorded.get("module", "")
    files = recorded.get("files")
    if recorded.get("hash") != digest or not isinstance(files, dict) or module not in files:
        return False
    return all(_sha256_of(target / rel) == digest_ for rel, digest_ in files.items())


def read_record(target: Path) -> dict | None:
    """The parsed build.json of ``target``, or None when it is missing or unreadable."""
    try:
        record = json.loads((target / BUILD_RECORD).read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def recorded_formulation(target: Path) -> str | None:
    """The formulation an existing build in ``target`` records, if any."""
    record = read_record(target)
    value = record.get("formulation") if record else None
    return value if isinstance(value, str) else None


def file_hashes(folder: Path) -> dict[str, str]:
    """SHA-256 hex of every file under ``folder`` but build.json: relative path → digest.

    Recorded in build.json at build time so a loader can tell a complete, untouched folder from
    a truncated or altered one (the compiled module included).
    """
    hashes = {}
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder).as_posix()
        if path.is_file() and rel != BUILD_RECORD and "__pycache__" not in path.parts:
            hashes[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
    return hashes


def _sha256_of(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def _build_into(target: Path, files: dict[str, bytes], digest: str, problem: Problem,
                bundle: bool = False) -> None:
    """Stage, compile, record and swap in one build; on any failure remove the staging folder."""
    stage = staging_folder(target)
    try:
        codegen.write_files(stage, files)
        if bundle:
            from absgen.build.bundle import (
                bundle_libraries,  # before compiling: the module links the copies
            )
            bundle_libraries(stage)
        staging.checkpoint("staged")
        module = compile_module(stage)
        staging.checkpoint("compiled")
        record = {"hash": digest, "absgen_version": __version__, "module": module.name,
                  "module_size": module.stat().st_size, "formulation": problem.formulation, "collocation": problem.scheme.name,
                  "bundled": bundle, "files": file_hashes(stage)}
        (stage / BUILD_RECORD).write_text(json.dumps(record, indent=2) + "\n")
        staging.checkpoint("recorded")
        replace_folder(target, stage)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


_COMPILE = ("import os, sys; sys.dont_write_bytecode = True; sys.path.insert(0, os.getcwd()); "
            "import build_cffi; print(build_cffi.build(tmpdir=build_cffi.HERE))")
_NO_SPACE = re.compile(r"(?:(?:writing to|write|writing|opening|open|create|creating) "
                       r"[`'\"]?([^\s:`'\"]+)[`'\"]?: ?)?(?:No space left on device|Disk quota exceeded)")


_PROGRESS: contextvars.ContextVar[Progress] = contextvars.ContextVar("absgen_compile_progress",
                                                                    default=_quiet)
"""The progress callback of the build whose compile stage is running (see _compile_progress)."""


@contextlib.contextmanager
def _compile_progress(progress: Progress) -> Iterator[None]:
    """Make ``progress`` the callback compile_module reports compiled files to, for this block."""
    token = _PROGRESS.set(progress)
    try:
        yield
    finally:
        _PROGRESS.reset(token)


def compile_module(folder: Path) -> Path:
    """Run the folder's own ``build_cffi.py`` in a child interpreter (its compiler output
    captured in memory); return the built extension's path. The child reports each compiled C
    file on a pipe ($ABSGEN_PROGRESS_FD), passed on to the running build's progress callback as
    ``"compile <done>/<total>"``.

    Raises OSError(ENOSPC) when the compiler ran out of disk space (gcc's temporary files may be
    in TMPDIR, not the output folder) and BuildError for any other compile failure, with the
    compiler output written to stderr.
    """
    with _progress_pipe(_PROGRESS.get()) as fd:
        proc = subprocess.run([sys.executable, "-B", "-c", _COMPILE], cwd=folder, capture_output=True,
                              text=True, errors="replace", pass_fds=(fd,),
                              env={**os.environ, "ABSGEN_PROGRESS_FD": str(fd)})
    if proc.returncode == 0:
        return Path(proc.stdout.strip().splitlines()[-1])
    output = proc.stdout + proc.stderr
    no_space = _NO_SPACE.search(output)
    if no_space:
        path = no_space.group(1) or str(folder)
        raise OSError(errno.ENOSPC, "No space left on device (while compiling)", path)
    sys.stderr.write(output)
    last = next((line for line in reversed(output.splitlines()) if line.strip()), "no output")
    raise BuildError(
        f"compiling the generated C failed: {last.strip()}\n"
        "The compiler output is above. Check that gcc (or cc) and the Python headers are "
        "installed; the previous build, if any, is untouched."
    )


_PROGRESS_LINE = re.compile(r"compiled (\d+)/(\d+) ")


@contextlib.contextmanager
def _progress_pipe(progress: Progress) -> Iterator[int]:
    """A pipe's write end for the compiling child; a thread reads its lines ("compiled 3/10
    file.c") and calls ``progress("compile 3/10")``. Closed (and the thread joined) on exit."""
    read_fd, write_fd = os.pipe()

    def relay() -> None:
        with os.fdopen(read_fd, "r", errors="replace") as lines:
            for line in lines:
                match = _PROGRESS_LINE.match(line)
                if match:
                    with contextlib.suppress(Exception):  # a display error must not fail the build
                        progress(f"compile {match.group(1)}/{match.group(2)}")

    reader = threading.Thread(target=relay, name="absgen-compile-progress", daemon=True)
    reader.start()
    try:
        yield write_fd
    finally:
        os.close(write_fd)
        reader.join(timeout=5)
