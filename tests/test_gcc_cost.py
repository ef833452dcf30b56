"""The kernels written with CasADi's work vector (absgen.codegen.gcc_cost).

- kernel_shape counts a CasADi function's statements and conditionals as one counts them by hand;
- the rule at its boundaries: gcc 12's simple allocators from statements × conditionals = 2^26,
  the work vector from WORK_VECTOR_MIN_STATEMENTS under the full ones;
- with the threshold lowered, exactly the hot kernels that compile at -O1 get the work vector,
  the same bytes twice, as CasADi's own ``generate`` writes them with ``avoid_stack``, warning-free
  under the strict flags, and their compiled values equal CasADi's own evaluation;
- a build whose hot -O1 kernels use the work vector solves to the optimum of the one with locals.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np
import pytest

from absgen.build.pipeline import BuildReport, build
from absgen.codegen import gcc_cost
from absgen.codegen import generate as codegen
from absgen.model import chain_model
from absgen.nlp.transcription import transcribe
from absgen.runtime import load

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def test_kernel_shape_is_the_hand_count() -> None:
    """f(x, y) = (sin(x)·y, x + y): CasADi writes two input reads (``arg[i] ? ... : 0``), sin, the
    product and the sum, and two output writes (``if (res[i] != 0) ...``): 7 statements, 4 of
    them conditional. With the work vector it is the same code over ``w``."""
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = ca.Function("shape_f", [x, y], [ca.sin(x) * y, x + y])
    for work_vector in (False, True):
        text = codegen.mark_unused_parameters(codegen._dump("shape_unit", [f], work_vector=work_vector))
        assert gcc_cost.kernel_shape(text) == (7, 4), text
        assert ("  w[0]=" in text) == work_vector
    assert gcc_cost.kernel_shape("int main(void) { return 0; }\n") == (0, 0)


def test_rule_boundaries() -> None:
    product = gcc_cost.SIMPLE_ALLOCATOR_PRODUCT
    assert product == 2 ** 26
    assert gcc_cost.full_allocators(product - 1, 1) and not gcc_cost.full_allocators(product, 1)
    least = gcc_cost.WORK_VECTOR_MIN_STATEMENTS
    assert not gcc_cost.uses_work_vector(least - 1, 1)
    assert gcc_cost.uses_work_vector(least, 1)
    assert gcc_cost.uses_work_vector(least, (product - 1) // least)
    assert not gcc_cost.uses_work_vector(least, -(-product // least))
    # the measured kernels (docs/benchmarks.md): Solo-12's relative Hessian gets it, ANYmal C's not
    assert gcc_cost.uses_work_vector(74_797, 725)
    assert not gcc_cost.uses_work_vector(105_121, 725)
    assert not gcc_cost.uses_work_vector(24_622, 886)


@pytest.fixture
def forced(monkeypatch: pytest.MonkeyPatch) -> None:
    """pendulum2's kernels split one per file over 1000 bytes, -O1 from 4700 bytes, and the work
    vector for any kernel under gcc's full allocators."""
    monkeypatch.setattr(codegen, "SPLIT_BYTES", 1000)
    monkeypatch.setattr(codegen, "O2_MAX_BYTES", 4700)
    monkeypatch.setattr(gcc_cost, "WORK_VECTOR_MIN_STATEMENTS", 1)


def _uses_work_vector(text: str) -> bool:
    return "\n  w[0]=" in text


@needs_gcc
def test_work_vector_exactly_for_hot_O1_kernels(forced: None, tmp_path: Path) -> None:
    problem = transcribe(chain_model(2, torque_limit=25.0), "relative", nodes=4)
    functions = codegen.kernel_functions(problem)
    hot = codegen.hot_kernels(problem, functions)
    units = codegen.kernel_units(problem, functions)
    again = codegen.kernel_units(problem, codegen.kernel_functions(problem))
    assert [(s, t) for s, _, t in units] == [(s, t) for s, _, t in again]
    flags = {u["source"]: u["flags"] for u in
             codegen.compile_units(problem.name, {f"{s}.c": t for s, _, t in units}, hot)}
    chosen = []
    for stem, fs, text in units:
        expected = (len(fs) == 1 and fs[0].name() in hot and flags[f"{stem}.c"] == ["-O1"]
                    and len(text) > codegen.SPLIT_BYTES)
        assert _uses_work_vector(text) == expected, stem
        if expected:
            chosen.append(stem)
            cg = ca.CodeGenerator(f"{stem}.c", codegen.codegen_options(work_vector=True))
            cg.add(fs[0])
            cg.generate(str(tmp_path) + "/")
            assert text == (tmp_path / f"{stem}.c").read_text()
    assert chosen, [(s, flags[f"{s}.c"]) for s, _, _ in units]
    sources = codegen.casadi_sources(problem, functions)
    (tmp_path / f"{problem.name}_kernels.h").write_text(sources[f"{problem.name}_kernels.h"])
    for stem in chosen:
        (tmp_path / f"{stem}.c").write_text(sources[f"{stem}.c"])
        subprocess.run(["gcc", *STRICT, "-fsyntax-only", str(tmp_path / f"{stem}.c")], check=True)


@needs_gcc
def test_work_vector_kernels_compute_what_casadi_computes(forced: None, tmp_path: Path) -> None:
    """Every work-vector kernel of the forced split, compiled at -O1 and called through ctypes
    with random inputs and a work vector of its ``_work`` size, returns CasADi's own values."""
    problem = transcribe(chain_model(2, torque_limit=25.0), "relative", nodes=4)
    functions = codegen.kernel_functions(problem)
    rng = np.random.default_rng(3)
    checked = 0
    for stem, fs, text in codegen.kernel_units(problem, functions):
        if not _uses_work_vector(text):
            continue
        f = fs[0]
        src, so = tmp_path / f"{stem}.c", tmp_path / f"{stem}.so"
        src.write_text(codegen.mark_unused_parameters(text))
        subprocess.run(["gcc", "-O1", "-fPIC", "-shared", str(src), "-o", str(so), "-lm"], check=True)
        lib = ctypes.CDLL(str(so))
        sizes = [ctypes.c_int() for _ in range(4)]
        getattr(lib, f"{f.name()}_work")(*[ctypes.byref(s) for s in sizes])
        assert sizes[3].value > 0
        ins = [rng.normal(size=f.nnz_in(i)) for i in range(f.n_in())]
        outs = [np.zeros(max(1, f.nnz_out(i))) for i in range(f.n_out())]
        D = ctypes.POINTER(ctypes.c_double)
        arg = (D * max(1, sizes[0].value))(*[a.ctypes.data_as(D) for a in ins])
        res = (D * max(1, sizes[1].value))(*[o.ctypes.data_as(D) for o in outs])
        iw, w = (ctypes.c_int * (sizes[2].value + 1))(), (ctypes.c_double * sizes[3].value)()
        assert getattr(lib, f.name())(arg, res, iw, w, 0) == 0
        theirs = f.call([ca.DM(f.sparsity_in(i), ins[i]) for i in range(f.n_in())])
        for i, value in enumerate(theirs):
            expected = np.asarray(value.nonzeros())
            np.testing.assert_allclose(outs[i][:expected.size], expected, rtol=1e-13, atol=1e-13)
        checked += 1
    assert checked >= 2


@pytest.mark.compile
@pytest.mark.solve
def test_work_vector_build_solves_like_the_locals_build(built: Callable[..., BuildReport], forced: None,
                                                        tmp_path: Path) -> None:
    """pendulum2 (relative) with its hot -O1 kernels in the work vector: the same iterations and
    optimum (1e-12) as the default build."""
    reference = built(2, "relative")
    forced_build = build(chain_model(2, torque_limit=25.0), "relative", out=tmp_path, name="pendulum2_relative")
    assert any(_uses_work_vector(p.read_text()) for p in forced_build.path.glob("*_kernels_*.c"))
    a = load(reference.path).solve(options={"tol": 1e-10})
    b = load(forced_build.path).solve(options={"tol": 1e-10})
    assert a.success and b.success
    assert a.iterations == b.iterations
    assert abs(a.objective - b.objective) <= 1e-12 * max(1.0, abs(a.objective))
    assert np.max(np.abs(np.asarray(a.x) - np.asarray(b.x))) <= 1e-12
