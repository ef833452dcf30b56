"""The file-system side of a build: a per-target lock, staging folders, an atomic swap.

Everything a build writes goes into a hidden staging folder beside the target, named from a hash
of the target's name (``.absgen-<hash>.<random>.building``) so no model name, however long,
reaches a file-name limit. The finished folder replaces ``OUT/<name>`` in one step: on Linux
``renameat2(RENAME_EXCHANGE)`` swaps the two folders atomically (``OUT/<name>`` is at every instant
either the complete old build or the complete new one, and stays a real folder, so
``absgen.load(OUT/<name>)`` and C users' include paths keep working); where that call is missing
(other systems, file systems that refuse it) two renames are the fallback, and a kill between
them is repaired by the next build.

A build holds an exclusive ``fcntl.flock`` on ``.absgen-<hash>.lock`` from before it looks at
the target until after the swap. So whatever staging or ``.old`` folder of that target exists
while the lock is held belongs to no running build (it is left over from a killed one) and is
removed. The lock file itself is unlinked on release, with an inode check on acquire, so no file
is left behind and two builders can never hold two different lock files of one target.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import functools
import hashlib
import os
import platform
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows: no advisory locks here; builds of one target must not overlap
    fcntl = None  # type: ignore[assignment]

LEGACY_AGE_S = 3600.0
"""Staging folders in absgen's earlier naming (``.<name>.XXXXXXXX.building`` / ``.old``) carry no
lock: they are removed only once this old, far longer than any build takes to touch them."""


def checkpoint(point: str) -> None:
    """Called at each step of a build (``staged``, ``compiled``, ``recorded``, ``moved_old``,
    ``swapped``); does nothing. Tests replace it to kill a build at a chosen step."""


def target_key(target: Path) -> str:
    """A short fixed-length tag for ``target``'s hidden files: 16 hex digits of its name's hash."""
    return hashlib.sha256(os.fsencode(target.name)).hexdigest()[:16]


def _prefix(target: Path) -> str:
    return f".absgen-{target_key(target)}."


def lock_path(target: Path) -> Path:
    return target.parent / f"{_prefix(target)}lock"


@contextlib.contextmanager
def target_lock(target: Path, wait: bool = True) -> Iterator[None]:
    """Hold the exclusive lock of ``target`` (blocking until another holder releases it; with
    ``wait=False``, BlockingIOError at once instead)."""
    if fcntl is None:
        yield
        return
    path = lock_path(target)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            try:
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False  # the holder we waited for unlinked it: lock the new one
        except BaseException:
            os.close(fd)
            raise
        if same:
            break
        os.close(fd)
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)  # still holding the lock, so no one else holds this file's lock
        os.close(fd)


def new_staging_folder(target: Path, suffix: str = ".building") -> Path:
    """A new hidden folder beside ``target``, with the permissions a plain mkdir would give
    (mkdtemp makes it private, but what lands at ``target`` is an ordinary shared folder)."""
    stage = Path(tempfile.mkdtemp(prefix=_prefix(target), suffix=suffix, dir=target.parent))
    umask = os.umask(0)  # reading the mask means setting it: set it back at once
    os.umask(umask)
    stage.chmod(0o777 & ~umask)
    return stage


def _leftovers(target: Path) -> tuple[list[Path], list[Path]]:
    """(staging folders, .old folders) of ``target`` in the parent, oldest first."""
    ours = re.compile(re.escape(_prefix(target)) + r"[^/]+\.(building|old)\Z")
    legacy = re.compile(r"\." + re.escape(target.name) + r"\.[A-Za-z0-9_]{8}\.(building|old)\Z")
    now = time.time()
    found: dict[str, list[Path]] = {"building": [], "old": []}
    with os.scandir(target.parent) as entries:
        for entry in entries:
            match = ours.match(entry.name) or legacy.match(entry.name)
            if match is None or not entry.is_dir(follow_symlinks=False):
                continue
            if match.re is legacy and now - entry.stat(follow_symlinks=False).st_mtime < LEGACY_AGE_S:
                continue
            found[match.group(1)].append(Path(entry.path))
    def by_age(paths: list[Path]) -> list[Path]:
        return sorted(paths, key=lambda p: p.stat(follow_symlinks=False).st_mtime)
    return by_age(found["building"]), by_age(found["old"])


def clean_leftovers(target: Path) -> list[Path]:
    """Remove what killed builds of ``target`` left; call with the target's lock held.

    If ``target`` is missing but a previous build sits in an ``.old`` folder (a kill between the
    fallback's two renames), that build is moved back first. Returns the paths removed.
    """
    staging, old = _leftovers(target)
    if old and not os.path.lexists(target):
        old.pop().rename(target)  # the newest .old is the build that was in place
    removed = staging + old
    for path in removed:
        shutil.rmtree(path, ignore_errors=True)
    return removed


def clean_staging(target: Path, suffix: str) -> list[Path]:
    """Remove the staging folders of ``target`` that end in ``suffix`` (``new_staging_folder``'s
    names, e.g. ``.partial`` for ``absgen compare``): call with the target's lock held, so
    they belong to no running writer (a killed one left them). Returns the paths removed."""
    ours = re.compile(re.escape(_prefix(target)) + r"[^/]+" + re.escape(suffix) + r"\Z")
    removed = []
    with os.scandir(target.parent) as entries:
        for entry in entries:
            if ours.match(entry.name) and entry.is_dir(follow_symlinks=False):
                removed.append(Path(entry.path))
    for path in removed:
        shutil.rmtree(path, ignore_errors=True)
    return removed


AT_FDCWD = -100
RENAME_EXCHANGE = 2
_SYS_RENAMEAT2 = {"x86_64": 316, "aarch64": 276, "arm64": 276, "riscv64": 276, "ppc64le": 357, "s390x": 347}


Renameat2 = Callable[[int, bytes, int, bytes, int], int]


def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(None, use_errno=True)  # the process's own symbols: libc on Linux


def libc_renameat2() -> Renameat2 | None:
    """glibc's renameat2 (glibc 2.28 and later), or None."""
    func = getattr(_libc(), "renameat2", None)
    if func is None:
        return None
    func.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    func.restype = ctypes.c_int
    return func


def syscall_renameat2() -> Renameat2 | None:
    """renameat2 through syscall(2) for C libraries without the wrapper, or None."""
    number = _SYS_RENAMEAT2.get(platform.machine())
    syscall = getattr(_libc(), "syscall", None)
    if number is None or syscall is None:
        return None
    syscall.restype = ctypes.c_long

    def via_syscall(olddfd: int, old: bytes, newdfd: int, new: bytes, flags: int) -> int:
        return int(syscall(ctypes.c_long(number), ctypes.c_int(olddfd), ctypes.c_char_p(old),
                           ctypes.c_int(newdfd), ctypes.c_char_p(new), ctypes.c_uint(flags)))
    return via_syscall


@functools.lru_cache(maxsize=1)
def _renameat2() -> Renameat2 | None:
    if platform.system() != "Linux":
        return None
    return libc_renameat2() or syscall_renameat2()


def exchange(a: Path, b: Path, func: Renameat2 | None = None) -> bool:
    """Atomically swap the folders ``a`` and ``b`` (with ``func``, default the first renameat2
    found); False if this system cannot (then nothing changed). Other failures raise OSError."""
    func = func or _renameat2()
    if func is None:
        return False
    if func(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(a), None, str(b))


def replace_folder(target: Path, stage: Path) -> None:
    """Put the finished folder ``stage`` at ``target``, replacing any previous build atomically
    (see the module docstring); the previous build is deleted afterwards."""
    if not os.path.lexists(target):
        stage.rename(target)
        checkpoint("swapped")
        return
    if exchange(stage, target):
        checkpoint("swapped")
        shutil.rmtree(stage, ignore_errors=True)  # stage now holds the previous build
        return
    old = new_staging_folder(target, suffix=".old")
    old.rmdir()
    target.rename(old)
    checkpoint("moved_old")
    stage.rename(target)
    checkpoint("swapped")
    shutil.rmtree(old, ignore_errors=True)
