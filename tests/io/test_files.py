from __future__ import annotations

import csv
import math
import re
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from legdet.errors import DataFileError, LegdetError, ScanError
from legdet.io import open_scans
from legdet.io.files import CSV_META_COLUMNS, read_scan_file, write_scan_file
from legdet.sensors.laser import Scan

N_BEAMS = 16


def make_scans(n_scans: int = 3, *, intensities: bool = False) -> list[Scan]:
    rng = np.random.default_rng(3)
    scans = []
    for k in range(n_scans):
        ranges = rng.uniform(0.1, 9.0, N_BEAMS).astype(np.float32)
        ranges[[1, 7]] = np.nan
        ranges[4] = np.inf
        ranges[k] = -np.inf
        scans.append(
            Scan(
                ranges=ranges,
                angle_min=-2.356194490192345,
                angle_increment=0.006135923151542565,
                range_min=0.02,
                range_max=30.0,
                stamp=1_600_000_000.123456 + k / 3,
                time_increment=1.7361111e-05,
                frame_id="laser, front",  # a comma needs CSV quoting
                intensities=rng.uniform(0, 1, N_BEAMS).astype(np.float32)
                if intensities
                else np.zeros(0, np.float32),
            )
        )
    return scans


def assert_same_scans(got: Sequence[Scan], want: Sequence[Scan]) -> None:
    assert len(got) == len(want)
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a.ranges, b.ranges)
        np.testing.assert_array_equal(a.intensities, b.intensities)
        for name in ("angle_min", "angle_increment", "range_min", "range_max", "stamp"):
            assert getattr(a, name) == getattr(b, name), name
        assert a.time_increment == b.time_increment
        assert a.frame_id == b.frame_id


def header(n_beams: int = 3) -> str:
    return ",".join([*CSV_META_COLUMNS, *(f"r{k}" for k in range(n_beams))])


META_ROW = "1.5,-0.1,0.1,0.0,10.0,0.0,laser"


# --- round trips -----------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
@pytest.mark.parametrize("intensities", [False, True])
def test_round_trip(tmp_path: Path, suffix: str, intensities: bool) -> None:
    scans = make_scans(intensities=intensities)
    path = tmp_path / f"scans{suffix}"
    write_scan_file(path, scans)
    assert_same_scans(list(read_scan_file(path)), scans)
    assert_same_scans(list(open_scans(path)), scans)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_csv_layout_on_disk(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    write_scan_file(path, make_scans(2))
    with path.open(newline="") as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == [*CSV_META_COLUMNS, *(f"r{k}" for k in range(N_BEAMS))]
    assert len(rows) == 3
    assert rows[1][6] == "laser, front"
    assert rows[1][7 + 1] == "nan"
    assert rows[1][7 + 4] == "inf"
    assert rows[1][7 + 0] == "-inf"


def test_npz_layout_on_disk(tmp_path: Path) -> None:
    path = tmp_path / "s.npz"
    write_scan_file(path, make_scans(2, intensities=True))
    with np.load(path, allow_pickle=False) as archive:
        assert archive["ranges"].shape == (2, N_BEAMS)
        assert archive["ranges"].dtype == np.float32
        assert archive["stamp"].dtype == np.float64
        assert archive["stamp"].shape == (2,)
        assert archive["angle_min"].shape == ()
        assert archive["frame_id"].item() == "laser, front"
        assert archive["intensities"].shape == (2, N_BEAMS)


def test_csv_empty_cells_are_no_return(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text(f"{header()}\n{META_ROW},1.0,,NaN\n\n{META_ROW},Inf, 2.5 ,-inf\n")
    first, second = read_scan_file(path)
    np.testing.assert_array_equal(first.ranges, [1.0, np.nan, np.nan])
    np.testing.assert_array_equal(second.ranges, [np.inf, 2.5, -np.inf])
    assert first.stamp == 1.5
    assert first.angle_max == pytest.approx(0.1)
    assert list(first.is_return) == [True, False, False]


finite_or_not = st.floats(width=32, allow_nan=True, allow_infinity=True)


@settings(max_examples=25, deadline=None)
@given(ranges=arrays(np.float32, st.integers(1, 40), elements=finite_or_not))
def test_any_float32_ranges_round_trip(ranges: np.ndarray[Any, np.dtype[np.float32]]) -> None:
    scan = Scan(ranges=ranges, angle_min=0.0, angle_increment=0.01, range_min=0.0, range_max=5.0)
    with tempfile.TemporaryDirectory() as directory:
        for suffix in (".csv", ".npz"):
            path = Path(directory) / f"s{suffix}"
            write_scan_file(path, [scan])
            (back,) = read_scan_file(path)
            np.testing.assert_array_equal(back.ranges, scan.ranges)


# --- write errors ----------------------------------------------------------------------------


def test_unknown_suffix(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=r"s\.txt: unknown scan file suffix '\.txt'"):
        write_scan_file(tmp_path / "s.txt", make_scans(1))
    with pytest.raises(DataFileError, match=r"expected one of \.csv, \.npz"):
        list(read_scan_file(tmp_path / "s.txt"))


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_no_scans_to_write(tmp_path: Path, suffix: str) -> None:
    with pytest.raises(DataFileError, match="no scans to write"):
        write_scan_file(tmp_path / f"s{suffix}", [])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_beam_counts_must_agree(tmp_path: Path, suffix: str) -> None:
    other = Scan(ranges=np.ones(5, np.float32), angle_min=0.0, angle_increment=0.1,
                 range_min=0.0, range_max=5.0)  # fmt: skip
    with pytest.raises(DataFileError, match="scan 1 has 5 beams, scan 0 has 16"):
        write_scan_file(tmp_path / f"s{suffix}", [make_scans(1)[0], other])


def test_intensities_all_or_none(tmp_path: Path) -> None:
    mixed = [make_scans(1)[0], make_scans(1, intensities=True)[0]]
    with pytest.raises(DataFileError, match="scan 1 and scan 0 differ in having intensities"):
        write_scan_file(tmp_path / "s.csv", mixed)


@pytest.mark.parametrize(
    ("field", "value"),
    [("angle_min", -1.0), ("range_max", 12.0), ("time_increment", 0.0), ("frame_id", "rear")],
)
def test_npz_metadata_must_agree(tmp_path: Path, field: str, value: object) -> None:
    first, second = make_scans(2)
    changed = Scan(**{**second.__dict__, field: value})
    with pytest.raises(DataFileError, match=f"scan 1 has {field}={value!r}, scan 0 has"):
        write_scan_file(tmp_path / "s.npz", [first, changed])
    # A CSV row carries its own metadata.
    write_scan_file(tmp_path / "s.csv", [first, changed])
    assert getattr(list(read_scan_file(tmp_path / "s.csv"))[1], field) == value


# --- CSV read errors -------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=r"gone\.csv: no such file"):
        list(read_scan_file(tmp_path / "gone.csv"))


def test_csv_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text("")
    with pytest.raises(DataFileError, match=r"s\.csv: empty file; expected a header row"):
        list(read_scan_file(path))


def test_csv_missing_column(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text("stamp,angle_min,range_min,range_max,time_increment,frame_id,r0\n")
    with pytest.raises(
        DataFileError, match=r"row 1: missing column 'angle_increment' at position 3"
    ):
        list(read_scan_file(path))


def test_csv_header_ends_early(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text("stamp,angle_min\n")
    with pytest.raises(DataFileError, match=r"missing column 'angle_increment'.*end of header"):
        list(read_scan_file(path))


def test_csv_no_range_columns(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text(",".join(CSV_META_COLUMNS) + "\n")
    with pytest.raises(DataFileError, match="missing range columns r0,r1"):
        list(read_scan_file(path))


def test_csv_range_columns_out_of_order(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text(",".join([*CSV_META_COLUMNS, "r0", "r2", "r1"]) + "\n")
    with pytest.raises(DataFileError, match="row 1: column 9 is 'r2', expected 'r1'"):
        list(read_scan_file(path))


def test_csv_extra_columns(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text(",".join([*CSV_META_COLUMNS, "r0", "r1", "i0"]) + "\n")
    with pytest.raises(
        DataFileError, match=r"1 columns after r1; expected none or the intensities"
    ):
        list(read_scan_file(path))


def test_csv_wrong_number_of_range_cells(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text(f"{header()}\n{META_ROW},1,2,3\n{META_ROW},1,2\n")
    with pytest.raises(
        DataFileError, match=r"s\.csv: wrong number of range cells in row 3: 2, expected 3"
    ):
        list(read_scan_file(path))


def test_csv_non_numeric_range(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    cells = ["1.0"] * 16
    cells[12] = "abc"
    path.write_text(
        f"{header(16)}\n{META_ROW},{','.join(['2.0'] * 16)}\n{META_ROW},{','.join(cells)}\n"
    )
    with pytest.raises(
        DataFileError, match=re.escape("non-numeric value 'abc' in row 3 column r12")
    ):
        list(read_scan_file(path))


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("x,-0.1,0.1,0.0,10.0,0.0,laser", "non-numeric value 'x' in row 2 column stamp"),
        (
            "1,-0.1,nan,0.0,10.0,0.0,laser",
            "'nan' in row 2 column angle_increment; expected a finite",
        ),
        ("1,-0.1,0.1,0.0,10.0,,laser", "non-numeric value '' in row 2 column time_increment"),
    ],
)
def test_csv_bad_metadata(tmp_path: Path, row: str, message: str) -> None:
    path = tmp_path / "s.csv"
    path.write_text(f"{header()}\n{row},1,2,3\n")
    with pytest.raises(DataFileError, match=re.escape(message)):
        list(read_scan_file(path))


def test_csv_inconsistent_scan_raises_scan_error(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_text(f"{header()}\n1,-0.1,0.1,5.0,1.0,0.0,laser,1,2,3\n")
    with pytest.raises(ScanError, match=r"s\.csv row 2: .*range_min=5\.0, range_max=1\.0"):
        list(read_scan_file(path))


def test_csv_not_text(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(DataFileError, match=r"s\.csv: not a readable CSV file"):
        list(read_scan_file(path))


# --- NPZ read errors -------------------------------------------------------------------------


def npz_arrays(n_scans: int = 2, n_beams: int = 4) -> dict[str, Any]:
    return {
        "ranges": np.ones((n_scans, n_beams), np.float32),
        "stamp": np.arange(n_scans, dtype=np.float64),
        "angle_min": np.array(0.0),
        "angle_increment": np.array(0.1),
        "range_min": np.array(0.0),
        "range_max": np.array(5.0),
        "time_increment": np.array(0.0),
        "frame_id": np.array("laser"),
    }


def save(path: Path, arrays: dict[str, Any]) -> Path:
    with path.open("wb") as stream:
        np.savez(stream, **arrays)
    return path


def test_npz_hand_written_reads(tmp_path: Path) -> None:
    scans = list(read_scan_file(save(tmp_path / "s.npz", npz_arrays())))
    assert [s.stamp for s in scans] == [0.0, 1.0]
    assert scans[0].n_beams == 4
    assert scans[0].frame_id == "laser"


@pytest.mark.parametrize("name", ["ranges", "stamp", "angle_increment", "frame_id"])
def test_npz_missing_array(tmp_path: Path, name: str) -> None:
    arrays = npz_arrays()
    del arrays[name]
    path = save(tmp_path / "s.npz", arrays)
    with pytest.raises(DataFileError, match=rf"s\.npz: missing array '{name}'; arrays present: "):
        list(read_scan_file(path))


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("ranges", np.ones(4, np.float32), r"array 'ranges' has shape \(4,\)"),
        ("ranges", np.ones((2, 0), np.float32), r"array 'ranges' has shape \(2, 0\)"),
        ("ranges", np.array([["a", "b"]]), r"array 'ranges' .* dtype <U1"),
        ("stamp", np.zeros(3), r"array 'stamp' has shape \(3,\) .*expected \(2,\)"),
        ("angle_min", np.zeros(2), r"array 'angle_min' has shape \(2,\) .*0-d number"),
        ("frame_id", np.array(3.0), r"array 'frame_id' .* expected a 0-d string"),
        ("intensities", np.ones((2, 3)), r"array 'intensities' has shape \(2, 3\)"),
    ],
)
def test_npz_wrong_shapes(tmp_path: Path, name: str, value: Any, message: str) -> None:
    arrays = npz_arrays()
    arrays[name] = value
    path = save(tmp_path / "s.npz", arrays)
    with pytest.raises(DataFileError, match=message):
        list(read_scan_file(path))


def test_npz_inconsistent_scan_raises_scan_error(tmp_path: Path) -> None:
    arrays = npz_arrays()
    arrays["range_max"] = np.array(-1.0)
    path = save(tmp_path / "s.npz", arrays)
    with pytest.raises(ScanError, match=r"s\.npz scan 0: .*range_max=-1\.0"):
        list(read_scan_file(path))


def test_npz_truncated(tmp_path: Path) -> None:
    path = tmp_path / "s.npz"
    write_scan_file(path, make_scans(5))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFileError, match=r"s\.npz: not a readable NPZ file"):
        list(read_scan_file(path))


@pytest.mark.parametrize("content", [b"", b"garbage" * 50, b"PK\x03\x04" + b"\0" * 60])
def test_npz_garbage(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "s.npz"
    path.write_bytes(content)
    with pytest.raises(DataFileError, match=r"s\.npz: not a readable NPZ file"):
        list(read_scan_file(path))


def test_npz_corrupt_member(tmp_path: Path) -> None:
    path = tmp_path / "s.npz"
    write_scan_file(path, make_scans(5))
    data = bytearray(path.read_bytes())
    start = data.index(b"ranges.npy") + 200
    data[start : start + 50] = b"\xff" * 50
    path.write_bytes(bytes(data))
    with pytest.raises(DataFileError, match=r"s\.npz: not a readable NPZ file"):
        list(read_scan_file(path))


def test_npz_with_pickled_object_array(tmp_path: Path) -> None:
    arrays = npz_arrays()
    arrays["frame_id"] = np.array(["laser", None], dtype=object)
    path = tmp_path / "s.npz"
    with path.open("wb") as stream:
        np.savez(stream, **arrays)
    with pytest.raises(DataFileError, match=r"not a readable NPZ file.*pickled") as raised:
        list(read_scan_file(path))
    assert "allow_pickle" not in str(raised.value)  # numpy's hint is not for the user


def test_single_npy_array_named_npz(tmp_path: Path) -> None:
    path = tmp_path / "s.npz"
    with path.open("wb") as stream:
        np.save(stream, np.ones(3))
    with pytest.raises(DataFileError, match=r"holds a single \.npy array"):
        list(read_scan_file(path))


# --- open_scans ------------------------------------------------------------------------------


def test_open_scans_unknown_suffix(tmp_path: Path) -> None:
    with pytest.raises(
        DataFileError,
        match=re.escape(
            "unknown scan source suffix '.txt'; supported: .bag, .db3, .mcap, .csv, .npz"
        ),
    ):
        open_scans(tmp_path / "s.txt")


def test_open_scans_topic_for_scan_file(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=r"a \.csv scan file has no topics, got topic '/scan'"):
        open_scans(tmp_path / "s.csv", "/scan")


def test_open_scans_reads_directories_as_bags(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=r"directory has no metadata\.yaml"):
        list(open_scans(tmp_path))


def test_finite_metadata_round_trips_exactly(tmp_path: Path) -> None:
    scan = Scan(ranges=np.ones(3, np.float32), angle_min=-math.pi, angle_increment=math.tau / 3,
                range_min=0.0, range_max=1e300, stamp=1 / 3, time_increment=5e-324)  # fmt: skip
    path = tmp_path / "s.csv"
    write_scan_file(path, [scan])
    (back,) = read_scan_file(path)
    assert (back.angle_min, back.angle_increment, back.range_max, back.stamp) == (
        scan.angle_min,
        scan.angle_increment,
        scan.range_max,
        scan.stamp,
    )
    assert back.time_increment == scan.time_increment


def test_npz_with_an_unsupported_compression(tmp_path: Path) -> None:
    path = tmp_path / "s.npz"
    write_scan_file(path, make_scans(2))
    data = bytearray(path.read_bytes())
    for signature, at in ((b"PK\x03\x04", 8), (b"PK\x01\x02", 10)):  # local and central headers
        start = 0
        while (start := data.find(signature, start)) >= 0:
            data[start + at : start + at + 2] = (97).to_bytes(2, "little")  # WavPack: not supported
            start += 4
    path.write_bytes(bytes(data))
    with pytest.raises(DataFileError, match=r"s\.npz: not a readable NPZ file .*compression"):
        list(read_scan_file(path))


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_flipped_bits_are_read_errors_naming_the_file(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"s{suffix}"
    write_scan_file(path, make_scans(3))
    data = path.read_bytes()
    refused: list[str] = []
    for offset in range(0, len(data), max(1, len(data) // 200)):
        flipped = bytearray(data)
        flipped[offset] ^= 0xFF
        path.write_bytes(bytes(flipped))
        try:
            list(read_scan_file(path))
        except LegdetError as err:
            refused.append(str(err))
    assert all(m.startswith(str(path)) for m in refused), refused


def test_csv_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "s.csv"
    path.write_bytes(b"stamp,\xff\xfe\n")
    with pytest.raises(DataFileError, match=r"s\.csv: not a readable CSV file"):
        list(read_scan_file(path))
