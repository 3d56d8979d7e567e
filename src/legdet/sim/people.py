"""People as the laser sees them: shin cross-sections of standing, walking and sitting crowds.

A :class:`Crowd` holds every person as rows of numpy arrays; :meth:`Crowd.legs_at` gives the
ellipse each leg cuts out of the horizontal plane at the laser's height (0.30 m by default: the
calf), for all people and any number of times at once. The model (ranges and sources in
``docs/people.md``):

* Bare calf: ellipse with antero-posterior semi-axis 0.055-0.070 m and medio-lateral 0.045-0.060 m
  (ANSUR II calf circumference, men 38.9 +/- 2.9 cm, women 36.5 cm). Tight trousers add
  0.01-0.02 m, wide ones 0.03-0.06 m to each semi-axis. A long skirt or coat (``SKIRT``) merges
  both legs into one ellipse that covers them both plus a flare of 0.05-0.15 m.
* Joints: ankle at 0.08 m, knee at 0.285 x, hip at 0.53 x body height (1.55-1.95 m). Each leg lies
  in a vertical plane along the heading through its foot (hip joint and foot share the lateral
  offset), the knee on the straight ankle-hip line. The cross-section is the point of the
  ankle-knee segment at the laser height; a shank tilted by ``alpha`` stretches the section's
  first semi-axis by ``1 / cos(alpha)``.
* Walking: stride ``S(v) = 0.75 + 0.5 v`` m, cycle frequency ``v / S``. Each foot stands still on
  the ground for 60 % of the cycle and swings for 40 %, from one foothold to the next one ``S``
  further along the path on a cosine ease; the legs are half a cycle apart and ``stance_width / 2``
  either side of the path. The pelvis moves along the path at constant speed. Footholds are
  placed by arc length, so feet cut corners on straight lines and jump nowhere.
* Paths are closed loops: after the last waypoint a walker goes straight back to the first (a
  two-point path is walked to and fro, turning on the spot at both ends). Before t = 0 (and for
  the feet behind the start at t = 0) a walker comes in straight along the first segment.
* Sitting: knees at 0.45 m (the seat height) on the seat's front edge, feet on the floor
  ``sit_offset`` in front of (or, negative, behind) the knees, thighs horizontal.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import ScanError

__all__ = [
    "ANKLE_HEIGHT_M",
    "HIP_HEIGHT_RATIO",
    "KNEE_HEIGHT_RATIO",
    "LASER_HEIGHT_M",
    "SEAT_HEIGHT_M",
    "STANCE_FRACTION",
    "Clothing",
    "Crowd",
    "Legs",
    "Pose",
    "concat",
    "sample_sitting",
    "sample_standing",
    "sample_walking",
    "stride_length_m",
]

ANKLE_HEIGHT_M = 0.08
"""Height of the ankle joint above the floor (m)."""
KNEE_HEIGHT_RATIO = 0.285
"""Knee height of a standing person as a fraction of body height."""
HIP_HEIGHT_RATIO = 0.53
"""Hip height of a standing person as a fraction of body height."""
SEAT_HEIGHT_M = 0.45
"""Knee and hip height of a sitting person (m): thighs lie horizontal on the seat."""
LASER_HEIGHT_M = 0.30
"""Default height of the laser's scan plane above the floor (m)."""
STANCE_FRACTION = 0.6
"""Share of the gait cycle in which a foot stands on the ground."""
_DEFAULT_FLARE_M = 0.10  # skirt flare when a Crowd is built without one
_COVER_SAMPLES = 32  # vertices of the polygon that circumscribes each leg of a skirt
_LEFT_RIGHT = np.array([1.0, -1.0])  # lateral side of leg 0 (left) and leg 1 (right)
_PHASE_OFFSET = np.array([0.0, 0.5])  # the legs are half a gait cycle apart


class Pose(enum.IntEnum):
    """What a person is doing."""

    STANDING = 0
    WALKING = 1
    SITTING = 2


class Clothing(enum.IntEnum):
    """What a person wears on the legs; ``SKIRT`` (long skirt or coat) merges both legs."""

    TIGHT = 0
    WIDE = 1
    SKIRT = 2


def stride_length_m(speed: ArrayLike) -> NDArray[np.float64]:
    """Return the stride length (two steps) at a walking speed: ``0.75 + 0.5 v`` m.

    Args:
        speed: Walking speed (m/s), any shape.

    Returns:
        Stride length (m), same shape.
    """
    return 0.75 + 0.5 * np.asarray(speed, np.float64)


def _array(
    value: ArrayLike, dtype: type[np.generic], shape: tuple[int, ...], name: str
) -> NDArray[Any]:
    raw = np.asarray(value)
    if np.issubdtype(dtype, np.integer) and raw.size:
        info = np.iinfo(np.dtype(dtype))
        if raw.dtype.kind not in "iub" or raw.min() < info.min or raw.max() > info.max:
            got = f"{raw.dtype} {raw.min()}..{raw.max()}"
            msg = f"crowd: {name} must be {info.dtype} integers, got {got}"
            raise ScanError(msg)
    if raw.shape != shape:
        msg = f"crowd: {name} must have shape {shape}, got {raw.shape}"
        raise ScanError(msg)
    if raw.dtype.kind == "f" and not np.isfinite(raw).all():
        msg = f"crowd: {name} must be finite, got {raw[~np.isfinite(raw)][0]}"
        raise ScanError(msg)
    out = np.array(raw, dtype=dtype)
    out.flags.writeable = False
    return out


def _check(bad: NDArray[np.bool_], values: NDArray[np.generic], what: str) -> None:
    if np.any(bad):
        i = int(np.flatnonzero(bad.reshape(bad.shape[0], -1).any(axis=1))[0])
        msg = f"crowd: {what}; person index {i} has {values[i]}"
        raise ScanError(msg)


@dataclass(frozen=True)
class Legs:
    """Cross-sections of every person's legs at the laser height (world frame, m).

    With a 1-D array of times every array gets a leading time axis.

    Attributes:
        centre: Ellipse centres, shape (..., n, 2, 2): person, leg (0 left, 1 right), xy.
        axes: Semi-axes, shape (..., n, 2, 2): first along ``yaw``, second across it.
        yaw: Direction of each ellipse's first axis (rad), shape (..., n, 2); continuous in time
            (not wrapped), so it may be interpolated linearly between close times.
        visible: Shape (..., n, 2); False for the right leg of a ``SKIRT`` person, whose one blob
            covering both legs is the left entry (the right entry keeps the hidden leg).
    """

    centre: NDArray[np.float64]
    axes: NDArray[np.float64]
    yaw: NDArray[np.float64]
    visible: NDArray[np.bool_]

    def __post_init__(self) -> None:
        centre = np.array(self.centre, np.float64)
        lead = centre.shape[:-2]
        if centre.ndim < 3 or centre.shape[-2:] != (2, 2):
            msg = f"legs: centre must have shape (..., n, 2, 2), got {centre.shape}"
            raise ScanError(msg)
        axes = np.array(self.axes, np.float64)
        yaw = np.array(self.yaw, np.float64)
        visible = np.array(self.visible, np.bool_)
        for name, arr, shape in (
            ("axes", axes, centre.shape),
            ("yaw", yaw, (*lead, 2)),
            ("visible", visible, (*lead, 2)),
        ):
            if arr.shape != shape:
                msg = f"legs: {name} must have shape {shape}, got {arr.shape}"
                raise ScanError(msg)
        if not (np.isfinite(centre).all() and np.isfinite(axes).all() and np.isfinite(yaw).all()):
            msg = "legs: centre, axes and yaw must be finite"
            raise ScanError(msg)
        if np.any(axes <= 0.0):
            msg = f"legs: semi-axes must be positive, got min {axes.min()}"
            raise ScanError(msg)
        for name, arr in (("centre", centre), ("axes", axes), ("yaw", yaw), ("visible", visible)):
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)


class _Joints(NamedTuple):
    """Joint positions over time: T times, n people."""

    ankle: NDArray[np.float64]  # (T, n, 2, 2) xy; z is ANKLE_HEIGHT_M
    knee: NDArray[np.float64]  # (T, n, 2, 2) xy
    knee_z: NDArray[np.float64]  # (n,)
    hip: NDArray[np.float64]  # (T, n, 2) mid-pelvis xy
    hip_z: NDArray[np.float64]  # (n,)
    heading: NDArray[np.float64]  # (T, n)
    leg_yaw: NDArray[np.float64]  # (T, n, 2)


class _Loop(NamedTuple):
    """Walkers' paths as closed loops of K segments (m walkers)."""

    start: NDArray[np.float64]  # (m, K, 2)
    step: NDArray[np.float64]  # (m, K, 2)
    length: NDArray[np.float64]  # (m, K)
    cum: NDArray[np.float64]  # (m, K + 1)
    yaw: NDArray[np.float64]  # (m, K) unwrapped direction of each segment
    turn: NDArray[np.float64]  # (m,) heading change over one lap (a multiple of 2 pi)

    @classmethod
    def of(cls, path: NDArray[np.float64]) -> _Loop:
        m, k = path.shape[:2]
        step = np.roll(path, -1, axis=1) - path
        length = np.hypot(step[..., 0], step[..., 1])
        cum = np.concatenate([np.zeros((m, 1)), np.cumsum(length, axis=1)], axis=1)
        # Zero-length segments take the direction of the last real one before them.
        real = length > 0.0
        last = np.maximum.accumulate(np.where(real, np.arange(k), -1), axis=1)
        last = np.where(last < 0, np.argmax(real, axis=1)[:, None], last)
        raw = np.arctan2(step[..., 1], step[..., 0])[np.arange(m)[:, None], last]
        # Turn at each vertex in (-pi, pi]; a U-turn (+-pi up to rounding) always turns left.
        bend = np.mod(np.diff(np.concatenate([raw, raw[:, :1]], axis=1), axis=1) + np.pi, 2 * np.pi)
        bend = np.where(bend < 1e-9, bend + np.pi, bend - np.pi)
        yaw = np.concatenate([raw[:, :1], raw[:, :1] + np.cumsum(bend, axis=1)], axis=1)
        turn = 2.0 * np.pi * np.round((yaw[:, k] - yaw[:, 0]) / (2.0 * np.pi))
        return cls(path, step, length, cum, yaw[:, :k], turn)

    def at(self, s: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Point (..., m, J, 2) and unwrapped direction (..., m, J) at arc lengths s (..., m, J)."""
        total = self.cum[:, -1][:, None]
        ahead = np.maximum(s, 0.0)
        lap = np.floor(ahead / total)
        r = ahead - lap * total
        over = r >= total
        r, lap = np.where(over, r - total, np.maximum(r, 0.0)), np.where(over, lap + 1.0, lap)
        rows = np.arange(self.cum.shape[0])[:, None]
        seg = np.minimum(
            (r[..., None] >= self.cum[:, None, 1:]).sum(axis=-1), self.length.shape[1] - 1
        )
        u = (r - self.cum[rows, seg]) / self.length[rows, seg]
        point = self.start[rows, seg] + u[..., None] * self.step[rows, seg]
        yaw = self.yaw[rows, seg] + lap * self.turn[:, None]
        # Before the start (s < 0), the walker comes in straight along the first segment.
        first = self.yaw[:, :1]
        before = s < 0.0
        point = np.where(before[..., None], self.start[:, :1] + s[..., None] * _unit(first), point)
        return point, np.where(before, first, yaw)


def _unit(yaw: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.stack([np.cos(yaw), np.sin(yaw)], axis=-1)


def _left(yaw: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.stack([-np.sin(yaw), np.cos(yaw)], axis=-1)


def _times(t: float | NDArray[np.float64]) -> tuple[NDArray[np.float64], bool]:
    times = np.asarray(t, np.float64)
    if times.ndim > 1 or not np.isfinite(times).all():
        msg = f"crowd: times must be a finite scalar or 1-D array, got shape {times.shape}"
        raise ScanError(msg)
    return times.reshape(-1), times.ndim == 0


@dataclass(frozen=True)
class Crowd:
    """People as rows of arrays: n people, walkers' paths padded to K waypoints.

    Attributes:
        person_id: Unique id of each person, shape (n,).
        pose: :class:`Pose` of each person, shape (n,).
        clothing: :class:`Clothing` of each person, shape (n,).
        leg_axes: Semi-axes of one leg's section at the laser height, clothing included (m),
            shape (n, 2): along the facing direction (antero-posterior), across it.
        height_m: Body height (m), shape (n,).
        position: Midpoint between the feet for standing and sitting people; first waypoint for
            walkers (m), shape (n, 2).
        yaw: Facing direction (rad), shape (n,); for walkers informational (first segment).
        stance_width_m: Lateral distance between the leg centres (m), shape (n,).
        speed: Walking speed (m/s), shape (n,); positive for walkers, 0 for others.
        path: Waypoints of each walker's closed-loop path (m), shape (n, K, 2), K >= 2; ignored
            for others. Repeated waypoints (padding) are allowed.
        phase0: Gait phase at t = 0 in [0, 1), shape (n,); phase 0 is the left heel strike.
        sit_offset: Sitting: horizontal distance of the feet in front of (positive) or behind
            (negative) the knees (m), shape (n,).
        skirt_flare_m: How far a ``SKIRT`` blob reaches beyond the legs it covers (m), shape (n,);
            empty means 0.10 m for skirts.
    """

    person_id: NDArray[np.int32]
    pose: NDArray[np.int8]
    clothing: NDArray[np.int8]
    leg_axes: NDArray[np.float64]
    height_m: NDArray[np.float64]
    position: NDArray[np.float64]
    yaw: NDArray[np.float64]
    stance_width_m: NDArray[np.float64]
    speed: NDArray[np.float64]
    path: NDArray[np.float64]
    phase0: NDArray[np.float64]
    sit_offset: NDArray[np.float64]
    skirt_flare_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        ids = np.asarray(self.person_id)
        if ids.ndim != 1:
            msg = f"crowd: person_id must be 1-D, got shape {ids.shape}"
            raise ScanError(msg)
        n = ids.shape[0]
        path_shape = np.shape(self.path)
        k = path_shape[1] if len(path_shape) == 3 and path_shape[1] >= 2 else 2
        if np.size(self.skirt_flare_m) == 0:
            flare = np.where(np.asarray(self.clothing) == Clothing.SKIRT, _DEFAULT_FLARE_M, 0.0)
            object.__setattr__(self, "skirt_flare_m", flare)
        for name, dtype, shape in (
            ("person_id", np.int32, (n,)),
            ("pose", np.int8, (n,)),
            ("clothing", np.int8, (n,)),
            ("leg_axes", np.float64, (n, 2)),
            ("height_m", np.float64, (n,)),
            ("position", np.float64, (n, 2)),
            ("yaw", np.float64, (n,)),
            ("stance_width_m", np.float64, (n,)),
            ("speed", np.float64, (n,)),
            ("path", np.float64, (n, k, 2)),
            ("phase0", np.float64, (n,)),
            ("sit_offset", np.float64, (n,)),
            ("skirt_flare_m", np.float64, (n,)),
        ):
            object.__setattr__(self, name, _array(getattr(self, name), dtype, shape, name))
        if np.unique(self.person_id).size != n:
            msg = f"crowd: person_id must be unique, got {np.sort(self.person_id).tolist()}"
            raise ScanError(msg)
        walking = self.pose == Pose.WALKING
        _check(~np.isin(self.pose, list(Pose)), self.pose, "pose must be 0, 1 or 2 (Pose)")
        _check(
            ~np.isin(self.clothing, list(Clothing)), self.clothing, "clothing must be a Clothing"
        )
        _check(self.leg_axes <= 0.0, self.leg_axes, "leg_axes must be positive")
        _check(
            self.height_m * KNEE_HEIGHT_RATIO <= ANKLE_HEIGHT_M,
            self.height_m,
            f"height_m must exceed {ANKLE_HEIGHT_M / KNEE_HEIGHT_RATIO:.3f} m (knee above ankle)",
        )
        _check(self.stance_width_m < 0.0, self.stance_width_m, "stance_width_m must be >= 0")
        _check(walking & (self.speed <= 0.0), self.speed, "a walker's speed must be positive")
        _check(~walking & (self.speed != 0.0), self.speed, "speed must be 0 unless walking")
        _check((self.phase0 < 0.0) | (self.phase0 >= 1.0), self.phase0, "phase0 must be in [0, 1)")
        _check(self.skirt_flare_m < 0.0, self.skirt_flare_m, "skirt_flare_m must be >= 0")
        if np.any(walking):
            lap = _Loop.of(self.path).cum[:, -1]
            _check(walking & (lap <= 0.0), self.path, "a walker's path must have length > 0")
            off = np.abs(self.position - self.path[:, 0]).max(axis=1) > 1e-9
            _check(walking & off, self.position, "a walker's position must be its first waypoint")

    @property
    def n_people(self) -> int:
        """Number of people."""
        return int(self.person_id.shape[0])

    def _joints(self, t: NDArray[np.float64]) -> _Joints:
        n_t = t.shape[0]
        facing, left = _unit(self.yaw), _left(self.yaw)
        side = _LEFT_RIGHT[:, None] * 0.5 * self.stance_width_m[:, None, None]
        ankle = self.position[:, None, :] + side * left[:, None, :]
        sitting = self.pose == Pose.SITTING
        reach = np.where(sitting, self.sit_offset, 0.0)
        knee = ankle - reach[:, None, None] * facing[:, None, :]
        thigh = (HIP_HEIGHT_RATIO - KNEE_HEIGHT_RATIO) * self.height_m
        hip = self.position - np.where(sitting, reach + thigh, 0.0)[:, None] * facing
        knee_z = np.where(sitting, SEAT_HEIGHT_M, KNEE_HEIGHT_RATIO * self.height_m)
        hip_z = np.where(sitting, SEAT_HEIGHT_M, HIP_HEIGHT_RATIO * self.height_m)
        joints = _Joints(
            np.repeat(ankle[None], n_t, axis=0),
            np.repeat(knee[None], n_t, axis=0),
            knee_z,
            np.repeat(hip[None], n_t, axis=0),
            hip_z,
            np.repeat(self.yaw[None], n_t, axis=0),
            np.repeat(np.repeat(self.yaw[:, None], 2, axis=1)[None], n_t, axis=0),
        )
        walkers = np.flatnonzero(self.pose == Pose.WALKING)
        if walkers.size:
            self._walk(t, walkers, joints)
        return joints

    def _walk(self, t: NDArray[np.float64], w: NDArray[np.intp], out: _Joints) -> None:
        """Write the walkers' joints into ``out`` (arrays indexed [time, walker, ...])."""
        loop = _Loop.of(self.path[w])
        v, phase0 = self.speed[w], self.phase0[w]
        stride = stride_length_m(v)
        half = 0.5 * self.stance_width_m[w][:, None, None] * _LEFT_RIGHT[:, None]
        centre, heading = loop.at((v * t[:, None])[..., None])
        phase = phase0[:, None] + (v / stride)[:, None] * t[:, None, None] + _PHASE_OFFSET
        cycle = np.floor(phase)
        # Foothold of each leg in this cycle, by arc length: under the hip at mid-stance.
        hold = stride[:, None] * (cycle + 0.5 * STANCE_FRACTION - phase0[:, None] - _PHASE_OFFSET)
        p0, yaw0 = loop.at(hold)
        p1, yaw1 = loop.at(hold + stride[:, None])
        f0, f1 = p0 + half * _left(yaw0), p1 + half * _left(yaw1)
        swing = np.clip((phase - cycle - STANCE_FRACTION) / (1.0 - STANCE_FRACTION), 0.0, 1.0)
        ease = 0.5 * (1.0 - np.cos(np.pi * swing))
        ankle = f0 + ease[..., None] * (f1 - f0)
        leg_yaw = yaw0 + ease * (yaw1 - yaw0)
        hip_joint = centre + half * _left(leg_yaw)
        frac = (out.knee_z[w] - ANKLE_HEIGHT_M) / (out.hip_z[w] - ANKLE_HEIGHT_M)
        out.ankle[:, w] = ankle
        out.knee[:, w] = ankle + frac[:, None, None] * (hip_joint - ankle)
        out.hip[:, w] = centre[:, :, 0]
        out.heading[:, w] = heading[:, :, 0]
        out.leg_yaw[:, w] = leg_yaw

    def legs_at(
        self, t: float | NDArray[np.float64], laser_height_m: float = LASER_HEIGHT_M
    ) -> Legs:
        """Return the legs' cross-sections at the laser height at one or several times.

        Args:
            t: Time (s), a scalar or a 1-D array of T times.
            laser_height_m: Height of the scan plane above the floor (m); must lie between the
                ankle (0.08 m) and every person's knee.

        Returns:
            The legs; with an array of times every array has a leading axis of length T.

        Raises:
            ScanError: If the times are not finite or 0/1-D, or the laser height is out of range.
        """
        times, is_scalar = _times(t)
        j = self._joints(times)
        knee_min = float(j.knee_z.min()) if self.n_people else np.inf
        if not ANKLE_HEIGHT_M < laser_height_m < knee_min:
            msg = (
                f"crowd: laser_height_m {laser_height_m} must lie between the ankle "
                f"({ANKLE_HEIGHT_M} m) and the lowest knee ({knee_min:.3f} m)"
            )
            raise ScanError(msg)
        rise = (j.knee_z - ANKLE_HEIGHT_M)[:, None, None]
        shank = j.knee - j.ankle
        centre = j.ankle + shank * (laser_height_m - ANKLE_HEIGHT_M) / rise
        slope = np.sum(shank * _unit(j.leg_yaw), axis=-1) / rise[..., 0]
        axes = np.broadcast_to(self.leg_axes[None, :, None, :], centre.shape).copy()
        axes[..., 0] *= np.sqrt(1.0 + slope**2)
        yaw = j.leg_yaw.copy()
        visible = np.ones(yaw.shape, np.bool_)
        skirt = np.flatnonzero(self.clothing == Clothing.SKIRT)
        if skirt.size:
            c, ax, yw = _cover(centre[:, skirt], axes[:, skirt], yaw[:, skirt])
            centre[:, skirt, 0] = c
            axes[:, skirt, 0] = ax + self.skirt_flare_m[skirt, None]
            yaw[:, skirt, 0] = yw
            visible[:, skirt, 1] = False
        if is_scalar:
            return Legs(centre[0], axes[0], yaw[0], visible[0])
        return Legs(centre, axes, yaw, visible)

    def keypoints_at(self, t: float | NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the 3D keypoints of every person at one or several times.

        Args:
            t: Time (s), a scalar or a 1-D array of T times.

        Returns:
            Shape (n, 5, 3) (or (T, n, 5, 3)): mid-pelvis, left knee, right knee, left ankle,
            right ankle; world x, y, z (m).

        Raises:
            ScanError: If the times are not finite or 0/1-D.
        """
        times, is_scalar = _times(t)
        j = self._joints(times)
        n_t, n = times.shape[0], self.n_people
        out = np.empty((n_t, n, 5, 3))
        out[:, :, 0, :2], out[:, :, 0, 2] = j.hip, j.hip_z
        out[:, :, 1:3, :2], out[:, :, 1:3, 2] = j.knee, j.knee_z[:, None]
        out[:, :, 3:5, :2], out[:, :, 3:5, 2] = j.ankle, ANKLE_HEIGHT_M
        return out[0] if is_scalar else out

    def centre_at(self, t: float | NDArray[np.float64]) -> NDArray[np.float64]:
        """Return each person's position: ``position``, or a walker's pelvis on its path.

        Args:
            t: Time (s), a scalar or a 1-D array of T times.

        Returns:
            World xy (m), shape (n, 2) (or (T, n, 2)).
        """
        times, is_scalar = _times(t)
        hip = self._joints(times).hip
        hip[:, self.pose == Pose.SITTING] = self.position[self.pose == Pose.SITTING]
        return hip[0] if is_scalar else hip

    def heading_at(self, t: float | NDArray[np.float64]) -> NDArray[np.float64]:
        """Return each person's facing (``yaw``) or walking direction (unwrapped, rad).

        Args:
            t: Time (s), a scalar or a 1-D array of T times.

        Returns:
            Shape (n,) (or (T, n)); a walker's heading turns at once at a path vertex.
        """
        times, is_scalar = _times(t)
        heading = self._joints(times).heading
        return heading[0] if is_scalar else heading


def _cover(
    centre: NDArray[np.float64], axes: NDArray[np.float64], yaw: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Smallest ellipse of a fixed shape around both legs: centre (..., 2), axes (..., 2), yaw.

    Each leg ellipse is replaced by the polygon that circumscribes it; the blob, centred between
    the legs along their mean yaw, has semi-axes proportional to the polygons' extents, scaled up
    until every vertex is inside, so it contains both legs exactly.
    """
    theta = np.linspace(0.0, 2.0 * np.pi, _COVER_SAMPLES, endpoint=False)
    ring = np.stack([np.cos(theta), np.sin(theta)], axis=-1) / np.cos(np.pi / _COVER_SAMPLES)
    local = axes[..., None, :] * ring  # (..., 2 legs, M, 2)
    c, s = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
    pts = centre[..., None, :] + np.stack(
        [c * local[..., 0] - s * local[..., 1], s * local[..., 0] + c * local[..., 1]], axis=-1
    )
    mid = centre.mean(axis=-2)
    blob_yaw = yaw.mean(axis=-1)
    rel = pts - mid[..., None, None, :]
    along = np.sum(rel * _unit(blob_yaw)[..., None, None, :], axis=-1)
    across = np.sum(rel * _left(blob_yaw)[..., None, None, :], axis=-1)
    extent = np.stack(
        [np.abs(along).max(axis=(-2, -1)), np.abs(across).max(axis=(-2, -1))], axis=-1
    )
    norm = (along / extent[..., 0, None, None]) ** 2 + (across / extent[..., 1, None, None]) ** 2
    scale = np.sqrt(norm.max(axis=(-2, -1)))
    return mid, extent * scale[..., None], blob_yaw


_CLOTHING_P = (0.45, 0.40, 0.15)  # TIGHT, WIDE, SKIRT
_SKIRT_STANCE_M = (0.12, 0.25)  # leg distance of standing and sitting people in a skirt


class _Bodies(NamedTuple):
    clothing: NDArray[np.int64]
    height_m: NDArray[np.float64]
    leg_axes: NDArray[np.float64]
    skirt_flare_m: NDArray[np.float64]


def _bodies(rng: np.random.Generator, n: int) -> _Bodies:
    """Draw clothing, body height, leg section and skirt flare of n people."""
    male = rng.random(n) < 0.5
    height = np.where(male, rng.normal(1.756, 0.069, n), rng.normal(1.629, 0.064, n))
    size = rng.random(n)
    calf = np.column_stack(
        [0.055 + 0.015 * size, 0.045 + 0.015 * np.clip(size + rng.uniform(-0.15, 0.15, n), 0, 1)]
    )
    clothing = rng.choice(3, size=n, p=_CLOTHING_P)
    extra = np.select(
        [clothing == Clothing.TIGHT, clothing == Clothing.WIDE],
        [rng.uniform(0.01, 0.02, n), rng.uniform(0.03, 0.06, n)],
        rng.uniform(0.0, 0.005, n),  # stockings or trousers under a skirt or coat
    )
    flare = np.where(clothing == Clothing.SKIRT, rng.uniform(0.05, 0.15, n), 0.0)
    return _Bodies(clothing, np.clip(height, 1.55, 1.95), calf + extra[:, None], flare)


def _count(n: int) -> int:
    if n < 0:
        msg = f"crowd: number of people must be >= 0, got {n}"
        raise ScanError(msg)
    return n


def _static(
    rng: np.random.Generator,
    pose: Pose,
    xy: NDArray[np.float64],
    yaw: NDArray[np.float64],
    stance: NDArray[np.float64],
    sit_offset: NDArray[np.float64],
    first_id: int,
) -> Crowd:
    n = xy.shape[0]
    body = _bodies(rng, n)
    # A long skirt or coat keeps the legs close together.
    narrow = rng.uniform(*_SKIRT_STANCE_M, n)
    return Crowd(
        person_id=np.arange(first_id, first_id + n, dtype=np.int32),
        pose=np.full(n, pose, np.int8),
        position=xy,
        yaw=yaw,
        stance_width_m=np.where(body.clothing == Clothing.SKIRT, narrow, stance),
        speed=np.zeros(n),
        path=np.repeat(xy[:, None, :], 2, axis=1),
        phase0=np.zeros(n),
        sit_offset=sit_offset,
        **body._asdict(),
    )


def sample_standing(
    rng: np.random.Generator, n: int, region: tuple[float, float, float, float], first_id: int
) -> Crowd:
    """Draw standing people, uniformly placed and turned, with random clothing.

    Clothing is TIGHT, WIDE or SKIRT with probabilities 0.45, 0.40, 0.15; feet together
    (0.12-0.20 m between the leg centres) or apart (0.25-0.45 m), equally likely; in a skirt or
    coat 0.12-0.25 m.

    Args:
        rng: Source of every random choice.
        n: Number of people.
        region: Where they stand: (x_min, y_min, x_max, y_max) in m.
        first_id: Person id of the first; the others follow.

    Returns:
        The crowd.

    Raises:
        ScanError: If n is negative or the region is empty.
    """
    x0, y0, x1, y1 = region
    if not (x0 <= x1 and y0 <= y1):
        msg = f"sample_standing: region must be (x_min, y_min, x_max, y_max), got {region}"
        raise ScanError(msg)
    n = _count(n)
    xy = np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)])
    yaw = rng.uniform(-np.pi, np.pi, n)
    apart = rng.random(n) < 0.5
    stance = np.where(apart, rng.uniform(0.25, 0.45, n), rng.uniform(0.12, 0.20, n))
    return _static(rng, Pose.STANDING, xy, yaw, stance, np.zeros(n), first_id)


def sample_sitting(
    rng: np.random.Generator, n: int, chairs_xy_yaw: ArrayLike, first_id: int
) -> Crowd:
    """Seat one person on each chair, knees on the seat's front edge.

    The seat is 0.40-0.48 m deep, so the knees are half of that plus 0.03 m (0.23-0.27 m) in
    front of the chair centre at 0.45 m. The shins are vertical (feet -0.03 to 0.03 m from
    under the knees, probability 0.5), tucked under the seat (feet 0.08-0.20 m behind, 0.25) or
    stretched out (feet 0.10-0.30 m in front, 0.25); the legs are 0.15-0.40 m apart (0.12-0.25 m
    in a skirt or coat). Clothing and body as :func:`sample_standing`.

    Args:
        rng: Source of every random choice.
        n: Number of people, one per chair.
        chairs_xy_yaw: Chair centre x, y (m) and the direction the seat faces (rad), (n, 3).
        first_id: Person id of the first; the others follow.

    Returns:
        The crowd.

    Raises:
        ScanError: If the chairs are not (n, 3) finite values.
    """
    chairs = np.asarray(chairs_xy_yaw, np.float64)
    if chairs.shape != (_count(n), 3) or not np.isfinite(chairs).all():
        msg = (
            f"sample_sitting: chairs_xy_yaw must be {n} finite rows (x, y, yaw), got {chairs.shape}"
        )
        raise ScanError(msg)
    knee = 0.5 * rng.uniform(0.40, 0.48, n) + 0.03
    mode = rng.choice(3, size=n, p=(0.5, 0.25, 0.25))
    offset = np.choose(
        mode,
        [rng.uniform(-0.03, 0.03, n), rng.uniform(-0.20, -0.08, n), rng.uniform(0.10, 0.30, n)],
    )
    yaw = chairs[:, 2]
    xy = chairs[:, :2] + (knee + offset)[:, None] * _unit(yaw)
    stance = rng.uniform(0.15, 0.40, n)
    return _static(rng, Pose.SITTING, xy, yaw, stance, offset, first_id)


def _pad(paths: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Stack paths of different lengths, repeating each one's last waypoint."""
    k = max([2, *(p.shape[0] for p in paths)])
    return np.stack([np.vstack([p, np.repeat(p[-1:], k - p.shape[0], axis=0)]) for p in paths])


def sample_walking(
    rng: np.random.Generator,
    paths: list[NDArray[np.float64]] | NDArray[np.float64],
    speeds: float | ArrayLike,
    first_id: int,
) -> Crowd:
    """Draw people walking given closed-loop paths at given speeds, with random clothing.

    Clothing and body as :func:`sample_standing`; step width (lateral distance between the feet)
    0.08-0.15 m; gait phase uniform.

    Args:
        rng: Source of every random choice.
        paths: Waypoints of each walker (m): a list of (K_i, 2) arrays, K_i >= 2, or (n, K, 2).
        speeds: Walking speed of all or of each walker (m/s), positive.
        first_id: Person id of the first; the others follow.

    Returns:
        The crowd.

    Raises:
        ScanError: If a path is not (K >= 2, 2) finite waypoints or has zero length, or the
            speeds do not fit.
    """
    pts = [np.asarray(p, np.float64) for p in paths]
    for i, p in enumerate(pts):
        if p.ndim != 2 or p.shape[0] < 2 or p.shape[1] != 2:
            msg = f"sample_walking: path {i} must have shape (K >= 2, 2), got {p.shape}"
            raise ScanError(msg)
    n = len(pts)
    v = np.asarray(speeds, np.float64)
    if v.ndim > 1 or v.size not in {1, n}:
        msg = f"sample_walking: speeds must be one value or {n}, got shape {v.shape}"
        raise ScanError(msg)
    path = _pad(pts) if n else np.zeros((0, 2, 2))
    step = np.diff(path, axis=1)
    first = np.argmax(np.hypot(step[..., 0], step[..., 1]) > 0.0, axis=1)
    head = step[np.arange(n), first] if n else np.zeros((0, 2))
    return Crowd(
        person_id=np.arange(first_id, first_id + n, dtype=np.int32),
        pose=np.full(n, Pose.WALKING, np.int8),
        position=path[:, 0],
        yaw=np.arctan2(head[:, 1], head[:, 0]),
        stance_width_m=rng.uniform(0.08, 0.15, n),
        speed=np.broadcast_to(v, (n,)),
        path=path,
        phase0=rng.random(n),
        sit_offset=np.zeros(n),
        **_bodies(rng, n)._asdict(),
    )


def concat(crowds: list[Crowd]) -> Crowd:
    """Put crowds together (ids are kept and must stay unique; paths are padded).

    Args:
        crowds: The parts.

    Returns:
        One crowd with all their people, in order.

    Raises:
        ScanError: If two parts share a person id.
    """
    crowds = [c for c in crowds if c.n_people]
    if not crowds:
        return sample_walking(np.random.default_rng(0), [], 1.0, 0)
    names = [f for f in Crowd.__dataclass_fields__ if f != "path"]
    parts = {f: np.concatenate([getattr(c, f) for c in crowds]) for f in names}
    path = _pad([p for c in crowds for p in c.path])
    return Crowd(path=path.reshape(-1, path.shape[1] if path.size else 2, 2), **parts)
