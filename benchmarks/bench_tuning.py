"""Default against tuned: one built folder solved in child processes under several environments.

    PYTHONPATH=$PWD python benchmarks/bench_tuning.py generated/monoped3d --rounds 3

Every round runs each environment once, in turn (interleaved, so a load change on a shared
machine hits every environment alike). A child loads the folder, solves from the straight line
once and prints its iterations, a SHA-256 of the returned x, and the solve's wall time and CPU
seconds (user, system: ``resource.getrusage(RUSAGE_SELF)`` around the solve, all threads); the
table gives medians, and ratios against the first environment.

Environments (``--envs``, comma-separated):

- ``untuned``: what a user got before absgen tuned the process: ABSGEN_TUNE=0, nothing else set.
- ``blas1``: ABSGEN_TUNE=0, OPENBLAS_NUM_THREADS=1.
- ``blas1_malloc``: ABSGEN_TUNE=0, OPENBLAS_NUM_THREADS=1 and glibc's MALLOC_MMAP_THRESHOLD_
  (32 MiB), MALLOC_TRIM_THRESHOLD_ (1 GiB), MALLOC_TOP_PAD_ (256 MiB): the issue's tuned run.
- ``default``: nothing set: absgen's own tuning (absgen.runtime.tuning) at the first solve.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import hashlib, json, resource, sys, time
import absgen
solver = absgen.load(sys.argv[1])
before, began = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
res = solver.solve()
wall, after = time.perf_counter() - began, resource.getrusage(resource.RUSAGE_SELF)
tuning = solver.tuning
print(json.dumps({"iterations": res.iterations, "status": res.status_name,
                  "x": hashlib.sha256(res.x.tobytes()).hexdigest()[:16], "wall": wall,
                  "user": after.ru_utime - before.ru_utime, "system": after.ru_stime - before.ru_stime,
                  "tuning": tuning.describe() if tuning else "none"}))
"""

MiB = 1024 * 1024
ENVIRONMENTS: dict[str, dict[str, str]] = {
    "untuned": {"ABSGEN_TUNE": "0"},
    "blas1": {"ABSGEN_TUNE": "0", "OPENBLAS_NUM_THREADS": "1"},
    "blas1_malloc": {"ABSGEN_TUNE": "0", "OPENBLAS_NUM_THREADS": "1", "MALLOC_MMAP_THRESHOLD_": str(32 * MiB),
                     "MALLOC_TRIM_THRESHOLD_": str(1024 * MiB), "MALLOC_TOP_PAD_": str(256 * MiB)},
    "default": {},
}
CLEARED = ("ABSGEN_TUNE", "OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS",
           "MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_", "GLIBC_TUNABLES")


def run_child(folder: str, extra: dict[str, str]) -> dict:
    """One child solve under the environment ``extra`` (over this one, tuning variables cleared)."""
    env = {k: v for k, v in os.environ.items() if k not in CLEARED}
    env.update(extra)
    out = subprocess.run([sys.executable, "-c", CHILD, folder], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--envs", default="untuned,blas1,blas1_malloc,default")
    args = parser.parse_args()
    names = args.envs.split(",")
    runs: dict[str, list[dict]] = {n: [] for n in names}
    for round_ in range(args.rounds):
        for name in names:
            r = run_child(str(Path(args.folder).resolve()), ENVIRONMENTS[name])
            runs[name].append(r)
            print(f"round {round_} {name:13s} {r['iterations']:5d} it  wall {r['wall']:.2f} s  user {r['user']:.2f} s  "
                  f"system {r['system']:.2f} s  x {r['x']}  [{r['tuning']}]", file=sys.stderr)
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}; {os.cpu_count()} cores; medians of "
          f"{args.rounds} interleaved rounds")
    print("| environment | iterations | x (SHA-256) | wall s | user CPU s | system CPU s | wall ratio | CPU ratio |")
    print("|---|---:|---|---:|---:|---:|---:|---:|")
    base = None
    for name in names:
        rs = runs[name]
        wall = statistics.median(r["wall"] for r in rs)
        user = statistics.median(r["user"] for r in rs)
        system = statistics.median(r["system"] for r in rs)
        cpu = statistics.median(r["user"] + r["system"] for r in rs)
        base = base or (wall, cpu)
        its = "/".join(sorted({str(r["iterations"]) for r in rs}))
        xs = "/".join(sorted({r["x"] for r in rs}))
        print(f"| {name} | {its} | {xs} | {wall:.2f} | {user:.2f} | {system:.2f} | {wall / base[0]:.2f} | {cpu / base[1]:.2f} |")


if __name__ == "__main__":
    main()
