"""absgen.sweep on a Dask LocalCluster (worker processes, loopback only): the same table as a plain
loop over Solver.solve, and a worker killed while it solves does not lose its task."""

from __future__ import annotations

import os
from functools import partial
from pathlib import Path

import pytest
import sweep_tasks
from test_sweep import GRID, SEEDS, assert_same_as, serial_loop

import absgen

distributed = pytest.importorskip("distributed")

pytestmark = [pytest.mark.compile, pytest.mark.solve]


@pytest.fixture(scope="module")
def folder(built) -> Path:
    return built(2, "relative").path


@pytest.fixture(scope="module")
def client():
    import cloudpickle

    cloudpickle.register_pickle_by_value(sweep_tasks)  # workers need not import tests/
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as cluster, distributed.Client(cluster) as c:
        yield c


def test_a_local_cluster_gives_the_table_of_a_plain_loop(folder: Path, client, tmp_path: Path) -> None:
    table = absgen.sweep(folder, GRID, SEEDS, out=tmp_path / "d", client=client)
    assert_same_as(table, serial_loop(folder, GRID["q_final[0]"], SEEDS))
    workers = {r["worker"].split(":")[1] for r in table.rows}
    assert len(workers) == 2  # both worker processes solved, none of them this process
    assert str(os.getpid()) not in workers


@pytest.mark.slow
def test_a_worker_killed_mid_task_does_not_lose_the_task(folder: Path, client, tmp_path: Path) -> None:
    markers = tmp_path / "markers"
    markers.mkdir()
    killer = sweep_tasks.WorkerKiller(markers)
    killer.start()
    try:
        table = absgen.sweep(folder, GRID, SEEDS, out=tmp_path / "k", client=client,
                             task_function=partial(sweep_tasks.slow_task, str(markers), 0.5))
    finally:
        killer.join()
    assert killer.killed, "no task started"
    assert [r["task"] for r in table.rows] == list(range(6))  # every task once, none lost
    assert_same_as(table, serial_loop(folder, GRID["q_final[0]"], SEEDS))
    assert killer.victim_ran_again()  # the killed task started again, in another process
    assert str(killer.killed[0]) not in {r["worker"].split(":")[1] for r in table.rows}
