"""Pictures of detections: a scan's points, its legs and people, as PNG, animated GIF or MP4.

Legs are circles at their segment centroids, coloured by their probability (colour bar); people
are crosses joined to their legs, labelled with their probability. Everything is in the laser
frame (x forward, y left, laser at the origin). One scan makes a PNG; a range of scans makes an
animated GIF (Pillow) or MP4 (ffmpeg, through imageio-ffmpeg), whose view is fixed: the field of
view out to the scans' range limit (at most :data:`ANIMATION_RANGE_M`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch
from PIL import Image

from legdet.errors import DataFileError
from legdet.io.atomic import atomic_write
from legdet.plot.map import add_sensor, marker_handle, new_figure, save_png
from legdet.plot.scan import fit_view
from legdet.results.detections import Detections
from legdet.sensors.laser import Scan, SensorSpec

__all__ = [
    "ANIMATION_RANGE_M",
    "DETECTION_SIZE_IN",
    "animate_detections",
    "check_suffix",
    "draw_detections",
]

DETECTION_SIZE_IN = (9.0, 7.0)
"""Width and height of a detection picture (inches)."""
ANIMATION_RANGE_M = 10.0
"""Farthest range an animation's fixed view shows (m)."""

_CMAP = "plasma"
_LEG_RADIUS_M = 0.1
_POINT_COLOUR = "0.45"
_PERSON_COLOUR = "tab:green"
_SUFFIXES = (".png", ".gif", ".mp4")


def _sensor(scan: Scan) -> SensorSpec:
    """The scan's geometry as a sensor, for the field-of-view wedge."""
    return SensorSpec(
        name=scan.frame_id,
        description="",
        angle_min=scan.angle_min,
        angle_increment=scan.angle_increment,
        n_beams=scan.n_beams,
        range_min=scan.range_min,
        range_max=scan.range_max,
        scan_time=0.0,
        range_noise_m=0.0,
    )


def _draw(ax: Axes, scan: Scan, detections: Detections) -> list[Line2D | Patch]:
    """Draw one scan and its detections; return the legend handles."""
    x, y = scan.points()
    ax.scatter(x, y, s=5, color=_POINT_COLOUR, zorder=2, linewidths=0)
    handles: list[Line2D | Patch] = [
        marker_handle(f"laser points: {x.size} of {scan.n_beams} beams", "o", _POINT_COLOUR)
    ]
    legs, people = detections.legs, detections.people
    if legs.n:
        rgba = colormaps[_CMAP](legs.probability.astype(np.float64))
        circles = PatchCollection(
            [
                Circle((float(a), float(b)), _LEG_RADIUS_M)
                for a, b in zip(legs.x, legs.y, strict=True)
            ],
            facecolor="none",
            edgecolors=[tuple(c) for c in rgba],
            linewidth=2.0,
            zorder=4,
        )
        ax.add_collection(circles)
    handles.append(
        marker_handle(
            f"leg (colour: probability): {legs.n}", "o", "tab:purple", size=9, is_hollow=True
        )
    )
    if people.n:
        both = people.right_leg >= 0
        a, b = people.left_leg[both], people.right_leg[both]
        segments = np.stack(
            [np.column_stack([legs.x[a], legs.y[a]]), np.column_stack([legs.x[b], legs.y[b]])],
            axis=1,
        )
        ax.add_collection(
            LineCollection(list(segments), colors=_PERSON_COLOUR, linewidths=1.0, zorder=3)
        )
        ax.scatter(
            people.x, people.y, s=70, marker="X", color=_PERSON_COLOUR, zorder=5, linewidths=0
        )
        for px, py, p in zip(people.x, people.y, people.probability, strict=True):
            ax.annotate(
                f"{p:.2f}",
                (float(px), float(py)),
                xytext=(6, 6),
                textcoords="offset points",
                fontsize=8,
                color="darkgreen",
                zorder=6,
            )
    one_leg = int(np.sum(people.right_leg < 0))
    handles.append(
        marker_handle(
            f"person: {people.n} ({one_leg} seen on one leg)", "X", _PERSON_COLOUR, size=8
        )
    )
    handles.append(add_sensor(ax, np.zeros(3), _sensor(scan), colour="gold"))
    ax.set_xlabel("x (m), laser frame: forward")
    ax.set_ylabel("y (m): left")
    ax.set_title(
        f"scan {detections.scan_index}, t = {detections.stamp:.3f} s, frame {scan.frame_id!r}: "
        f"{detections.n_segments} segments",
        fontsize=11,
    )
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncols=2, fontsize=8)
    return handles


def _figure() -> tuple[Figure, Axes]:
    fig, ax = new_figure(DETECTION_SIZE_IN)
    colours = ScalarMappable(norm=Normalize(0.0, 1.0), cmap=_CMAP)
    fig.colorbar(colours, ax=ax, label="leg probability", shrink=0.8)
    return fig, ax


def draw_detections(scan: Scan, detections: Detections, out: Path) -> Path:
    """Draw one scan with its legs and people and write it as PNG (atomically).

    Args:
        scan: The scan.
        detections: What was found in it.
        out: Destination ``.png`` file.

    Returns:
        ``out``.

    Raises:
        DataFileError: If the file cannot be written.
    """
    fig, ax = _figure()
    _draw(ax, scan, detections)
    x, y = scan.points()
    extent = [np.column_stack([x, y]), np.zeros((1, 2))]
    extent += [np.column_stack([detections.legs.x, detections.legs.y])]
    fit_view(ax, np.concatenate(extent))
    return save_png(fig, out)


def _fixed_view(ax: Axes, scan: Scan) -> None:
    """Show the field of view out to the range limit (capped), the same for every frame."""
    reach = min(scan.range_max, ANIMATION_RANGE_M)
    angles = np.append(scan.angles, 0.0)
    x = np.append(reach * np.cos(angles), 0.0)
    y = np.append(reach * np.sin(angles), 0.0)
    fit_view(ax, np.column_stack([x, y]))


def has_ffmpeg() -> bool:
    """Return whether MP4 can be written: whether imageio-ffmpeg finds an ffmpeg.

    It takes the one that ``IMAGEIO_FFMPEG_EXE`` names, else the binary its wheel ships
    (imageio-ffmpeg is a dependency of legdet's ``plot`` extra), else ``ffmpeg`` on PATH.
    """
    try:
        import imageio_ffmpeg  # noqa: PLC0415 - only for MP4

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return False
    return True


class _GifFrames:
    """Frames collected and written as one animated GIF by Pillow.

    The first frame gets the adaptive (median cut) palette that Pillow makes for a frame, and
    it serves every frame: each pixel takes the nearest of its colours, looked up in a table of
    every RGB colour filled in as colours appear. A palette of its own took about 0.1 s a frame,
    and Pillow's own mapping onto a given palette is approximate (white came out light grey).
    The colour bar is in every frame, so the colours of the legs are in the palette.
    """

    def __init__(self, path: Path, size: tuple[int, int], fps: int) -> None:
        self._path, self._size, self._fps = path, size, fps
        self._frames: list[Image.Image] = []
        self._palette = np.zeros((0, 3))
        self._index = np.zeros(0, np.int16)  # palette index of each 24-bit colour, -1 unknown

    def add(self, rgba: bytes) -> None:
        rgb = Image.frombuffer("RGBA", self._size, rgba, "raw", "RGBA", 0, 1).convert("RGB")
        if not self._frames:
            first = rgb.quantize(256, method=Image.Quantize.MEDIANCUT)
            self._palette = np.asarray(first.getpalette(), np.float64).reshape(-1, 3)
            self._index = np.full(1 << 24, -1, np.int16)
        pixels = np.frombuffer(rgb.tobytes(), np.uint8).reshape(-1, 3).astype(np.int32)
        codes = (pixels[:, 0] << 16) | (pixels[:, 1] << 8) | pixels[:, 2]
        index = self._index[codes]
        unknown = index < 0
        if unknown.any():
            new = np.unique(codes[unknown])
            colours = np.column_stack([new >> 16, (new >> 8) & 255, new & 255])
            distance = ((colours[:, None, :] - self._palette[None, :, :]) ** 2).sum(axis=2)
            self._index[new] = np.argmin(distance, axis=1)
            index = self._index[codes]
        frame = Image.frombuffer(
            "P", self._size, index.astype(np.uint8).tobytes(), "raw", "P", 0, 1
        )
        frame.putpalette(self._palette.astype(np.uint8).reshape(-1).tolist())
        self._frames.append(frame)

    def close(self) -> None:
        first, *rest = self._frames
        first.save(
            self._path, save_all=True, append_images=rest, duration=int(1000 / self._fps), loop=0
        )


class _Mp4Frames:
    """Frames piped to ffmpeg (imageio-ffmpeg) as they come, encoded as H.264 MP4."""

    def __init__(self, path: Path, size: tuple[int, int], fps: int) -> None:
        import imageio_ffmpeg  # noqa: PLC0415 - only for MP4

        self._pipe = imageio_ffmpeg.write_frames(
            str(path),
            size,
            pix_fmt_in="rgba",
            fps=fps,
            macro_block_size=1,
            ffmpeg_log_level="error",
        )
        self._pipe.send(None)  # start ffmpeg

    def add(self, rgba: bytes) -> None:
        self._pipe.send(rgba)

    def close(self) -> None:
        self._pipe.close()


def _frames_for(out: Path) -> type[_GifFrames | _Mp4Frames]:
    suffix = out.suffix.lower()
    if suffix == ".gif":
        return _GifFrames
    if suffix == ".mp4":
        if not has_ffmpeg():
            msg = (
                f"{out}: writing MP4 needs ffmpeg, which was not found (not on PATH); install "
                "ffmpeg, or write an animated GIF instead (--out NAME.gif)"
            )
            raise DataFileError(msg)
        return _Mp4Frames
    msg = f"{out}: an animation is written as .gif or .mp4, got {out.suffix!r}"
    raise DataFileError(msg)


class _Animation:
    """One figure whose static parts are drawn once; each frame redraws only what changes.

    The layout is fixed on the first frame (drawn whole, legend and title included, so the
    constrained layout leaves them room). The axes, ticks, grid, labels and colour bar are then
    drawn once into a background, which each frame restores before drawing its own points,
    legs, people, laser wedge, title and legend on top (matplotlib's blitting): drawing the text
    of the static parts was most of a frame's time.
    """

    def __init__(self, first: tuple[Scan, Detections]) -> None:
        self.fig, self.ax = _figure()
        canvas: Any = FigureCanvasAgg(self.fig)  # matplotlib's Agg methods are untyped
        self.canvas = canvas
        self._view: tuple[tuple[float, float], tuple[float, float]] | None = None
        self._background: Any = None
        added = self._add(*first)
        _fixed_view(self.ax, first[0])
        canvas.draw()
        self.fig.set_layout_engine("none")
        self._remove(added)

    def _add(self, scan: Scan, detections: Detections) -> list[Artist]:
        before = set(self.ax.get_children())
        _draw(self.ax, scan, detections)
        added = [a for a in self.ax.get_children() if a not in before]
        return sorted(added, key=lambda a: a.get_zorder())

    def _remove(self, added: list[Artist]) -> None:
        for artist in added:
            artist.remove()
        self.ax.set_title("")

    def frame(self, scan: Scan, detections: Detections) -> bytes:
        """Draw one scan and its detections; return the figure's pixels (RGBA rows)."""
        _fixed_view(self.ax, scan)
        view = (self.ax.get_xlim(), self.ax.get_ylim())
        if view != self._view:  # a laser of another reach: the ticks change
            self.canvas.draw()
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
            self._view = view
        self.canvas.restore_region(self._background)
        added = self._add(scan, detections)
        renderer = self.canvas.get_renderer()
        for artist in [*added, self.ax.title]:
            artist.draw(renderer)
        pixels = bytes(self.canvas.buffer_rgba())
        self._remove(added)
        return pixels

    @property
    def size(self) -> tuple[int, int]:
        """Width and height of a frame (pixels)."""
        width, height = self.canvas.get_width_height()
        return width, height


def animate_detections(
    frames: Iterable[tuple[Scan, Detections]], out: Path, *, fps: int = 10
) -> int:
    """Draw a range of scans with their detections as an animated GIF or MP4 (atomically).

    Frames are drawn and handed to the writer one at a time (the GIF writer keeps the images).
    One figure serves every frame: only what changes is redrawn (:class:`_Animation`).

    Args:
        frames: The scans and their detections, in order.
        out: Destination ``.gif`` (Pillow) or ``.mp4`` (ffmpeg) file.
        fps: Frames per second.

    Returns:
        The number of frames written.

    Raises:
        DataFileError: If the suffix is neither, ffmpeg is missing for an MP4 (the message
            suggests a GIF), there are no frames, or the file cannot be written.
    """
    out = Path(out)
    kind = _frames_for(out)
    iterator = iter(frames)
    first = next(iterator, None)
    if first is None:
        msg = f"{out}: no scans to animate"
        raise DataFileError(msg)
    picture = _Animation(first)
    count = 0
    with atomic_write(out) as tmp:
        staged = tmp.with_name(tmp.name + out.suffix)  # ffmpeg picks the format by suffix
        try:
            sink = kind(staged, picture.size, fps)
            try:
                for scan, detections in itertools.chain([first], iterator):
                    sink.add(picture.frame(scan, detections))
                    count += 1
            finally:
                sink.close()
            staged.rename(tmp)
        finally:
            staged.unlink(missing_ok=True)
    return count


def check_suffix(out: Path) -> str:
    """Return the picture kind of an output path: ``png``, ``gif`` or ``mp4``.

    Args:
        out: The output path.

    Returns:
        The suffix without its dot.

    Raises:
        DataFileError: If the suffix is none of them.
    """
    suffix = out.suffix.lower()
    if suffix not in _SUFFIXES:
        msg = f"{out}: unknown picture suffix {out.suffix!r}; expected {', '.join(_SUFFIXES)}"
        raise DataFileError(msg)
    return suffix[1:]
