"""What predicts gcc's time on a CasADi kernel, and the kernels written with a work vector.

CasADi writes an SX function as straight-line code over ``casadi_real`` locals (``a0000 = ...``),
reusing each local once its value is dead. At -O1 gcc gives every assignment a pseudo register of
its own (one per statement, about) and allocates registers for them: about 70-80 % of -O1's time
on these kernels is register allocation (IRA and LRA, docs/benchmarks.md, "gcc level per kernel").
gcc 12 runs two kinds of allocator. On a function whose pseudo registers times basic blocks reach
2^26 it switches to the simple ones (``lra_simple_p`` in gcc's ira.cc: one region, no conflict
table), whose time is linear, about 0.1 ms of CPU per statement; below that it runs the full ones,
whose time grows with the square of the statements: gcc -O1 CPU ≈ 1e-4 s·S + 1e-8 s·S² for S
statements under the full allocators, 1e-4 s·S under the simple ones. The basic
blocks of a CasADi kernel come from its conditional statements (``arg[i] ? ... : 0`` and
``if (res[i] != 0) ...``), so the number to look at is ``statements × conditionals``
(``kernel_shape``): Solo-12's relative Newton–Euler dynamics Hessian (74,797 statements × 725
conditionals = 54 M) took 61 s of gcc at -O1 while ANYmal C's, larger (105,121 × 725 = 76 M), took
11 s. On the 60 hot -O1 files of five robots in both formulations that model is within 0.46-1.42x
of the measured time for every file of one kernel (docs/benchmarks.md, "What predicts gcc's time
on a kernel"); the byte size is not (quadruped3d's 2.53 MB relative Hessian: 11 s).

For such a kernel (``uses_work_vector``) the C is written with CasADi's ``avoid_stack`` option:
its temporaries are the entries of the caller's work vector ``w`` (``w[17] = ...``, sized by the
kernel's ``_work``, which the driver allocates per solver: still reentrant), not locals, so gcc
has little to allocate: the Solo-12 Hessian compiles in 20 s instead of 61 s at -O1 and evaluates
as fast (27.7 against 26.8 µs per call). At -O0 the work vector is the slower form (12 s against
3 s of gcc), and on the large kernels gcc already allocates simply it is too (ANYmal C's 4.45 MB
absolute Hessian: 54 s against 27 s at -O1), so only hot kernels under the full allocators and
large enough for their quadratic term to dominate get it.
"""

from __future__ import annotations

import re

SIMPLE_ALLOCATOR_PRODUCT = 1 << 26
"""``statements × conditionals`` from which gcc 12 allocates registers by its simple, linear
algorithms (measured boundary: between 54 M, slow, and 76 M, fast)."""
WORK_VECTOR_MIN_STATEMENTS = 30_000
"""Statements from which a kernel under gcc's full allocators is written with the work vector.
Above it the quadratic term dominates and the work vector saves gcc time (measured at -O1:
13.7 → 7.7 s at 34,829 statements, 21.7 → 11.0 s at 47,311, 61.3 → 20.3 s at 74,797); below it
it saves nothing (4.86 → 4.66 s at 24,622, 3.78 → 3.89 s at 17,698)."""

_FUNCTION = re.compile(r"^static int casadi_f\d+\(const casadi_real\*\* arg[^\n]*\{\n(.*?)^\}\n", re.M | re.S)


def kernel_shape(c_text: str) -> tuple[int, int]:
    """(statements, conditionals) of the largest computing function (``casadi_f<i>``) in a CasADi
    C file: its lines ending in ``;`` other than declarations and ``(void)`` casts, and those of
    them that branch (a ``?`` or an ``if (``). (0, 0) when the file defines none."""
    best = (0, 0)
    for match in _FUNCTION.finditer(c_text):
        statements = conditionals = 0
        for line in match.group(1).splitlines():
            line = line.strip()
            if not line.endswith(";") or line.startswith(("casadi_real ", "casadi_int ", "(void)", "return")):
                continue
            statements += 1
            conditionals += "?" in line or line.startswith("if (")
        best = max(best, (statements, conditionals))
    return best


def full_allocators(statements: int, conditionals: int) -> bool:
    """Whether gcc 12 runs its full (quadratic) register allocators on a function of this shape."""
    return statements * conditionals < SIMPLE_ALLOCATOR_PRODUCT


def uses_work_vector(statements: int, conditionals: int) -> bool:
    """Whether a hot kernel compiled at -O1 of this shape (kernel_shape of its C with locals) is
    written with the work vector instead: under gcc's full allocators and at least
    WORK_VECTOR_MIN_STATEMENTS long."""
    return statements >= WORK_VECTOR_MIN_STATEMENTS and full_allocators(statements, conditionals)

