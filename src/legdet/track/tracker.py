"""Follow detected people over scans: Kalman filters, global assignment, confirmation, deletion.

Every scan, :meth:`Tracker.update` runs these steps (all settings in
:class:`~legdet.config.TrackConfig`):

1. **Time step.** ``dt`` is the scan's stamp minus the previous scan's. On the first scan there
   is nothing to predict. A stamp that is not later than the previous one (a repeated stamp, a
   bag that loops, a clock reset) or not finite logs a warning and counts as one
   ``fallback_period_s``; the next step is measured from the new stamp. A long gap is simply a
   long prediction: the tracks' uncertainty grows and rule 6 deletes them.
2. **Odometry.** Tracks live in a fixed frame. ``odometry`` is the laser's pose ``(x, y, yaw)`` in
   that frame at the scan's stamp; detections are moved into it, and the outputs back into the
   scan's laser frame. ``None`` means no odometry for this scan: the robot is taken to stand
   still at its last valid pose (the laser frame itself before any pose arrived). A pose with
   NaN or inf logs a warning (once per run of bad poses) and is treated like ``None``, so the
   tracker never fails and never emits NaN. When the first valid pose arrives after scans
   without one, the existing tracks are carried into the fixed frame at that pose.
2b. **Static clutter** (``static_map``, off by default; :mod:`legdet.track.static_map`). People
   whose legs stand on cells learned as leg-like clutter (from scans taken at new viewpoints)
   are dropped before association, unless a track that has moved ``static_moved_m`` from its
   start takes them; then the scan's points teach the map.
3. **Prediction** with the constant-velocity model of :mod:`legdet.track.kalman`.
4. **Association.** The squared Mahalanobis distance of every detected person from every
   track's prediction is gated at the ``gate_probability`` quantile of the chi-square law with 2
   degrees of freedom (9.21 for 0.99). ``scipy.optimize.linear_sum_assignment`` then finds the
   assignment with the most pairs inside the gate and, among those, the least total distance
   (a pair outside the gate costs more than any sum of pairs inside;
   :mod:`legdet.track.association`). Tentative and confirmed tracks compete on equal terms.
5. **Update.** A matched track is corrected by its detection (hits + 1, misses reset to 0);
   an unmatched one coasts on its prediction (misses + 1). Every track ages by one scan.
6. **Confirmation and deletion.** A track is confirmed once it has been matched
   ``confirm_hits`` times within its first ``confirm_window`` scans, and stays confirmed; a
   tentative track that can no longer reach that count is dropped. Confirmation needs only
   that the person keeps being detected, never that they move: a person standing still is
   confirmed and kept like anyone else. A confirmed track is deleted after more than
   ``max_misses`` consecutive unmatched scans. Any track is deleted when its position
   uncertainty (the square root of the largest eigenvalue of its position covariance) exceeds
   ``max_position_std_m``.
7. **New tracks** start at every detected person that no track took, with the detection's
   position, zero velocity, ``measurement_std_m`` position and ``initial_velocity_std_mps``
   velocity uncertainty, and a new id (ids count up from 0 and are never reused).

Steps 3 to 7 and the output run in one compiled call per scan (:func:`legdet.track.state.step`,
over the filter of :mod:`legdet.track.kalman` and the assignment of
:mod:`legdet.track.association`), on track arrays kept with room to grow: at a handful of tracks
the cost of numpy, or of any call from Python, is its per-call overhead.

**Track probability** (in [0, 1]): an exponential moving average of per-scan evidence with
weight ``a = probability_smoothing``: ``p <- (1 - a) p + a e``, where ``e`` is the matched
detection's probability in a scan where the track is matched and 0 in a scan where it is
missed, starting at the probability of the detection that started the track. A person detected
steadily with probability ``q`` keeps about ``q``; a coasting track decays by ``1 - a`` per scan.

:meth:`Tracker.update` returns the confirmed tracks, in the scan's laser frame; velocities are
motion relative to the fixed frame, expressed along the laser's axes. A confirmed track that
coasts is reported for ``max_reported_misses`` scans (2 by default) and then kept silently until
it is found again or deleted: a person hidden for a moment keeps their id, and a person who has
left is not reported for a whole second. (On simulated scenes scored against the people the
laser sees, reporting every coasting track, ``max_reported_misses = max_misses``, lowers MOTA
from 0.82 to 0.65: docs/tracking.md.) A track is also reported only while its probability is at
least ``min_reported_probability`` (0 by default: every confirmed track).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

from legdet.config import TrackConfig
from legdet.errors import LegdetError
from legdet.jit import packed
from legdet.results.detections import Detections
from legdet.results.tracks import Tracks
from legdet.sensors.laser import Scan
from legdet.track import kalman, state
from legdet.track.state import TrackSettings, TrackTable
from legdet.track.static_map import StaticMap, near_legs

__all__ = ["Tracker", "gate_distance"]

logger = logging.getLogger(__name__)

_INITIAL_CAPACITY = 16  # rows of the track buffers at first; they double when full


def gate_distance(probability: float) -> float:
    """Return the squared Mahalanobis distance that holds ``probability`` of true detections.

    It is the ``probability`` quantile of the chi-square law with 2 degrees of freedom (an
    exponential law of mean 2): ``-2 ln(1 - probability)``, 9.21 for 0.99. The closed form agrees
    with ``scipy.stats.chi2.ppf(probability, 2)`` to the last bit or two (exactly at 0.99) and
    spares the tracker the import of ``scipy.stats``.

    Args:
        probability: Gate probability in (0, 1).

    Returns:
        The gate on the squared distance.
    """
    return -2.0 * math.log1p(-probability)


def _rotation(yaw: float) -> NDArray[np.float64]:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _state_rotation(yaw: float) -> NDArray[np.float64]:
    """Rotation of a state (x, y, vx, vy): both position and velocity turn by ``yaw``."""
    r = np.zeros((4, 4))
    r[:2, :2] = r[2:, 2:] = _rotation(yaw)
    return r


class Tracker:
    """A multi-person tracker: one constant-velocity Kalman filter per person.

    Args:
        config: Tracking settings; None uses the defaults.
    """

    _table: TrackTable  # the track buffers (first ``_n`` rows held), made by _allocate

    def __init__(self, config: TrackConfig | None = None) -> None:
        self.config = TrackConfig() if config is None else config
        cfg = self.config
        initial_cov = kalman.initial_covariance(
            1, cfg.measurement_std_m, cfg.initial_velocity_std_mps
        )[0]
        gate = gate_distance(cfg.gate_probability)
        self._settings = packed(
            TrackSettings(
                acceleration_std=cfg.acceleration_std_mps2,
                measurement_std=cfg.measurement_std_m,
                gate=gate,
                smoothing=cfg.probability_smoothing,
                confirm_hits=cfg.confirm_hits,
                confirm_window=cfg.confirm_window,
                max_misses=cfg.max_misses,
                max_variance=cfg.max_position_std_m**2,
                initial_cov=initial_cov,
                is_confirmed_at_once=cfg.confirm_hits <= 1,
                max_reported_misses=cfg.max_reported_misses,
                min_reported_probability=cfg.min_reported_probability,
                moved_m=cfg.static_moved_m,
            )
        )
        self.static_map = StaticMap(cfg) if cfg.static_map else None
        self.reset()

    def reset(self) -> None:
        """Forget every track, the last stamp and the last pose (ids start again at 0)."""
        self._n = 0  # tracks held: the first rows of the buffers below
        self._allocate(_INITIAL_CAPACITY)
        self._next_id = 0
        self._stamp: float | None = None
        self._pose = np.zeros(3)
        self._has_pose = False
        self._pose_is_bad = False
        if self.static_map is not None:
            self.static_map.reset()

    def _allocate(self, capacity: int) -> None:
        """Make the track buffers hold ``capacity`` rows, keeping the tracks held."""
        n = self._n
        table = TrackTable(
            mean=np.zeros((capacity, 4)),
            cov=np.zeros((capacity, 4, 4)),
            track_id=np.zeros(capacity, np.int64),
            hits=np.zeros(capacity, np.int64),
            age=np.zeros(capacity, np.int64),
            misses=np.zeros(capacity, np.int64),
            probability=np.zeros(capacity),
            confirmed=np.zeros(capacity, bool),
            origin=np.zeros((capacity, 2)),
            travel=np.zeros(capacity),
        )
        if n:
            for new, kept in zip(table, self._table, strict=True):
                new[:n] = kept[:n]
        self._table = table
        self._packed_table = packed(table)

    @property
    def n_tracks(self) -> int:
        """Number of tracks held, tentative ones included."""
        return self._n

    def update(
        self,
        detections: Detections,
        odometry: NDArray[np.float64] | None = None,
        scan: Scan | None = None,
    ) -> Tracks:
        """Take the people detected in one scan and return the confirmed tracks.

        Args:
            detections: The scan's detections: its people, and their legs for the static map.
            odometry: The laser's pose ``(x m, y m, yaw rad)`` in a fixed frame at the scan's
                stamp, or None (the robot is taken to stand still). Non-finite values are
                treated as None (see the module docstring).
            scan: The scan itself, whose points teach the static map (``track.static_map``);
                None adds nothing to the map (what it holds still applies).

        Returns:
            The confirmed tracks in the scan's laser frame.

        Raises:
            LegdetError: If ``odometry`` is not three numbers.
        """
        dt = self._time_step(detections)
        pose = self._pose_of(odometry, detections.scan_index)
        people = detections.people
        capacity = self._table.track_id.size
        if self._n + people.n > capacity:
            self._allocate(max(2 * capacity, self._n + people.n))
        is_static = self._static_people(detections, pose, scan)
        self._n, n_new, laser_state, probability, covariance, counts = state.step(
            self._packed_table,
            self._settings,
            self._n,
            self._next_id,
            people.x,
            people.y,
            people.probability,
            is_static,
            pose,
            dt,
        )
        self._next_id += n_new
        return Tracks.from_kernel(
            float(detections.stamp),
            detections.frame_id,
            detections.scan_index,
            laser_state,
            probability,
            covariance,
            counts,
        )

    # --- the steps ------------------------------------------------------------------------------

    def _static_people(
        self, detections: Detections, pose: NDArray[np.float64], scan: Scan | None
    ) -> NDArray[np.bool_]:
        """Flag the people on static clutter, then teach the map this scan (rule 2b)."""
        people, static_map = detections.people, self.static_map
        if static_map is None:
            return np.zeros(people.n, np.bool_)
        legs = detections.legs
        leg_xy = state.to_fixed_frame(legs.x, legs.y, pose)
        is_static = static_map.is_static(
            leg_xy[:, 0], leg_xy[:, 1], people.left_leg, people.right_leg
        )
        if scan is not None and self._has_pose and static_map.is_new_viewpoint(pose):
            px, py = scan.points()
            xy = state.to_fixed_frame(px, py, pose)
            is_leg = near_legs(px, py, legs.x, legs.y, self.config.static_leg_radius_m)
            static_map.update(pose, xy[:, 0], xy[:, 1], is_leg)
        return is_static

    def _time_step(self, detections: Detections) -> float:
        stamp = float(detections.stamp)
        last = self._stamp
        if last is None:
            dt = 0.0
        elif math.isfinite(stamp) and stamp > last:
            dt = stamp - last
        else:
            dt = self.config.fallback_period_s
            logger.warning(
                "scan %d: stamp %r is not later than the previous %r; assuming %g s passed",
                detections.scan_index,
                stamp,
                last,
                dt,
            )
        if math.isfinite(stamp):
            self._stamp = stamp
        elif last is not None:
            self._stamp = last + dt
        return dt

    def _pose_of(
        self, odometry: NDArray[np.float64] | None, scan_index: int
    ) -> NDArray[np.float64]:
        if odometry is None:
            return self._pose
        pose = np.asarray(odometry, np.float64)
        if pose.shape != (3,):
            msg = f"tracker: odometry of scan {scan_index} has shape {pose.shape}; expected (3,)"
            raise LegdetError(msg)
        if not np.isfinite(pose).all():
            if not self._pose_is_bad:
                logger.warning(
                    "scan %d: odometry %s is not finite; keeping the last valid pose %s until "
                    "it is",
                    scan_index,
                    pose.tolist(),
                    self._pose.tolist(),
                )
            self._pose_is_bad = True
            return self._pose
        if self._pose_is_bad:
            logger.info("scan %d: odometry is finite again", scan_index)
        self._pose_is_bad = False
        if not self._has_pose:
            self._carry_into(pose)
        self._pose, self._has_pose = pose.copy(), True
        return self._pose

    def _carry_into(self, pose: NDArray[np.float64]) -> None:
        """Move tracks kept in the laser frame (no pose yet) into the fixed frame at ``pose``."""
        n, r, t = self._n, _state_rotation(float(pose[2])), self._table
        t.mean[:n] = t.mean[:n] @ r.T
        t.mean[:n, :2] += pose[:2]
        t.cov[:n] = r @ t.cov[:n] @ r.T
        t.origin[:n] = t.origin[:n] @ r[:2, :2].T + pose[:2]
