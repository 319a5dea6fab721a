"""Atomic files and directories."""

import stat

import pytest

from drawing_drake.files import AtomicDirectory, atomic_write_text


def test_atomic_file_replaces_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "a.txt"
    atomic_write_text(path, "one")
    atomic_write_text(path, "two")
    assert path.read_text() == "two"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]
    assert stat.S_IMODE(path.stat().st_mode) & 0o044  # Readable by others.


def test_directory_appears_whole_or_not_at_all(tmp_path):
    target = tmp_path / "run"
    with pytest.raises(RuntimeError):
        with AtomicDirectory(target) as staging:
            atomic_write_text(staging / "half.csv", "t\n")
            raise RuntimeError("crash mid-run")
    assert list(tmp_path.iterdir()) == []

    with AtomicDirectory(target) as staging:
        atomic_write_text(staging / "first.csv", "t\n")
    with pytest.raises(RuntimeError):
        with AtomicDirectory(target) as staging:
            atomic_write_text(staging / "second.csv", "t\n")
            raise RuntimeError("crash")
    # A failed rewrite keeps the earlier whole directory.
    assert [p.name for p in target.iterdir()] == ["first.csv"]

    with AtomicDirectory(target) as staging:
        atomic_write_text(staging / "third.csv", "t\n")
    assert [p.name for p in target.iterdir()] == ["third.csv"]
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
