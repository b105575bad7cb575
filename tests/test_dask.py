"""Dask execution: same rows as a local run, and a worker killed mid-survey is survived."""

from __future__ import annotations

import os
import signal
import threading
import time

import pandas as pd
import pytest

from delaymap.errors import DelaymapInputError
from delaymap.spec import spec_from_dict
from delaymap.store import load_survey
from delaymap.survey import run_survey

distributed = pytest.importorskip("distributed")


def _spec():
    # 24 delays x 2 alpha x 2 m = 96 members in 16 chunks of 6
    return spec_from_dict({
        "grid": {"tau": {"start": 0.0, "stop": 2.3, "num": 24}, "alpha": [0.1, 0.4],
                 "m": [1.0, 2.0], "inertia": [0.8, 0.5, 0.4]},
        "integration": {"T": 200.0, "h": 0.02, "n_windows": 20},
        "run": {"chunk_size": 6},
    })


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    run_survey(_spec(), out, progress=False, report=False)
    return load_survey(out)


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None,
                                  env={"DELAYMAP_THREADS": "1"}) as c:
        yield c


def test_local_cluster_gives_the_local_rows(tmp_path, reference):
    out = run_survey(_spec(), tmp_path, executor="dask", workers=2, progress=False,
                     report=False)
    pd.testing.assert_frame_equal(load_survey(out), reference)


def test_killed_worker_is_survived(tmp_path, reference, cluster):
    with distributed.Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
    assert len(pids) == 2
    killed = []

    def kill_one_worker_mid_survey() -> None:
        t0 = time.monotonic()
        while not list((tmp_path / "members").glob("chunk-*.parquet")):
            if time.monotonic() - t0 > 120:
                return
            time.sleep(0.005)
        os.kill(pids[0], signal.SIGKILL)
        killed.append(len(list((tmp_path / "members").glob("chunk-*.parquet"))))

    killer = threading.Thread(target=kill_one_worker_mid_survey)
    killer.start()
    run_survey(_spec(), tmp_path, executor="dask", scheduler=cluster.scheduler_address,
               progress=False, report=False)
    killer.join()
    assert killed and killed[0] < 16  # the kill landed before the survey ended
    pd.testing.assert_frame_equal(load_survey(tmp_path), reference)
    with distributed.Client(cluster) as client:
        compiles = client.run(_kernel_compiles)
    # every worker process compiled the kernel at most once, however many chunks it ran
    assert all(misses <= 1 for misses, _ in compiles.values())
    assert sum(hits for _, hits in compiles.values()) >= 1


def _kernel_compiles() -> tuple[int, int]:
    from delaymap.kernels.lanes import get_lane_kernel

    info = get_lane_kernel.cache_info()
    return info.misses, info.hits


def test_dask_argument_checks(tmp_path):
    with pytest.raises(DelaymapInputError, match="workers = 0"):
        run_survey(_spec(), tmp_path, executor="dask", workers=0)
    with pytest.raises(DelaymapInputError, match="workers = 2: must be left out"):
        run_survey(_spec(), tmp_path, executor="dask", workers=2, scheduler="tcp://x:1")
    with pytest.raises(DelaymapInputError, match="executor = 'local'"):
        run_survey(_spec(), tmp_path, scheduler="tcp://x:1")
    with pytest.raises(DelaymapInputError, match="executor = 'ray'"):
        run_survey(_spec(), tmp_path, executor="ray")
