"""What a solve at a mesh will need in memory, estimated from the layout before anything is
allocated, against what this machine can give (``MeshTooLargeError``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

SOLVE_BYTES_PER_NONZERO = 200
"""Memory one solve takes per Jacobian and Hessian nonzero (the runtime's and the C driver's
buffers, Ipopt's copies, the linear solver's factor): 218 to 240 bytes measured (peak RSS) on
the 2-link pendulum at 2000 to 32000 intervals, rounded down so that only a mesh that cannot fit
is refused."""


class MeshTooLargeError(ValueError):
    """A mesh whose solve needs more memory than this machine (or this process) can give."""


def solve_memory_estimate(layout: Mapping[str, Any]) -> int:
    """Bytes a solve of ``layout`` (an effective layout, absgen.runtime.mesh) needs, about: the nonzeros
    of the constraint Jacobian and the Lagrangian Hessian dominate (layout nnz_jac, nnz_hess),
    plus a few vectors of the variables and constraints."""
    nonzeros = int(layout["nnz_jac"]) + int(layout["nnz_hess"])
    return SOLVE_BYTES_PER_NONZERO * nonzeros + 8 * 16 * (int(layout["n_x"]) + int(layout["n_g"]))


def memory_limit() -> tuple[int, str] | None:
    """(bytes, what they are) of the memory this process can still get: the smaller of the
    machine's available memory (Linux MemAvailable, else its physical memory) and the room left
    under the process's address-space limit (ulimit -v); None where neither can be read."""
    limits: list[tuple[int, str]] = []
    try:
        with open("/proc/meminfo") as f:
            info = dict(line.split(":", 1) for line in f if ":" in line)
        limits.append((int(info["MemAvailable"].split()[0]) * 1024, "the machine's available memory"))
    except (OSError, KeyError, ValueError):
        try:
            limits.append((os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"), "the machine's memory"))
        except (AttributeError, OSError, ValueError):
            pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            with open("/proc/self/statm") as f:
                used = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
            limits.append((max(soft - used, 0), "the room left under this process's address-space "
                                                "limit (ulimit -v)"))
    except (ImportError, OSError, ValueError, AttributeError):
        pass
    return min(limits) if limits else None


def _gib(n: int) -> str:
    return f"{n / 2**30:.1f} GiB"


def check_solve_memory(layout: Mapping[str, Any]) -> None:
    """MeshTooLargeError, with the estimate and the limit, for a mesh whose solve cannot fit in
    memory: refused before anything is allocated instead of a MemoryError or a swap-bound run."""
    limit = memory_limit()
    need = solve_memory_estimate(layout)
    if limit is not None and need > limit[0]:
        raise MeshTooLargeError(
            f"intervals: {layout['intervals']} intervals need about {_gib(need)} to solve "
            f"({layout['n_x']} variables, {layout['nnz_jac']} Jacobian and {layout['nnz_hess']} "
            f"Hessian nonzeros), more than {limit[1]}, {_gib(limit[0])}; choose fewer intervals")
