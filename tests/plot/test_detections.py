"""Pictures of detections: PNG for a scan, GIF or MP4 for a range."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import imageio_ffmpeg
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image

from legdet.config import SimConfig
from legdet.detect import LegDetector
from legdet.errors import DataFileError
from legdet.plot.detections import (
    _draw,
    _figure,
    _fixed_view,
    animate_detections,
    check_suffix,
    draw_detections,
    has_ffmpeg,
)
from legdet.results import Detections
from legdet.sensors.laser import Scan, sensor
from legdet.sim import make_scenario, simulate


@pytest.fixture(scope="module")
def frames() -> list[tuple[Scan, Detections]]:
    detector = LegDetector("simulator")  # the model of simulated LMS200 scans
    scans = simulate(make_scenario("group", 3, n_scans=3), SimConfig()).scans()
    spec = sensor("sick_lms200")
    scans.append(spec.make_scan(np.full(spec.n_beams, np.inf), stamp=1.0))  # nothing in range
    return [(s, detector.detect(s, k)) for k, s in enumerate(scans)]


def test_a_png_of_one_scan(tmp_path: Path, frames: list[tuple[Scan, Detections]]) -> None:
    assert frames[0][1].people.n > 0
    for k, (scan, found) in enumerate(frames):
        out = draw_detections(scan, found, tmp_path / f"s{k}.png")
        with Image.open(out) as image:
            assert image.format == "PNG"
            assert image.size == (900, 700)


def test_a_gif_of_a_range(tmp_path: Path, frames: list[tuple[Scan, Detections]]) -> None:
    out = tmp_path / "r.gif"
    assert animate_detections(iter(frames), out, fps=5) == 4
    with Image.open(out) as image:
        assert image.format == "GIF"
        assert getattr(image, "n_frames", 1) == 4
        assert image.info["duration"] == 200
    assert [p.name for p in tmp_path.iterdir()] == ["r.gif"]  # no temporary left


def _whole(scan: Scan, found: Detections) -> np.ndarray:
    """A frame drawn whole on a figure of its own, as animations were drawn before."""
    fig, ax = _figure()
    _draw(ax, scan, found)
    _fixed_view(ax, scan)
    canvas: Any = FigureCanvasAgg(fig)  # matplotlib's Agg methods are untyped
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].astype(np.float64)


def test_each_animation_frame_is_its_scan_drawn_whole(
    tmp_path: Path, frames: list[tuple[Scan, Detections]]
) -> None:
    """The frames drawn over one background look as each frame drawn on a figure of its own."""
    animate_detections(iter(frames), tmp_path / "r.gif")
    with Image.open(tmp_path / "r.gif") as gif:
        drawn = []
        for k in range(len(frames)):
            gif.seek(k)
            drawn.append(np.asarray(gif.convert("RGB"), dtype=np.float64))
    for k, (scan, found) in enumerate(frames):
        errors = [float(np.abs(d - _whole(scan, found)).mean()) for d in drawn]
        # Its own frame is the closest, and close: the animation keeps the first frame's
        # layout, and only the empty last scan's legend is narrow enough to move the axes on a
        # figure of its own.
        assert int(np.argmin(errors)) == k, errors
        if k < len(frames) - 1:
            assert errors[k] < 0.5, errors


def test_mp4_without_ffmpeg_says_so_and_suggests_a_gif(
    tmp_path: Path, frames: list[tuple[Scan, Detections]], monkeypatch: pytest.MonkeyPatch
) -> None:
    def missing() -> str:
        msg = "no ffmpeg"
        raise RuntimeError(msg)

    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", missing)
    with pytest.raises(DataFileError, match=r"needs ffmpeg.*\.gif"):
        animate_detections(frames, tmp_path / "r.mp4")
    assert not (tmp_path / "r.mp4").exists()


def test_mp4_with_ffmpeg(tmp_path: Path, frames: list[tuple[Scan, Detections]]) -> None:
    if not has_ffmpeg():
        pytest.skip("no ffmpeg: neither on PATH nor from the imageio-ffmpeg package")
    out = tmp_path / "r.mp4"
    assert animate_detections(frames, out) == 4
    assert out.stat().st_size > 0


def test_bad_animations_are_refused(tmp_path: Path, frames: list[tuple[Scan, Detections]]) -> None:
    with pytest.raises(DataFileError, match="no scans to animate"):
        animate_detections([], tmp_path / "r.gif")
    with pytest.raises(DataFileError, match=r"\.gif or \.mp4"):
        animate_detections(frames, tmp_path / "r.png")

    def broken() -> Iterator[tuple[Scan, Detections]]:
        yield frames[0]
        msg = "bag cut short"
        raise RuntimeError(msg)

    with pytest.raises(RuntimeError, match="cut short"):
        animate_detections(broken(), tmp_path / "r.gif")
    assert list(tmp_path.iterdir()) == []
    assert check_suffix(Path("a.MP4")) == "mp4"
    with pytest.raises(DataFileError, match="unknown picture suffix"):
        check_suffix(Path("a.jpg"))
