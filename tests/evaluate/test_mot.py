"""CLEAR-MOT: MOTA, MOTP and ID switches on cases worked by hand, and against py-motmetrics."""

from __future__ import annotations

import math
from collections.abc import Sequence

import motmetrics as mm
import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.errors import DataFileError
from legdet.evaluate.mot import MOT_THRESHOLD_M, clear_mot, duration_s
from legdet.results.positions import ScanPositions

Scene = Sequence[Sequence[tuple[int, float, float]]]  # per scan: (id, x, y)


def positions(scans: Scene) -> ScanPositions:
    n = len(scans)
    return ScanPositions.from_scans(
        list(range(n)),
        [0.1 * k for k in range(n)],
        [np.array([(x, y) for _, x, y in s], np.float64).reshape(-1, 2) for s in scans],
        ids=[np.array([i for i, _, _ in s], np.int64) for s in scans],
    )


def test_the_threshold_is_leigh_s() -> None:
    assert MOT_THRESHOLD_M == 0.75


def test_two_scans_two_people() -> None:
    # scan 0: person 1 at (0,0) <- track a (10) at 0.1 m; person 2 at (3,0) <- track b (11) at
    #   0.2 m: 2 matches.
    # scan 1: person 1 <- track c (12) at 0.2 m: person 1 was with a, a is gone, so c matches in
    #   step 2 -> 1 ID switch. Person 2 has nothing within 0.75 m -> 1 miss. Track d (13) at
    #   (6,0) -> 1 false positive.
    # People 4; MOTA = 1 - (1 + 1 + 1) / 4 = 0.25; MOTP = (0.1 + 0.2 + 0.2) / 3 m.
    truth = positions([[(1, 0, 0), (2, 3, 0)], [(1, 0, 0), (2, 3, 0)]])
    tracks = positions([[(10, 0.1, 0), (11, 3.2, 0)], [(12, 0.2, 0), (13, 6, 0)]])
    m = clear_mot(tracks, truth)
    counts = (m.n_truth, m.n_matches, m.n_false_positives, m.n_misses, m.n_id_switches)
    assert counts == (4, 3, 1, 1, 1)
    assert m.mota == pytest.approx(0.25)
    assert m.motp_m == pytest.approx(0.5 / 3)


def test_a_track_near_a_person_in_under_half_its_reports_is_a_false_track() -> None:
    # Person 1 stands at (0, 0) for four scans (0.1 s apart). Track 10 follows them in scans 0-3;
    # track 11 sits on a pole at (4, 0) in all four; track 12 is near person 1 in scan 0 only of
    # its two reports (1 of 2 is not under half: not false); track 13 near them in 1 of its 3.
    truth = positions([[(1, 0, 0)]] * 4)
    tracks = positions(
        [
            [(10, 0, 0), (11, 4, 0), (12, 0.5, 0), (13, 0.3, 0)],
            [(10, 0, 0), (11, 4, 0), (12, 3, 0), (13, 3, 0)],
            [(10, 0, 0), (11, 4, 0), (13, 3, 0)],
            [(10, 0, 0), (11, 4, 0)],
        ]
    )
    m = clear_mot(tracks, truth)
    assert (m.n_tracks, m.n_false_tracks) == (4, 2)
    assert m.duration_s == pytest.approx(0.4)  # 0 to 0.3 s, plus one period
    assert m.false_tracks_per_minute == pytest.approx(60 * 2 / 0.4)
    assert m.as_dict()["false_tracks"] == 2


def test_duration_needs_increasing_stamps() -> None:
    assert duration_s(np.array([0.0, 0.5, 1.0])) == pytest.approx(1.5)
    assert duration_s(np.zeros(5)) == 0.0  # unknown stamps
    assert duration_s(np.array([3.0])) == 0.0
    unstamped = ScanPositions.from_scans([0, 1], [0.0, 0.0], [np.zeros((1, 2))] * 2)
    assert clear_mot(unstamped, unstamped).false_tracks_per_minute is None


def test_a_kept_correspondence_beats_a_nearer_track() -> None:
    # scan 0: person 1 at (0,0) <- track a at 0.5 m. scan 1: a is 0.6 m away (still within 0.75),
    # track b 0.05 m away. Step 1 keeps (1, a): no switch; b is a false positive.
    # (Hungarian alone would take b and count a switch.) MOTA = 1 - 1/2 = 0.5.
    truth = positions([[(1, 0, 0)], [(1, 0, 0)]])
    tracks = positions([[(10, 0.5, 0)], [(10, 0.6, 0), (11, 0.05, 0)]])
    m = clear_mot(tracks, truth)
    assert (m.n_matches, m.n_false_positives, m.n_id_switches) == (2, 1, 0)
    assert m.mota == pytest.approx(0.5)
    assert m.motp_m == pytest.approx(0.55)


def test_a_switch_is_counted_after_a_gap() -> None:
    # person 1 matched to a in scan 0, unmatched in scan 1 (no track), matched to b in scan 2:
    # the person remembers a, so b is an ID switch. Matches 2, misses 1, switches 1:
    # MOTA = 1 - 2/3.
    truth = positions([[(1, 0, 0)], [(1, 0, 0)], [(1, 0, 0)]])
    tracks = positions([[(10, 0, 0)], [], [(11, 0, 0)]])
    m = clear_mot(tracks, truth)
    assert (m.n_matches, m.n_misses, m.n_id_switches) == (2, 1, 1)
    assert m.mota == pytest.approx(1 / 3)


def test_swapped_ids_count_two_switches() -> None:
    # two people far apart; their tracks swap between the scans: both memories break (a and b
    # are 3 m from the person they used to follow), both people are matched in step 2 to the
    # other track: 2 switches. MOTA = 1 - 2/4.
    truth = positions([[(1, 0, 0), (2, 3, 0)], [(1, 0, 0), (2, 3, 0)]])
    tracks = positions([[(10, 0, 0), (11, 3, 0)], [(10, 3, 0), (11, 0, 0)]])
    m = clear_mot(tracks, truth)
    assert m.n_id_switches == 2
    assert m.mota == pytest.approx(0.5)


def test_beyond_the_threshold_is_a_miss_and_a_false_positive() -> None:
    truth = positions([[(1, 0, 0)]])
    m = clear_mot(positions([[(10, 0.8, 0)]]), truth)
    assert (m.n_matches, m.n_misses, m.n_false_positives) == (0, 1, 1)
    assert m.mota == pytest.approx(-1.0)
    assert m.motp_m is None
    assert clear_mot(positions([[(10, 0.8, 0)]]), truth, threshold_m=1.0).n_matches == 1


def test_perfect_tracks() -> None:
    truth = positions([[(1, 0, 0), (2, 1, 1)], [(1, 0.1, 0), (2, 1, 1.1)]])
    m = clear_mot(truth, truth)
    assert m.mota == 1.0
    assert m.motp_m == 0.0
    assert m.as_dict()["id_switches"] == 0


def test_errors() -> None:
    truth = positions([[(1, 0, 0)]])
    with pytest.raises(DataFileError, match="has nobody in it"):
        clear_mot(truth, positions([[]]))
    with pytest.raises(DataFileError, match="1 track scans but 2 ground-truth scans"):
        clear_mot(truth, positions([[(1, 0, 0)], [(1, 0, 0)]]))
    with pytest.raises(DataFileError, match="ids repeat in scan 0"):
        clear_mot(positions([[(10, 0, 0), (10, 1, 0)]]), truth)
    with pytest.raises(DataFileError, match="threshold_m -1"):
        clear_mot(truth, truth, threshold_m=-1.0)


# --- cross-check against py-motmetrics ---------------------------------------------------------


def _generated_sequence(rng: np.random.Generator) -> tuple[ScanPositions, ScanPositions]:
    """People wandering in a 4 m square, come and go; tracks that miss, drift, switch, swap."""
    n_scans, n_people = int(rng.integers(5, 40)), int(rng.integers(1, 6))
    where = rng.uniform(0, 4, (n_people, 2))
    here = rng.random(n_people) < 0.8
    track_of = 100 + np.arange(n_people)  # each person's current track id
    next_id = 1000
    false_tracks: dict[int, NDArray[np.float64]] = {}
    truth_scans: list[list[tuple[int, float, float]]] = []
    track_scans: list[list[tuple[int, float, float]]] = []
    for _ in range(n_scans):
        where = where + rng.normal(0, 0.15, where.shape)
        here ^= rng.random(n_people) < 0.1  # leave or come back
        if n_people > 1 and rng.random() < 0.1:  # two tracks swap their people
            a, b = rng.choice(n_people, 2, replace=False)
            track_of[[a, b]] = track_of[[b, a]]
        for i in np.flatnonzero(rng.random(n_people) < 0.05):  # a track breaks: a new id
            track_of[i], next_id = next_id, next_id + 1
        if rng.random() < 0.3:  # a false track appears
            false_tracks[next_id], next_id = rng.uniform(0, 4, 2), next_id + 1
        for t in [t for t in false_tracks if rng.random() < 0.2]:  # or ends
            del false_tracks[t]
        truth_scans.append([(int(i), *where[i].tolist()) for i in np.flatnonzero(here)])
        seen = np.flatnonzero(here & (rng.random(n_people) < 0.85))  # misses
        noise = rng.normal(0, rng.choice([0.1, 0.4]), (seen.size, 2))  # 0.4: some beyond 0.75 m
        scan = [
            (int(track_of[i]), *(where[i] + e).tolist()) for i, e in zip(seen, noise, strict=True)
        ]
        scan += [(t, *xy.tolist()) for t, xy in false_tracks.items()]
        track_scans.append(scan)
    return positions(track_scans), positions(truth_scans)


def _motmetrics(tracks: ScanPositions, truth: ScanPositions) -> dict[str, float]:
    acc = mm.MOTAccumulator(auto_id=True)
    for k in range(truth.n_scans):
        gt_xy, hyp_xy = truth.xy[truth.of(k)], tracks.xy[tracks.of(k)]
        d = np.linalg.norm(gt_xy[:, None, :] - hyp_xy[None, :, :], axis=2)
        d[d > MOT_THRESHOLD_M] = np.nan  # motmetrics: NaN = may not be paired
        acc.update(truth.ids[truth.of(k)].tolist(), tracks.ids[tracks.of(k)].tolist(), d)
    names = ["mota", "motp", "num_switches", "num_false_positives", "num_misses", "num_matches"]
    summary = mm.metrics.create().compute(acc, metrics=names)
    return {name: float(summary[name].iloc[0]) for name in names}


def test_clear_mot_equals_py_motmetrics_on_generated_tracks() -> None:
    rng = np.random.default_rng(15)
    n_switches = n_misses = n_false = 0
    for _ in range(100):
        tracks, truth = _generated_sequence(rng)
        if truth.n == 0:
            continue
        ours, theirs = clear_mot(tracks, truth), _motmetrics(tracks, truth)
        assert ours.mota == pytest.approx(theirs["mota"], abs=1e-12)
        if ours.motp_m is None:
            assert math.isnan(theirs["motp"])
        else:
            assert ours.motp_m == pytest.approx(theirs["motp"], abs=1e-12)
        assert ours.n_id_switches == theirs["num_switches"]
        assert ours.n_false_positives == theirs["num_false_positives"]
        assert ours.n_misses == theirs["num_misses"]
        # motmetrics counts a switch as its own event, not as a match
        assert ours.n_matches == theirs["num_matches"] + theirs["num_switches"]
        n_switches += ours.n_id_switches
        n_misses += ours.n_misses
        n_false += ours.n_false_positives
    assert min(n_switches, n_misses, n_false) > 100  # the sequences exercise every kind of error
