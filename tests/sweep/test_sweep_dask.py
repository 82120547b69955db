"""hystcomp.sweep on a dask.distributed LocalCluster of 2 worker processes (one
thread each), shared by the module: the same table as the local engine, cases
lost with a worker recomputed once and never twice, a case that kills every
worker an error row, interrupted sweeps that resume."""

from __future__ import annotations

import os
import signal
import threading
import time

import dask
import pandas as pd
import pytest
from dask import distributed

from hystcomp import ParameterError, sweep
from test_sweep import VARYING, interrupted_then_resumed
from test_sweep_tasks import die_always, die_once, gated, square, thread_environ


@pytest.fixture(scope="module")
def client():
    # one retry: a case whose worker dies runs again once, dying twice is KilledWorker;
    # one task per worker thread at a time, so no other case is on a worker when it dies
    config = {
        "distributed.scheduler.allowed-failures": 1,
        "distributed.scheduler.worker-saturation": 1.0,
    }
    with dask.config.set(config):
        cluster = distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=50,  # the killed workers' tracebacks are expected
        )
        c = distributed.Client(cluster)
        try:
            yield c
        finally:
            c.close()
            cluster.close()


def test_same_table_as_the_local_engine_bit_for_bit(client):
    cases = sweep.grid(x=[1, 2, 13, 4], label=["p", "q"]) + sweep.sample(3, 9, x=sweep.choice(5, 6))
    local = sweep.run(square, cases, progress=False, workers=2)
    dist = sweep.run(square, cases, client=client, progress=False)
    pd.testing.assert_frame_equal(local.drop(columns=VARYING), dist.drop(columns=VARYING))
    assert (dist["status"] == "error").sum() == 2  # x = 13 raised; the others finished
    assert set(dist.loc[dist["status"] == "error", "error"]) == {"ValueError: thirteen is refused"}
    workers = set(client.run(lambda: __import__("os").getpid()).values())
    assert {int(w.rsplit("/", 1)[1]) for w in dist["worker"]} <= workers


def test_builtin_task_gives_the_floats_of_a_call_here(client):
    cases = sweep.grid(frequency_hz=25.0, resonance_scale=[0.8, 1.2]) * sweep.sample(
        1, 4, pi_error=sweep.uniform(0.0, 0.2)
    )
    dist = sweep.run("repetitive", cases, client=client, progress=False).set_index("case")
    assert (dist["status"] == "ok").all()
    for cid, params, seed in cases.resolved(0, "repetitive"):
        here = sweep.repetitive(**params, seed=seed)
        row = dist.loc[cid]
        assert {k: row[k] for k in here} == here  # bit for bit


def test_dask_workers_run_with_one_thread(client):
    df = sweep.run(thread_environ, sweep.grid(k=[1]), client=client, progress=False)
    assert df.loc[0, "openblas"] == "1" and df.loc[0, "hystcomp"] == "1"


def test_worker_killed_mid_sweep_loses_and_duplicates_nothing(client, tmp_path):
    mark = tmp_path / "mark"
    cases = sweep.grid(x=list(range(8)), mark=str(mark))
    df = sweep.run(die_once, cases, client=client, progress=False)
    assert mark.exists()  # a worker process was ended mid-sweep
    assert len(df) == 8 and df["case"].is_unique
    assert set(df["case"]) == {cid for cid, _, _ in cases.resolved(0, die_once)}
    assert (df["status"] == "ok").all() and sorted(df["y"]) == [x + 0.5 for x in range(8)]


def test_case_that_always_kills_its_worker_is_an_error_row(client):
    df = sweep.run(die_always, sweep.grid(x=list(range(5))), client=client, progress=False)
    assert len(df) == 5 and df["case"].is_unique
    bad = df[df["status"] == "error"]
    assert list(bad["x"]) == [2] and bad["error"].iloc[0].startswith("KilledWorker")
    assert sorted(df.loc[df["status"] == "ok", "y"]) == [x + 0.25 for x in (0, 1, 3, 4)]


def test_interrupted_sweep_resumes_to_the_uninterrupted_table(client, tmp_path):
    interrupted_then_resumed(tmp_path, client=client)


def test_scheduler_address_string_connects(client):
    df = sweep.run(square, sweep.grid(x=[2]), client=client.scheduler.address, progress=False)
    assert df.loc[0, "y"] == 4


def test_workers_with_a_client_is_refused(client):
    with pytest.raises(ParameterError, match="^workers:"):
        sweep.run(square, sweep.grid(x=[2]), client=client, workers=2, progress=False)


def test_worker_process_killed_from_the_test_loses_no_case(client, tmp_path):
    gate = tmp_path / "gate"
    cases = sweep.grid(x=list(range(6)), gate=str(gate))  # x >= 2 waits for the gate
    path = tmp_path / "k.parquet"
    victim = next(iter(client.run(os.getpid).values()))

    def kill_then_open():
        t0 = time.monotonic()
        while time.monotonic() - t0 < 30:
            try:
                if len(pd.read_parquet(path)) >= 2:
                    break
            except (OSError, ValueError):
                pass
            time.sleep(0.02)
        os.kill(victim, signal.SIGKILL)  # mid-sweep: its worker holds a waiting case
        time.sleep(0.3)
        gate.touch()

    th = threading.Thread(target=kill_then_open, daemon=True)
    th.start()
    df = sweep.run(gated, cases, client=client, results=path, progress=False, batch_s=0.0)
    th.join()
    assert victim not in client.run(os.getpid).values()  # it was ended (and replaced)
    assert len(df) == 6 and df["case"].is_unique and (df["status"] == "ok").all()
    assert list(df.sort_values("x")["y"]) == [x**0.5 for x in range(6)]
