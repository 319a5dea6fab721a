"""A command's outputs: checked before any work, written all or nothing.

Every command that writes declares its outputs first, in one ``Outputs``:

    with Outputs(inputs=[args.reference], overwrite=args.overwrite) as out:
        plan_path = out.file(args.out, PLAN_FILE, "--out")
        stats_path = out.file(args.stats, STATS_FILE, "--stats")
        ...  # the work, writing to plan_path and stats_path
    # here both stand in place, or neither does

Each declaration checks its path at once, before the work:
- it is not the working directory or a parent of it, not one of the
  command's inputs, not a parent of an input and not inside an input
  directory, and not another output of the same command;
- what stands there is nothing, an empty directory, or an earlier result
  of the same kind, and an earlier result is replaced only with
  ``--overwrite`` (a directory result is one whose manifest, see
  ``files.MANIFEST``, names every file in it; a file result is one whose
  contents have its format's signature);
- its nearest existing parent is a directory that can be written: a hidden
  staging directory is made there at once, and the output is written into
  it.

When the block ends without an exception every staged output is moved into
place, each earlier result removed only once its replacement stands; if a
move fails the ones already made are undone. On an exception, Ctrl-C
included, the staging directories are removed and nothing else is touched,
except that an incomplete result its writer kept (``<out>.incomplete``,
``files.AtomicDirectory``'s ``keep_incomplete``) is moved beside the output.
"""

import dataclasses as dc
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from drawing_drake.errors import InputError
from drawing_drake.files import (
    check_replaceable_directory,
    incomplete_destination,
    replace_path,
    result_kind,
)

STAGING_PREFIX = ".drawing-drake-staging."


@dc.dataclass(frozen=True)
class FileKind:
    """A kind of output file: its name for messages and how to recognise an
    earlier one (``recognise(path) -> bool``, reading the file)."""

    name: str
    recognise: Callable[[Path], bool]


def _starts_with(prefix: bytes) -> Callable[[Path], bool]:
    def recognise(path: Path) -> bool:
        try:
            with open(path, "rb") as stream:
                return stream.read(len(prefix)) == prefix
        except OSError:
            return False

    return recognise


def csv_file(name: str, columns: Iterable[str]) -> FileKind:
    """A CSV output whose first line is ``columns``, comma-separated."""
    header = ",".join(columns).encode()
    return FileKind(name, _starts_with(header + b"\n"))


PNG_FILE = FileKind("PNG image", _starts_with(b"\x89PNG\r\n\x1a\n"))
JSON_FILE = FileKind("JSON file", _starts_with(b"{"))


def yaml_file(name: str, key: str) -> FileKind:
    """A YAML output whose first mapping key is ``key``."""

    def recognise(path: Path) -> bool:
        try:
            text = path.read_text("utf-8")
        except (OSError, UnicodeDecodeError):
            return False
        lines = [s for s in text.splitlines() if s and not s.startswith("#")]
        return bool(lines) and lines[0].startswith(f"{key}:")

    return FileKind(name, recognise)


@dc.dataclass
class _Output:
    target: Path
    staged: Path
    option: str


class Outputs:
    """The outputs of one command; see the module's docstring.

    Args:
      inputs: the command's input files and directories (None entries are
        skipped).
      overwrite: whether earlier results of the same kind may be replaced.
    """

    def __init__(self, *, inputs: Iterable = (), overwrite: bool = False):
        self._inputs = [
            (Path(p), _absolute(Path(p))) for p in inputs if p is not None
        ]
        self._overwrite = overwrite
        self._outputs: list[_Output] = []
        self._staging: dict[Path, Path] = {}

    def __enter__(self) -> "Outputs":
        return self

    def file(self, path, kind: FileKind, option: str) -> Path | None:
        """Declare an output file; returns where to write it (None when
        ``path`` is None, an output not asked for)."""
        if path is None:
            return None
        path = Path(path)
        self._check_place(path, option)
        if os.path.lexists(path):
            if path.is_symlink() or not path.is_file():
                raise InputError(
                    f"{option} {path}: exists and is not a file; a "
                    f"{kind.name} is written there. Choose a new path."
                )
            if not kind.recognise(path):
                raise InputError(
                    f"{option} {path}: an existing file that is not a "
                    f"{kind.name}; it is left as it is. Choose a new path."
                )
            self._need_overwrite(path, kind.name, option)
        return self._stage(path, option)

    def directory(self, path, kind: str, option: str) -> Path:
        """Declare an output directory holding a ``kind`` result (the kind
        its writer's ``AtomicDirectory`` records); returns where to write
        it."""
        path = Path(path)
        self._check_place(path, option)
        try:
            check_replaceable_directory(path, kind)
        except InputError as error:
            raise InputError(f"{option} {error}") from None
        if path.is_dir() and result_kind(path) == kind:
            self._need_overwrite(path, f"{kind} result", option)
        return self._stage(path, option)

    def __exit__(self, kind, value, traceback) -> bool:
        try:
            if kind is None:
                self._commit()
            else:
                self._rescue_incomplete(value)
        finally:
            for staging in self._staging.values():
                shutil.rmtree(staging, ignore_errors=True)
        return False

    def _need_overwrite(self, path: Path, what: str, option: str) -> None:
        if not self._overwrite:
            raise InputError(
                f"{option} {path}: holds an earlier {what}; pass --overwrite "
                "to replace it, or choose a new path."
            )

    def _check_place(self, path: Path, option: str) -> None:
        target = _absolute(path)
        here = _absolute(Path.cwd())
        if target == here or _inside(here, target):
            raise InputError(
                f"{option} {path}: is the working directory or a parent of "
                "it; name a new file or directory."
            )
        for given, source in self._inputs:
            if target == source:
                raise InputError(
                    f"{option} {path}: is one of the command's inputs "
                    f"({given}); choose another path."
                )
            if _inside(source, target):
                raise InputError(
                    f"{option} {path}: holds the command's input {given}; "
                    "choose another path."
                )
            if _inside(target, source) and source.is_dir():
                raise InputError(
                    f"{option} {path}: is inside the command's input "
                    f"{given}; choose a path outside it."
                )
        for other in self._outputs:
            earlier = _absolute(other.target)
            if target == earlier or _inside(target, earlier):
                raise InputError(
                    f"{option} {path}: is also {other.option} "
                    f"{other.target}; give each output its own path."
                )
            if _inside(earlier, target):
                raise InputError(
                    f"{option} {path}: holds {other.option} "
                    f"{other.target}; give each output its own path."
                )

    def _stage(self, path: Path, option: str) -> Path:
        parent = _existing_parent(path, option)
        staging = self._staging.get(parent)
        if staging is None:
            try:
                staging = Path(
                    tempfile.mkdtemp(dir=parent, prefix=STAGING_PREFIX)
                )
            except OSError as error:
                raise InputError(
                    f"{option} {path}: {parent} cannot be written "
                    f"({error.strerror}); choose a writable place."
                ) from None
            self._staging[parent] = staging
        staged = staging / f"{len(self._outputs)}" / path.name
        staged.parent.mkdir()
        self._outputs.append(_Output(path, staged, option))
        return staged

    def _rescue_incomplete(self, error) -> None:
        """Move what a failed writer kept beside a staged output
        (``AtomicDirectory(keep_incomplete=True)``'s ``<out>.incomplete``)
        to beside the output itself, and name the new place in
        ``error``'s notes."""
        for output in self._outputs:
            prefix = output.staged.name + ".incomplete"
            for kept in sorted(output.staged.parent.glob(prefix + "*")):
                kind = result_kind(kept) or "result, incomplete"
                wanted = output.target.with_name(kept.name)
                target = incomplete_destination(wanted, kind)
                try:
                    target.parent.mkdir(parents=True, exist_ok=True)
                    replace_path(kept, target)
                except OSError:
                    continue
                notes = getattr(error, "__notes__", None)
                if notes is not None:
                    notes[:] = [
                        n.replace(str(kept), str(target)) for n in notes
                    ]

    def _commit(self) -> None:
        done = []  # (target, retired copy or None)
        try:
            for output in self._outputs:
                if not os.path.lexists(output.staged):
                    continue  # Not produced (an optional output).
                target = output.target
                target.parent.mkdir(parents=True, exist_ok=True)
                retired = None
                if os.path.lexists(target):
                    retired = output.staged.parent / "retired"
                    os.replace(target, retired)
                os.replace(output.staged, target)
                done.append((target, retired))
        except BaseException:
            for target, retired in reversed(done):
                _remove(target)
                if retired is not None:
                    os.replace(retired, target)
            raise


def _absolute(path: Path) -> Path:
    return Path(os.path.realpath(path))


def _inside(path: Path, parent: Path) -> bool:
    """Whether ``path`` lies strictly inside ``parent``."""
    return path != parent and path.is_relative_to(parent)


def _existing_parent(path: Path, option: str) -> Path:
    """The nearest existing directory above ``path``; InputError if a file
    stands in the way."""
    parent = _absolute(path).parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(
            f"{option} {path}: {parent} is a file, not a directory; choose "
            "another path."
        )
    return parent


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()
