"""What a segment was in the last scans: its features and leg probability, averaged over them.

One scan's segment of a leg and one of a chair leg can look alike, and a segment's features and
probability waver from scan to scan with the few points it has. A :class:`LegHistory` follows
each segment back through the scans before it and averages over them:

- a segment **goes on from** the nearest segment of the previous scan (centroids in the laser
  frame) when that lies within ``history_radius_m``; a walking leg moves up to about 0.4 m
  between scans at 7.5 Hz;
- **feature means** (for a model trained on them, ``Manifest.history_features``): each feature
  averaged over the segment and the segments it goes on from, that many scans in all. Columns
  ``history_<feature>`` after the feature set's own (:func:`history_columns`);
- **speed** (for a model trained on it, ``Manifest.history_speed``): how fast the segment's
  centroid moves in the laser frame, over that many scans (:data:`SPEED_COLUMN`, last). A chair
  leg seen by a laser that stands still, or the robot's own frame in its laser's view, does not
  move; a walking leg does. It is the distance from the centroid's mean over those scans to the
  centroid now, over the time from their mean stamp to now (m/s; 0 for a segment seen for the
  first time). On a robot that drives, static things move at its speed in the laser frame;
- **probability means**: the leg probability averaged the same way over ``history_scans`` scans
  (1: this scan only). The leg threshold is applied to the mean;
- the history starts again when a scan is not later than the previous one, or more than
  ``history_gap_s`` later (a recording cut into pieces, a bag played again). A scan without
  segments leaves the history as it is.

A mean of probabilities stays in [0, 1], and a segment seen for the first time keeps its own
values. Only the speed measures motion: a person who stands still has the same means as one who
walks, scan for scan, and a speed near 0, as the static background has. The detector
(:class:`legdet.detect.LegDetector`) keeps one history per laser (``frame_id``); training and the
real-data scoreboard apply the same to the rows of a feature table (:func:`with_history_means`,
:func:`with_history_speed`, :func:`smooth_rows`), so that they see what the detector sees.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from typing import NamedTuple, TypeVar

import numpy as np
from numpy.typing import NDArray

from legdet.config import DetectConfig
from legdet.errors import FeatureError
from legdet.features.table import FeatureTable
from legdet.jit import compiled

__all__ = [
    "HISTORY_PREFIX",
    "SPEED_COLUMN",
    "HistorySettings",
    "LegHistory",
    "history_columns",
    "model_columns",
    "model_rows",
    "smooth_rows",
    "with_history_means",
    "with_history_speed",
]

F = TypeVar("F", np.float32, np.float64)

HISTORY_PREFIX = "history_"
"""Prefix of a feature's column averaged over the segment's last scans."""


SPEED_COLUMN = HISTORY_PREFIX + "speed"
"""The column of a segment's speed over its last scans (m/s), after every other column."""


def history_columns(columns: tuple[str, ...]) -> tuple[str, ...]:
    """The columns of the features' means over the last scans (``history_<feature>``)."""
    return tuple(HISTORY_PREFIX + c for c in columns)


def model_columns(
    columns: tuple[str, ...], history_features: int, history_speed: int
) -> tuple[str, ...]:
    """The columns a model takes: the feature set's, their means (if any), the speed (if any).

    Args:
        columns: The feature set's columns.
        history_features: The manifest's ``history_features`` (0: no means).
        history_speed: The manifest's ``history_speed`` (0: no speed).

    Returns:
        The model's columns, in order.
    """
    means = history_columns(columns) if history_features else ()
    return (*columns, *means, *((SPEED_COLUMN,) if history_speed else ()))


class HistorySettings(NamedTuple):
    """How a segment is followed back and how far its probability is averaged."""

    scans: int
    """Scans the probability is averaged over, this one included (1: none before it)."""
    radius_m: float
    """A segment goes on from the nearest segment of the previous scan within this (m)."""
    gap_s: float
    """The history starts again after a pause longer than this (s)."""

    @classmethod
    def of(cls, config: DetectConfig) -> HistorySettings:
        """The history settings of a detection config."""
        return cls(config.history_scans, config.history_radius_m, config.history_gap_s)


class LegHistory:
    """The last scans of one laser: where its segments were, their features and probabilities.

    Per scan: :meth:`begin` with the segments (which previous segment each goes on from), then
    :meth:`feature_means` (for a model of history features) and :meth:`speeds` (for a model of
    the speed), then :meth:`probability_means`, which closes the scan.
    """

    def __init__(
        self, settings: HistorySettings, feature_scans: int = 0, speed_scans: int = 0
    ) -> None:
        """Start with no history.

        Args:
            settings: How segments are followed back, and the probability's scans.
            feature_scans: Scans the features are averaged over (0: none are).
            speed_scans: Scans the speed is measured over (0: it is not).
        """
        self.settings = settings
        self.feature_scans = feature_scans
        self.speed_scans = speed_scans
        self.reset()

    def reset(self) -> None:
        """Forget every scan seen so far."""
        self._stamp = -np.inf
        self._x, self._y = np.zeros(0), np.zeros(0)
        self._p_chains = np.zeros((0, max(self.settings.scans, 1), 1))
        self._f_chains: NDArray[np.float64] | None = None
        self._pending: tuple[float, NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]
        self._pending_f: NDArray[np.float64] | None = None
        self._m_chains: NDArray[np.float64] | None = None
        self._pending_m: NDArray[np.float64] | None = None
        self._origin = 0.0

    def begin(self, stamp: float, x: NDArray[np.float64], y: NDArray[np.float64]) -> None:
        """Start a scan: its segments, by their centroids, and what each goes on from.

        Args:
            stamp: The scan's time (s).
            x: Centroid x of each segment, laser frame (m), shape (n,)
                (:meth:`legdet.segment.segments.Segments.centroids`).
            y: Centroid y (m).
        """
        dt = stamp - self._stamp
        goes_on = self._x.size > 0 and 0.0 < dt <= self.settings.gap_s
        radius = self.settings.radius_m if goes_on else -1.0
        if not goes_on:  # the speed's stamps count from here: their means keep every digit
            self._origin = stamp
        cx, cy = np.asarray(x, np.float64), np.asarray(y, np.float64)
        self._pending = (stamp, cx, cy, _link(cx, cy, self._x, self._y, radius))
        self._pending_f = self._pending_m = None

    def feature_means(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """The scan's features averaged over each segment's last ``feature_scans`` scans.

        Args:
            values: The features of the scan's segments, shape (n, d).

        Returns:
            Their means, shape (n, d).
        """
        previous, link = self._carried(self._f_chains, self.feature_scans, values.shape[1])
        self._pending_f, means = _chain_means(np.asarray(values, np.float64), link, previous)
        return means

    def speeds(self) -> NDArray[np.float64]:
        """Each segment's speed over its last ``speed_scans`` scans (m/s), shape (n,).

        The distance from the mean of its centroids (its own and those it goes on from) to its
        centroid now, over the time from their mean stamp to now; 0 for a segment seen for the
        first time.
        """
        stamp, cx, cy, _ = self._pending
        previous, link = self._carried(self._m_chains, self.speed_scans, 3)
        now = stamp - self._origin
        where = np.column_stack([cx, cy, np.full(cx.size, now)])
        self._pending_m, means = _chain_means(where, link, previous)
        dt = now - means[:, 2]
        out: NDArray[np.float64] = np.zeros(cx.size)
        moving = dt > 0.0
        out[moving] = np.hypot(cx - means[:, 0], cy - means[:, 1])[moving] / dt[moving]
        return out

    def _carried(
        self, chains: NDArray[np.float64] | None, scans: int, width: int
    ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """The previous scan's chains of ``width`` values and this scan's links into them.

        Where the previous scan kept none of that width (none computed), empty chains and no
        links: every segment starts again.
        """
        link = self._pending[3]
        if chains is None or chains.shape[2] != width:
            empty = np.zeros((self._x.size, max(scans, 1), width))
            return empty, np.full(link.size, -1, np.int64)
        return chains, link

    def probability_means(self, probability: NDArray[F]) -> NDArray[F]:
        """The scan's leg probabilities averaged over ``settings.scans`` scans; closes the scan.

        Args:
            probability: Each segment's leg probability, shape (n,); the result has its dtype.

        Returns:
            The means, shape (n,), in [0, 1].
        """
        stamp, cx, cy, link = self._pending
        if cx.size == 0:  # a scan without segments leaves the history as it is
            return probability
        chains, means = _chain_means(probability.astype(np.float64)[:, None], link, self._p_chains)
        self._stamp, self._x, self._y, self._p_chains = stamp, cx, cy, chains
        self._f_chains, self._m_chains = self._pending_f, self._pending_m
        return means[:, 0].astype(probability.dtype)

    def update(
        self,
        stamp: float,
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        probability: NDArray[F],
    ) -> NDArray[F]:
        """One scan's segments by their centroids and probabilities; the probability means."""
        self.begin(stamp, x, y)
        return self.probability_means(probability)


@compiled
def _link(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    prev_x: NDArray[np.float64],
    prev_y: NDArray[np.float64],
    radius: float,
) -> NDArray[np.int64]:
    """Each centroid's nearest previous centroid within ``radius`` (-1: none; all -1 if < 0)."""
    link = np.full(x.size, -1, np.int64)
    if radius < 0.0:
        return link
    r2 = radius * radius
    for i in range(x.size):
        best = np.inf
        for j in range(prev_x.size):
            d2 = (x[i] - prev_x[j]) ** 2 + (y[i] - prev_y[j]) ** 2
            if d2 <= r2 and d2 < best:
                best, link[i] = d2, j
    return link


@compiled
def _chain_means(
    values: NDArray[np.float64], link: NDArray[np.int64], prev_chains: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Each segment's chain of values (its own, then its predecessors', NaN beyond) and mean.

    ``prev_chains`` (m, k, d) are the previous scan's chains; ``link`` the previous segment each
    goes on from (-1: none).
    """
    n, d = values.shape
    k = prev_chains.shape[1]
    chains = np.full((n, k, d), np.nan)
    means = np.empty((n, d))
    for i in range(n):
        count = 1
        j = link[i]
        if j >= 0:
            while count < k and not np.isnan(prev_chains[j, count - 1, 0]):
                count += 1
        for c in range(d):
            chains[i, 0, c] = values[i, c]
            total = values[i, c]
            for m in range(1, count):
                q = prev_chains[j, m - 1, c]
                chains[i, m, c] = q
                total += q
            means[i, c] = total / count
    return chains, means


def _scans(table: FeatureTable) -> Iterator[tuple[str, NDArray[np.int64]]]:
    """The rows of each scan of each recording, scans in order: (recording, row indices)."""
    for name in dict.fromkeys(table.recording.tolist()):
        rows = np.flatnonzero(table.recording == name)
        rows = rows[np.argsort(table.scan_index[rows], kind="stable")]
        cuts = np.flatnonzero(np.diff(table.scan_index[rows])) + 1
        for part in np.split(rows, cuts):
            yield name, part


def _follow(
    table: FeatureTable, settings: HistorySettings, feature_scans: int, speed_scans: int = 0
) -> Iterator[tuple[LegHistory, NDArray[np.int64]]]:
    """Each scan of each recording begun in that recording's history: (history, its rows)."""
    history, current = LegHistory(settings, feature_scans, speed_scans), None
    for name, rows in _scans(table):
        if name != current:
            history, current = LegHistory(settings, feature_scans, speed_scans), name
        history.begin(float(table.stamp[rows[0]]), table.x[rows], table.y[rows])
        yield history, rows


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
    out = p.copy()
    if settings.scans <= 1:
        return out
    for history, rows in _follow(table, settings, 0):
        out[rows] = history.probability_means(p[rows])
    return out


def _with_history(
    table: FeatureTable,
    feature_scans: int | None,
    speed_scans: int | None,
    settings: HistorySettings,
) -> FeatureTable:
    """Add a table's history columns (:func:`model_columns`), following each recording once.

    ``feature_scans`` and ``speed_scans``: the scans of the means and of the speed, at least 2
    each, or None for no such columns.
    """
    for what, scans in (
        ("features: feature_scans", feature_scans),
        ("speed: speed_scans", speed_scans),
    ):
        if scans is not None and scans < 2:
            msg = f"history {what} {scans}; expected at least 2"
            raise FeatureError(msg)
    if feature_scans is not None and any(c.startswith(HISTORY_PREFIX) for c in table.columns):
        msg = f"history features: the table has {HISTORY_PREFIX}* columns already"
        raise FeatureError(msg)
    if speed_scans is not None and SPEED_COLUMN in table.columns:
        msg = f"history speed: the table has a {SPEED_COLUMN} column already"
        raise FeatureError(msg)
    means = None if feature_scans is None else np.empty_like(table.values)
    speed = None if speed_scans is None else np.empty(table.n_rows)
    for history, rows in _follow(table, settings, feature_scans or 0, speed_scans or 0):
        if means is not None:
            means[rows] = history.feature_means(table.values[rows])
        if speed is not None:
            speed[rows] = history.speeds()
        history.probability_means(np.zeros(rows.size))  # closes the scan
    added = [a for a in (means, None if speed is None else speed[:, None]) if a is not None]
    return replace(
        table,
        values=np.hstack([table.values, *added]),
        columns=model_columns(table.columns, feature_scans or 0, speed_scans or 0),
    )


def with_history_means(
    table: FeatureTable, feature_scans: int, settings: HistorySettings
) -> FeatureTable:
    """Add to a table each feature's mean over the segment's last scans, as the detector does.

    Args:
        table: Rows of whole scans (every segment of each scan, unknown rows too); its columns
            the feature set's.
        feature_scans: Scans each mean runs over, the row's own included (at least 2).
        settings: How segments are followed back (radius, pause).

    Returns:
        The table with the columns :func:`history_columns` after its own.

    Raises:
        FeatureError: If ``feature_scans`` is below 2 or the table has history columns already.
    """
    return _with_history(table, feature_scans, None, settings)


def with_history_speed(
    table: FeatureTable, speed_scans: int, settings: HistorySettings
) -> FeatureTable:
    """Add to a table each segment's speed over its last scans, as the detector measures it.

    Args:
        table: Rows of whole scans (every segment of each scan, unknown rows too).
        speed_scans: Scans the speed is measured over, the row's own included (at least 2).
        settings: How segments are followed back (radius, pause).

    Returns:
        The table with the column :data:`SPEED_COLUMN` after its own.

    Raises:
        FeatureError: If ``speed_scans`` is below 2 or the table has the column already.
    """
    return _with_history(table, None, speed_scans, settings)


def model_rows(
    table: FeatureTable, history_features: int, config: DetectConfig, history_speed: int = 0
) -> FeatureTable:
    """A whole-scan table as a model takes it: with the history columns it was trained on.

    Args:
        table: Rows of whole scans, the feature set's columns.
        history_features: The model's ``Manifest.history_features`` (0: no means).
        config: Detection settings (how segments are followed back).
        history_speed: The model's ``Manifest.history_speed`` (0: no speed).

    Returns:
        The table, or the table with the means (:func:`with_history_means`) and the speed
        (:func:`with_history_speed`) the model takes (:func:`model_columns`), in one pass.
    """
    if not history_features and not history_speed:
        return table
    settings = HistorySettings.of(config)
    return _with_history(table, history_features or None, history_speed or None, settings)
