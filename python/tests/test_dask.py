"""undulate.dask.sweep on a local two-process cluster equals `undulate sweep`, also when a worker
is killed mid-sweep."""

from __future__ import annotations

import os
import signal
import threading
import time

import pandas as pd
import pytest

distributed = pytest.importorskip("distributed")

import undulate  # noqa: E402
import undulate.dask  # noqa: E402


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        processes=True, n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_dask_sweep_equals_cli(client, small_spec, cli_small_parquet):
    want = pd.read_parquet(cli_small_parquet)
    for partitions in (None, 1, 4, 6):
        got = undulate.dask.sweep(small_spec, client=client, partitions=partitions)
        assert got.equals(want), partitions
    lazy = undulate.dask.sweep(small_spec, client=client, partitions=3, lazy=True)
    rows = lazy.compute().sort_values("run").reset_index(drop=True)
    assert rows[want.columns].equals(want)


def test_dask_sweep_refuses_a_bad_spec(client):
    with pytest.raises(undulate.SweepError, match="unknown key"):
        undulate.dask.sweep("bacth = 3\n", client=client)


def test_a_killed_worker_costs_only_its_task(client, dask_spec, cli_dask_parquet):
    want = pd.read_parquet(cli_dask_parquet)
    result = {}

    def run():
        result["df"] = undulate.dask.sweep(dask_spec, client=client, partitions=16)

    t = threading.Thread(target=run)
    t.start()
    # Wait until the sweep is under way (some task finished), then kill one worker process.
    deadline = time.time() + 120
    while time.time() < deadline:
        done = sum(
            1 for s in client.run_on_scheduler(
                lambda dask_scheduler: [ts.state for ts in dask_scheduler.tasks.values()]
            )
            if s == "memory"
        )
        if done >= 1:
            break
        time.sleep(0.05)
    assert t.is_alive(), "the sweep finished before a worker could be killed"
    pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    os.kill(victim, signal.SIGKILL)
    t.join(timeout=300)
    assert not t.is_alive()
    assert result["df"].equals(want)
