"""Labelling recordings: laser scans and camera images read as synchronised (Scan, Frame) pairs.

Two kinds of recording (layouts also in ``docs/formats.md``):

* **A bag** (ROS 1 ``.bag``, ROS 2 bag folder, or its ``.db3``/``.mcap``) with one
  ``sensor_msgs/LaserScan`` topic and one ``sensor_msgs/Image`` (``bgr8``, ``rgb8``, ``mono8``)
  or ``sensor_msgs/CompressedImage`` (jpeg, png) topic; each is taken by name, or as the only one
  of its kind. A simulator's bag may also hold ``/sim/keypoints`` (``geometry_msgs/PoseArray``,
  4 poses per person: left knee, right knee, left ankle, right ankle in the laser frame); the
  message with an image's stamp becomes that frame's ``truth``. A stamp is the header stamp, or
  the bag time where the header stamp is zero.
* **A folder** ``DIR`` with ``DIR/scans.csv`` or ``DIR/scans.npz`` (legdet's scan files,
  :mod:`legdet.io.files`) or ``DIR/scans/`` (a folder of ``.ply`` / ``.pcd`` point clouds named
  by frame number, :mod:`legdet.io.cloudfiles`), and images ``DIR/images/<stamp>.png`` (or
  ``.jpg``, ``.jpeg``), each named by its stamp: in seconds with a decimal point
  (``1700000000.125.png``) or in integer nanoseconds (``1700000000125000000.png``).
  **Without stamps** (every scan's stamp is 0, as in point-cloud files without a ``stamp``
  comment), images are named by frame number instead (``000123.png``) and pair with the scan of
  the same number: the point cloud's frame number, or the scan's index in a scan file. The frame
  number then stands in for the stamps (a frame's ``stamp`` is its number, in s). Optionally
  ``DIR/keypoints/<image name>.npy``: the simulator's true knees and ankles of that image,
  (n_people, 4, 3) float, as ``/sim/keypoints`` in a bag.

Opening a recording reads only the stamps; :meth:`LabellingRecording.pairs` then streams the
pairs (:func:`~legdet.io.sync.pair_by_stamp`), decoding one image at a time.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np
from numpy.typing import NDArray

from legdet.autolabel.keypoints import Frame
from legdet.config import PointCloudConfig
from legdet.errors import DataFileError
from legdet.io.bags import read_messages, read_scans, scan_topics, topic_types
from legdet.io.cloudfiles import frame_number, read_cloud_folder
from legdet.io.files import read_scan_file
from legdet.io.sync import SyncResult, pair_by_stamp
from legdet.sensors.laser import Scan

__all__ = [
    "IMAGE",
    "IMAGE_SUFFIXES",
    "IMAGE_TYPES",
    "TRUTH_TOPIC",
    "LabellingRecording",
    "decode_image",
    "open_recording",
]

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
IMAGE_TYPES = (IMAGE, COMPRESSED_IMAGE)
"""Message types of a camera topic."""

TRUTH_TOPIC = "/sim/keypoints"
"""The simulator's true knees and ankles per image (``geometry_msgs/PoseArray``)."""

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
"""Image files of a folder recording."""

_CHANNELS = {"bgr8": 3, "rgb8": 3, "mono8": 1, "8uc3": 3, "8uc1": 1}
_COMPRESSED = re.compile(r"jpe?g|png", re.IGNORECASE)


def _header_ns(message: Any, t_ns: int) -> int:  # noqa: ANN401 - a rosbags dataclass
    stamp = message.header.stamp
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return ns if ns else t_ns


def decode_image(message: Any, msgtype: str, where: str) -> NDArray[np.uint8]:  # noqa: ANN401
    """Decode an Image or CompressedImage message to a BGR uint8 image.

    Args:
        message: The deserialized message.
        msgtype: Its type, one of :data:`IMAGE_TYPES`.
        where: File, topic and message index, for error messages.

    Returns:
        The image, shape (height, width, 3), BGR.

    Raises:
        DataFileError: If the encoding or format is not supported, or the data does not decode.
    """
    data = np.asarray(message.data, np.uint8).reshape(-1)
    if msgtype == COMPRESSED_IMAGE:
        fmt = str(message.format)
        if not _COMPRESSED.search(fmt):
            msg = f"{where}: unknown CompressedImage format {fmt!r}; expected jpeg or png"
            raise DataFileError(msg)
        image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
        if image is None:
            msg = f"{where}: CompressedImage ({fmt!r}, {data.size} bytes) does not decode"
            raise DataFileError(msg)
        return np.ascontiguousarray(image, np.uint8)
    encoding = str(message.encoding)
    channels = _CHANNELS.get(encoding.lower())
    if channels is None:
        msg = f"{where}: unknown Image encoding {encoding!r}; expected bgr8, rgb8 or mono8"
        raise DataFileError(msg)
    h, w, step = int(message.height), int(message.width), int(message.step)
    if h <= 0 or w <= 0 or step < w * channels or data.size < h * step:
        msg = (
            f"{where}: Image {w}x{h} {encoding} with step {step} does not fit its "
            f"{data.size} bytes of data"
        )
        raise DataFileError(msg)
    pixels = data[: h * step].reshape(h, step)[:, : w * channels].reshape(h, w, channels)
    if channels == 1:
        pixels = np.repeat(pixels, 3, axis=2)
    elif encoding.lower() == "rgb8":
        pixels = pixels[:, :, ::-1]
    return np.ascontiguousarray(pixels)


def _truth(message: Any, where: str) -> NDArray[np.float64]:  # noqa: ANN401
    poses = message.poses
    if len(poses) % 4:
        msg = f"{where}: {len(poses)} poses; expected 4 per person (knees, then ankles)"
        raise DataFileError(msg)
    xyz = [(p.position.x, p.position.y, p.position.z) for p in poses]
    return np.array(xyz, np.float64).reshape(-1, 4, 3)


def _image_topic(path: Path, types: dict[str, str], topic: str | None) -> str:
    images = sorted(t for t, kind in types.items() if kind in IMAGE_TYPES)
    listed = ", ".join(images) or "none"
    if topic is not None:
        if types.get(topic) not in IMAGE_TYPES:
            what = f"has type {types[topic]}" if topic in types else "does not exist"
            msg = f"{path}: image topic {topic!r} {what}; image topics: {listed}"
            raise DataFileError(msg)
        return topic
    if len(images) != 1:
        kinds = "Image or CompressedImage"
        msg = (
            f"{path}: no {kinds} topic; topics: "
            + ", ".join(f"{t} ({k})" for t, k in sorted(types.items()))
            if not images
            else f"{path}: {len(images)} image topics: {listed}; choose one by name"
        )
        raise DataFileError(msg)
    return images[0]


def _stamp_of_name(path: Path) -> int:
    """Stamp (ns) of an image file named by its stamp in seconds (with a point) or ns."""
    stem = path.stem
    try:
        if re.fullmatch(r"\d+", stem):
            return int(stem)
        if re.fullmatch(r"\d*\.\d*", stem) and stem != ".":
            whole, _, frac = stem.partition(".")
            return int(whole or 0) * 1_000_000_000 + int((frac + "0" * 9)[:9])
    except ValueError:
        pass
    msg = (
        f"{path}: image name {path.name!r} is not a stamp; name images by their stamp in "
        "seconds with a decimal point (1700000000.125.png) or in integer nanoseconds"
    )
    raise DataFileError(msg)


def _advance(items: Iterator[tuple[int, Any]], index: int | None, path: Path, what: str) -> Any:  # noqa: ANN401 - an item of either stream
    """Return the item ``index`` (or the next one, with its index) of an enumerated stream."""
    for k, item in items:
        if index is None:
            return k, item
        if k == index:
            return item
    msg = f"{path}: {what} {index} is missing on the second reading; was the recording changed?"
    raise DataFileError(msg)


@dataclass(frozen=True)
class LabellingRecording:
    """A recording opened for labelling: its stamps and their pairing.

    Attributes:
        path: The bag or folder.
        kind: ``bag`` or ``folder``.
        scan_topic: The LaserScan topic (None for a folder).
        image_topic: The image topic (None for a folder).
        scan_stamps: Stamp of every scan (s), in file order; its frame number where
            ``by_number``.
        image_stamps: Stamp of every image (s), in file order; its frame number where
            ``by_number``.
        sync: The pairing of scans and images.
        by_number: Scans and images are paired by frame number (the scans have no stamps).
    """

    path: Path
    kind: Literal["bag", "folder"]
    scan_topic: str | None
    image_topic: str | None
    scan_stamps: NDArray[np.float64]
    image_stamps: NDArray[np.float64]
    sync: SyncResult
    _image_ns: NDArray[np.int64] = field(repr=False)
    by_number: bool = False
    _image_files: tuple[Path, ...] = field(default=(), repr=False)
    _scan_file: Path | None = field(default=None, repr=False)
    _cloud: PointCloudConfig = field(default_factory=PointCloudConfig, repr=False)
    _truth: dict[int, NDArray[np.float64]] = field(default_factory=dict, repr=False)

    @property
    def source(self) -> str:
        """Kind of source for the feature table: ``bag`` or ``file``."""
        return "bag" if self.kind == "bag" else "file"

    def _scans(self) -> Iterator[Scan]:
        if self._scan_file is not None:
            return _folder_scans(self._scan_file, self._cloud)
        return read_scans(self.path, self.scan_topic, self._cloud)

    def describe_stamps(self) -> str:
        """Say what the pairing read: the range and count of the scan and image stamps."""

        def span(values: NDArray[np.float64], what: str) -> str:
            if values.size == 0:
                return f"no {what}"
            if self.by_number:
                return f"{what} numbered {values.min():.0f}..{values.max():.0f} ({values.size})"
            return f"{what} stamped {values.min():.3f}..{values.max():.3f} s ({values.size})"

        return f"{span(self.scan_stamps, 'scans')}, {span(self.image_stamps, 'images')}"

    def pairs(self, start: int = 0) -> Iterator[tuple[Scan, Frame]]:
        """Yield the synchronised (scan, frame) pairs in scan order, one image in memory at a time.

        Args:
            start: Number of pairs to skip (not decoded), to resume an interrupted run.

        Yields:
            The scan and its frame (image, stamp, and the simulator's truth where present).

        Raises:
            DataFileError: If a file or an image cannot be read or decoded.
        """
        wanted = list(
            zip(self.sync.scan[start:].tolist(), self.sync.image[start:].tolist(), strict=True)
        )
        if not wanted:
            return
        needed = {i for _, i in wanted}
        scans = enumerate(self._scans())
        images = self._raw_images()
        buffer: dict[int, Any] = {}
        for s, i in wanted:
            scan = _advance(scans, s, self.path, "scan")
            while i not in buffer:
                k, raw = _advance(images, None, self.path, "image")
                if k in needed:
                    buffer[k] = raw
            image = self._decode(i, buffer.pop(i))
            stamp_ns = int(self._image_ns[i])
            stamp = float(self.image_stamps[i]) if self.by_number else stamp_ns * 1e-9
            yield scan, Frame(image, stamp, truth=self._truth.get(stamp_ns))

    def _raw_images(self) -> Iterator[tuple[int, Any]]:
        if self.kind == "folder":
            yield from enumerate(self._image_files)
            return
        topic = str(self.image_topic)
        kind = topic_types(self.path)[topic]
        for k, (_, message) in enumerate(read_messages(self.path, topic)):
            yield k, (kind, message)

    def _decode(self, index: int, raw: Any) -> NDArray[np.uint8]:  # noqa: ANN401
        if self.kind == "folder":
            path = Path(raw)
            try:
                data = np.fromfile(path, np.uint8)
            except OSError as err:
                msg = f"{path}: cannot read image: {err.strerror or err}"
                raise DataFileError(msg) from err
            image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
            if image is None:
                msg = f"{path}: not a readable image ({data.size} bytes)"
                raise DataFileError(msg)
            return np.ascontiguousarray(image, np.uint8)
        kind, message = raw
        where = f"{self.path}: topic {self.image_topic} message {index}"
        return decode_image(message, kind, where)


def _folder_scans(source: Path, cloud: PointCloudConfig) -> Iterator[Scan]:
    if source.is_dir():
        return (item.scan for item in read_cloud_folder(source, cloud))
    return read_scan_file(source)


def _open_bag(
    path: Path,
    scan_topic: str | None,
    image_topic: str | None,
    max_sync_s: float,
    cloud: PointCloudConfig,
) -> LabellingRecording:
    types = topic_types(path)
    images = _image_topic(path, types, image_topic)
    scans = read_scans(path, scan_topic, cloud)
    scan_stamps = np.array([s.stamp for s in scans], np.float64)
    chosen_scan = scan_topic or scan_topics(path)[0]
    image_ns = np.array(
        [_header_ns(m, t) for t, m in read_messages(path, images)], np.int64
    ).reshape(-1)
    truth: dict[int, NDArray[np.float64]] = {}
    if TRUTH_TOPIC in types:
        for k, (t, message) in enumerate(read_messages(path, TRUTH_TOPIC)):
            truth[_header_ns(message, t)] = _truth(message, f"{path}: {TRUTH_TOPIC} message {k}")
    image_stamps = image_ns.astype(np.float64) * 1e-9
    return LabellingRecording(
        path=path,
        kind="bag",
        scan_topic=chosen_scan,
        image_topic=images,
        scan_stamps=scan_stamps,
        image_stamps=image_stamps,
        sync=pair_by_stamp(scan_stamps, image_stamps, max_sync_s),
        _image_ns=image_ns,
        _truth=truth,
        _cloud=cloud,
    )


def _open_folder(path: Path, max_sync_s: float, cloud: PointCloudConfig) -> LabellingRecording:
    names = ("scans.csv", "scans.npz", "scans")
    scan_files = [path / name for name in names if (path / name).exists()]
    if len(scan_files) != 1:
        found = (
            " and ".join(p.name for p in scan_files)
            if scan_files
            else "no scans.csv, scans.npz or scans/"
        )
        msg = (
            f"{path}: {found}; a folder recording holds one scan file (or a scans/ folder of "
            "point clouds) and images/"
        )
        raise DataFileError(msg)
    folder = path / "images"
    files = (
        [p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES]
        if folder.is_dir()
        else []
    )
    if not files:
        msg = f"{folder}: no images ({', '.join(IMAGE_SUFFIXES)}) named by stamp or frame number"
        raise DataFileError(msg)
    source = scan_files[0]
    if source.is_dir():
        items = list(read_cloud_folder(source, cloud))
        scan_stamps = np.array([item.scan.stamp for item in items], np.float64)
        numbers = np.array([item.frame for item in items], np.float64)
    else:
        scan_stamps = np.array([s.stamp for s in read_scan_file(source)], np.float64)
        numbers = np.arange(scan_stamps.size, dtype=np.float64)
    by_number = bool(scan_stamps.size) and not scan_stamps.any()
    if by_number:
        numbered = sorted((frame_number(p), p) for p in files)
        image_ns = np.array([n for n, _ in numbered], np.int64)  # keys the truth
        image_stamps = image_ns.astype(np.float64)
        scan_stamps, max_sync_s = numbers, 0.25  # equal numbers pair, one to one
    else:
        numbered = sorted((_stamp_of_name(p), p) for p in files)
        image_ns = np.array([ns for ns, _ in numbered], np.int64)
        image_stamps = image_ns.astype(np.float64) * 1e-9
    return LabellingRecording(
        path=path,
        kind="folder",
        scan_topic=None,
        image_topic=None,
        scan_stamps=scan_stamps,
        image_stamps=image_stamps,
        sync=pair_by_stamp(scan_stamps, image_stamps, max_sync_s),
        _image_ns=image_ns,
        by_number=by_number,
        _image_files=tuple(p for _, p in numbered),
        _scan_file=source,
        _cloud=cloud,
        _truth=_folder_truth(path / "keypoints", numbered),
    )


def _folder_truth(folder: Path, images: list[tuple[int, Path]]) -> dict[int, NDArray[np.float64]]:
    """Read the optional true keypoints of a folder recording, by image key."""
    truth: dict[int, NDArray[np.float64]] = {}
    if not folder.is_dir():
        return truth
    for key, image in images:
        path = folder / f"{image.stem}.npy"
        if not path.is_file():
            continue
        try:
            points = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as err:
            msg = f"{path}: not a readable .npy array: {err}"
            raise DataFileError(msg) from err
        if points.ndim != 3 or points.shape[1:] != (4, 3) or points.dtype.kind != "f":
            msg = (
                f"{path}: keypoints of shape {points.shape} dtype {points.dtype}; expected "
                "(n_people, 4, 3) float (knees, then ankles, laser frame)"
            )
            raise DataFileError(msg)
        truth[key] = points.astype(np.float64)
    return truth


def open_recording(
    path: Path,
    *,
    max_sync_s: float,
    scan_topic: str | None = None,
    image_topic: str | None = None,
    cloud: PointCloudConfig | None = None,
) -> LabellingRecording:
    """Open a bag or folder recording: read its stamps and pair scans with images.

    Args:
        path: A bag (``.bag``, ROS 2 folder, ``.db3``/``.mcap``) or a folder recording.
        max_sync_s: Largest time offset of a scan-image pair (s).
        scan_topic: LaserScan or PointCloud2 topic of a bag (default: the only one).
        image_topic: Image or CompressedImage topic of a bag (default: the only one).
        cloud: How point clouds become beam grids (default ``PointCloudConfig()``).

    Returns:
        The recording, ready to stream its pairs.

    Raises:
        DataFileError: If the path is neither kind, a topic is missing or cannot be chosen, or a
            file is unreadable; topics given for a folder.
    """
    path = Path(path)
    cloud = cloud or PointCloudConfig()
    is_folder = path.is_dir() and not (path / "metadata.yaml").is_file()
    if not is_folder:
        return _open_bag(path, scan_topic, image_topic, max_sync_s, cloud)
    if scan_topic is not None or image_topic is not None:
        msg = f"{path}: a folder recording has no topics, got {scan_topic or image_topic!r}"
        raise DataFileError(msg)
    return _open_folder(path, max_sync_s, cloud)
