"""People positions per scan: the CSR container and the prediction and ground-truth files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from legdet.errors import DataFileError
from legdet.results.positions import (
    PREDICTION_CSV_HEADER,
    TRUTH_CSV_HEADER,
    ScanPositions,
    read_predictions,
    read_truth_csv,
)


def two_scans() -> ScanPositions:
    return ScanPositions.from_scans(
        [3, 7],
        [0.3, 0.7],
        [[[1.0, 2.0], [3.0, 4.0]], np.zeros((0, 2))],
        [[0.9, 0.4], []],
        [[5, 6], []],
    )


def test_from_scans_lays_out_rows_with_offsets() -> None:
    p = two_scans()
    assert (p.n_scans, p.n) == (2, 2)
    assert p.offsets.tolist() == [0, 2, 2]
    assert p.counts.tolist() == [2, 0]
    assert p.scan_of.tolist() == [0, 0]
    assert p.xy[p.of(0)].tolist() == [[1.0, 2.0], [3.0, 4.0]]
    assert p.ids.tolist() == [5, 6]
    assert not p.xy.flags.writeable


def test_defaults_are_score_one_and_ids_by_index() -> None:
    p = ScanPositions.from_scans([0], [0.0], [[[0.0, 0.0], [1.0, 1.0]]])
    assert p.score.tolist() == [1.0, 1.0]
    assert p.ids.tolist() == [0, 1]


def test_select_reorders_scans_and_their_rows() -> None:
    p = ScanPositions.from_scans(
        [0, 1, 2], [0.0, 0.1, 0.2], [[[0.0, 0.0]], [[1.0, 1.0], [2.0, 2.0]], []]
    )
    s = p.select([2, 1])
    assert s.scan_index.tolist() == [2, 1]
    assert s.offsets.tolist() == [0, 0, 2]
    assert s.xy.tolist() == [[1.0, 1.0], [2.0, 2.0]]


def test_keep_drops_rows_and_keeps_every_scan() -> None:
    p = ScanPositions.from_scans(
        [0, 1, 2], [0.0, 0.1, 0.2], [[[0.0, 0.0]], [[1.0, 1.0], [2.0, 2.0]], []]
    )
    k = p.keep([False, True, False])
    assert k.scan_index.tolist() == [0, 1, 2]
    assert k.offsets.tolist() == [0, 0, 1, 1]
    assert k.xy.tolist() == [[1.0, 1.0]]
    with pytest.raises(DataFileError, match=r"positions\.keep: mask of 2 entries for 3 positions"):
        p.keep([True, False])


def test_invalid_layouts_are_errors() -> None:
    i0, i1, i2 = (np.zeros(n, np.int64) for n in (0, 1, 2))
    with pytest.raises(DataFileError, match="do not fit"):
        ScanPositions(i1, np.zeros(1), np.array([0, 2]), np.zeros((1, 2)), np.ones(1), i1)
    with pytest.raises(DataFileError, match="scan indices repeat"):
        ScanPositions(i2, np.zeros(2), np.zeros(3, np.int64), np.zeros((0, 2)), np.zeros(0), i0)
    with pytest.raises(DataFileError, match=r"positions\.xy: values must be finite"):
        ScanPositions.from_scans([0], [0.0], [[[math.nan, 0.0]]])
    with pytest.raises(DataFileError, match="1 positions but 2 scores"):
        ScanPositions(i1, np.zeros(1), np.array([0, 1]), np.zeros((1, 2)), np.ones(2), i1)


# --- prediction files (the contract of legdet detect / legdet track, docs/formats.md) ---------


def write_jsonl(path: Path) -> Path:
    records = [
        {
            "scan_index": 0,
            "stamp": 10.0,
            "frame_id": "laser",
            "n_segments": 4,
            "legs": [{"x": 1.0, "y": 0.1, "probability": 0.9, "segment": 1}],
            "people": [
                {"x": 1.0, "y": 0.0, "probability": 0.8, "legs": [0]},
                {"x": 2.0, "y": 1.0, "probability": 0.6, "legs": [1, 2]},
            ],
            "tracks": [{"id": 4, "x": 1.0, "y": 0.0, "vx": 0.1, "vy": 0.0, "probability": 0.5}],
        },
        {
            "scan_index": 1,
            "stamp": 10.1,
            "frame_id": "laser",
            "n_segments": 0,
            "legs": [],
            "people": [],
            "tracks": [],
        },
    ]
    path.write_text("\n".join(json.dumps(r) for r in records) + "\n\n", encoding="utf-8")
    return path


def test_reads_people_and_tracks_from_jsonl(tmp_path: Path) -> None:
    path = write_jsonl(tmp_path / "d.jsonl")
    people = read_predictions(path, "person")
    assert people.scan_index.tolist() == [0, 1]
    assert people.stamp.tolist() == [10.0, 10.1]
    assert people.xy.tolist() == [[1.0, 0.0], [2.0, 1.0]]
    assert people.score.tolist() == [0.8, 0.6]
    assert people.ids.tolist() == [0, 1]
    assert people.counts.tolist() == [2, 0]
    tracks = read_predictions(path, "track")
    assert tracks.ids.tolist() == [4]
    assert tracks.score.tolist() == [0.5]


CSV_ROWS = [
    "0,10.0,laser,leg,0,1.0,0.1,0.9,,",
    "0,10.0,laser,person,0,1.0,0.0,0.8,,",
    "0,10.0,laser,person,1,2.0,1.0,0.6,,",
    "0,10.0,laser,track,4,1.0,0.0,0.5,0.1,0.0",
    "1,10.1,laser,scan,-1,,,,,",
]


def test_reads_people_and_tracks_from_csv(tmp_path: Path) -> None:
    path = tmp_path / "d.csv"
    path.write_text(",".join(PREDICTION_CSV_HEADER) + "\n" + "\n".join(CSV_ROWS) + "\n")
    people = read_predictions(path, "person")
    assert people.scan_index.tolist() == [0, 1]
    assert people.xy.tolist() == [[1.0, 0.0], [2.0, 1.0]]
    assert people.counts.tolist() == [2, 0]
    tracks = read_predictions(path, "track")
    assert (tracks.ids.tolist(), tracks.counts.tolist()) == ([4], [1, 0])


def test_jsonl_and_csv_read_alike(tmp_path: Path) -> None:
    csv_path = tmp_path / "d.csv"
    csv_path.write_text(",".join(PREDICTION_CSV_HEADER) + "\n" + "\n".join(CSV_ROWS) + "\n")
    a = read_predictions(write_jsonl(tmp_path / "d.jsonl"), "person")
    b = read_predictions(csv_path, "person")
    for name in ("scan_index", "stamp", "offsets", "xy", "score", "ids"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("a.jsonl", '{"scan_index": 0, "stamp": 0}\n{not json\n', r"a\.jsonl:2: not JSON"),
        ("b.jsonl", '{"stamp": 0}\n', r"b\.jsonl:1: expected an object with scan_index"),
        (
            "c.jsonl",
            '{"scan_index": 0, "stamp": 0, "people": [{"x": "a", "y": 0, "probability": 1}]}\n',
            r"people\[0\]\.x 'a' is not a float",
        ),
        (
            "d.jsonl",
            '{"scan_index": 0, "stamp": 0, "people": [{"x": 0, "y": 0, "probability": 1.5}]}\n',
            r"probabilities must lie in \[0, 1\]",
        ),
        (
            "e.jsonl",
            '{"scan_index": 0, "stamp": 0}\n{"scan_index": 0, "stamp": 1}\n',
            r"e\.jsonl:2: scan 0 has stamp 1.0, earlier 0.0",
        ),
        (
            "f.csv",
            "scan_index,stamp\n0,0\n",
            r"f\.csv: header \['scan_index', 'stamp'\]; expected scan_index,stamp,frame_id",
        ),
        (
            "g.csv",
            ",".join(PREDICTION_CSV_HEADER) + "\n0,0,laser,person\n",
            r"g\.csv:2: 4 cells; expected 10",
        ),
        (
            "h.csv",
            ",".join(PREDICTION_CSV_HEADER) + "\n0,0,laser,person,0,inf,0,1,,\n",
            r"h\.csv:2: x 'inf' is not finite",
        ),
        ("i.txt", "", r"i\.txt: predictions must be \.jsonl or \.csv"),
    ],
)
def test_malformed_predictions_name_the_line(
    tmp_path: Path, name: str, text: str, match: str
) -> None:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    with pytest.raises(DataFileError, match=match):
        read_predictions(path, "person")


def test_a_missing_file_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match="cannot read"):
        read_predictions(tmp_path / "none.jsonl")


# --- ground truth as CSV -------------------------------------------------------------------------


def test_reads_truth_csv_with_an_empty_scan(tmp_path: Path) -> None:
    path = tmp_path / "gt.csv"
    rows = ["2,0.2,7,1.5,-0.5", "0,0.0,7,1.0,-0.5", "0,0.0,8,3.0,2.0", "1,0.1,,,"]
    path.write_text(",".join(TRUTH_CSV_HEADER) + "\n" + "\n".join(rows) + "\n")
    truth = read_truth_csv(path)
    assert truth.scan_index.tolist() == [0, 1, 2]
    assert truth.counts.tolist() == [2, 0, 1]
    assert truth.ids.tolist() == [7, 8, 7]
    assert truth.xy.tolist() == [[1.0, -0.5], [3.0, 2.0], [1.5, -0.5]]
    assert truth.score.tolist() == [1.0, 1.0, 1.0]


def test_truth_csv_errors(tmp_path: Path) -> None:
    path = tmp_path / "gt.csv"
    path.write_text(",".join(TRUTH_CSV_HEADER) + "\n0,0.0,7,,1\n")
    with pytest.raises(DataFileError, match=r"gt\.csv:2: x '' is not a float"):
        read_truth_csv(path)
    path.write_text("scan,stamp,person_id,x,y\n")
    with pytest.raises(DataFileError, match="expected scan_index,stamp,person_id,x,y"):
        read_truth_csv(path)
