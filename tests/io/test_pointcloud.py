"""Point clouds of a planar scanner as Scans: PointCloud2 bags, .ply / .pcd files and folders."""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.config import PointCloudConfig
from legdet.errors import DataFileError
from legdet.io import open_scans, read_scans, scan_topics, write_cloud_file, write_scans
from legdet.io.bags import (
    LASERSCAN,
    BagTopic,
    MessageBuilder,
    laserscan_message,
    pointcloud2_message,
    scan_stamp_ns,
    write_bag,
)
from legdet.io.pointcloud import POINTCLOUD2, scan_from_points
from legdet.sensors.laser import Scan

STEP_DEG = 0.5


def _scan(stamp: float = 0.0, seed: int = 0) -> Scan:
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.5, 12.0, 181).astype(np.float32)
    ranges[[5, 6, 50, 120]] = np.nan  # dropouts inside the field of view
    return Scan(
        ranges=ranges,
        angle_min=math.radians(-45.0),
        angle_increment=math.radians(STEP_DEG),
        range_min=0.0,
        range_max=30.0,
        stamp=stamp,
        frame_id="lidar",
    )


def _same_grid(got: Scan, want: Scan) -> None:
    assert got.n_beams == want.n_beams
    assert got.angle_min == pytest.approx(want.angle_min, abs=1e-6)
    assert got.angle_increment == pytest.approx(want.angle_increment, rel=1e-6)
    np.testing.assert_allclose(got.ranges, want.ranges, rtol=1e-5, equal_nan=True)


def _xyz(scan: Scan, z: float | NDArray[np.float64] = 0.0) -> NDArray[np.float64]:
    x, y = scan.points()
    return np.column_stack([x, y, np.broadcast_to(z, x.shape)])


def test_grid_is_inferred_from_the_angles() -> None:
    want = _scan()
    got = scan_from_points(
        _xyz(want), PointCloudConfig(range_max_m=30.0), stamp=1.5, frame_id="f", where="w"
    )
    _same_grid(got, want)
    assert got.range_max == 30.0
    assert got.stamp == 1.5


def test_missing_beams_take_the_configured_kind() -> None:
    want = _scan()
    free = scan_from_points(
        _xyz(want), PointCloudConfig(missing_beam="free"), stamp=0.0, frame_id="f", where="w"
    )
    assert np.isposinf(free.ranges[[5, 6, 50, 120]]).all()
    assert free.range_max == pytest.approx(float(np.nanmax(want.ranges)))


def test_a_configured_grid_keeps_the_beams_at_the_edges() -> None:
    want = _scan()
    xyz = _xyz(want)[3:]  # the first three beams saw nothing
    config = PointCloudConfig(angle_min_deg=-45.0, angle_max_deg=45.0, angle_increment_deg=0.5)
    got = scan_from_points(xyz, config, stamp=0.0, frame_id="f", where="w")
    assert got.n_beams == want.n_beams
    assert np.isnan(got.ranges[:3]).all()


def test_points_outside_the_configured_grid_are_refused_not_wrapped() -> None:
    config = PointCloudConfig(angle_min_deg=-40.0, angle_max_deg=45.0, angle_increment_deg=0.5)
    with pytest.raises(DataFileError, match=r"w: 8 of 177 points lie outside the grid -40.000 deg"):
        scan_from_points(_xyz(_scan()), config, stamp=0.0, frame_id="f", where="w")


def test_a_tilted_cloud_is_refused() -> None:
    scan = _scan()
    x, _ = scan.points()
    tilted = _xyz(scan, z=0.05 * x)  # about 3 degrees of tilt
    with pytest.raises(DataFileError, match=r"w: not a planar scan: \d+ of 177 points lie more"):
        scan_from_points(tilted, PointCloudConfig(), stamp=0.0, frame_id="f", where="w")
    lifted = scan_from_points(
        _xyz(scan, z=0.95), PointCloudConfig(), stamp=0.0, frame_id="f", where="w"
    )
    _same_grid(lifted, scan)


def test_off_grid_and_doubled_points_are_refused() -> None:
    xyz = _xyz(_scan())
    config = PointCloudConfig(angle_increment_deg=STEP_DEG * 0.6)
    with pytest.raises(DataFileError, match=r"off the grid .* by more than a quarter step"):
        scan_from_points(xyz, config, stamp=0.0, frame_id="f", where="w")
    doubled = np.vstack([xyz, xyz[10] * 0.5])
    with pytest.raises(DataFileError, match=r"1 beams of the grid .* hold more than one point"):
        scan_from_points(doubled, PointCloudConfig(), stamp=0.0, frame_id="f", where="w")
    empty = np.full((3, 3), np.nan)
    config = PointCloudConfig(angle_min_deg=-1.0, angle_max_deg=1.0, angle_increment_deg=0.5)
    assert np.isnan(scan_from_points(empty, config, stamp=0, frame_id="", where="").ranges).all()
    with pytest.raises(DataFileError, match=r"w: no finite point"):
        scan_from_points(
            np.full((3, 3), np.nan), PointCloudConfig(), stamp=0, frame_id="", where="w"
        )


@pytest.mark.parametrize("name", ["cloud.bag", "cloud_db3", "cloud.mcap"])
def test_pointcloud2_bags_read_as_scans(tmp_path: Path, name: str) -> None:
    scans = [_scan(stamp=10.0 + 0.1 * k, seed=k) for k in range(3)]

    def messages() -> list[tuple[int, MessageBuilder]]:
        out: list[tuple[int, MessageBuilder]] = []
        for k, scan in enumerate(scans):
            t = scan_stamp_ns(scan, tmp_path, k)
            out.append((t, partial(pointcloud2_message, scan=scan, stamp_ns=t, height_m=0.3)))
        return out

    bag = tmp_path / name
    fmt = "mcap" if name.endswith("mcap") else None
    write_bag(bag, [BagTopic("/cloud", POINTCLOUD2, messages())], fmt)  # type: ignore[arg-type]
    assert scan_topics(bag) == ["/cloud"]
    got = list(open_scans(bag, cloud=PointCloudConfig(range_max_m=30.0)))
    assert [s.stamp for s in got] == pytest.approx([s.stamp for s in scans])
    assert got[0].frame_id == "lidar"
    for g, w in zip(got, scans, strict=True):
        _same_grid(g, w)


def test_a_laserscan_topic_is_chosen_before_a_cloud(tmp_path: Path) -> None:
    bag = tmp_path / "both.bag"
    scan = _scan(stamp=1.0)
    t = scan_stamp_ns(scan, bag, 0)
    write_scans(tmp_path / "only.bag", [scan])
    write_bag(
        bag,
        [
            BagTopic(
                "/cloud", POINTCLOUD2, [(t, partial(pointcloud2_message, scan=scan, stamp_ns=t))]
            ),
            *_scan_topic(scan, t),
        ],
    )
    assert scan_topics(bag) == ["/scan"]
    assert len(list(read_scans(bag, "/cloud"))) == 1
    with pytest.raises(DataFileError, match=r"no topic '/x'; LaserScan topics: /scan; PointCloud2"):
        list(read_scans(bag, "/x"))


def _scan_topic(scan: Scan, t: int) -> list[BagTopic]:
    return [BagTopic("/scan", LASERSCAN, [(t, partial(laserscan_message, scan=scan, stamp_ns=t))])]


@pytest.mark.parametrize("name", ["a.ply", "a.pcd"])
@pytest.mark.parametrize("fmt", ["ascii", "binary"])
def test_cloud_files_read_back(tmp_path: Path, name: str, fmt: str) -> None:
    want = _scan(stamp=3.25)
    path = tmp_path / name
    write_cloud_file(path, want, fmt=fmt, stamp=True)  # type: ignore[arg-type]
    (got,) = open_scans(path, cloud=PointCloudConfig(range_max_m=30.0))
    _same_grid(got, want)
    assert (got.stamp, got.frame_id) == (3.25, "lidar")


def test_a_folder_of_clouds_is_read_in_frame_order(tmp_path: Path) -> None:
    scans = [_scan(seed=k) for k in range(3)]
    for k, name in zip((2, 10, 1), ("frame_2.ply", "frame_10.pcd", "frame_1.ply"), strict=True):
        write_cloud_file(tmp_path / name, scans[k % 3])
    got = list(open_scans(tmp_path))
    for g, w in zip(got, [scans[1], scans[2], scans[1]], strict=True):
        _same_grid(g, w)
    assert {s.stamp for s in got} == {0.0}
    (tmp_path / "frame_01.ply").write_bytes((tmp_path / "frame_1.ply").read_bytes())
    with pytest.raises(DataFileError, match=r"have the same frame number 1"):
        list(open_scans(tmp_path))
    with pytest.raises(DataFileError, match=r"has no topics"):
        open_scans(tmp_path, "/scan")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (b"ply\nformat ascii 1.0\nelement face 1\nend_header\n", "first PLY element is not"),
        (
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n2\n",
            "no 'y'",
        ),
        (
            b"ply\nformat binary_little_endian 1.0\nelement vertex 9\nproperty float x\n"
            b"property float y\nproperty float z\nend_header\n\x00",
            "truncated",
        ),
        (b"ply\nformat ascii 1.0\nelement vertex 1\n", "no 'end_header' line"),
        (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n", "not read"),
    ],
)
def test_malformed_cloud_files_name_the_file(tmp_path: Path, text: bytes, match: str) -> None:
    path = tmp_path / ("bad.pcd" if text.startswith(b"FIELDS") else "bad.ply")
    path.write_bytes(text)
    with pytest.raises(DataFileError, match=rf"bad\.p..: .*{match}"):
        list(open_scans(path))
