"""Which extra a library comes from, so that a command run without it says what to install.

``pip install legdet`` is the runtime (read, detect, track, the ROS node). Training, the paper's
experiments, auto-labelling, plots and Dask are extras (``pyproject.toml``); a command that needs
one imports it when it runs, and :func:`missing_extra` turns the ``ImportError`` of a library that
is not installed into one line naming the extra and the command that installs it.
"""

from __future__ import annotations

__all__ = ["COMMAND_EXTRA", "EXTRA_OF_LIBRARY", "missing_extra"]

EXTRA_OF_LIBRARY: dict[str, str] = {
    "sklearn": "train",
    "xgboost": "train",
    "lightgbm": "train",
    "onnx": "train",
    "skl2onnx": "train",
    "onnxmltools": "train",
    "threadpoolctl": "train",
    "scipy": "data",
    "pyarrow": "data",
    "cv2": "autolabel",
    "absl": "autolabel",
    "flatbuffers": "autolabel",
    "matplotlib": "plot",
    "imageio_ffmpeg": "plot",
    "dask": "cluster",
    "distributed": "cluster",
}
"""Top-level import name of each library of an extra, and its extra (``data`` is in ``train``
and ``autolabel``)."""


COMMAND_EXTRA: dict[str, str] = {
    "train": "train",
    "evaluate": "train",
    "default-model": "train",
    "reproduce": "train",
    "bench": "train",
    "autolabel": "autolabel",
    "calibrate": "autolabel",
    "plot": "plot",
}
"""The extra each command that needs one needs as a whole (``bench`` and ``reproduce`` are the
experiments, which train)."""

_WITH_DATA = ("train", "autolabel")
"""The extras that include ``data``."""


def missing_extra(err: ImportError, command: str | None = None) -> str | None:
    """Say which extra to install for a library that could not be imported.

    Args:
        err: The error of a failed import.
        command: The command that was run (``train``), or None. When its extra holds the
            library (``data`` is in ``train``), that extra is named: the one a user needs.

    Returns:
        One line naming the extra and the ``pip install`` that adds it, or None when the missing
        module belongs to no extra (a bug or a broken install: that error is not to be hidden).
    """
    if not isinstance(err, ModuleNotFoundError) or not err.name:
        return None
    library = err.name.split(".")[0]
    extra = EXTRA_OF_LIBRARY.get(library)
    if extra is None:
        return None
    needed = COMMAND_EXTRA.get(command or "")
    if needed is not None and (needed == extra or (extra == "data" and needed in _WITH_DATA)):
        extra = needed
    who = "this command" if command is None else f"legdet {command}"
    return (
        f"{who} needs the {extra!r} extra, which is not installed here (no "
        f"module named {library!r}): pip install 'legdet[{extra}]' (or 'legdet[all]')"
    )
