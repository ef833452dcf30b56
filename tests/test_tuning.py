"""Process tuning (absgen.runtime.tuning, NAME_tune_process): the default solve is the one-BLAS-thread
solve, bit for bit; the user's environment is respected and reported; the C library tunes only
when its host asks; sweep workers never oversubscribe; Result reuses the driver's g.

Every check of process state runs in a child process (tuning changes the whole process), with
the tuning variables of this environment removed first.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from absgen.runtime import tuning
from absgen.build import BuildReport
from absgen.sweep.execute import worker_blas_threads

HERE = Path(__file__).resolve().parent
REPO = HERE.parent

pytestmark = [pytest.mark.solve]

CHILD = r"""
import ctypes, hashlib, json, sys
import absgen
from absgen.runtime import tuning
limit = sys.argv[2]
if limit != "none":
    tuning.limit_blas_threads(int(limit))
solver = absgen.load(sys.argv[1])
res = solver.solve()
counts = [ctypes.CDLL(p).openblas_get_num_threads() for p in tuning.loaded_openblas()]
state = solver.tuning
print(json.dumps({"iterations": res.iterations, "x": hashlib.sha256(res.x.tobytes()).hexdigest(),
                  "threads": counts, "enabled": state.enabled, "source": state.blas_source,
                  "reported": state.blas_threads, "malloc": state.malloc, "kept": state.malloc_kept,
                  "notes": list(state.notes)}))
"""


def clean_env(**extra: str) -> dict[str, str]:
    """This environment without any tuning variable, plus ``extra``; PYTHONPATH this tree."""
    names = (tuning.TUNE_ENV, *tuning.BLAS_THREAD_VARIABLES, "GLIBC_TUNABLES",
             *(setting[3] for setting in tuning.MALLOC_SETTINGS))
    env = {k: v for k, v in os.environ.items() if k not in names}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    return {**env, **extra}


def child_solve(folder: Path, limit: int | None = None, **extra: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, str(folder), str(limit or "none")], env=clean_env(**extra),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def folder(built: Callable[..., BuildReport]) -> Path:
    return built(2, "absolute").path


def test_default_solve_is_the_one_thread_solve(folder: Path) -> None:
    """Nothing set: absgen sets the loaded OpenBLAS to one thread, so the solve is the one a user
    gets with OPENBLAS_NUM_THREADS=1 (and no tuning) — same iterations, same bits of x."""
    default = child_solve(folder)
    pinned = child_solve(folder, OPENBLAS_NUM_THREADS="1", ABSGEN_TUNE="0")
    assert default["threads"] and set(default["threads"]) == {1}
    assert default["enabled"] and default["source"] == "absgen" and default["reported"] == 1
    assert (default["iterations"], default["x"]) == (pinned["iterations"], pinned["x"])
    names = {setting[0] for setting in tuning.MALLOC_SETTINGS}
    assert set(default["malloc"]) == names and default["kept"] == {} and default["notes"] == []


def test_user_settings_are_respected_and_reported(folder: Path) -> None:
    out = child_solve(folder, OPENBLAS_NUM_THREADS="2", MALLOC_TOP_PAD_="65536")
    assert set(out["threads"]) == {2} and out["source"] == "OPENBLAS_NUM_THREADS=2"
    assert any("iteration path may then differ" in note for note in out["notes"])
    assert out["kept"] == {"top_pad": "MALLOC_TOP_PAD_"} and "top_pad" not in out["malloc"]
    assert "mmap_threshold" in out["malloc"]


def test_tuning_off_changes_nothing(folder: Path) -> None:
    untouched = child_solve(folder, ABSGEN_TUNE="0", OPENBLAS_NUM_THREADS="2")
    assert not untouched["enabled"] and untouched["malloc"] == {} and set(untouched["threads"]) == {2}


def test_a_sweep_worker_limit_caps_even_the_users_threads(folder: Path) -> None:
    """A process-pool worker's cap (cores // workers) wins over OPENBLAS_NUM_THREADS, tuning on or off."""
    capped = child_solve(folder, limit=1, OPENBLAS_NUM_THREADS="2")
    assert set(capped["threads"]) == {1} and any("capped at 1" in n for n in capped["notes"])
    off = child_solve(folder, limit=1, OPENBLAS_NUM_THREADS="2", ABSGEN_TUNE="0")
    assert set(off["threads"]) == {1} and not off["enabled"]


def test_worker_blas_threads_never_oversubscribe() -> None:
    assert worker_blas_threads(2, cores=2) == 1
    assert worker_blas_threads(1, cores=8) == 8
    assert worker_blas_threads(3, cores=8) == 2
    assert worker_blas_threads(4, cores=2) == 1  # more workers than cores: the caller's choice


def test_cli_reports_the_users_blas_threads(folder: Path) -> None:
    proc = subprocess.run([sys.executable, "-c", "import sys; from absgen.cli import main; sys.exit(main())",
                           "solve", str(folder), "--quiet", "--no-audit"],
                          env=clean_env(OPENBLAS_NUM_THREADS="2"), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count("note: BLAS threads: OPENBLAS_NUM_THREADS=2 is set, kept as you chose") == 1
    assert "iteration path may then differ" in proc.stderr


def test_result_g_is_the_drivers_own_without_evaluating_again(folder: Path) -> None:
    """Result.g comes from the C driver (its last evaluation at the returned x): Solver.solve no
    longer calls <name>_eval, and g equals a fresh evaluation at res.x bit for bit."""
    import absgen

    solver = absgen.load(folder)
    cold = solver.solve()
    calls = []
    c_eval = solver._fn["eval"]
    solver._fn["eval"] = lambda *a: calls.append(a) or c_eval(*a)
    # converged warm and cold (g kept from Ipopt's last evaluation), stopped early (either path)
    for kwargs in ({"guess": cold}, {}, {"options": {"max_iter": 3}}):
        calls.clear()
        res = solver.solve(**kwargs)
        assert calls == []
        _, g = solver.evaluate(res.x)
        assert np.array_equal(res.g, g)


@pytest.mark.compile
@pytest.mark.skipif(sys.platform != "linux", reason="glibc malloc and /proc: Linux")
def test_c_library_tunes_only_when_asked(folder: Path, tmp_path: Path) -> None:
    """tests/c/check_tune.c (strict warnings): without the call the host's BLAS threads are
    untouched; pendulum2_absolute_tune_process() sets one thread and the three malloc
    parameters (bits 1, 2, 4, 8), and leaves what the environment sets."""
    from tests.test_capi import CC, compile_c_program

    if CC is None:
        pytest.skip("no C compiler (cc or gcc) on PATH")
    exe = compile_c_program(HERE / "c" / "check_tune.c", folder, tmp_path / "tune")

    def run(*args: str, **extra: str) -> list[str]:
        env = {k: v for k, v in clean_env(**extra).items() if k != "PYTHONPATH"}
        proc = subprocess.run([str(exe), *args], env=env, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        return proc.stdout.split("\n")[:-1]

    assert run(OPENBLAS_NUM_THREADS="2") == ["threads 2", "status 0"]
    assert run("tune") == ["threads " + run()[0].split()[1], "tuned 15", "threads 1", "status 0"]
    assert run("tune", OPENBLAS_NUM_THREADS="2", MALLOC_TOP_PAD_="65536") == ["threads 2", "tuned 6", "threads 2", "status 0"]
    assert run("tune", GLIBC_TUNABLES="glibc.malloc.trim_threshold=1000000")[1] == "tuned 11"
