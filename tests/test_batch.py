"""The Dask layer: one task per recording, outcomes in order, a failure kept to its recording."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from legdet import batch
from legdet.batch import Outcome, output_name, output_paths, run_batch, run_job
from legdet.cli.jobs import ExtractJob
from legdet.config import Config
from legdet.errors import ConfigError, DataFileError
from legdet.io import write_scan_file
from legdet.io.tables import read_feature_table
from legdet.sensors.laser import sensor

pytest.importorskip("distributed", reason="the cluster extra (dask distributed) is not installed")
from distributed import LocalCluster


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """A LocalCluster of two worker threads on loopback (TCP): its scheduler's address."""
    with LocalCluster(  # type: ignore[no-untyped-call]
        n_workers=2,
        threads_per_worker=1,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        yield str(cluster.scheduler_address)


@dataclass(frozen=True)
class WriteJob:
    """Writes the source's name into the output; refuses names with 'bad', breaks on 'bug'."""

    def __call__(self, source: Path, out: Path) -> str:
        if "bad" in source.name:
            msg = f"{source}: not a recording"
            raise DataFileError(msg)
        if "bug" in source.name:
            return str(1 / 0)
        out.write_text(source.name, encoding="utf-8")
        return f"wrote {source.name}"


def _scan_file(path: Path, n: int = 3) -> Path:
    spec = sensor("sick_lms200")
    scans = []
    for k in range(n):
        ranges = np.full(spec.n_beams, 5.0, np.float32)
        ranges[100:112] = 2.0
        scans.append(spec.make_scan(ranges, stamp=float(k)))
    write_scan_file(path, scans)
    return path


def test_an_output_is_named_after_its_recording(tmp_path: Path) -> None:
    folder = tmp_path / "ros2_run"
    folder.mkdir()
    assert output_name(Path("a/run1.bag")) == "run1"
    assert output_name(Path("a/scans.NPZ")) == "scans"
    assert output_name(folder) == "ros2_run"
    assert output_paths([Path("a/x.bag"), folder], tmp_path / "o", ".parquet") == [
        tmp_path / "o" / "x.parquet",
        tmp_path / "o" / "ros2_run.parquet",
    ]


def test_two_recordings_of_one_name_are_refused_naming_both(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=r"both a/run\.bag and b/run\.mcap would be written"):
        output_paths([Path("a/run.bag"), Path("b/run.mcap")], tmp_path, ".jsonl")


def test_every_recording_runs_and_a_failure_stays_its_own(scheduler: str, tmp_path: Path) -> None:
    names = ["one.bag", "bad.bag", "two.bag", "bug.bag", "three.bag"]
    pairs = [(tmp_path / n, tmp_path / "out" / f"{n}.txt") for n in names]
    (tmp_path / "out").mkdir()
    seen: list[Outcome] = []
    outcomes = run_batch(WriteJob(), pairs, scheduler=scheduler, on_done=seen.append)
    assert [o.source.name for o in outcomes] == names  # input order, whatever finished first
    assert sorted(o.source.name for o in seen) == sorted(names)
    assert [o.ok for o in outcomes] == [True, False, True, False, True]
    assert outcomes[0].summary == "wrote one.bag"
    assert outcomes[1].error == f"{tmp_path / 'bad.bag'}: not a recording"
    assert outcomes[1].traceback is None  # a legdet error is one line
    assert outcomes[3].error == "ZeroDivisionError: division by zero"
    assert "1 / 0" in str(outcomes[3].traceback)  # a bug keeps its traceback
    assert all(o.worker.startswith("tcp://127.0.0.1:") for o in outcomes)
    assert all(o.pid == os.getpid() for o in outcomes)  # worker threads of this process
    written = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert written == ["one.bag.txt", "three.bag.txt", "two.bag.txt"]


def test_a_job_runs_here_without_dask_the_same_way(tmp_path: Path) -> None:
    good = run_job(WriteJob(), tmp_path / "one.bag", tmp_path / "one.txt")
    bad = run_job(WriteJob(), tmp_path / "bad.bag", tmp_path / "bad.txt")
    assert (good.source, good.out, good.summary) == (
        tmp_path / "one.bag",
        tmp_path / "one.txt",
        "wrote one.bag",
    )
    assert (good.ok, good.error, good.worker, good.pid) == (True, None, "", os.getpid())
    assert good.seconds > 0
    assert not bad.ok
    assert bad.error == f"{tmp_path / 'bad.bag'}: not a recording"


def test_an_unreachable_scheduler_is_one_clear_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(batch, "CONNECT_TIMEOUT_S", 0.5)
    with pytest.raises(ConfigError, match=r"--scheduler tcp://127\.0\.0\.1:9: cannot connect"):
        run_batch(WriteJob(), [(tmp_path / "a", tmp_path / "b")], scheduler="tcp://127.0.0.1:9")


def test_zero_workers_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="--workers 0"):
        run_batch(WriteJob(), [(tmp_path / "a", tmp_path / "b")], workers=0)


def test_extract_jobs_write_one_table_per_recording(scheduler: str, tmp_path: Path) -> None:
    sources = [_scan_file(tmp_path / f"rec{k}.csv", n=2 + k) for k in range(2)]
    outs = output_paths(sources, tmp_path / "features", ".parquet")
    pairs = list(zip(sources, outs, strict=True))
    outcomes = run_batch(ExtractJob(None, Config()), pairs, scheduler=scheduler)
    assert all(o.ok for o in outcomes), [o.error for o in outcomes]
    assert [read_feature_table(p).n_rows for p in outs] == [2 * 3, 3 * 3]  # 3 segments a scan
    assert [o.summary for o in outcomes] == [
        "6 segments x 9 features (paper)",
        "9 segments x 9 features (paper)",
    ]


def test_the_default_local_cluster_runs_jobs_in_worker_processes(tmp_path: Path) -> None:
    # os.path.join is a job of the right shape that any process imports at once
    pairs = [(tmp_path / "a.bag", tmp_path / "a.txt"), (tmp_path / "b.bag", tmp_path / "b.txt")]
    outcomes = run_batch(os.path.join, pairs, workers=1)
    assert [o.summary for o in outcomes] == [str(tmp_path / "a.txt"), str(tmp_path / "b.txt")]
    # a LocalCluster of processes on loopback: the jobs ran outside this test's process
    assert {o.worker.rpartition(":")[0] for o in outcomes} == {"tcp://127.0.0.1"}
    assert all(o.pid not in (0, os.getpid()) for o in outcomes)
