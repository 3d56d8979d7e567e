"""Leg probabilities over the last scans: a segment must stay leg-like to be a leg.

One scan's segment of a leg and one of a chair leg can look alike, and a segment's probability
wavers from scan to scan with the few points it has. :class:`LegHistory` replaces each segment's
probability by the mean over the segment and the segments it continues in the scans before it:

- a segment **continues** the nearest segment of the previous scan (centroids in the laser
  frame) when that lies within ``history_radius_m``; a walking leg moves up to about 0.4 m
  between scans at 7.5 Hz;
- the mean runs over at most ``history_scans`` scans in all, this one included (1: this scan
  only, no history);
- the history starts again when a scan is not later than the previous one, or more than
  ``history_gap_s`` later (a recording cut into pieces, a bag played again). A scan without
  segments leaves the history as it is.

A mean of probabilities stays in [0, 1], and a segment seen for the first time keeps its own.
Nothing here looks at motion, so a person who stands still keeps his probability. The detector
(:class:`legdet.detect.LegDetector`) keeps one history per laser (``frame_id``); the real-data
scoreboard applies the same to the rows of a feature table (:func:`smooth_rows`), so that its
figures are those of the detector.
"""

from __future__ import annotations

from typing import NamedTuple, TypeVar

import numpy as np
from numpy.typing import NDArray

from legdet.config import DetectConfig
from legdet.features.table import FeatureTable
from legdet.jit import compiled

__all__ = ["HistorySettings", "LegHistory", "smooth_rows"]

F = TypeVar("F", np.float32, np.float64)


class HistorySettings(NamedTuple):
    """How far back a segment's leg probability is averaged (from a ``DetectConfig``)."""

    scans: int
    """Scans averaged over, this one included (1: none before it)."""
    radius_m: float
    """A segment continues the nearest segment of the previous scan within this distance (m)."""
    gap_s: float
    """The history starts again after a pause longer than this (s)."""

    @classmethod
    def of(cls, config: DetectConfig) -> HistorySettings:
        """The history settings of a detection config."""
        return cls(config.history_scans, config.history_radius_m, config.history_gap_s)


class LegHistory:
    """The leg probabilities of the last scans of one laser, and what each segment continues."""

    def __init__(self, settings: HistorySettings) -> None:
        """Start with no history.

        Args:
            settings: How far back to average.
        """
        self.settings = settings
        self._stamp = -np.inf
        self._x = np.zeros(0)
        self._y = np.zeros(0)
        self._chains = np.zeros((0, settings.scans))  # a row per segment; NaN: none that far back

    def reset(self) -> None:
        """Forget every scan seen so far."""
        self._stamp = -np.inf
        self._x, self._y = np.zeros(0), np.zeros(0)
        self._chains = np.zeros((0, self.settings.scans))

    def update(
        self,
        stamp: float,
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        probability: NDArray[F],
    ) -> NDArray[F]:
        """Add one scan's segments, by their centroids; their probabilities averaged.

        Args:
            stamp: The scan's time (s).
            x: Centroid x of each segment, laser frame (m), shape (n,).
            y: Centroid y (m).
            probability: Each segment's leg probability in this scan, shape (n,); the result
                has its dtype.

        Returns:
            The averaged probabilities, shape (n,), in [0, 1].
        """
        one_point_each = np.arange(x.size + 1, dtype=np.int64)  # a point's centroid is itself
        return self.update_points(stamp, x, y, one_point_each, probability)

    def update_points(
        self,
        stamp: float,
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        offsets: NDArray[np.int64],
        probability: NDArray[F],
    ) -> NDArray[F]:
        """Add one scan's segments, by their points (the detector's); as :meth:`update`.

        Args:
            stamp: The scan's time (s).
            x: x of the segments' points (m), segment after segment.
            y: y of the points (m).
            offsets: Segment starts, shape (n + 1,).
            probability: Each segment's leg probability in this scan, shape (n,); the result
                has its dtype.

        Returns:
            The averaged probabilities, shape (n,), in [0, 1].
        """
        if self.settings.scans <= 1 or probability.size == 0:
            return probability
        dt = stamp - self._stamp
        goes_on = self._x.size > 0 and 0.0 < dt <= self.settings.gap_s
        self._x, self._y, self._chains, mean = _extend(
            x,
            y,
            offsets,
            probability,
            self._x,
            self._y,
            self._chains,
            self.settings.radius_m if goes_on else -1.0,
        )
        self._stamp = stamp
        return mean


@compiled
def _extend(
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    offsets: NDArray[np.int64],
    p: NDArray[F],
    prev_x: NDArray[np.float64],
    prev_y: NDArray[np.float64],
    prev_chains: NDArray[np.float64],
    radius: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[F]]:
    """The segments' centroids, chains and mean probabilities.

    A chain is the segment's probability, then its predecessors' (NaN beyond). A segment goes on
    from the nearest previous segment within ``radius`` (none when negative).
    """
    n, k = p.size, prev_chains.shape[1]
    x, y = np.zeros(n), np.zeros(n)
    for i in range(n):
        a, b = offsets[i], offsets[i + 1]
        for m in range(a, b):
            x[i] += px[m]
            y[i] += py[m]
        x[i] /= b - a
        y[i] /= b - a
    chains = np.full((n, k), np.nan)
    mean = np.empty_like(p)
    r2 = radius * radius
    for i in range(n):
        chains[i, 0] = p[i]
        best, nearest = np.inf, -1
        for j in range(prev_x.size):
            d2 = (x[i] - prev_x[j]) ** 2 + (y[i] - prev_y[j]) ** 2
            if d2 <= r2 and d2 < best:
                best, nearest = d2, j
        total, count = float(p[i]), 1
        if radius >= 0.0 and nearest >= 0:
            for m in range(1, k):
                q = prev_chains[nearest, m - 1]
                if np.isnan(q):
                    break
                chains[i, m] = q
                total += q
                count += 1
        mean[i] = total / count
    return x, y, chains, mean


def smooth_rows(
    table: FeatureTable, probability: NDArray[np.floating], settings: HistorySettings
) -> NDArray[np.float64]:
    """Average the leg probabilities of a table's rows over their scans, as the detector does.

    Each recording of the table gets its own :class:`LegHistory`, fed its scans in order (rows
    of a scan: same recording and scan index). A scan whose rows are missing from the table (left
    out of a split) is a pause: the history goes on only across gaps of at most
    ``settings.gap_s``.

    Args:
        table: Rows of whole scans: every segment of each scan the table holds (unknown rows
            too, as the detector sees them).
        probability: Leg probability of each row, shape (n_rows,).
        settings: How far back to average.

    Returns:
        The averaged probability of each row, shape (n_rows,).
    """
    p = np.asarray(probability, np.float64)
    if settings.scans <= 1 or table.n_rows == 0:
        return p.copy()
    out = np.empty_like(p)
    for name in dict.fromkeys(table.recording.tolist()):
        rows = np.flatnonzero(table.recording == name)
        rows = rows[np.argsort(table.scan_index[rows], kind="stable")]
        scan = table.scan_index[rows]
        cuts = np.flatnonzero(np.diff(scan)) + 1
        history = LegHistory(settings)
        for part in np.split(rows, cuts):
            out[part] = history.update(
                float(table.stamp[part[0]]), table.x[part], table.y[part], p[part]
            )
    return out
