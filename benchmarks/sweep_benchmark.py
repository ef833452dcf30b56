#!/usr/bin/env python3
"""Throughput of absgen.sweep on this machine: serial, threads, processes and a Dask LocalCluster.

Measured (docs/sweeps.md records one run):

1. throughput, solves per second, of a multi-start sweep (one grid point, S seeds) of a chain
   swing-up (default examples/pendulum2.yaml): serial; thread pool of 1 and 2; process pool of 2;
   Dask LocalCluster of 2 worker processes (1 thread each). "steady" is the rate between the
   first and the last finished solve (pool and cluster start-up left out), "wall" includes it.
   Each configuration runs ``--repeats`` times, interleaved, and the medians are reported; the
   ratios (parallel efficiency, threads against processes) are taken within one run.
2. overhead per task: wall time × workers − the time spent inside the task function, per task,
   for the thread pool and for Dask; and the round trip of a task that does nothing but return
   a result-sized payload.
3. the GIL: how fast a pure-Python loop in a second thread runs while the first thread is inside
   a C solve, relative to while the first thread sleeps; for reference, beside a busy Python
   thread (the two share the GIL) and beside a C call that keeps the GIL (ctypes.PyDLL usleep).
4. data moved per task: pickled size of the arguments (cold and warm start) and of the result.
5. continuation on the monoped distance sweep (default examples/monoped2d.yaml, distance
   1:5:0.5, straight-line start): a cold sweep against a continuation sweep, both serial;
   iterations and solve time saved (``absgen.sweep.table.iterations_saved``).

The machine is shared (other jobs run): every number comes with the load average before and
after. OPENBLAS_NUM_THREADS is pinned to 1 unless set, so that a worker is one core.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import pickle
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def load_text() -> str:
    one, five, _ = os.getloadavg()
    return f"load {one:.1f}/{five:.1f}"


def build_folder(model: Path, out: Path) -> Path:
    from absgen.build.pipeline import build
    from absgen.model import load_model

    return build(load_model(model), out=out).path


def run_sweep(folder: Path, seeds: int, out: Path, **kwargs: Any) -> dict[str, Any]:
    """One sweep into a fresh folder: wall time, steady rate, and the task-function time."""
    import absgen

    stamps: list[float] = []
    began = time.perf_counter()
    table = absgen.sweep(folder, {"q_final[0]": [float(np.pi)]}, seeds, out=out,
                         progress=lambda done, total, row: stamps.append(time.perf_counter()) if row else None,
                         **kwargs)
    wall = time.perf_counter() - began
    n = len(table)
    steady = (n - 1) / (stamps[-1] - stamps[0]) if n > 1 and stamps[-1] > stamps[0] else float("nan")
    return {"wall": wall, "rate_wall": n / wall, "rate_steady": steady, "n": n,
            "task_time": sum(r["wall_time"] for r in table.rows),
            "objectives": [r["objective"] for r in table.rows]}


def throughput(folder: Path, seeds: int, repeats: int, client: Any, tmp: Path) -> dict[str, Any]:
    configs = {"serial": {"jobs": 1, "backend": "serial"}, "threads 1": {"jobs": 1, "backend": "threads"},
               "threads 2": {"jobs": 2, "backend": "threads"}, "processes 2": {"jobs": 2, "backend": "processes"},
               "dask 2": {"client": client}}
    runs: dict[str, list[dict[str, Any]]] = {k: [] for k in configs}
    for rep in range(repeats):
        for name, kwargs in configs.items():
            runs[name].append(run_sweep(folder, seeds, tmp / f"{name.replace(' ', '_')}_{rep}", **kwargs))
            print(f"  repeat {rep + 1}/{repeats} {name:12s} {runs[name][-1]['rate_steady']:.2f} solves/s "
                  f"({load_text()})", file=sys.stderr)
    reference = runs["serial"][0]["objectives"]
    same = all(np.allclose(r["objectives"], reference, rtol=1e-9, atol=1e-9) for rs in runs.values() for r in rs)
    slots = {"serial": 1, "threads 1": 1, "threads 2": 2, "processes 2": 2, "dask 2": 2}
    summary = {}
    for name, rs in runs.items():
        summary[name] = {
            "steady": statistics.median(r["rate_steady"] for r in rs),
            "wall": statistics.median(r["rate_wall"] for r in rs),
            "overhead_ms": 1e3 * statistics.median((r["wall"] * slots[name] - r["task_time"]) / r["n"] for r in rs),
        }
    ratios = {  # within each repeat, then the median
        "efficiency threads 2": statistics.median(runs["threads 2"][i]["rate_steady"] / (2 * runs["threads 1"][i]["rate_steady"]) for i in range(repeats)),
        "efficiency processes 2": statistics.median(runs["processes 2"][i]["rate_steady"] / (2 * runs["serial"][i]["rate_steady"]) for i in range(repeats)),
        "efficiency dask 2": statistics.median(runs["dask 2"][i]["rate_steady"] / (2 * runs["serial"][i]["rate_steady"]) for i in range(repeats)),
        "threads 2 / processes 2": statistics.median(runs["threads 2"][i]["rate_steady"] / runs["processes 2"][i]["rate_steady"] for i in range(repeats)),
    }
    return {"summary": summary, "ratios": ratios, "same_objectives": same, "runs": runs}


def _noop(payload: Any) -> Any:
    return payload


def task_overhead(client: Any, payload: dict[str, Any], n: int) -> dict[str, float]:
    """Round trip of a task that returns ``payload``: one at a time (latency) and n at once."""
    from concurrent.futures import ThreadPoolExecutor

    out = {}
    with ThreadPoolExecutor(2) as pool:
        began = time.perf_counter()
        for _ in range(n):
            pool.submit(_noop, payload).result()
        out["threads latency ms"] = 1e3 * (time.perf_counter() - began) / n
        began = time.perf_counter()
        for f in [pool.submit(_noop, payload) for _ in range(n)]:
            f.result()
        out["threads batch ms/task"] = 1e3 * (time.perf_counter() - began) / n
    remote = client.scatter(payload, broadcast=True)
    client.submit(_noop, remote, pure=False).result()
    began = time.perf_counter()
    for _ in range(n):
        client.submit(_noop, payload, pure=False).result()
    out["dask latency ms"] = 1e3 * (time.perf_counter() - began) / n
    began = time.perf_counter()
    client.gather([client.submit(_noop, payload, pure=False) for _ in range(n)])
    out["dask batch ms/task"] = 1e3 * (time.perf_counter() - began) / n
    return out


def gil_check(folder: Path, seeds: int) -> dict[str, float]:
    """Rate of a Python counting loop beside a solving thread, against beside a sleeping one."""
    import absgen

    solver = absgen.load(folder)
    guesses = [solver.random_guess(s) for s in range(seeds)]

    def count_while(busy: Any) -> tuple[float, float]:
        stop = threading.Event()
        counter = [0]

        def count() -> None:
            while not stop.is_set():
                counter[0] += 1

        worker = threading.Thread(target=count)
        began = time.perf_counter()
        worker.start()
        solve_s = busy()
        stop.set()
        worker.join()
        return counter[0] / (time.perf_counter() - began), solve_s

    def solving() -> float:
        return sum(solver.solve(guess=g).solve_time for g in guesses)

    c_time = sum(solver.solve(guess=g).solve_time for g in guesses)

    def sleeping() -> float:
        time.sleep(c_time)
        return c_time

    def python_busy() -> float:  # holds the GIL but for the interpreter's switches
        end = time.perf_counter() + c_time
        while time.perf_counter() < end:
            pass
        return c_time

    import ctypes

    usleep = ctypes.PyDLL(None).usleep  # a PyDLL call keeps the GIL: the "held" reference

    def c_holding_the_gil() -> float:
        usleep(int(1e6 * c_time))
        return c_time

    solve_rates, busy_rates, held_rates = [], [], []
    for _ in range(3):
        during_sleep, _ = count_while(sleeping)
        solve_rates.append(count_while(solving)[0] / during_sleep)
        busy_rates.append(count_while(python_busy)[0] / during_sleep)
        held_rates.append(count_while(c_holding_the_gil)[0] / during_sleep)
    return {"beside a thread in the C solve": statistics.median(solve_rates),
            "beside a busy Python thread": statistics.median(busy_rates),
            "beside a thread in a C call that keeps the GIL": statistics.median(held_rates)}


def data_sizes(folder: Path) -> dict[str, int]:
    """Pickled bytes a task sends and receives (what Dask moves), cold and warm."""
    import absgen
    from absgen.sweep.execute import solve_task

    solver = absgen.load(folder)
    params = {"q_final": [float(np.pi)] + [0.0] * (solver.layout["nj"] - 1)}
    result = solve_task(str(folder), params, 0, {}, None)
    warm = (result["x"], result["lam_g"], result["lam_x"])
    return {"args cold (B)": len(pickle.dumps((str(folder), params, 0, {}, None))),
            "args warm (B)": len(pickle.dumps((str(folder), params, 0, {}, warm))),
            "result (B)": len(pickle.dumps(result)),
            "n_x": solver.layout["n_x"], "n_g": solver.layout["n_g"]}


def continuation(folder: Path, values: np.ndarray, jobs: int, tmp: Path) -> dict[str, Any]:
    import absgen
    from absgen.sweep.table import iterations_saved

    grid = {"distance": values}
    options = {"max_iter": 3000}
    began = time.perf_counter()
    cold = absgen.sweep(folder, grid, None, options=options, out=tmp / "cold", jobs=jobs)
    cold_wall = time.perf_counter() - began
    began = time.perf_counter()
    warm = absgen.sweep(folder, grid, None, options=options, out=tmp / "warm", continuation=True)
    warm_wall = time.perf_counter() - began
    saved = iterations_saved(cold, warm)
    saved["cold wall (s)"], saved["warm wall (s)"] = cold_wall, warm_wall
    saved["per point"] = [(c["distance"], c["iterations"], w["iterations"], c["success"], w["success"],
                           c["objective"], w["objective"]) for c, w in zip(cold.rows, warm.rows)]
    return saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", type=Path, default=REPO / "examples" / "pendulum2.yaml")
    parser.add_argument("--seeds", type=int, default=64, help="solves per throughput sweep")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--continuation-model", type=Path, default=REPO / "examples" / "monoped2d.yaml")
    parser.add_argument("--distances", default="1:5:0.5", help="START:STOP:STEP of the monoped sweep")
    parser.add_argument("--skip-continuation", action="store_true")
    parser.add_argument("--out-dir", type=Path, help="builds and sweep folders (default: a temporary folder)")
    parser.add_argument("--json", type=Path, help="also write every number here")
    args = parser.parse_args()

    import distributed

    from absgen.sweep.grid import parse_axis

    tmp = args.out_dir or Path(tempfile.mkdtemp(prefix="absgen-sweep-bench-"))
    report: dict[str, Any] = {"cpus": os.cpu_count(), "load_before": os.getloadavg()}
    folder = build_folder(args.model, tmp / "generated")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as cluster, \
            distributed.Client(cluster) as client:
        client.run(lambda: None)
        print(f"throughput: {args.model.name}, {args.seeds} solves per sweep, {args.repeats} repeats",
              file=sys.stderr)
        report["throughput"] = throughput(folder, args.seeds, args.repeats, client, tmp / "sweeps")
        report["data"] = data_sizes(folder)
        from absgen.sweep.execute import solve_task

        payload = solve_task(str(folder), {}, 0, {}, None)
        report["overhead"] = task_overhead(client, payload, 200)
    report["gil"] = gil_check(folder, 6)
    if not args.skip_continuation:
        mono = build_folder(args.continuation_model, tmp / "generated")
        values = np.asarray(parse_axis(f"distance={args.distances}")[1])
        print(f"continuation: {args.continuation_model.name}, distance {args.distances}", file=sys.stderr)
        report["continuation"] = continuation(mono, values, 1, tmp / "mono")  # both serial: times compare
    report["load_after"] = os.getloadavg()
    print_report(report)
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=float))


def print_report(report: dict[str, Any]) -> None:
    t = report["throughput"]
    print(f"machine: {report['cpus']} cpus, load average before {report['load_before'][0]:.1f}, "
          f"after {report['load_after'][0]:.1f} (shared with other jobs)")
    print("\n| backend | steady solves/s | wall solves/s (with start-up) | overhead per task (ms) |")
    print("|---|---|---|---|")
    for name, s in t["summary"].items():
        print(f"| {name} | {s['steady']:.2f} | {s['wall']:.2f} | {s['overhead_ms']:.1f} |")
    print("\n| ratio (median over repeats, within each) | value |\n|---|---|")
    for name, value in t["ratios"].items():
        print(f"| {name} | {value:.2f} |")
    print(f"\nsame objectives in every configuration (1e-9): {t['same_objectives']}")
    print("\n| round trip of a no-op task returning a result-sized payload | ms |\n|---|---|")
    for name, value in report["overhead"].items():
        print(f"| {name} | {value:.2f} |")
    print("\n| data per task | |\n|---|---|")
    for name, value in report["data"].items():
        print(f"| {name} | {value} |")
    print("\n| rate of a Python loop in a second thread, relative to beside a sleeping thread | |\n|---|---|")
    for name, value in report["gil"].items():
        print(f"| {name} | {value:.2f} |")
    if "continuation" in report:
        c = report["continuation"]
        print(f"\ncontinuation: {c['tasks']} points; iterations cold {c['cold_iterations']}, warm "
              f"{c['warm_iterations']} (saved {c['saved']}, {100 * c['saved_fraction']:.0f} %); converged cold "
              f"{c['cold_converged']}, warm {c['warm_converged']}; solve time cold {c['cold_solve_time']:.1f} s, "
              f"warm {c['warm_solve_time']:.1f} s")
        print("\n| distance | iterations cold | iterations warm | converged cold / warm | objective cold | objective warm |")
        print("|---|---|---|---|---|---|")
        for d, ic, iw, sc, sw, oc, ow in c["per point"]:
            print(f"| {d:g} | {ic} | {iw} | {sc} / {sw} | {oc:.4g} | {ow:.4g} |")


if __name__ == "__main__":
    main()
