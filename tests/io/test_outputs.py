"""Claiming an output: never an input, a suffix the command writes, a writable place, one writer."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from legdet.errors import DataFileError
from legdet.io.outputs import check_output, claim_output, lock_path


def test_the_input_itself_is_refused(tmp_path: Path) -> None:
    source = tmp_path / "run.bag"
    source.write_bytes(b"bag")
    with pytest.raises(DataFileError, match=r"run\.bag: the output is the input"):
        check_output(source, [source])
    with pytest.raises(DataFileError, match="the output is the input"):
        check_output(tmp_path / "sub" / ".." / "run.bag", [source])
    assert source.read_bytes() == b"bag"


def test_links_do_not_hide_the_input(tmp_path: Path) -> None:
    source = tmp_path / "scans.csv"
    source.write_text("x")
    (tmp_path / "link.csv").symlink_to(source)
    os.link(source, tmp_path / "hard.csv")
    for alias in ("link.csv", "hard.csv"):
        with pytest.raises(DataFileError, match="the output is the input"):
            check_output(tmp_path / alias, [source])


def test_an_output_inside_or_around_an_input_is_refused(tmp_path: Path) -> None:
    bag = tmp_path / "ros2_bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("x")
    with pytest.raises(DataFileError, match="inside the input"):
        check_output(bag / "new" / "x.jsonl", [bag])
    with pytest.raises(DataFileError, match="holds the input"):
        check_output(tmp_path, [bag / "metadata.yaml"], kind="folder")


def test_suffix_and_place_are_checked(tmp_path: Path) -> None:
    with pytest.raises(
        DataFileError, match=r"x\.bag: cannot write suffix '\.bag'; expected \.parquet"
    ):
        check_output(tmp_path / "x.bag", suffixes=(".parquet",))
    a_file = tmp_path / "some_file"
    a_file.write_text("x")
    with pytest.raises(DataFileError, match="is a file; expected a folder"):
        check_output(a_file, kind="folder")
    with pytest.raises(DataFileError, match="some_file is a file, not a folder"):
        check_output(a_file / "out.jsonl")
    with pytest.raises(DataFileError, match="is a folder; expected a file"):
        check_output(tmp_path)


def test_an_unwritable_folder_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "access", lambda *_args: False)  # root writes anywhere: pretend
    with pytest.raises(DataFileError, match=f"folder {tmp_path} is not writable"):
        check_output(tmp_path / "new" / "out.jsonl")


def test_claim_locks_and_leaves_nothing_behind(tmp_path: Path) -> None:
    out = tmp_path / "deep" / "er" / "out.jsonl"
    with claim_output(out):
        assert lock_path(out).is_file()
        with (
            pytest.raises(DataFileError, match=r"another legdet run is writing it"),
            claim_output(out),
        ):
            pass
    assert not (tmp_path / "deep").exists()  # folders made for the lock and left empty are gone


def test_a_lock_held_by_another_process_refuses(tmp_path: Path) -> None:
    out = tmp_path / "people.jsonl"
    holder = textwrap.dedent(
        f"""
        import fcntl, os, sys, time
        fd = os.open({str(lock_path(out))!r}, os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX)
        print("held", flush=True)
        sys.stdin.read()
        """
    )
    with subprocess.Popen(
        [sys.executable, "-c", holder], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    ) as proc:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(DataFileError, match=f"{out}: another legdet run"), claim_output(out):
            pass
        assert proc.stdin is not None
        proc.stdin.close()
        proc.wait()
    with claim_output(out):  # released when the holder exits
        fd = os.open(lock_path(out), os.O_RDWR)
        with pytest.raises(BlockingIOError):
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.close(fd)
    assert not out.exists()
