"""Writing files so that a crash, a full disk or a second process never leaves a broken or mixed one.

* `atomic_write`: the new content goes to a temporary file in the target's folder, is flushed and
  fsynced, then renamed over the target (``os.replace`` is atomic on POSIX and Windows). A failure at any
  point leaves the previous file as it was and removes the temporary file.
* `write_json`: `atomic_write` of a JSON document.
* `FolderLock`: an exclusive, non-blocking lock on a folder (``flock`` on ``<folder>/.tailkit.lock``),
  held while a calibration appends to the folder's run files; a second process is refused at once with
  `FolderInUseError`. The kernel releases the lock when its holder exits, even on a crash, so a stale
  lock file never blocks anyone.
* `check_writable_folder`: whether a folder can be created and written, asked before long work.
* `cut_torn_line`: cut the last line of an append-only file that a write cut short (no final newline).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

from tailkit.errors import TailkitError

LOCK_NAME = ".tailkit.lock"


class FolderInUseError(TailkitError):
    """Another process (or another lock in this one) holds the folder."""


def atomic_write(path: str | os.PathLike, content: bytes | str | Callable[[IO[bytes]], None]) -> Path:
    """Replace ``path`` with ``content`` (bytes, text in UTF-8, or a function writing to a binary file).

    Either the whole new file is there afterwards or the old one is untouched (see the module docstring);
    OSError (e.g. a full disk) propagates after the temporary file is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            if callable(content):
                content(fh)
            else:
                fh.write(content.encode("utf-8") if isinstance(content, str) else content)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _sync_folder(path.parent)
    return path


def _sync_folder(folder: Path) -> None:
    """fsync the folder so the rename itself survives a power cut (not possible on every platform)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def cut_torn_line(path: str | os.PathLike) -> bytes | None:
    """Cut a last line without its newline (an append cut short) from ``path``, fsynced; returns it, or None
    when the file is missing, empty or ends with a newline."""
    path = Path(path)
    if not path.exists():
        return None
    with open(path, "rb+") as fh:
        data = fh.read()
        if not data or data.endswith(b"\n"):
            return None
        keep = data.rfind(b"\n") + 1
        fh.truncate(keep)
        fh.flush()
        os.fsync(fh.fileno())
    return data[keep:]


def write_json(path: str | os.PathLike, doc: object, indent: int | None = 1) -> Path:
    """`atomic_write` of ``doc`` as JSON (with a final newline)."""
    return atomic_write(path, json.dumps(doc, indent=indent) + "\n")


def check_writable_folder(folder: str | os.PathLike, what: str) -> Path:
    """Create ``folder`` if needed and check a file can be written in it; TailkitError naming it if not."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise TailkitError(f"{what} {folder} is not a writable folder ({exc.strerror or exc})") from None
    return folder


class FolderLock:
    """Exclusive lock on a folder for the duration of a ``with`` block (see the module docstring).

    Raises `FolderInUseError` on entry when another holder has it. The lock file stays behind (removing
    it would let a third process lock a new file while the second still holds the old one).
    """

    def __init__(self, folder: str | os.PathLike) -> None:
        self.folder = Path(folder)
        self._fd: int | None = None

    def __enter__(self) -> FolderLock:
        import fcntl  # POSIX; imported here so that the rest of tailkit also runs where it is missing

        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / LOCK_NAME
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderInUseError(
                f"folder {self.folder} is in use by another calibration (it holds {path}); wait for it to "
                "finish or use another folder"
            ) from None
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None
