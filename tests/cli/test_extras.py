"""A command run without the extra it needs says which one to install, in one line."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import tomllib

from legdet.cli.extras import COMMAND_EXTRA, EXTRA_OF_LIBRARY, missing_extra

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def _missing(name: str) -> ModuleNotFoundError:
    return ModuleNotFoundError(f"No module named {name!r}", name=name)


@pytest.mark.parametrize(
    ("library", "command", "extra"),
    [
        ("sklearn.base", "train", "train"),
        ("threadpoolctl", "bench", "train"),
        ("pyarrow", "reproduce", "train"),  # data is in train: name what the command needs
        ("pyarrow", "extract", "data"),
        ("scipy", "autolabel", "autolabel"),
        ("cv2", "bench", "autolabel"),  # not in train: the library's own extra
        ("matplotlib", "plot", "plot"),
        ("distributed", None, "cluster"),
    ],
)
def test_the_message_names_the_extra_and_how_to_install_it(
    library: str, command: str | None, extra: str
) -> None:
    line = missing_extra(_missing(library), command)
    assert line is not None
    assert f"needs the {extra!r} extra" in line
    assert f"pip install 'legdet[{extra}]'" in line
    assert repr(library.split(".", maxsplit=1)[0]) in line
    assert ("this command" if command is None else f"legdet {command}") in line
    assert "\n" not in line


@pytest.mark.parametrize(
    "err",
    [
        _missing("no_such_library"),  # not an extra's: a bug, to be shown as it is
        ImportError("cannot import name 'x' from 'sklearn'"),  # installed but broken
        ModuleNotFoundError("No module named x"),  # no name to tell by
    ],
)
def test_other_import_errors_are_not_hidden(err: ImportError) -> None:
    assert missing_extra(err, "train") is None


def test_every_extra_named_is_one_of_the_package() -> None:
    extras = set(
        tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["project"]["optional-dependencies"]
    )
    assert set(EXTRA_OF_LIBRARY.values()) <= extras
    assert set(COMMAND_EXTRA.values()) <= extras


def test_a_command_without_its_extra_exits_with_one_line(tmp_path: Path) -> None:
    table = tmp_path / "legs.parquet"
    table.write_bytes(b"")
    script = textwrap.dedent(
        f"""
        import importlib.abc, sys

        class Refuse(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("sklearn", "xgboost", "lightgbm", "threadpoolctl"):
                    raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
                return None

        sys.meta_path.insert(0, Refuse())
        sys.argv = ["legdet", "train", {str(table)!r}, "--out", {str(tmp_path / "m.onnx")!r}]
        from legdet.cli.main import main
        main()
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("error: legdet train needs the 'train' extra")
    assert "pip install 'legdet[train]'" in lines[0]
    assert not (tmp_path / "m.onnx").exists()
