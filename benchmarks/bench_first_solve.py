"""Benchmark (not a test): the first `absgen solve` of a model, build included, as a user runs it.

Runs ``absgen solve MODEL --formulation F --out NEW_DIR -q --no-audit`` in a new process, ROUNDS
times, each into a new folder with an empty object cache (``ABSGEN_OBJECT_CACHE`` pointing at a new
empty folder), so every run derives, generates, compiles and solves from nothing. The template
cache (absgen.codegen.template_cache) is warm by default, as Python's own __pycache__ is after the
first run of any program; ``--cold-templates`` gives every run an empty one too.

With ``--compare CHECKOUT`` the same runs of another absgen checkout (e.g. a worktree of the
previous commit) are interleaved with these, round by round, so that the ratio holds on a busy
machine. Prints, per tree: median and range of the wall time, the CPU seconds (user + system, of
all processes the run started) and the ratio to the seed library's 124 s (issue 9) and to the
issue 23 target of 6.2 s (20x).

    python benchmarks/bench_first_solve.py --rounds 5
    python benchmarks/bench_first_solve.py --rounds 5 --compare /work/old-checkout
"""

from __future__ import annotations

import argparse
import os
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SEED_LIBRARY_S = 124.0
TARGET_S = 6.2


def one_run(tree: Path, model: Path, formulation: str, cold_templates: bool, templates: Path) -> tuple[float, float]:
    """(wall s, CPU s) of one first solve with absgen from ``tree``."""
    with tempfile.TemporaryDirectory() as scratch:
        env = {**os.environ, "PYTHONPATH": str(tree), "ABSGEN_OBJECT_CACHE": str(Path(scratch) / "objects"),
               "ABSGEN_TEMPLATE_CACHE": str(Path(scratch) / "templates" if cold_templates else templates)}
        command = [sys.executable, "-m", "absgen.cli", "solve", str(model), "--formulation", formulation,
                   "--out", str(Path(scratch) / "out"), "-q", "--no-audit"]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        run = subprocess.run(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             cwd=scratch, check=False)
        if run.returncode != 0:
            raise SystemExit(f"{shlex.join(command)} failed ({run.returncode}):\n{run.stderr}")
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=Path, default=REPO / "examples" / "monoped3d.yaml")
    parser.add_argument("--formulation", default="absolute", choices=("absolute", "relative"))
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--compare", type=Path, help="another absgen checkout, run interleaved")
    parser.add_argument("--cold-templates", action="store_true", help="an empty template cache every run")
    args = parser.parse_args()
    trees = {"this tree": REPO} | ({"compared": args.compare.resolve()} if args.compare else {})
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
    with tempfile.TemporaryDirectory() as templates:
        for name, tree in trees.items():  # warm each tree's template cache once (not timed)
            one_run(tree, args.model, args.formulation, False, Path(templates) / name)
        for round_ in range(args.rounds):
            for name, tree in trees.items():
                wall, cpu = one_run(tree, args.model, args.formulation, args.cold_templates,
                                    Path(templates) / name)
                times[name].append((wall, cpu))
                print(f"round {round_ + 1} {name}: {wall:.2f} s wall, {cpu:.2f} s CPU", flush=True)
    print(f"\n{args.model.name} ({args.formulation}), first `absgen solve`, {args.rounds} rounds, "
          f"load average {os.getloadavg()[0]:.1f}")
    for name, runs in times.items():
        walls, cpus = [w for w, _ in runs], [c for _, c in runs]
        median = statistics.median(walls)
        print(f"{name:10s} wall median {median:.2f} s (range {min(walls):.2f}-{max(walls):.2f}), "
              f"CPU median {statistics.median(cpus):.2f} s; {SEED_LIBRARY_S / median:.1f}x the seed "
              f"library's 124 s; target {TARGET_S} s {'met' if median <= TARGET_S else 'not met'}")
    if args.compare:
        ratios = [a[0] / b[0] for a, b in zip(times["this tree"], times["compared"])]
        cpu_ratios = [a[1] / b[1] for a, b in zip(times["this tree"], times["compared"])]
        print(f"this / compared, per round: wall median {statistics.median(ratios):.2f} "
              f"(range {min(ratios):.2f}-{max(ratios):.2f}), CPU median {statistics.median(cpu_ratios):.2f}")


if __name__ == "__main__":
    main()
