"""Several lasers at once: their detections in a common frame, each person reported once.

Each laser has its own detector; its detections are moved into the common frame
(:func:`legdet.detect.frames.detections_in_frame`), and :class:`LaserMerger` joins them into one
result per scan of the first (reference) laser:

* the reference scan's detections, and those of the scan of every other laser nearest to it in
  time, if at most ``merge_window_s`` away (before or after it);
* every leg of them (legs are observations: two lasers that see a leg give two legs);
* the people, most probable first, each dropped when a person of another laser already kept
  lies within ``merge_radius_m`` (the same person seen twice). People of one laser never merge
  with each other: the detector has paired their legs already.

The stamp, scan index and segment count of a result are the reference scan's (the segment count
adds the others'). Leg indices of a person point into the joined legs.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Generic, TypeVar

import numpy as np

from legdet.config import DetectConfig
from legdet.errors import LegdetError
from legdet.results.detections import Detections, Legs, People

__all__ = ["LaserMerger", "merge_detections"]

_S = TypeVar("_S")


def merge_detections(
    parts: Sequence[Detections], frame: str, radius_m: float
) -> tuple[Detections, int]:
    """Join the detections of several lasers, all in one frame, into one result.

    Args:
        parts: One laser's detections each, positions in ``frame``; the first gives the stamp
            and scan index.
        frame: The common frame.
        radius_m: People of different lasers closer than this are one person (m).

    Returns:
        The joined detections, and how many people were dropped as seen twice.

    Raises:
        LegdetError: If ``parts`` is empty or a part is in another frame.
    """
    if not parts:
        msg = "merge_detections: no detections to merge"
        raise LegdetError(msg)
    for part in parts:
        if part.frame_id != frame:
            msg = f"merge_detections: detections in frame {part.frame_id!r}; expected {frame!r}"
            raise LegdetError(msg)
    leg_offset = np.cumsum([0] + [p.legs.n for p in parts])[:-1]
    legs = Legs(
        np.concatenate([p.legs.x for p in parts]),
        np.concatenate([p.legs.y for p in parts]),
        np.concatenate([p.legs.probability for p in parts]),
        np.concatenate([p.legs.segment for p in parts]),
    )
    laser = np.concatenate([np.full(p.people.n, k) for k, p in enumerate(parts)]).astype(int)
    x = np.concatenate([p.people.x for p in parts])
    y = np.concatenate([p.people.y for p in parts])
    probability = np.concatenate([p.people.probability for p in parts])
    left = np.concatenate([p.people.left_leg + o for p, o in zip(parts, leg_offset, strict=True)])
    right = np.concatenate(
        [
            np.where(p.people.right_leg >= 0, p.people.right_leg + o, -1)
            for p, o in zip(parts, leg_offset, strict=True)
        ]
    )
    order = np.argsort(-probability, kind="stable")
    kept: list[int] = []
    for i in order.tolist():  # a handful of people per scan
        near = [
            k
            for k in kept
            if laser[k] != laser[i] and np.hypot(x[k] - x[i], y[k] - y[i]) < radius_m
        ]
        if not near:
            kept.append(i)
    keep = np.sort(np.array(kept, dtype=np.int64))
    people = People(x[keep], y[keep], probability[keep], left[keep], right[keep])
    first = parts[0]
    merged = Detections(
        first.stamp,
        frame,
        first.scan_index,
        sum(p.n_segments for p in parts),
        legs,
        people,
    )
    return merged, int(x.size - keep.size)


class LaserMerger(Generic[_S]):
    """Joins the detections of several lasers, scan by scan of the first one.

    A reference scan is joined once the stream has moved on past it: at the next reference scan
    (:meth:`add` returns it then) or at the end (:meth:`finish`). Of each other laser, the scan
    nearest in time within ``merge_window_s`` (before or after) joins it, each scan at most one
    reference scan.

    Args:
        lasers: The lasers' names (topics), the reference first.
        frame: The common frame the detections are given in.
        config: ``merge_radius_m`` and ``merge_window_s``.
    """

    def __init__(self, lasers: Sequence[str], frame: str, config: DetectConfig) -> None:
        if not lasers:
            msg = "LaserMerger: no lasers"
            raise LegdetError(msg)
        self.lasers = tuple(lasers)
        self.frame = frame
        self.config = config
        self.n_duplicates = 0
        self.n_joined = dict.fromkeys(self.lasers, 0)
        self._pending: tuple[_S, Detections] | None = None
        self._latest: dict[str, Detections] = {}
        self._candidates: dict[str, list[Detections]] = {}
        self._used: set[int] = set()

    def add(self, laser: str, detections: Detections, item: _S) -> tuple[_S, Detections] | None:
        """Take one laser's detections; a reference scan returns the previous one, joined.

        Args:
            laser: The laser's name (one of ``lasers``).
            detections: Its detections of one scan, in the common frame.
            item: What to hand back with a reference scan's joined result (its scan).

        Returns:
            The previous reference scan's item and joined detections, when ``laser`` is the
            reference and there was one; else None.

        Raises:
            LegdetError: If the laser is not one of ``lasers``.
        """
        if laser not in self.n_joined:
            msg = f"LaserMerger: laser {laser!r}; expected one of {', '.join(self.lasers)}"
            raise LegdetError(msg)
        window = self.config.merge_window_s
        if laser != self.lasers[0]:
            self._latest[laser] = detections
            pending = self._pending
            if pending is not None and abs(detections.stamp - pending[1].stamp) <= window:
                self._candidates.setdefault(laser, []).append(detections)
            return None
        joined = self.finish()
        self._pending = (item, detections)
        self._candidates = {
            name: [d]
            for name, d in self._latest.items()
            if id(d) not in self._used and abs(d.stamp - detections.stamp) <= window
        }
        return joined

    def finish(self) -> tuple[_S, Detections] | None:
        """Return the last reference scan, joined (None when there is none left)."""
        if self._pending is None:
            return None
        item, reference = self._pending
        self._pending = None
        parts = [reference]
        for name in self.lasers[1:]:
            found = self._candidates.get(name, [])
            if found:
                best = min(found, key=lambda d: abs(d.stamp - reference.stamp))
                parts.append(best)
                self._used.add(id(best))
                self.n_joined[name] += 1
        self._used &= {id(d) for d in self._latest.values()}  # only these can come again
        self.n_joined[self.lasers[0]] += 1
        merged, duplicates = merge_detections(parts, self.frame, self.config.merge_radius_m)
        self.n_duplicates += duplicates
        return item, merged
