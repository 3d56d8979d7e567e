from __future__ import annotations

import re
from pathlib import Path

import pytest

from legdet.errors import DataFileError
from legdet.io.atomic import atomic_write, remove_stale_temporaries


def _entries(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def test_file_appears_only_after_the_block(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    with atomic_write(target) as tmp:
        assert tmp.parent == tmp_path
        assert re.fullmatch(r"\.out\.txt\.tmp-\d+-[0-9a-f]+", tmp.name)
        assert not tmp.exists()
        tmp.write_text("hello")
        assert not target.exists()
    assert target.read_text() == "hello"
    assert _entries(tmp_path) == ["out.txt"]


def test_existing_file_is_replaced(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_write(target) as tmp:
        tmp.write_text("new")
    assert target.read_text() == "new"
    assert _entries(tmp_path) == ["out.txt"]


def _fail_half_way(target: Path, *, as_directory: bool = False) -> None:
    with atomic_write(target) as tmp:
        if as_directory:
            tmp.mkdir()
            (tmp / "part.db3").write_bytes(b"123")
        else:
            tmp.write_text("half")
        msg = "boom"
        raise RuntimeError(msg)


def _write_during(target: Path, tmp_content: str, *, overwrite: bool = False) -> None:
    """Write ``tmp_content`` ("dir" or a text) to the temporary; a "dir" also appears at target."""
    with atomic_write(target, overwrite=overwrite) as tmp:
        if tmp_content == "dir":
            tmp.mkdir()
            target.mkdir()
            (target / "theirs").write_text("x")
        else:
            tmp.write_text(tmp_content)


def test_exception_removes_temporary_and_keeps_old_file(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError, match="boom"):
        _fail_half_way(target)
    assert target.read_text() == "old"
    assert _entries(tmp_path) == ["out.txt"]


def test_exception_removes_temporary_directory(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="boom"):
        _fail_half_way(tmp_path / "bag", as_directory=True)
    assert _entries(tmp_path) == []


def test_parent_directories_are_created(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b" / "out.txt"
    with atomic_write(target) as tmp:
        tmp.write_text("x")
    assert target.read_text() == "x"


def test_parent_that_is_a_file_raises(tmp_path: Path) -> None:
    (tmp_path / "a").write_text("a file")
    with (
        pytest.raises(DataFileError, match="cannot create directory"),
        atomic_write(tmp_path / "a" / "out.txt"),
    ):
        pass  # pragma: no cover


def test_directory_target(tmp_path: Path) -> None:
    target = tmp_path / "bag"
    with atomic_write(target) as tmp:
        tmp.mkdir()
        (tmp / "metadata.yaml").write_text("m")
    assert (target / "metadata.yaml").read_text() == "m"
    assert _entries(tmp_path) == ["bag"]


def test_existing_directory_needs_overwrite(tmp_path: Path) -> None:
    target = tmp_path / "bag"
    target.mkdir()
    (target / "old").write_text("old")
    with (
        pytest.raises(DataFileError, match=r"bag: exists already as a directory; pass overwrite"),
        atomic_write(target),
    ):
        pass  # pragma: no cover
    assert _entries(target) == ["old"]


def test_existing_directory_replaced_with_overwrite(tmp_path: Path) -> None:
    target = tmp_path / "bag"
    target.mkdir()
    (target / "old").write_text("old")
    with atomic_write(target, overwrite=True) as tmp:
        tmp.mkdir()
        (tmp / "new").write_text("new")
    assert _entries(target) == ["new"]
    assert _entries(tmp_path) == ["bag"]


def test_directory_appearing_during_the_block_is_kept(tmp_path: Path) -> None:
    target = tmp_path / "bag"
    with pytest.raises(DataFileError, match="exists already; pass overwrite"):
        _write_during(target, "dir")
    assert _entries(target) == ["theirs"]
    assert _entries(tmp_path) == ["bag"]


def test_nothing_written_raises(tmp_path: Path) -> None:
    with (
        pytest.raises(DataFileError, match="nothing was written"),
        atomic_write(tmp_path / "out.txt"),
    ):
        pass
    assert _entries(tmp_path) == []


def test_file_onto_directory_raises_and_cleans_up(tmp_path: Path) -> None:
    target = tmp_path / "out"
    target.mkdir()
    with pytest.raises(DataFileError, match="cannot rename"):
        _write_during(target, "x", overwrite=True)
    assert _entries(tmp_path) == ["out"]


def test_remove_stale_temporaries_keeps_the_own_process(tmp_path: Path) -> None:
    out = tmp_path / "x.csv"
    with atomic_write(out) as tmp:
        tmp.write_text("a")
        assert remove_stale_temporaries(out) == []
        assert tmp.exists()
    assert out.read_text() == "a"
