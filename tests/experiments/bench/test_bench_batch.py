"""``legdet bench batch`` on a loopback cluster: both ways run every recording, same results."""

from __future__ import annotations

import logging

import pytest

from legdet.cli.jobs import DetectJob, ExtractJob
from legdet.config import Config
from legdet.experiments.bench.batch import bench_batch

pytest.importorskip("distributed", reason="the cluster extra (dask distributed) is not installed")
from distributed import LocalCluster


def test_both_ways_give_the_same_results_and_the_ratio_of_their_times() -> None:
    with LocalCluster(  # type: ignore[no-untyped-call]
        n_workers=2,
        threads_per_worker=1,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        address = str(cluster.scheduler_address)
        extract = bench_batch(
            "extract", ExtractJob(None, Config()), n_recordings=3, n_scans=8, scheduler=address
        )
        detect = bench_batch(
            "detect",
            DetectJob(),
            n_recordings=2,
            n_scans=5,
            rounds=2,
            scheduler=address,
        )
    assert extract.same_results
    assert extract.failed == 0
    assert extract.recordings == 3
    assert len(extract.one_process_s) == len(extract.cluster_s) == len(extract.cluster_idle_s) == 1
    assert extract.speedup == extract.one_process_s[0] / extract.cluster_s[0]
    assert detect.same_results
    assert len(detect.cluster_s) == 2
    assert detect.as_dict()["command"] == "detect"
