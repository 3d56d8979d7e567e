"""The package's names resolve on first use, and starting ``legdet`` loads no heavy library."""

from __future__ import annotations

import subprocess
import sys

import pytest

import legdet

HEAVY = (
    "numpy",
    "numba",
    "pydantic",
    "rosbags",
    "onnxruntime",
    "rich.table",
    "matplotlib",
    "dask",
    "distributed",
)
"""Libraries that `import legdet` and `legdet --help` must not load (they cost seconds)."""


@pytest.mark.parametrize("name", legdet.__all__)
def test_every_public_name_resolves(name: str) -> None:
    assert getattr(legdet, name) is not None
    assert name in dir(legdet)


def test_an_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="module 'legdet' has no attribute 'nope'"):
        legdet.nope  # noqa: B018


@pytest.mark.parametrize(
    "code",
    [
        "import legdet",
        "import sys; sys.argv = ['legdet', '--help']\nfrom legdet.cli.main import main\n"
        "try:\n    main()\nexcept SystemExit:\n    pass",
    ],
)
def test_starting_loads_no_heavy_library(code: str) -> None:
    script = f"{code}\nimport sys\nprint(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1] == "[]"
