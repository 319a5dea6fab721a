"""Atomic file writing: a crash or a bad input never leaves half a file."""

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

from drawing_drake.errors import InputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file and a rename."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    directory.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(
        dir=directory, prefix=f".{path.name}.", suffix=".tmp"
    )
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


MANIFEST = ".drawing-drake-manifest.json"
"""The hidden file in every result directory: the kind of result and every
file the command wrote, so a later command knows what it may replace."""


class AtomicDirectory:
    """A result directory that appears whole or not at all.

    Use as a context manager: files go into a hidden sibling, which replaces
    ``path`` only when the block ends without an exception, together with
    a manifest (``MANIFEST``) naming ``kind`` and every file written. An
    earlier directory at ``path`` is replaced only if it is empty or an
    earlier result of the same kind that holds nothing its manifest does not
    name; otherwise ``InputError`` is raised before anything is written.

    With ``keep_incomplete``, a block that fails after writing files (a run
    the robot stopped at iteration 7) leaves them at ``incomplete_path``,
    as a result of kind "<kind>, incomplete", and the exception gains a
    note naming it: what a robot drew is never thrown away.
    """

    def __init__(self, path, kind: str, *, keep_incomplete: bool = False):
        self.path = Path(path)
        self.kind = kind
        self.keep_incomplete = keep_incomplete
        self.staging: Path | None = None

    @property
    def incomplete_path(self) -> Path:
        """Where a failed block's files are kept: ``<path>.incomplete``."""
        return self.path.with_name(self.path.name + ".incomplete")

    def __enter__(self) -> Path:
        check_replaceable_directory(self.path, self.kind)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.staging = Path(
            tempfile.mkdtemp(dir=self.path.parent, prefix=f".{self.path.name}.")
        )
        os.chmod(self.staging, 0o777 & ~_umask())
        return self.staging

    def __exit__(self, kind, value, traceback) -> bool:
        if kind is not None:
            kept = self._keep_incomplete() if self.keep_incomplete else None
            if kept is not None and isinstance(value, Exception):
                value.add_note(
                    f"what was done before this is kept in {kept} (a "
                    f"{self.kind}, incomplete)."
                )
            shutil.rmtree(self.staging, ignore_errors=True)
            return False
        try:
            write_manifest(self.staging, self.kind)
            check_replaceable_directory(self.path, self.kind)
            replace_path(self.staging, self.path)
        except BaseException:
            shutil.rmtree(self.staging, ignore_errors=True)
            raise
        return False

    def _keep_incomplete(self) -> Path | None:
        """Move a failed block's files to ``incomplete_path`` (or, when
        that holds something else, a dated sibling); None if it wrote
        none or they cannot be moved."""
        if all(name.endswith("/") for name in _tree(self.staging)):
            return None
        kind = f"{self.kind}, incomplete"
        target = incomplete_destination(self.incomplete_path, kind)
        try:
            write_manifest(self.staging, kind)
            replace_path(self.staging, target)
        except OSError:
            return None
        return target


def incomplete_destination(path: Path, kind: str) -> Path:
    """Where an incomplete ``kind`` result meant for ``path`` goes:
    ``path`` when that holds nothing or an earlier one of the kind, else a
    dated sibling (``path-<date>-<time>-<pid>``), so nothing is replaced
    that a user put there."""
    try:
        check_replaceable_directory(path, kind)
        return path
    except InputError:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        return path.with_name(f"{path.name}-{stamp}-{os.getpid()}")


def write_manifest(directory: Path, kind: str) -> None:
    """Write ``directory``'s manifest: ``kind`` and every file in it."""
    files = sorted(_tree(directory) - {MANIFEST})
    atomic_write_text(
        directory / MANIFEST,
        json.dumps({"kind": kind, "files": files}, indent=1) + "\n",
    )


def result_kind(directory: Path) -> str | None:
    """The kind of result ``directory`` holds, or None when it is not a
    whole result: no readable manifest, or a file its manifest does not
    name (something a user added)."""
    try:
        manifest = json.loads((directory / MANIFEST).read_text("utf-8"))
        kind, files = manifest["kind"], set(manifest["files"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not isinstance(kind, str) or _tree(directory) - {MANIFEST} - files:
        return None
    return kind


def foreign_file(directory: Path) -> str | None:
    """A file in ``directory`` (relative path) that no manifest names."""
    try:
        manifest = json.loads((directory / MANIFEST).read_text("utf-8"))
        files = set(manifest["files"])
    except (OSError, ValueError, KeyError, TypeError):
        files = set()
    extra = sorted(_tree(directory) - {MANIFEST} - files)
    return extra[0] if extra else None


def _tree(directory: Path) -> set[str]:
    """Every file and empty folder under ``directory``, relative, with /."""
    names = set()
    for root, folders, files in os.walk(directory):
        base = Path(root).relative_to(directory)
        for name in files:
            names.add((base / name).as_posix())
        if not folders and not files and root != str(directory):
            names.add(base.as_posix() + "/")
    return names


def check_replaceable_directory(path: Path, kind: str) -> None:
    """Raise ``InputError`` unless writing a ``kind`` result at ``path``
    loses nothing: ``path`` is absent, an empty directory, or a whole
    earlier ``kind`` result."""
    if not os.path.lexists(path):
        return
    if path.is_symlink() or not path.is_dir():
        raise InputError(
            f"{path}: exists and is not a directory; a {kind} result is a "
            "directory. Choose a new path."
        )
    if not any(path.iterdir()):
        return
    found = result_kind(path)
    if found == kind:
        return
    if found is not None:
        raise InputError(
            f"{path}: holds a {found} result, not a {kind} one; choose a new "
            "path."
        )
    extra = foreign_file(path)
    raise InputError(
        f"{path}: is a non-empty directory that is not a whole earlier "
        f"{kind} result (it holds {extra}, which no drawing-drake manifest "
        "names); move it or choose a new or empty directory."
    )


def replace_path(source: Path, target: Path) -> None:
    """Move ``source`` to ``target``; an earlier ``target`` is removed only
    once ``source`` stands in its place."""
    if not os.path.lexists(target):
        os.replace(source, target)
        return
    retired = Path(tempfile.mkdtemp(dir=target.parent, prefix=".retired."))
    try:
        os.replace(target, retired / "old")
        try:
            os.replace(source, target)
        except BaseException:
            os.replace(retired / "old", target)
            raise
    finally:
        shutil.rmtree(retired, ignore_errors=True)


def read_input_bytes(path, error, what: str = "") -> bytes:
    """The bytes of an input file, or ``error`` naming it and why not.

    Args:
      path: the file.
      error: the InputError subclass to raise.
      what: a word before the path in the message ("scenario"), or "".
    """
    path = Path(path)
    name = f"{what} {path}" if what else str(path)
    try:
        return path.read_bytes()
    except IsADirectoryError:
        raise error(f"{name}: is a directory, not a file.") from None
    except OSError as problem:
        reason = problem.strerror or type(problem).__name__
        raise error(f"{name}: cannot be read ({reason}).") from None
