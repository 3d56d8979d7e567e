"""Fuzz the readers of users' files: bytes flipped and cut, nothing but a LegdetError escapes.

Every reader of a file a user hands legdet (ROS 1, ROS 2 SQLite and MCAP bags, CSV and NPZ scan
files, Parquet feature tables, TOML config, calibration JSON, model files) is given small valid
files, generated here, with bytes flipped or the end cut off. It may read them (a flipped range is
still a range) or raise a :class:`~legdet.errors.LegdetError`; anything else is a bug. The runs
are derandomized (repeatable in CI) and sized to take seconds in all.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from legdet.autolabel.calibfile import read_calibration, write_calibration
from legdet.config import load_config
from legdet.errors import LegdetError
from legdet.features.table import FeatureTable
from legdet.io import read_scan_file, write_scan_file, write_scans
from legdet.io.bags import laserscan_topics, read_scans
from legdet.io.tables import read_feature_table, write_feature_table
from legdet.model.default import default_model_path
from legdet.model.file import load_model
from legdet.sensors.camera import Calibration, Camera, Extrinsics
from legdet.sensors.laser import Scan, sensor

Damage = tuple[str, list[tuple[float, int]]]
"""How a file is damaged: ``("cut", [(where, 0)])`` or ``("flip", [(where, xor mask), ...])``."""

damages = st.one_of(
    st.tuples(
        st.just("cut"), st.lists(st.tuples(st.floats(0, 1), st.just(0)), min_size=1, max_size=1)
    ),
    st.tuples(
        st.just("flip"),
        st.lists(st.tuples(st.floats(0, 1), st.integers(1, 255)), min_size=1, max_size=6),
    ),
)

FUZZ = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def damaged(data: bytes, damage: Damage) -> bytes:
    """Return ``data`` cut at a fraction of its length, or with bytes flipped (xor) there."""
    kind, spots = damage
    if kind == "cut":
        return data[: int(spots[0][0] * len(data))]
    out = bytearray(data)
    for where, mask in spots:
        out[min(int(where * len(out)), len(out) - 1)] ^= mask
    return bytes(out)


def _scans(n: int = 3) -> list[Scan]:
    spec = sensor("sick_lms200")
    rng = np.random.default_rng(3)
    return [
        spec.make_scan(rng.uniform(0.5, 7.5, spec.n_beams).astype(np.float32), stamp=float(k))
        for k in range(n)
    ]


def _table() -> FeatureTable:
    n = 6
    rng = np.random.default_rng(1)
    return FeatureTable(
        feature_set="test",
        columns=("a", "b"),
        values=rng.standard_normal((n, 2)),
        source=np.full(n, "bag"),
        recording=np.full(n, "r.bag"),
        scan_index=np.arange(n, dtype=np.int64),
        segment_index=np.zeros(n, np.int64),
        stamp=np.arange(n, dtype=np.float64),
        x=rng.uniform(1, 5, n),
        y=rng.uniform(-2, 2, n),
        range=np.ones(n),
        label=np.array([0, 1, -1, 0, 1, 0], np.int8),
    )


def _consume(items: Iterator[object]) -> None:
    for _ in items:
        pass


def _read_bag(path: Path) -> None:
    laserscan_topics(path)
    _consume(read_scans(path))


def _calibration() -> Calibration:
    camera = Camera(640, 480, np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), np.zeros(5))
    return Calibration(camera, Extrinsics(np.eye(3), np.array([0.1, 0.0, 0.2])), 0.3)


Reader = Callable[[Path], object]


def _original(kind: str, folder: Path) -> tuple[Path, Path, Reader]:
    """Write a valid file of ``kind`` in ``folder``: (file to damage, path to read, reader)."""
    if kind == "ros1":
        path = folder / "run.bag"
        write_scans(path, _scans())
        return path, path, _read_bag
    if kind == "db3":
        bag = folder / "run"
        write_scans(bag, _scans(), fmt="db3")
        return next(bag.glob("*.db3")), bag, _read_bag
    if kind == "metadata":
        bag = folder / "run"
        write_scans(bag, _scans(), fmt="db3")
        return bag / "metadata.yaml", bag, _read_bag
    if kind == "mcap":
        path = folder / "run.mcap"
        write_scans(path, _scans(), fmt="mcap")
        return path, path, _read_bag
    if kind in ("csv", "npz"):
        path = folder / f"scans.{kind}"
        write_scan_file(path, _scans())
        return path, path, lambda p: _consume(read_scan_file(p))
    if kind == "parquet":
        path = folder / "table.parquet"
        write_feature_table(_table(), path)
        return path, path, read_feature_table
    if kind == "toml":
        path = folder / "config.toml"
        path.write_text(
            '[segment]\nmethod = "adaptive"\nmax_gap_beams = 10\nmin_points = 3\n\n'
            '[features]\nfeature_set = "leigh"\n',
            encoding="utf-8",
        )
        return path, path, load_config
    if kind == "calibration":
        path = folder / "camera.json"
        write_calibration(_calibration(), path, comment="fuzz")
        return path, path, read_calibration
    if kind == "model":
        path = folder / "m.legdet.onnx"
        path.write_bytes(default_model_path().read_bytes())
        return path, path, load_model
    raise AssertionError(kind)  # pragma: no cover


KINDS = ("ros1", "db3", "metadata", "mcap", "csv", "npz", "parquet", "toml", "calibration", "model")
_ORIGINALS: dict[str, tuple[Path, Path, Reader, bytes]] = {}
_FOLDER = tempfile.TemporaryDirectory(prefix="legdet-fuzz-")


def _setup(kind: str) -> tuple[Path, Path, Reader, bytes]:
    if kind not in _ORIGINALS:
        folder = Path(_FOLDER.name) / kind
        folder.mkdir()
        target, read_path, reader = _original(kind, folder)
        reader(read_path)  # the valid file is read
        _ORIGINALS[kind] = (target, read_path, reader, target.read_bytes())
    return _ORIGINALS[kind]


@pytest.mark.parametrize("kind", KINDS)
@FUZZ
@given(damage=damages)
def test_a_damaged_file_is_read_or_refused_with_a_legdet_error(kind: str, damage: Damage) -> None:
    target, read_path, reader, original = _setup(kind)
    target.write_bytes(damaged(original, damage))
    message = ""
    try:
        reader(read_path)
    except LegdetError as err:
        message = str(err)
    finally:
        target.write_bytes(original)
    assert "\n" not in message  # an error is one line


def test_damage_changes_the_bytes() -> None:
    data = bytes(range(100))
    assert damaged(data, ("cut", [(0.5, 0)])) == data[:50]
    flipped = damaged(data, ("flip", [(0.0, 1), (1.0, 255)]))
    assert flipped[0] == 1
    assert flipped[-1] == 99 ^ 255
    assert flipped[1:-1] == data[1:-1]
