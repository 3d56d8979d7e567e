"""Pair records by their time stamps: scans with images one to one, stamps with their nearest scan.

Each scan is paired with the nearest image in time, within ``max_sync_s``, and every image with at
most one scan: candidate pairs are taken in order of their time offset (ties: earlier scan, then
earlier image), and a pair is kept when neither its scan nor its image is taken yet. Scans and
images left without a partner are returned, so that callers count and report them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import DataFileError

__all__ = ["SyncResult", "nearest_by_stamp", "pair_by_stamp"]


@dataclass(frozen=True)
class SyncResult:
    """Scan-image pairs and what was left over.

    Attributes:
        scan: Index of the scan of each pair, ascending, shape (n_pairs,).
        image: Index of the image of each pair, shape (n_pairs,).
        offset_s: Image stamp minus scan stamp of each pair (s), shape (n_pairs,).
        unmatched_scans: Indices of the scans without an image, ascending.
        unmatched_images: Indices of the images without a scan, ascending.
    """

    scan: NDArray[np.int64]
    image: NDArray[np.int64]
    offset_s: NDArray[np.float64]
    unmatched_scans: NDArray[np.int64]
    unmatched_images: NDArray[np.int64]

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            getattr(self, name).setflags(write=False)

    @property
    def n_pairs(self) -> int:
        """Number of pairs."""
        return int(self.scan.size)


def _stamps(values: ArrayLike, what: str) -> NDArray[np.float64]:
    stamps = np.asarray(values, np.float64).reshape(-1)
    if not np.isfinite(stamps).all():
        bad = int(np.argmax(~np.isfinite(stamps)))
        msg = f"{what} stamp {bad} is {stamps[bad]}; stamps must be finite seconds"
        raise DataFileError(msg)
    return stamps


def pair_by_stamp(scan_stamps: ArrayLike, image_stamps: ArrayLike, max_sync_s: float) -> SyncResult:
    """Pair scans with images one to one, nearest in time first, within a tolerance.

    Args:
        scan_stamps: Stamp of each scan (s), shape (n_scans,), in any order.
        image_stamps: Stamp of each image (s), shape (n_images,), in any order.
        max_sync_s: Largest time offset of a pair (s).

    Returns:
        The pairs, ordered by scan index, and the unmatched scans and images.

    Raises:
        DataFileError: If a stamp is not finite.
    """
    scans = _stamps(scan_stamps, "scan")
    images = _stamps(image_stamps, "image")
    order = np.argsort(images, kind="stable")
    sorted_images = images[order]
    lo = np.searchsorted(sorted_images, scans - max_sync_s, side="left")
    hi = np.searchsorted(sorted_images, scans + max_sync_s, side="right")
    counts = hi - lo
    scan_of = np.repeat(np.arange(scans.size), counts)
    first = np.repeat(lo - np.cumsum(counts) + counts, counts)
    image_of = order[first + np.arange(scan_of.size)]
    gap = np.abs(images[image_of] - scans[scan_of])
    keep = gap <= max_sync_s
    scan_of, image_of, gap = scan_of[keep], image_of[keep], gap[keep]
    scan_used = np.zeros(scans.size, bool)
    image_used = np.zeros(images.size, bool)
    pairs: list[tuple[int, int]] = []
    for k in np.lexsort((image_of, scan_of, gap)).tolist():
        s, i = int(scan_of[k]), int(image_of[k])
        if not (scan_used[s] or image_used[i]):
            scan_used[s] = image_used[i] = True
            pairs.append((s, i))
    pairs.sort()
    paired = np.array(pairs, np.int64).reshape(-1, 2)
    return SyncResult(
        scan=paired[:, 0].copy(),
        image=paired[:, 1].copy(),
        offset_s=images[paired[:, 1]] - scans[paired[:, 0]],
        unmatched_scans=np.flatnonzero(~scan_used).astype(np.int64),
        unmatched_images=np.flatnonzero(~image_used).astype(np.int64),
    )


def nearest_by_stamp(
    scan_stamps: NDArray[np.float64], stamps: NDArray[np.float64], tolerance_s: float
) -> NDArray[np.int64]:
    """Find, for each stamp, the scan nearest to it in time (several stamps may share a scan).

    Args:
        scan_stamps: Stamps of the scans (s), shape (n,), in any order.
        stamps: Stamps to pair (s), shape (m,).
        tolerance_s: Largest time between a stamp and its scan (s).

    Returns:
        For each stamp, the index into ``scan_stamps`` of its nearest scan, or -1 when none
        lies within ``tolerance_s``; shape (m,).
    """
    if scan_stamps.size == 0:
        return np.full(stamps.size, -1, np.int64)
    order = np.argsort(scan_stamps, kind="stable")
    sorted_stamps = scan_stamps[order]
    after = np.searchsorted(sorted_stamps, stamps)
    left = np.clip(after - 1, 0, sorted_stamps.size - 1)
    right = np.clip(after, 0, sorted_stamps.size - 1)
    is_right = np.abs(sorted_stamps[right] - stamps) < np.abs(stamps - sorted_stamps[left])
    nearest = np.where(is_right, right, left)
    paired = order[nearest].astype(np.int64)
    return np.where(np.abs(sorted_stamps[nearest] - stamps) <= tolerance_s, paired, -1)
