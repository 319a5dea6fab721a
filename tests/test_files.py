"""Atomic files and result directories."""

import json
import stat

import pytest

from drawing_drake.errors import InputError
from drawing_drake.files import (
    MANIFEST,
    AtomicDirectory,
    atomic_write_text,
    result_kind,
)


def test_atomic_file_replaces_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "a.txt"
    atomic_write_text(path, "one")
    atomic_write_text(path, "two")
    assert path.read_text() == "two"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]
    assert stat.S_IMODE(path.stat().st_mode) & 0o044  # Readable by others.


def names(directory):
    return sorted(p.name for p in directory.iterdir())


def test_directory_appears_whole_or_not_at_all(tmp_path):
    target = tmp_path / "run"
    with pytest.raises(RuntimeError):
        with AtomicDirectory(target, "test") as staging:
            atomic_write_text(staging / "half.csv", "t\n")
            raise RuntimeError("crash mid-run")
    assert list(tmp_path.iterdir()) == []

    with AtomicDirectory(target, "test") as staging:
        atomic_write_text(staging / "first.csv", "t\n")
    with pytest.raises(RuntimeError):
        with AtomicDirectory(target, "test") as staging:
            atomic_write_text(staging / "second.csv", "t\n")
            raise RuntimeError("crash")
    # A failed rewrite keeps the earlier whole directory.
    assert names(target) == [MANIFEST, "first.csv"]

    with AtomicDirectory(target, "test") as staging:
        atomic_write_text(staging / "third.csv", "t\n")
    assert names(target) == [MANIFEST, "third.csv"]
    assert names(tmp_path) == ["run"]


def test_manifest_names_the_kind_and_every_file(tmp_path):
    target = tmp_path / "result"
    with AtomicDirectory(target, "test") as staging:
        (staging / "runs" / "a").mkdir(parents=True)
        atomic_write_text(staging / "runs" / "a" / "x.csv", "t\n")
        (staging / "empty").mkdir()
    manifest = json.loads((target / MANIFEST).read_text())
    assert manifest == {"kind": "test", "files": ["empty/", "runs/a/x.csv"]}
    assert result_kind(target) == "test"
    (target / "runs" / "notes.txt").write_text("mine")
    assert result_kind(target) is None


@pytest.mark.parametrize("setup", ["user file", "other kind", "a file"])
def test_what_it_did_not_write_is_never_replaced(tmp_path, setup):
    target = tmp_path / "out"
    if setup == "user file":
        target.mkdir()
        (target / "important.txt").write_text("keep me")
        expected = "it holds important.txt"
    elif setup == "other kind":
        with AtomicDirectory(target, "other") as staging:
            atomic_write_text(staging / "x.csv", "t\n")
        expected = "holds a other result, not a test one"
    else:
        target.write_text("keep me")
        expected = "is not a directory"
    before = sorted(p.name for p in tmp_path.rglob("*"))
    with pytest.raises(InputError, match=expected):
        with AtomicDirectory(target, "test") as staging:
            atomic_write_text(staging / "new.csv", "t\n")
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
    if setup != "other kind":
        assert "keep me" in (
            target.read_text()
            if target.is_file()
            else (target / "important.txt").read_text()
        )


def test_an_empty_directory_is_replaced(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    with AtomicDirectory(target, "test") as staging:
        atomic_write_text(staging / "a.csv", "t\n")
    assert names(target) == [MANIFEST, "a.csv"]


def test_a_failed_block_keeps_its_files_when_asked(tmp_path):
    target = tmp_path / "experiment"
    kept = tmp_path / "experiment.incomplete"
    with pytest.raises(RuntimeError) as failure:
        with AtomicDirectory(target, "test", keep_incomplete=True) as staging:
            atomic_write_text(staging / "runs" / "iteration_01.csv", "t\n")
            raise RuntimeError("the robot stopped iteration 2")
    assert not target.exists()
    assert names(kept) == [MANIFEST, "runs"]
    assert result_kind(kept) == "test, incomplete"
    assert str(kept) in " ".join(failure.value.__notes__)

    # A second failure replaces an earlier incomplete result of its kind.
    with pytest.raises(RuntimeError):
        with AtomicDirectory(target, "test", keep_incomplete=True) as staging:
            atomic_write_text(staging / "second.csv", "t\n")
            raise RuntimeError("again")
    assert names(kept) == [MANIFEST, "second.csv"]

    # A block that wrote no file keeps nothing, and says nothing of it.
    with pytest.raises(RuntimeError) as failure:
        with AtomicDirectory(target, "test", keep_incomplete=True) as staging:
            (staging / "runs").mkdir()
            raise RuntimeError("before any run")
    assert not hasattr(failure.value, "__notes__")
    assert names(tmp_path) == ["experiment.incomplete"]


def test_kept_files_never_replace_what_a_user_put_there(tmp_path):
    target = tmp_path / "experiment"
    kept = tmp_path / "experiment.incomplete"
    kept.mkdir()
    atomic_write_text(kept / "notes.txt", "mine")
    with pytest.raises(RuntimeError) as failure:
        with AtomicDirectory(target, "test", keep_incomplete=True) as staging:
            atomic_write_text(staging / "run.csv", "t\n")
            raise RuntimeError("stopped")
    assert (kept / "notes.txt").read_text() == "mine"
    (dated,) = [
        p for p in tmp_path.iterdir() if p.name.startswith(kept.name + "-")
    ]
    assert names(dated) == [MANIFEST, "run.csv"]
    assert str(dated) in failure.value.__notes__[0]
