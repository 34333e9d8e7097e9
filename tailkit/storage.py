"""Writing files so that a crash, a full disk or a second process never leaves a broken or mixed one.

* `atomic_write`: the new content goes to a temporary file in the target's folder, is flushed and
  fsynced, then renamed over the target (``os.replace`` is atomic on POSIX and Windows). A failure at any
  point leaves the previous file as it was and removes the temporary file. The new file keeps the mode of
  the file it replaces (a new file gets the umask's, as ``open`` would give it), and a temporary file a
  killed process left behind (``.NAME.*.tmp``, an hour old or from a process that is gone) is removed by
  the next write to the same target.
* `write_json`: `atomic_write` of a JSON document; NaN and infinity are refused (they are not JSON).
* `read_json` / `parse_json`: a JSON document read with limits (size, nesting depth, integer digits; no
  NaN or Infinity), every failure a `TailkitError` naming the file; `read_regular` opens only regular
  files, so a FIFO or a device given as an input is refused instead of blocking forever.
* `FolderLock`: an exclusive, non-blocking lock on a folder (``flock`` on ``<folder>/.tailkit.lock``, or
  another lock name), held while a calibration appends to the folder's run files or a sweep to its
  results; a second process is refused at once with `FolderInUseError`. The kernel releases the lock when
  its holder exits, even on a crash, so a stale lock file never blocks anyone.
* `check_writable_folder`, `check_output_file`: whether a folder, or a file to be written, can be
  written, asked before long work.
* `cut_torn_line`: cut the last line of an append-only file that a write cut short (no final newline).
"""

from __future__ import annotations

import glob
import json
import os
import re
import stat
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO

import numpy as np

from tailkit.errors import TailkitError

LOCK_NAME = ".tailkit.lock"
#: A temporary file of `atomic_write` older than this (s) belongs to a write that was killed.
STALE_TMP_AGE = 3600.0
#: Limits of `parse_json`: the largest document (bytes), the deepest nesting, the longest integer (digits).
JSON_MAX_BYTES = 64 * 2**20
JSON_MAX_DEPTH = 64
JSON_MAX_DIGITS = 30


class FolderInUseError(TailkitError):
    """Another process (or another lock in this one) holds the folder."""


def atomic_write(path: str | os.PathLike, content: bytes | str | Callable[[IO[bytes]], None]) -> Path:
    """Replace ``path`` with ``content`` (bytes, text in UTF-8, or a function writing to a binary file).

    Either the whole new file is there afterwards or the old one is untouched (see the module docstring);
    OSError (e.g. a full disk) propagates after the temporary file is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_tmp(path)
    mode = _mode_for(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp")
    try:
        os.fchmod(fd, mode)  # mkstemp makes 0600; the file keeps the mode its readers rely on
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


def _mode_for(path: Path) -> int:
    """The mode the new ``path`` gets: that of the file it replaces, else 0666 less the umask."""
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _remove_stale_tmp(path: Path) -> None:
    """Remove ``path``'s temporary files left by killed writes: from a process that is gone, or old."""
    now = time.time()
    for tmp in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
        pid = tmp.name[len(path.name) + 2 :].split(".", 1)[0]
        try:
            stale = (pid.isdigit() and not _alive(int(pid))) or now - tmp.stat().st_mtime > STALE_TMP_AGE
            if stale:
                tmp.unlink()
        except OSError:  # another writer removed or renamed it first
            pass


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # it exists but belongs to someone else
        return True
    return True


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
    """`atomic_write` of ``doc`` as JSON (with a final newline); TailkitError if it holds NaN or infinity."""
    try:
        text = json.dumps(doc, indent=indent, allow_nan=False)
    except ValueError as exc:
        raise TailkitError(f"{path} would not be JSON: a value is NaN or infinite ({exc})") from None
    return atomic_write(path, text + "\n")


def read_regular(path: str | os.PathLike, what: str, max_bytes: int = JSON_MAX_BYTES) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``max_bytes``; TailkitError naming it if not
    (see `open_regular`)."""
    with open_regular(path, what) as fh:
        check_regular(fh, path, what, max_bytes)
        try:
            return fh.read(max_bytes + 1)
        except OSError as exc:
            raise TailkitError(f"cannot read {what} {path}: {exc.strerror or exc}") from None


def check_regular(fh: IO[bytes], path: str | os.PathLike, what: str, max_bytes: int | None = None) -> int:
    """The size of the open file ``fh`` if it is a regular file (of at most ``max_bytes``); else TailkitError."""
    st = os.fstat(fh.fileno())
    if not stat.S_ISREG(st.st_mode):
        raise TailkitError(f"{what} {path} is not a regular file; give a file, not a folder, FIFO or device")
    if max_bytes is not None and st.st_size > max_bytes:
        raise TailkitError(f"{what} {path} has {st.st_size} bytes; at most {max_bytes} are read")
    return st.st_size


def open_regular(path: str | os.PathLike, what: str) -> IO[bytes]:
    """``path`` opened for binary reading if it is a regular file; TailkitError naming it if not.

    The file is opened without blocking and checked before it is read, so a FIFO, a socket or a device is
    refused at once instead of waiting forever for a writer.
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise TailkitError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    fh = os.fdopen(fd, "rb")
    try:
        check_regular(fh, path, what)
    except BaseException:
        fh.close()
        raise
    return fh


def read_json(path: str | os.PathLike, what: str, max_bytes: int = JSON_MAX_BYTES) -> object:
    """`parse_json` of a regular file's contents (`read_regular`)."""
    return parse_json(read_regular(path, what, max_bytes), f"{what} {path}", max_bytes)


_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"')


def parse_json(
    text: str | bytes, what: str, max_bytes: int = JSON_MAX_BYTES, max_depth: int = JSON_MAX_DEPTH
) -> object:
    """A JSON document, parsed with limits; every failure is a TailkitError naming ``what``.

    Refused: more than ``max_bytes`` bytes, nesting deeper than ``max_depth`` (measured before parsing, so
    no recursion limit is reached), an integer of more than `JSON_MAX_DIGITS` digits, NaN and Infinity
    (not JSON), text that is not UTF-8.
    """
    data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    if len(data) > max_bytes:
        raise TailkitError(f"{what} has {len(data)} bytes; at most {max_bytes} are read")
    code = np.frombuffer(_STRING.sub(b'""', data), dtype=np.uint8)
    step = np.isin(code, (ord("["), ord("{"))).astype(np.int64) - np.isin(code, (ord("]"), ord("}")))
    depth = int(np.cumsum(step).max(initial=0))
    if depth > max_depth:
        raise TailkitError(f"{what} is nested {depth} deep; tailkit reads JSON nested at most {max_depth} deep")
    try:
        return json.loads(data.decode("utf-8"), parse_int=_json_int, parse_constant=_json_constant)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        if isinstance(exc, TailkitError):
            raise TailkitError(f"{what}: {exc}") from None
        raise TailkitError(f"{what} is not JSON: {exc}") from None


def _json_int(text: str) -> int:
    if len(text.lstrip("-")) > JSON_MAX_DIGITS:
        raise TailkitError(f"an integer of {len(text)} digits; at most {JSON_MAX_DIGITS} are read")
    return int(text)


def _json_constant(text: str) -> float:
    raise TailkitError(f"{text} is not a JSON number (JSON has no NaN or infinity)")


def json_number(value: object, name: str, error: type[TailkitError] = TailkitError) -> float:
    """A JSON value that must be a number (int or float, not a bool or a string) as a finite float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise error(f"{name} must be a finite JSON number, got {value!r:.60}")
    return float(value)


def json_numbers(value: object, name: str, shape: tuple[int, ...], error: type[TailkitError] = TailkitError):
    """A JSON array of finite numbers (no bools or strings) of ``shape`` as a float array."""

    def flat(v: object, dims: tuple[int, ...]) -> list[float]:
        if not dims:
            return [json_number(v, name, error)]
        if not isinstance(v, list) or len(v) != dims[0]:
            raise error(f"{name} must be a JSON array of shape {shape} of numbers, got {value!r:.80}")
        return [x for item in v for x in flat(item, dims[1:])]

    return np.array(flat(value, shape), dtype=float).reshape(shape)


def check_output_file(path: str | os.PathLike, what: str) -> Path:
    """Check before long work that ``path`` can be written: its folder is writable and it is not a folder
    (or another non-regular file) itself; TailkitError naming it if not."""
    path = Path(path)
    check_writable_folder(path.parent, f"{what}'s folder")
    if path.exists() or path.is_symlink():
        if not path.is_file():
            raise TailkitError(f"{what} {path} exists and is not a regular file; give a file path")
        if not os.access(path, os.W_OK):
            raise TailkitError(f"{what} {path} is not writable")
    return path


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

    def __init__(self, folder: str | os.PathLike, name: str = LOCK_NAME, holder: str = "another calibration") -> None:
        self.folder = Path(folder)
        self.name = name
        self.holder = holder
        self._fd: int | None = None

    def __enter__(self) -> FolderLock:
        import fcntl  # POSIX; imported here so that the rest of tailkit also runs where it is missing

        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / self.name
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderInUseError(
                f"folder {self.folder} is in use by {self.holder} (it holds {path}); wait for it to "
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
