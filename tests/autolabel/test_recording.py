"""Reading labelling recordings: bags with scans and images (and the simulator's truth), folders."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from functools import partial
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.autolabel.recording import TRUTH_TOPIC, open_recording
from legdet.errors import DataFileError
from legdet.io.bags import LASERSCAN, BagTopic, MessageBuilder, topic_types, write_bag
from legdet.io.cloudfiles import write_cloud_file
from legdet.io.files import write_scan_file
from legdet.sensors.laser import Scan, sensor

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
POSES = "geometry_msgs/msg/PoseArray"
SPEC = sensor("sick_lms200")


def picture(k: int, size: tuple[int, int] = (40, 30)) -> NDArray[np.uint8]:
    """A small BGR test image whose blue channel holds k."""
    w, h = size
    image = np.zeros((h, w, 3), np.uint8)
    image[:, :, 0] = k
    image[:, :, 1] = np.arange(w, dtype=np.uint8)[None, :]
    image[:, :, 2] = 200
    return image


def header(types: Mapping[str, Any], seq: int | None, t_ns: int, frame: str) -> object:
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    fields: dict[str, Any] = {
        "stamp": types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
        "frame_id": frame,
    }
    if seq is not None:
        fields["seq"] = seq
    return types["std_msgs/msg/Header"](**fields)


def scan_message(types: Mapping[str, Any], seq: int | None, *, t: int) -> object:
    ranges = np.full(SPEC.n_beams, 5.0, np.float32)
    return types[LASERSCAN](
        header=header(types, seq, t, "laser"),
        angle_min=SPEC.angle_min,
        angle_max=SPEC.angle_min + (SPEC.n_beams - 1) * SPEC.angle_increment,
        angle_increment=SPEC.angle_increment,
        time_increment=0.0,
        scan_time=0.0,
        range_min=SPEC.range_min,
        range_max=SPEC.range_max,
        ranges=ranges,
        intensities=np.zeros(0, np.float32),
    )


def raw_image(
    types: Mapping[str, Any], seq: int | None, *, t: int, image: NDArray[np.uint8], encoding: str
) -> object:
    pixels = {"bgr8": image, "rgb8": image[:, :, ::-1], "mono8": image[:, :, :1]}.get(
        encoding, image
    )
    h, w, c = pixels.shape
    step = w * c + 3  # padded rows
    data = np.zeros((h, step), np.uint8)
    data[:, : w * c] = pixels.reshape(h, w * c)
    return types[IMAGE](
        header=header(types, seq, t, "camera"),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=step,
        data=data.reshape(-1),
    )


def compressed(
    types: Mapping[str, Any], seq: int | None, *, t: int, data: NDArray[np.uint8], fmt: str
) -> object:
    return types[COMPRESSED](header=header(types, seq, t, "camera"), format=fmt, data=data)


def png(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    ok, data = cv2.imencode(".png", image)
    assert ok
    return np.asarray(data, np.uint8).reshape(-1)


def truth_message(
    types: Mapping[str, Any], seq: int | None, *, t: int, points: NDArray[np.float64]
) -> object:
    poses = [
        types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=x, y=y, z=z),
            orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        for x, y, z in points.reshape(-1, 3).tolist()
    ]
    return types[POSES](header=header(types, seq, t, "laser"), poses=poses)


Build = Callable[..., object]


def topic(name: str, msgtype: str, stamps_ns: list[int], build: Build, **kw: Any) -> BagTopic:
    def messages() -> Iterator[tuple[int, MessageBuilder]]:
        for k, t in enumerate(stamps_ns):
            extra = {key: value(k) if callable(value) else value for key, value in kw.items()}
            yield t, partial(build, t=t, **extra)

    return BagTopic(name, msgtype, messages())


SCAN_NS = [1_000_000_000 + k * 100_000_000 for k in range(5)]  # 1.0 .. 1.4 s
IMAGE_NS = [t + 10_000_000 for t in SCAN_NS[1:]] + [3_000_000_000]  # scan 0 and the last unpaired


def sim_bag(path: Path) -> Path:
    """A ROS 1 bag like the simulator's: scans, PNG CompressedImages and the true keypoints."""
    write_bag(
        path,
        [
            topic("/scan", LASERSCAN, SCAN_NS, scan_message),
            topic(
                "/camera/image/compressed",
                COMPRESSED,
                IMAGE_NS,
                compressed,
                data=lambda k: png(picture(k)),
                fmt="png",
            ),
            topic(
                TRUTH_TOPIC,
                POSES,
                IMAGE_NS,
                truth_message,
                points=lambda k: np.full((4, 3), float(k)),
            ),
        ],
    )
    return path


def test_a_bag_streams_its_pairs_with_images_and_truth(tmp_path: Path) -> None:
    path = sim_bag(tmp_path / "sim.bag")
    assert topic_types(path) == {
        "/scan": LASERSCAN,
        "/camera/image/compressed": COMPRESSED,
        TRUTH_TOPIC: POSES,
    }
    recording = open_recording(path, max_sync_s=0.05)
    assert recording.kind == "bag"
    assert recording.source == "bag"
    assert (recording.scan_topic, recording.image_topic) == ("/scan", "/camera/image/compressed")
    np.testing.assert_array_equal(recording.sync.unmatched_scans, [0])
    np.testing.assert_array_equal(recording.sync.unmatched_images, [4])
    pairs = list(recording.pairs())
    assert len(pairs) == 4
    for k, (scan, frame) in enumerate(pairs):
        assert scan.stamp == pytest.approx(SCAN_NS[k + 1] * 1e-9)
        assert frame.stamp == pytest.approx(IMAGE_NS[k] * 1e-9)
        np.testing.assert_array_equal(frame.image, picture(k))
        assert frame.truth is not None
        np.testing.assert_array_equal(frame.truth, np.full((1, 4, 3), float(k)))
    resumed = list(recording.pairs(start=3))
    assert len(resumed) == 1
    np.testing.assert_array_equal(resumed[0][1].image, picture(3))


@pytest.mark.parametrize("encoding", ["bgr8", "rgb8", "mono8"])
def test_raw_images_of_a_ros2_bag_decode_to_bgr(tmp_path: Path, encoding: str) -> None:
    stamps = SCAN_NS[:2]
    path = tmp_path / "ros2"
    write_bag(
        path,
        [
            topic("/scan", LASERSCAN, stamps, scan_message),
            topic("/cam", IMAGE, stamps, raw_image, image=picture, encoding=encoding),
        ],
    )
    recording = open_recording(path, max_sync_s=0.05)
    frames = [frame for _, frame in recording.pairs()]
    assert [f.truth for f in frames] == [None, None]
    expected = picture(1)
    if encoding == "mono8":
        expected = np.repeat(expected[:, :, :1], 3, axis=2)
    np.testing.assert_array_equal(frames[1].image, expected)


def test_a_bag_without_an_image_topic_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "scans.bag"
    write_bag(path, [topic("/scan", LASERSCAN, SCAN_NS, scan_message)])
    with pytest.raises(DataFileError, match=r"scans\.bag: no Image or CompressedImage topic"):
        open_recording(path, max_sync_s=0.05)


def test_two_image_topics_need_a_choice(tmp_path: Path) -> None:
    path = tmp_path / "two.bag"
    images = {"data": lambda k: png(picture(k)), "fmt": "png"}
    write_bag(
        path,
        [
            topic("/scan", LASERSCAN, SCAN_NS, scan_message),
            topic("/a", COMPRESSED, SCAN_NS, compressed, **images),
            topic("/b", COMPRESSED, SCAN_NS, compressed, **images),
        ],
    )
    with pytest.raises(DataFileError, match=r"2 image topics: /a, /b; choose one"):
        open_recording(path, max_sync_s=0.05)
    assert open_recording(path, max_sync_s=0.05, image_topic="/b").image_topic == "/b"
    with pytest.raises(DataFileError, match=r"image topic '/scan' has type .*LaserScan"):
        open_recording(path, max_sync_s=0.05, image_topic="/scan")


def test_an_undecodable_image_names_the_topic_and_message(tmp_path: Path) -> None:
    path = tmp_path / "bad.bag"
    junk = np.frombuffer(b"not a jpeg at all", np.uint8)
    write_bag(
        path,
        [
            topic("/scan", LASERSCAN, SCAN_NS, scan_message),
            topic("/cam", COMPRESSED, SCAN_NS, compressed, data=junk, fmt="jpeg"),
        ],
    )
    recording = open_recording(path, max_sync_s=0.05)
    with pytest.raises(DataFileError, match=r"bad\.bag: topic /cam message 0: .*does not decode"):
        list(recording.pairs())


@pytest.mark.parametrize(
    ("build", "extra", "error"),
    [
        (raw_image, {"image": picture(0), "encoding": "bgra16"}, "unknown Image encoding 'bgra16'"),
        (compressed, {"data": png(picture(0)), "fmt": "qoi"}, "unknown CompressedImage format"),
    ],
)
def test_unknown_encodings_are_named(
    tmp_path: Path, build: Build, extra: dict[str, Any], error: str
) -> None:
    path = tmp_path / "enc.bag"
    msgtype = IMAGE if build is raw_image else COMPRESSED
    write_bag(
        path,
        [
            topic("/scan", LASERSCAN, SCAN_NS[:1], scan_message),
            topic("/cam", msgtype, SCAN_NS[:1], build, **extra),
        ],
    )
    with pytest.raises(DataFileError, match=rf"topic /cam message 0: {error}"):
        list(open_recording(path, max_sync_s=0.05).pairs())


def test_truth_with_a_partial_person_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "truth.bag"
    write_bag(
        path,
        [
            topic("/scan", LASERSCAN, SCAN_NS[:1], scan_message),
            topic("/cam", COMPRESSED, SCAN_NS[:1], compressed, data=png(picture(0)), fmt="png"),
            topic(TRUTH_TOPIC, POSES, SCAN_NS[:1], truth_message, points=np.zeros((3, 3))),
        ],
    )
    with pytest.raises(DataFileError, match=r"/sim/keypoints message 0: 3 poses; expected 4"):
        open_recording(path, max_sync_s=0.05)


def scans(stamps_ns: list[int]) -> list[Scan]:
    return [
        SPEC.make_scan(np.full(SPEC.n_beams, 4.0, np.float32), stamp=t * 1e-9) for t in stamps_ns
    ]


@pytest.mark.parametrize("names", ["seconds", "nanoseconds"])
def test_a_folder_recording(tmp_path: Path, names: str) -> None:
    folder = tmp_path / "run"
    (folder / "images").mkdir(parents=True)
    write_scan_file(folder / "scans.npz", scans(SCAN_NS))
    for k, t in enumerate(IMAGE_NS):
        stem = f"{t // 10**9}.{t % 10**9:09d}" if names == "seconds" else str(t)
        suffix = ".png" if k % 2 else ".jpg"
        cv2.imwrite(str(folder / "images" / f"{stem}{suffix}"), picture(k))
    (folder / "images" / "notes.txt").write_text("not an image")
    recording = open_recording(folder, max_sync_s=0.05)
    assert recording.kind == "folder"
    assert recording.source == "file"
    pairs = list(recording.pairs())
    assert len(pairs) == 4
    assert pairs[1][1].stamp == pytest.approx(IMAGE_NS[1] * 1e-9)
    np.testing.assert_array_equal(pairs[1][1].image, picture(1))  # PNG: lossless
    assert pairs[0][1].image.shape == (30, 40, 3)


def test_folder_errors(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    folder.mkdir()
    with pytest.raises(DataFileError, match=r"no scans\.csv, scans\.npz or scans/"):
        open_recording(folder, max_sync_s=0.05)
    write_scan_file(folder / "scans.npz", scans(SCAN_NS))
    with pytest.raises(DataFileError, match=r"images: no images"):
        open_recording(folder, max_sync_s=0.05)
    (folder / "images").mkdir()
    (folder / "images" / "frame7.png").write_bytes(b"x")
    with pytest.raises(
        DataFileError, match=r"frame7\.png: image name 'frame7\.png' is not a stamp"
    ):
        open_recording(folder, max_sync_s=0.05)
    (folder / "images" / "frame7.png").unlink()
    (folder / "images" / "1.1.png").write_bytes(b"broken")
    with pytest.raises(DataFileError, match=r"1\.1\.png: not a readable image"):
        list(open_recording(folder, max_sync_s=0.05).pairs())
    with pytest.raises(DataFileError, match=r"a folder recording has no topics"):
        open_recording(folder, max_sync_s=0.05, image_topic="/cam")


def test_clouds_and_images_without_stamps_pair_by_frame_number(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    for name in ("scans", "images", "keypoints"):
        (folder / name).mkdir(parents=True)
    for k in (3, 4, 5, 7):
        ranges = np.full(SPEC.n_beams, 2.0 + k / 2, np.float32)
        write_cloud_file(folder / "scans" / f"{k:06d}.ply", SPEC.make_scan(ranges))
    for k in (4, 5, 6, 7):  # image 6 has no scan, scan 3 no image
        cv2.imwrite(str(folder / "images" / f"{k:06d}.png"), picture(k))
    np.save(folder / "keypoints" / "000005.npy", np.ones((1, 4, 3)))
    recording = open_recording(folder, max_sync_s=0.05)
    assert recording.by_number
    pairs = list(recording.pairs())
    assert [float(np.nanmax(s.ranges)) for s, _ in pairs] == [4.0, 4.5, 5.5]
    assert [f.stamp for _, f in pairs] == [4.0, 5.0, 7.0]
    np.testing.assert_array_equal(pairs[2][1].image, picture(7))
    assert pairs[1][1].truth is not None
    assert pairs[0][1].truth is None
    assert recording.sync.unmatched_scans.tolist() == [0]
    assert recording.sync.unmatched_images.tolist() == [2]
    assert recording.describe_stamps() == "scans numbered 3..7 (4), images numbered 4..7 (4)"


def test_the_sync_description_shows_the_stamps_read(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    (folder / "images").mkdir(parents=True)
    write_scan_file(folder / "scans.npz", scans([1_000_000_000, 2_000_000_000]))
    cv2.imwrite(str(folder / "images" / "100.5.png"), picture(0))
    recording = open_recording(folder, max_sync_s=0.05)
    assert recording.sync.n_pairs == 0
    assert recording.describe_stamps() == (
        "scans stamped 1.000..2.000 s (2), images stamped 100.500..100.500 s (1)"
    )
