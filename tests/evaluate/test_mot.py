"""CLEAR-MOT: MOTA, MOTP and ID switches on small cases worked by hand."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from legdet.errors import DataFileError
from legdet.evaluate.mot import MOT_THRESHOLD_M, clear_mot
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
