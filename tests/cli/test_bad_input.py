"""Bad input as a new user gives it, through ``legdet``'s entry point: one line on stderr, exit 1.

Each case asserts the one line (naming the file, field or option and the value), that the inputs
are untouched and that nothing is left behind (issue 14).
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.cli.main import app, main
from legdet.features.table import FeatureTable
from legdet.io import write_scans
from legdet.io.bags import read_scans
from legdet.io.tables import read_feature_table, write_feature_table
from legdet.sensors.laser import Scan, sensor

runner = CliRunner()


def _scans(n: int = 4) -> list[Scan]:
    spec = sensor("sick_lms200")
    scans = []
    for k in range(n):
        ranges = np.full(spec.n_beams, 5.0, np.float32)
        ranges[100:112] = 2.0
        ranges[200 + k : 206 + k] = 3.0
        scans.append(spec.make_scan(ranges, stamp=float(k)))
    return scans


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _run(
    argv: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> tuple[int, str, str]:
    """Run ``legdet ARGV`` through its entry point; return (exit status, stdout, stderr)."""
    monkeypatch.setattr(sys, "argv", ["legdet", *argv])
    code = 0
    try:
        main()
    except SystemExit as done:
        code = int(done.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def _one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert "Traceback" not in err
    return lines[0].removeprefix("error: ")


@pytest.fixture
def bag(tmp_path: Path) -> Path:
    path = tmp_path / "run.bag"
    write_scans(path, _scans(), topic="/scan")
    return path


def _jsonl_without_tracks(folder: Path) -> Path:
    path = folder / "people.jsonl"
    records = [{"scan_index": k, "stamp": float(k), "people": []} for k in range(3)]
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    return path


def _truth_csv(folder: Path) -> Path:
    path = folder / "truth.csv"
    path.write_text("scan_index,stamp,person_id,x,y\n0,0.0,1,2.0,0.5\n")
    return path


def _one_class_table(folder: Path) -> Path:
    n = 20
    table = FeatureTable(
        feature_set="test",
        columns=("a",),
        values=np.linspace(0, 1, n)[:, None],
        source=np.full(n, "bag"),
        recording=np.full(n, "neg.bag"),
        scan_index=np.arange(n, dtype=np.int64),
        segment_index=np.zeros(n, np.int64),
        stamp=np.arange(n, dtype=np.float64),
        x=np.ones(n),
        y=np.zeros(n),
        range=np.ones(n),
        label=np.zeros(n, np.int8),
    )
    path = folder / "negatives.parquet"
    write_feature_table(table, path)
    return path


Argv = Callable[[Path], list[str]]

CASES: dict[str, tuple[Argv, str]] = {
    "gt-min-points": (
        lambda d: (
            [
                "evaluate-people",
                str(_jsonl_without_tracks(d)),
                str(d / "run.bag"),
                "--gt-min-points",
                "-1",
            ]
        ),
        "--gt-min-points -1: expected 0 or more laser points",
    ),
    "frame-drop": (
        lambda d: (
            [
                "simulate",
                "--scenario",
                "single",
                "--scans",
                "2",
                "--camera",
                "--frame-drop",
                "2",
                "--out",
                str(d / "sim"),
            ]
        ),
        "frame_drop 2.0: expected a share of images left out in [0, 1)",
    ),
    "kind track": (
        lambda d: (
            [
                "evaluate-people",
                str(_jsonl_without_tracks(d)),
                str(_truth_csv(d)),
                "--kind",
                "track",
            ]
        ),
        "people.jsonl: no tracks in it (legdet detect writes none, legdet track does)",
    ),
    "feature set in config": (
        lambda d: (
            [
                "extract",
                str(d / "run.bag"),
                "--config",
                str(d / "c.toml"),
                "--out",
                str(d / "f.parquet"),
            ]
        ),
        "c.toml: [features] feature_set: no feature set 'nope'; feature sets:",
    ),
    "one-class table": (
        lambda d: ["train", str(_one_class_table(d)), "--out", str(d / "trained")],
        "negatives.parquet: balance: no rows of class legs (label 1)",
    ),
    "extract without scans": (
        lambda d: (
            ["extract", str(d / "empty.bag"), "--topic", "/scan", "--out", str(d / "f.parquet")]
        ),
        "empty.bag: no scans on topic /scan; nothing written",
    ),
    "broken ROS 2 metadata": (
        lambda d: ["info", str(d / "ros2")],
        "ros2: cannot read bag (not a bag, truncated or corrupt): Could not load YAML",
    ),
}


@pytest.mark.parametrize("case", CASES)
def test_bad_input_is_one_line_on_stderr_and_nothing_is_written(
    case: str,
    bag: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    (tmp_path / "c.toml").write_text('[features]\nfeature_set = "nope"\n')
    write_scans(tmp_path / "empty.bag", [], topic="/scan")
    write_scans(tmp_path / "ros2", _scans(2), topic="/scan")
    (tmp_path / "ros2" / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  a: [\n b: :\n"
    )
    argv_of, expected = CASES[case]
    argv = argv_of(tmp_path)
    before = _listing(tmp_path)
    code, out, err = _run(argv, monkeypatch, capsys)
    assert code == 1, (out, err)
    assert expected in _one_error_line(err)
    assert out.strip() == ""  # nothing on stdout
    assert _listing(tmp_path) == before  # inputs untouched, nothing left behind


def test_pickled_npz_does_not_pass_on_numpys_hint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.npz"
    with path.open("wb") as stream:
        np.savez(stream, ranges=np.array([None, 1], dtype=object))
    code, _, err = _run(["info", str(path)], monkeypatch, capsys)
    assert code == 1
    line = _one_error_line(err)
    assert line.startswith(f"{path}: not a readable NPZ file: not an archive of plain arrays")
    assert "allow_pickle" not in line


# --- file names that are not UTF-8 -----------------------------------------------------------

NOT_UTF8 = os.fsdecode(b"caf\xe9")  # Latin-1 bytes: surrogate escapes in Python


@pytest.mark.parametrize("name", ["run.bag", "run.mcap", "run"])
def test_a_bag_with_a_name_that_is_not_utf8_is_read(name: str, tmp_path: Path) -> None:
    folder = tmp_path / NOT_UTF8
    fmt = {"run.bag": "ros1", "run.mcap": "mcap", "run": "db3"}[name]
    write_scans(folder / f"{NOT_UTF8}-{name}", _scans(), topic="/scan", fmt=fmt)  # type: ignore[arg-type]
    result = runner.invoke(app, ["info", str(folder / f"{NOT_UTF8}-{name}")])
    assert result.exit_code == 0, result.output
    assert "4 scans, 361 beams" in result.output


@pytest.mark.parametrize("suffix", [".parquet", ".jsonl", ".bag", ".mcap", ""])
def test_an_output_named_in_bytes_that_are_not_utf8_gets_that_name(
    suffix: str, bag: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = tmp_path / NOT_UTF8
    out = folder / f"{NOT_UTF8}{suffix}"
    command = "extract" if suffix == ".parquet" else "detect"
    stdout = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")  # strict, as in a UTF-8 locale
    monkeypatch.setattr(sys, "stdout", stdout)
    monkeypatch.setattr(sys, "argv", ["legdet", command, str(bag), "--out", str(out)])
    with pytest.raises(SystemExit) as done:
        main()
    assert done.value.code == 0
    stdout.flush()
    assert os.fsencode(out) in stdout.buffer.getvalue()  # as its bytes
    names = [os.fsencode(p.name) for p in folder.iterdir()]
    assert names == [b"caf\xe9" + suffix.encode()]  # the bytes given, no escapes
    if suffix == ".parquet":
        assert read_feature_table(out).n_rows > 0
    elif suffix in (".bag", ".mcap", ""):
        assert len(list(read_scans(out))) == 4


def test_an_error_shows_a_name_that_is_not_utf8_as_its_bytes(bag: Path, tmp_path: Path) -> None:
    other = tmp_path / f"{NOT_UTF8}.bag"
    other.write_bytes(bag.read_bytes())
    done = subprocess.run(
        [sys.executable, "-m", "legdet", "info", os.fsencode(other), "--topic", "/x"],
        capture_output=True,
        check=False,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src")},
    )
    assert done.returncode == 1
    assert done.stderr.startswith(b"error: " + os.fsencode(other) + b": no topic '/x'")
    assert done.stderr.count(b"\n") == 1


# --- stale temporaries -----------------------------------------------------------------------


def _dead_pid() -> int:
    child = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], check=True, capture_output=True
    )
    return int(child.stdout)


def test_temporaries_of_dead_processes_are_removed_on_the_next_run(
    bag: Path, tmp_path: Path
) -> None:
    out = tmp_path / "f.parquet"
    dead = _dead_pid()
    stale_file = tmp_path / f".f.parquet.tmp-{dead}-0badf00d"
    stale_file.write_bytes(b"half a table")
    stale_folder = tmp_path / f".f.parquet.old-{dead}-0badf00d"
    stale_folder.mkdir()
    (stale_folder / "x").write_text("x")
    live = tmp_path / f".f.parquet.tmp-{os.getppid()}-0badf00d"  # our parent runs
    live.write_bytes(b"being written")
    other = tmp_path / f".g.parquet.tmp-{dead}-0badf00d"  # another output's
    other.write_bytes(b"not ours")
    result = runner.invoke(app, ["extract", str(bag), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert not stale_file.exists()
    assert not stale_folder.exists()
    assert live.read_bytes() == b"being written"
    assert other.read_bytes() == b"not ours"


# --- the overwrite policy is stated ----------------------------------------------------------


@pytest.mark.parametrize(
    "command",
    [
        ["extract"],
        ["label"],
        ["detect"],
        ["track"],
        ["simulate"],
        ["train"],
        ["reproduce"],
        ["autolabel"],
        ["plot", "scan"],
        ["calibrate", "intrinsics"],
    ],
)
def test_every_writing_command_states_the_overwrite_policy(command: list[str]) -> None:
    result = runner.invoke(app, [*command, "--help"], terminal_width=400)
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.replace("│", " ").split())
    assert "replaced" in text
    assert "never an input" in text
