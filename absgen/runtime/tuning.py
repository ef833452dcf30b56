"""Tune this process for fast, reproducible solves: one BLAS thread and a malloc that keeps memory.

This module needs only the standard library: it is part of the runtime package that every
generated folder carries (``_absgen_runtime/tuning.py``), whose Solver calls ``ensure_tuned``
before every solve.

Two process-wide settings, measured on the spatial models (docs/benchmarks.md, "Default against
tuned"):

- **BLAS threads = 1.** Ipopt's MUMPS calls the OpenBLAS that the casadi wheel bundles
  (``libcasadi-tp-openblas``, a pthreads build, up to 16 threads), which by default starts a thread per
  core and spins them on MUMPS's small dense fronts: on the quadruped's drop test that burned
  both cores for a slower solve, and, because a threaded BLAS sums in another order, the iteration
  count depended on the machine's core count (246 iterations against 213). One thread gives the
  same iterations and the same bits on any machine. Set after the library has loaded, through
  its own ``openblas_set_num_threads`` (found with ``dlopen(RTLD_NOLOAD)`` among the libraries
  this process has mapped).
- **glibc malloc keeps freed memory** (``mallopt``: M_MMAP_THRESHOLD, M_TRIM_THRESHOLD, M_TOP_PAD,
  MALLOC_SETTINGS). MUMPS allocates and frees its work arrays at every factorisation; glibc's
  defaults hand large blocks to ``mmap`` and trim the heap top after each ``free``, so the kernel
  zeroes and maps the same pages again and again (40 % of the quadruped's CPU was system time).

A user's explicit choice wins and is reported: any of OPENBLAS_NUM_THREADS, GOTO_NUM_THREADS or
OMP_NUM_THREADS (in the order OpenBLAS reads them) leaves the BLAS threads alone, and each of
MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_, MALLOC_TOP_PAD_ (or its GLIBC_TUNABLES
``glibc.malloc.*`` entry) leaves that one malloc parameter alone. ABSGEN_TUNE=0 in the environment,
or ``automatic(False)`` before the first solve, turns the automatic tuning off; ``tune_process()``
applies it explicitly (the CLI does, for itself). The state is ``process_tuning()``.
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading
import types
from dataclasses import dataclass, field
from typing import Any

TUNE_ENV = "ABSGEN_TUNE"
"""Environment variable: ``0`` (or ``no``, ``off``, ``false``) turns the automatic tuning off."""

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
"""The variables OpenBLAS reads its thread count from, first one set wins."""

BLAS_THREADS = 1
"""absgen's BLAS thread count: one, so the iteration path does not depend on the machine."""

M_TRIM_THRESHOLD, M_TOP_PAD, M_MMAP_THRESHOLD = -1, -2, -3
"""glibc's mallopt parameter numbers (malloc.h)."""

MALLOC_SETTINGS: tuple[tuple[str, int, int, str, str], ...] = (
    ("mmap_threshold", M_MMAP_THRESHOLD, 32 * 1024 * 1024, "MALLOC_MMAP_THRESHOLD_", "glibc.malloc.mmap_threshold"),
    ("trim_threshold", M_TRIM_THRESHOLD, 1024 * 1024 * 1024, "MALLOC_TRIM_THRESHOLD_", "glibc.malloc.trim_threshold"),
    ("top_pad", M_TOP_PAD, 256 * 1024 * 1024, "MALLOC_TOP_PAD_", "glibc.malloc.top_pad"),
)
"""(name, mallopt parameter, value, environment variable, tunable) of every malloc setting.
mmap threshold 32 MiB (glibc's maximum on 64-bit: blocks below it come from the heap, which is
reused, instead of a fresh mmap per factorisation); trim threshold 1 GiB (the heap top is not
returned after every free); top pad 256 MiB (the heap grows in large steps). Virtual memory: only
pages a solve touches are resident, and they stay mapped for the next factorisation."""

_OFF = ("0", "no", "off", "false")


@dataclass(frozen=True)
class Tuning:
    """What the process tuning found and did.

    blas_threads: OpenBLAS's thread count after tuning (None: no OpenBLAS loaded yet, or one
    without ``openblas_get_num_threads``); blas_source: "absgen" when this module set it, the
    user's variable (``"OPENBLAS_NUM_THREADS=4"``) when that was respected, "off" when tuning was
    off, "not loaded" when no OpenBLAS was found; malloc: name → value of each setting this module
    applied; malloc_kept: name → the user's variable respected instead; notes: lines for the user
    (respected settings, and the warning that more BLAS threads may change the iteration path).
    """

    enabled: bool
    blas_threads: int | None = None
    blas_source: str = "off"
    libraries: tuple[str, ...] = ()
    malloc: dict[str, int] = field(default_factory=dict)
    malloc_kept: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def describe(self) -> str:
        """One line: the BLAS threads and the malloc settings in effect, and why."""
        if not self.enabled:
            capped = f" (BLAS threads capped: {self.blas_threads})" if "capped" in self.blas_source else ""
            return f"process tuning off ({TUNE_ENV}=0 or tuning.automatic(False)): BLAS threads and malloc as the environment sets them{capped}"
        threads = "?" if self.blas_threads is None else str(self.blas_threads)
        blas = f"BLAS threads {threads} ({self.blas_source})"
        parts = [f"{name} {_size(value)}" for name, value in self.malloc.items()]
        parts += [f"{name} yours ({var})" for name, var in self.malloc_kept.items()]
        return f"{blas}; malloc {', '.join(parts) if parts else 'untouched (not glibc)'}"


_SHARED_NAME = "_absgen_tuning_state"
"""The name in sys.modules of the one state every copy of this module shares: absgen.runtime.tuning and
each generated folder's ``_absgen_runtime.tuning`` are distinct modules, but the settings are the
process's, so what one copy applied the others report and do not apply again."""


def _shared() -> dict[str, Any]:
    """The process-wide state: "lock", "state" (a Tuning or None), "automatic" (None: ABSGEN_TUNE
    decides), "blas_limit" (None: no limit) and "retried"."""
    holder = sys.modules.get(_SHARED_NAME)
    if holder is None:
        fresh = types.ModuleType(_SHARED_NAME, "absgen's process tuning state (absgen.runtime.tuning)")
        fresh.__dict__.update(lock=threading.RLock(), state=None, automatic=None, blas_limit=None, retried=False)
        holder = sys.modules.setdefault(_SHARED_NAME, fresh)
    return holder.__dict__


def _size(value: int) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if value >= scale and value % scale == 0:
            return f"{value // scale} {unit}"
    return str(value)


def automatic(enabled: bool) -> None:
    """Turn the tuning that solvers apply before their first solve on or off for this process
    (over ABSGEN_TUNE). Settings already applied stay: call it before the first solve."""
    _shared()["automatic"] = bool(enabled)


def automatic_enabled() -> bool:
    """Whether solvers tune the process before a solve: ``automatic(...)`` if called, else
    ABSGEN_TUNE (on unless 0 / no / off / false)."""
    chosen = _shared()["automatic"]
    if chosen is not None:
        return bool(chosen)
    return os.environ.get(TUNE_ENV, "1").strip().lower() not in _OFF


def process_tuning() -> Tuning | None:
    """The tuning applied to this process, or None before any (see ``ensure_tuned``)."""
    return _shared()["state"]


def ensure_tuned() -> Tuning:
    """Tune the process once, if automatic tuning is on (else record that it is off); later
    calls return the first result. Called by every solve, after the solver's library has
    loaded: cheap after the first. A tuning applied before any OpenBLAS was loaded (an early
    ``tune_process()``) is applied once more, the first time this is called."""
    shared = _shared()
    state = shared["state"]
    if state is not None and _settled(state, shared):
        return state  # the fast path of every solve after the first
    with shared["lock"]:  # first solves of several threads: one tunes, the others see its result
        state = shared["state"]
        if state is not None and state.enabled and state.blas_source == "not loaded" and not shared["retried"]:
            shared["retried"] = True
            return tune_process()
        if state is not None and (state.enabled or not automatic_enabled()):
            return state
        if automatic_enabled():
            return tune_process()
        shared["state"] = _untuned(shared["blas_limit"])
        return shared["state"]


def _settled(state: Tuning, shared: dict[str, Any]) -> bool:
    """True when ``ensure_tuned`` has nothing left to do for ``state``."""
    if state.enabled:
        return state.blas_source != "not loaded" or bool(shared["retried"])
    return not automatic_enabled()


def _untuned(limit: int | None) -> Tuning:
    """The state when tuning is off: nothing changed, except that a BLAS thread limit (a sweep
    worker's share of the cores) is still enforced, since oversubscribing is never wanted."""
    if limit is None:
        return Tuning(enabled=False)
    libraries = loaded_openblas()
    count = _thread_count(libraries)
    if count is None or count <= limit:
        return Tuning(enabled=False, blas_threads=count, blas_source="off", libraries=tuple(sorted(libraries)))
    _set_threads(libraries, limit)
    return Tuning(enabled=False, blas_threads=_thread_count(libraries), blas_source=f"off, capped at {limit}",
                  libraries=tuple(sorted(libraries)),
                  notes=(f"BLAS threads: {count} capped at {limit}, this process's share of the cores",))


def limit_blas_threads(limit: int | None) -> None:
    """Cap this process's BLAS threads at ``limit`` even where the user's environment asks for
    more (None: no cap); applied by the next ``tune_process``. A sweep's worker processes set it
    to cores // workers, so that processes x BLAS threads never exceed the cores."""
    _shared()["blas_limit"] = None if limit is None else max(1, int(limit))


def tune_process(blas_threads: int = BLAS_THREADS, malloc: bool = True) -> Tuning:
    """Set OpenBLAS's thread count and glibc's malloc parameters now, each unless the user's
    environment set it (see the module docstring); return (and remember) what was done.

    Call it after the solver's library is loaded (``absgen.load``): the BLAS is found among the
    libraries mapped into the process. Calling it again re-applies (e.g. after loading another)."""
    shared = _shared()
    with shared["lock"]:
        threads, source, libraries, notes = _tune_blas(blas_threads, shared["blas_limit"])
        applied, kept = _tune_malloc() if malloc else ({}, {})
        notes += [f"malloc {name}: {var} is set, kept as you chose" for name, var in kept.items()]
        shared["state"] = Tuning(True, threads, source, libraries, applied, kept, tuple(notes))
        return shared["state"]


def user_blas_setting() -> tuple[str, str] | None:
    """(variable, value) of the first BLAS thread variable set in the environment, or None."""
    for name in BLAS_THREAD_VARIABLES:
        value = os.environ.get(name, "").strip()
        if value:
            return name, value
    return None


def _tune_blas(threads: int, limit: int | None) -> tuple[int | None, str, tuple[str, ...], list[str]]:
    """Set every loaded OpenBLAS to ``threads`` threads unless the user chose a count; in either
    case no more than ``limit`` (a sweep worker's share of the cores)."""
    libraries = loaded_openblas()
    user = user_blas_setting()
    notes: list[str] = []
    if not libraries:
        return None, "not loaded", (), notes
    if user is not None:
        source = f"{user[0]}={user[1]}"
        notes.append(f"BLAS threads: {source} is set, kept as you chose")
    else:
        source = "absgen"
        _set_threads(libraries, threads)
    count = _thread_count(libraries)
    if limit is not None and count is not None and count > limit:
        _set_threads(libraries, limit)
        notes.append(f"BLAS threads: {count} capped at {limit}, this process's share of the cores")
        source, count = f"{source}, capped at {limit}", _thread_count(libraries)
    if count is not None and count > 1:
        notes.append(f"BLAS threads: {count}; the iteration path may then differ from a "
                     "one-thread solve's (threaded BLAS sums in another order); unset "
                     f"{user[0] if user else 'it'} for absgen's reproducible default")
    return count, source, tuple(sorted(libraries)), notes


def _set_threads(libraries: dict[str, ctypes.CDLL], threads: int) -> None:
    for lib in libraries.values():
        lib.openblas_set_num_threads(int(threads))


def _thread_count(libraries: dict[str, ctypes.CDLL]) -> int | None:
    """The largest thread count among ``libraries`` (None: none can tell)."""
    counts = [_get_threads(lib) for lib in libraries.values()]
    return max((c for c in counts if c is not None), default=None)


def _get_threads(lib: ctypes.CDLL) -> int | None:
    try:
        getter = lib.openblas_get_num_threads
    except AttributeError:
        return None
    getter.restype = ctypes.c_int
    return int(getter())


def loaded_openblas() -> dict[str, ctypes.CDLL]:
    """Path → handle of every OpenBLAS mapped into this process that exports the unsuffixed
    ``openblas_set_num_threads`` (the LP64 interface MUMPS calls; numpy's own OpenBLAS exports
    suffixed names such as ``scipy_openblas_set_num_threads64_`` and is left alone). Linux:
    read from /proc/self/maps; elsewhere nothing is found."""
    found: dict[str, ctypes.CDLL] = {}
    for path in _mapped_libraries():
        if "blas" not in os.path.basename(path).lower():
            continue
        try:
            lib = ctypes.CDLL(path, mode=getattr(os, "RTLD_NOLOAD", 0) | ctypes.RTLD_LOCAL)
        except OSError:
            continue
        if hasattr(lib, "openblas_set_num_threads"):
            lib.openblas_set_num_threads.restype = None
            lib.openblas_set_num_threads.argtypes = [ctypes.c_int]
            found[path] = lib
    return found


def _mapped_libraries() -> list[str]:
    """The shared libraries mapped into this process (Linux /proc/self/maps), each once."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as maps:
            fields = [line.split(None, 5) for line in maps]
    except OSError:
        return []
    paths = {f[5].strip() for f in fields if len(f) == 6}
    return sorted(p for p in paths if p.startswith("/") and ".so" in os.path.basename(p))


def _is_glibc() -> bool:
    try:
        return os.confstr("CS_GNU_LIBC_VERSION").startswith("glibc")
    except (ValueError, OSError, AttributeError):
        return False


def user_malloc_setting(variable: str, tunable: str) -> str | None:
    """The user's own setting of one malloc parameter: its MALLOC_*_ variable, or its entry in
    GLIBC_TUNABLES (``glibc.malloc.top_pad=...``), named; None when neither is set."""
    if os.environ.get(variable, "").strip():
        return variable
    tunables = os.environ.get("GLIBC_TUNABLES", "")
    if any(item.split("=", 1)[0].strip() == tunable for item in tunables.split(":")):
        return f"GLIBC_TUNABLES {tunable}"
    return None


def _tune_malloc() -> tuple[dict[str, int], dict[str, str]]:
    """Apply MALLOC_SETTINGS through glibc's mallopt, each unless the user set it: (applied
    name → value, kept name → the user's variable). Not glibc: nothing."""
    if not _is_glibc():
        return {}, {}
    mallopt = ctypes.CDLL(None).mallopt
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    applied: dict[str, int] = {}
    kept: dict[str, str] = {}
    for name, param, value, variable, tunable in MALLOC_SETTINGS:
        user = user_malloc_setting(variable, tunable)
        if user is not None:
            kept[name] = user
        elif mallopt(param, value) == 1:
            applied[name] = value
    return applied, kept
