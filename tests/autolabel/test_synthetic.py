from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.autolabel.keypoints import LEFT_ANKLE, LEFT_KNEE, RIGHT_ANKLE, RIGHT_KNEE, Frame
from legdet.autolabel.synthetic import SyntheticPose
from legdet.config import AutolabelConfig
from legdet.errors import ConfigError, LegdetError
from legdet.sensors.camera import Calibration, Camera, Extrinsics, look_rotation

LASER_HEIGHT_M = 0.3
LEGS = [LEFT_KNEE, RIGHT_KNEE, LEFT_ANKLE, RIGHT_ANKLE]
IMAGE = np.zeros((480, 640, 3), np.uint8)
EXACT = AutolabelConfig(
    keypoint_noise_px=0.0, keypoint_miss_prob=0.0, person_miss_prob=0.0, false_people_per_frame=0.0
)


@pytest.fixture(scope="module")
def calibration() -> Calibration:
    """A 640x480 camera of 60 deg, 0.5 m above the laser, looking along the laser's x axis."""
    camera = Camera.from_fov(640, 480, 60.0)
    extrinsics = Extrinsics.from_mount([0.0, 0.0, 0.5], look_rotation())
    return Calibration(camera, extrinsics, laser_height_m=LASER_HEIGHT_M)


def person(x: float, y: float) -> NDArray[np.float64]:
    """True L knee, R knee, L ankle, R ankle (4, 3) of a person facing the laser at (x, y)."""
    knee, ankle = 0.5 - LASER_HEIGHT_M, 0.08 - LASER_HEIGHT_M
    return np.array(
        [[x, y + 0.1, knee], [x, y - 0.1, knee], [x, y + 0.1, ankle], [x, y - 0.1, ankle]]
    )


def frame(*people: NDArray[np.float64], stamp: float = 1.0) -> Frame:
    truth = np.stack(people) if people else np.zeros((0, 4, 3))
    return Frame(IMAGE, stamp, truth=truth)


def test_exact_keypoints_are_the_projections(calibration: Calibration) -> None:
    truth = person(3.0, 0.5)
    found = SyntheticPose(calibration, EXACT).detect(frame(truth))
    assert found.n == 1
    uv, valid = calibration.project(truth)
    assert valid.all()
    np.testing.assert_allclose(found.xy[0, LEGS], uv, atol=1e-9)
    assert (found.confidence[0, LEGS] > 0).all()
    others = np.setdiff1d(np.arange(17), LEGS)
    assert (found.confidence[0, others] == 0).all()
    assert found.score[0] == pytest.approx(found.confidence[0, LEGS].mean(), abs=1e-6)


def test_noise_scales_with_one_over_depth(calibration: Calibration) -> None:
    config = EXACT.model_copy(update={"keypoint_noise_px": 4.0, "keypoint_noise_distance_m": 3.0})
    detector = SyntheticPose(calibration, config, seed=1)
    near, far = person(3.0, -0.6), person(6.0, 0.8)
    expected = np.stack([calibration.project(p)[0] for p in (near, far)])
    errors = np.stack(
        [
            detector.detect(frame(near, far, stamp=0.1 * i)).xy[:, LEGS] - expected
            for i in range(300)
        ]
    )  # (frames, people, 4, 2)
    std = errors.std(axis=(0, 2))  # (people, axis)
    np.testing.assert_allclose(std[0], 4.0, rtol=0.08)
    np.testing.assert_allclose(std[1], 2.0, rtol=0.08)
    assert np.abs(errors.mean(axis=(0, 2))).max() < 0.3


def test_confident_keypoints_are_the_well_placed_ones(calibration: Calibration) -> None:
    config = EXACT.model_copy(update={"keypoint_noise_px": 4.0})
    detector = SyntheticPose(calibration, config, seed=2)
    truth = person(3.0, 0.0)
    expected = calibration.project(truth)[0]
    found = [detector.detect(frame(truth, stamp=0.1 * i)) for i in range(300)]
    error = np.concatenate([np.linalg.norm(k.xy[0, LEGS] - expected, axis=1) for k in found])
    confidence = np.concatenate([k.confidence[0, LEGS] for k in found])
    assert 0.7 < confidence.mean() < 0.9
    assert error[confidence > np.median(confidence)].mean() < error[confidence < 0.5].mean()


def test_miss_rates(calibration: Calibration) -> None:
    config = EXACT.model_copy(update={"person_miss_prob": 0.3, "keypoint_miss_prob": 0.2})
    detector = SyntheticPose(calibration, config, seed=3)
    found = [detector.detect(frame(person(3.0, 0.0), stamp=0.1 * i)) for i in range(1000)]
    counts = np.array([k.n for k in found])
    # A found person is dropped only when all four keypoints are missed (0.2^4).
    assert counts.mean() == pytest.approx(0.7 * (1 - 0.2**4), abs=0.05)
    confidence = np.concatenate([k.confidence[:, LEGS].reshape(-1) for k in found])
    assert (confidence == 0).mean() == pytest.approx(0.2, abs=0.025)


def test_false_people_stand_in_view(calibration: Calibration) -> None:
    config = EXACT.model_copy(update={"false_people_per_frame": 2.0})
    detector = SyntheticPose(calibration, config, seed=4)
    found = [detector.detect(frame(stamp=0.1 * i)) for i in range(300)]
    counts = np.array([k.n for k in found])
    assert counts.mean() == pytest.approx(2.0, abs=0.25)
    xy = np.concatenate([k.xy[:, LEGS] for k in found])
    assert (xy >= 0).all()
    assert (xy <= [639, 479]).all()
    # Knees above ankles, and a leg of plausible length in the image.
    shin = xy[:, 2:, 1] - xy[:, :2, 1]
    assert (shin > 10).all()
    assert (shin < 300).all()
    # False people are less sure of themselves than real ones.
    real = SyntheticPose(calibration, EXACT).detect(frame(person(3.0, 0.0))).score
    assert np.concatenate([k.score for k in found]).mean() < 0.6 < real[0]


def test_a_nearer_shin_hides_the_ankles_behind_it(calibration: Calibration) -> None:
    detector = SyntheticPose(calibration, EXACT)
    near, behind = person(2.0, 0.0), person(4.0, 0.0)
    for order in ((near, behind), (behind, near)):
        found = detector.detect(frame(*order))
        assert found.n == 2
        depth_order = np.argsort(found.xy[:, LEFT_ANKLE, 1])  # the farther one's ankles are higher
        far_one, near_one = found.confidence[depth_order[0]], found.confidence[depth_order[1]]
        assert (near_one[LEGS] > 0).all()
        # The farther person's ankles are behind the near one's shins; its knees show above.
        assert (far_one[[LEFT_KNEE, RIGHT_KNEE]] > 0).all()
        assert (far_one[[LEFT_ANKLE, RIGHT_ANKLE]] == 0).all()
    # One metre to the side, nobody hides anybody.
    found = detector.detect(frame(near, person(4.0, 1.0)))
    assert (found.confidence[:, LEGS] > 0).all()


def test_a_shin_partly_out_of_the_image_still_hides(calibration: Calibration) -> None:
    # 1.2 m away, the near person's ankles are below the image; their shins still hide the
    # ankles of the person 2 m away.
    found = SyntheticPose(calibration, EXACT).detect(frame(person(1.2, 0.0), person(2.0, 0.0)))
    assert found.n == 2
    near, far = found.confidence
    assert (near[[LEFT_KNEE, RIGHT_KNEE]] > 0).all()
    assert (near[[LEFT_ANKLE, RIGHT_ANKLE]] == 0).all()
    assert (far[[LEFT_KNEE, RIGHT_KNEE]] > 0).all()
    assert (far[[LEFT_ANKLE, RIGHT_ANKLE]] == 0).all()


def test_people_out_of_view_are_not_returned(calibration: Calibration) -> None:
    detector = SyntheticPose(calibration, EXACT)
    assert detector.detect(frame(person(-3.0, 0.0), person(3.0, 10.0))).n == 0
    # At the image's left edge (y = 3 tan 30 deg): the left leg is out, the right one in.
    edge = detector.detect(frame(person(3.0, 3.0 * np.tan(np.radians(30.0)))))
    assert edge.n == 1
    assert edge.confidence[0, [LEFT_KNEE, LEFT_ANKLE]].tolist() == [0.0, 0.0]
    assert (edge.confidence[0, [RIGHT_KNEE, RIGHT_ANKLE]] > 0).all()


def test_deterministic_per_seed_and_frame(calibration: Calibration) -> None:
    config = AutolabelConfig(false_people_per_frame=1.0)
    frames = [frame(person(3.0, 0.0), person(5.0, 1.0), stamp=0.1 * i) for i in range(5)]
    first = [SyntheticPose(calibration, config, seed=7).detect(f) for f in frames]
    detector = SyntheticPose(calibration, config, seed=7)
    again = [detector.detect(f) for f in reversed(frames)][::-1]
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.xy, b.xy)
        np.testing.assert_array_equal(a.confidence, b.confidence)
    other = SyntheticPose(calibration, config, seed=8).detect(frames[0])
    assert other.xy.shape != first[0].xy.shape or not np.array_equal(other.xy, first[0].xy)


def test_a_frame_without_truth_is_refused(calibration: Calibration) -> None:
    with pytest.raises(LegdetError, match=r"stamp 2\.5 has no true knees and ankles"):
        SyntheticPose(calibration, EXACT).detect(Frame(IMAGE, 2.5))


def test_negative_seed_is_refused(calibration: Calibration) -> None:
    with pytest.raises(ConfigError, match="seed must be >= 0, got -1"):
        SyntheticPose(calibration, EXACT, seed=-1)
