"""Where the solves of a sweep run: in this thread, a thread pool, a process pool, or on Dask.

Every backend runs the same function, ``solve_task``, on plain data (a folder path, parameter
lists, a seed, Ipopt options, optionally the arrays of a warm start) and gets plain data back (a
dict of numbers and numpy arrays), so a result that crosses a process or a network is the same
as one computed here. Each thread of each process loads its own solver handle once
(``absgen.load``: a handle per thread, as the runtime requires) and keeps it.

Process pools never oversubscribe the cores: each worker's BLAS threads are capped at
cores // workers (``worker_blas_threads``; absgen's default is one anyway, absgen.runtime.tuning), even
when the user's environment asks for more. Threads share one Ipopt, whose MUMPS interface holds a process-wide lock around every MUMPS
call (``mumps_call_mutex`` in libipopt, since Ipopt 3.14: MUMPS is not thread-safe), so
factorisations of two threads never overlap; processes do not share it. docs/sweeps.md has the
measured consequence.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import socket
import threading
import time
import types
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

BACKENDS = ("serial", "threads", "processes", "dask")

_LOCAL = threading.local()


def _solver(folder: str) -> Any:
    """This thread's solver handle for ``folder`` (loaded on first use, then kept)."""
    cache = getattr(_LOCAL, "solvers", None)
    if cache is None:
        cache = _LOCAL.solvers = {}
    if folder not in cache:
        from absgen.runtime import load

        cache[folder] = load(folder)
    return cache[folder]


def solve_task(folder: str, params: Mapping[str, Sequence[float]], seed: int | None,
               options: Mapping[str, Any], warm: Sequence[np.ndarray] | None = None,
               audit: bool = True) -> dict[str, Any]:
    """Solve one point of a sweep and return its result as plain data.

    Start: ``warm`` = (x, lam_g, lam_x) of a neighbour's solution (a warm start, primal and
    dual), else ``random_guess(seed)``, else (seed None) the straight-line guess. ``audit``:
    also audit the returned motion (``Result.audit()``, after the timed solve) into the
    ``absgen.analysis.audits.SWEEP_COLUMNS`` values (None when off).
    """
    solver = _solver(folder)
    if warm is not None:
        x, lam_g, lam_x = (np.asarray(a, dtype=float) for a in warm)
        # the runtime takes any object with a Result's vectors and layout as a warm start
        guess: Any = types.SimpleNamespace(x=x, lam_g=lam_g, lam_x=lam_x, layout=solver.layout,
                                           status_name="warm start")
    elif seed is not None:
        guess = solver.random_guess(seed, params)
    else:
        guess = None
    began = time.perf_counter()
    res = solver.solve(params=params, guess=guess, options=options)
    wall = time.perf_counter() - began
    return {
        **audit_columns(res, audit),
        "status": int(res.status), "status_name": res.status_name, "iterations": int(res.iterations),
        "objective": float(res.objective), "constr_viol": float(res.constr_viol),
        "dual_inf": float(res.dual_inf), "solve_time": float(res.solve_time),
        "eval_time": float(res.eval_time), "wall_time": wall, "evaluations": dict(res.evaluations),
        "x": res.x, "g": res.g, "lam_g": res.lam_g, "lam_x": res.lam_x, "params": res.params,
        "worker": f"{socket.gethostname()}:{os.getpid()}:{threading.current_thread().name}",
    }


def audit_columns(res: Any, audit: bool) -> dict[str, Any]:
    """The audit's sweep columns of a result: its verdict and worst errors, or every column
    None when ``audit`` is off or the folder cannot audit (built before the audit existed)."""
    from absgen.analysis.audits import SWEEP_COLUMNS, AuditSummary

    if audit:
        try:
            return AuditSummary.of(res.audit()).sweep_columns()
        except ValueError:  # no compiled dynamics terms in an old folder: not audited
            pass
    return dict.fromkeys(SWEEP_COLUMNS)


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system tells, else all)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def worker_blas_threads(workers: int, cores: int | None = None) -> int:
    """The most BLAS threads each of ``workers`` processes may use so that workers x threads
    never exceed the cores (at least 1: more workers than cores is the caller's choice)."""
    return max(1, (cores or available_cores()) // max(1, workers))


def limit_worker_blas(limit: int) -> None:
    """Process-pool initializer: cap this worker's BLAS threads at ``limit``, applied when its
    first solve tunes the process (absgen.runtime.tuning.limit_blas_threads) — even over a user's
    OPENBLAS_NUM_THREADS, or with ABSGEN_TUNE=0."""
    from absgen.runtime import tuning

    tuning.limit_blas_threads(limit)


class Backend:
    """submit(fn, *args) → future; wait(futures, timeout) → finished ones; close()."""

    name = "serial"
    slots = 1

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args))
        except Exception as exc:  # noqa: BLE001 - handed to the caller through the future, like a pool
            future.set_exception(exc)
        return future

    def wait(self, futures: set[Any], timeout: float) -> set[Any]:
        done, _ = cf.wait(futures, timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return set(done)

    def close(self, cancel: bool = False) -> None:
        pass

    def restart(self) -> None:
        raise RuntimeError(f"the {self.name} backend cannot restart its workers")

    def describe(self) -> str:
        return "serial (this thread)"


class PoolBackend(Backend):
    """A concurrent.futures thread or process pool of ``jobs`` workers."""

    def __init__(self, kind: str, jobs: int) -> None:
        self.name, self.slots = kind, jobs
        self._pool = self._new_pool()

    def _new_pool(self) -> cf.Executor:
        if self.name == "threads":
            return cf.ThreadPoolExecutor(self.slots, thread_name_prefix="absgen-sweep")
        # spawn: no fork of a process that runs threads (the progress display)
        return cf.ProcessPoolExecutor(self.slots, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=limit_worker_blas, initargs=(worker_blas_threads(self.slots),))

    def restart(self) -> None:
        """A new pool after a worker process died (the old pool is broken, its tasks lost)."""
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self._pool.submit(fn, *args)

    def close(self, cancel: bool = False) -> None:
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)

    def describe(self) -> str:
        return f"{self.slots} {'threads' if self.name == 'threads' else 'processes'}"


class DaskBackend(Backend):
    """A dask.distributed Client (given, or connected to a scheduler address). Workers must see
    the generated folder at the same path (a shared file system) and have absgen installed."""

    name = "dask"

    def __init__(self, client: Any = None, address: str | None = None) -> None:
        try:
            import distributed
        except ImportError:
            raise RuntimeError("the Dask backend needs dask.distributed: pip install 'absgen[dask]'") from None
        self._distributed = distributed
        self._own = client is None
        self.client = client if client is not None else distributed.Client(address, timeout="10s")
        workers = self.client.scheduler_info().get("workers", {})
        self.slots = max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()))

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        # pure=False: every submission is its own task, even for equal arguments
        return self.client.submit(fn, *args, pure=False)

    def wait(self, futures: set[Any], timeout: float) -> set[Any]:
        timeouts = (TimeoutError, getattr(self._distributed, "TimeoutError", TimeoutError))  # 3.10: asyncio's
        try:
            done, _ = self._distributed.wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except timeouts:
            return set()
        return set(done)

    def close(self, cancel: bool = False) -> None:
        if self._own:
            self.client.close()

    def describe(self) -> str:
        return f"Dask scheduler {self.client.scheduler.address} ({self.slots} worker threads)"


def make_backend(backend: str | None, jobs: int, client: Any = None, scheduler: str | None = None) -> Backend:
    """The backend a sweep asked for. Defaults: Dask when a client or scheduler is given, else
    processes for jobs > 1, else serial."""
    if client is not None or scheduler is not None:
        if backend not in (None, "dask"):
            raise ValueError(f"backend {backend!r} with a Dask client or scheduler: use backend='dask' or drop the client")
        return DaskBackend(client, scheduler)
    if backend == "dask":
        raise ValueError("backend 'dask' needs a client (absgen.sweep(..., client=Client(...))) "
                         "or a scheduler address (--scheduler tcp://HOST:8786)")
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise ValueError(f"jobs: expected a whole number >= 1, got {jobs!r}")
    chosen = backend or ("processes" if jobs > 1 else "serial")
    if chosen not in BACKENDS:
        raise ValueError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if chosen == "serial":
        return Backend()
    return PoolBackend(chosen, jobs)
