"""Checks of the files and folders a user names, made before any work starts.

Inputs must be existing regular files: a folder, a named pipe (which would block reading
forever), a device or a socket is refused after one ``os.stat``, before anything is opened.
Outputs must be writable where they will be written: a path that is a folder, a device or a
read-only file, or whose folder is a file, is read-only or on a read-only file system, is
refused. Every problem is a :class:`~pinid.errors.PathError` naming the option and the path.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Iterable
from pathlib import Path

from ..errors import PathError

MAX_INPUT_BYTES = 2**30
"""Largest input file read (1 GiB; a 10-minute trial at 50 Hz is about 5 MB)."""

_KINDS = ((stat.S_ISREG, "a regular file"), (stat.S_ISDIR, "a folder"),
          (stat.S_ISFIFO, "a named pipe"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def _as_path(path: str | os.PathLike, field: str) -> Path:
    if not isinstance(path, str | os.PathLike):
        raise PathError(field, f"{type(path).__name__} is not a path", "a file name")
    text = os.fspath(path)
    if not isinstance(text, str) or not text.strip():
        raise PathError(field, "is empty", "a file name")
    if "\0" in text or any(ord(c) < 32 for c in text):
        raise PathError(field, f"{text!r} holds control characters", "a printable file name")
    too_long = [part for part in Path(text).parts if len(os.fsencode(part)) > 255]
    if too_long:
        raise PathError(field, f"a name in {text[:60]!r}... is longer than 255 bytes",
                        "names of at most 255 bytes")
    return Path(text)


def _stat(path: Path, field: str, missing_ok: bool) -> os.stat_result | None:
    try:
        return os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        if missing_ok:
            return None
        raise PathError(field, f"{path} does not exist", "an existing file") from None
    except OSError as error:
        raise PathError(field, f"{path} cannot be reached ({error.strerror})",
                        "a readable path") from None


def check_input_file(path: str | os.PathLike, field: str = "path") -> Path:
    """``path`` as a Path if it is an existing, readable regular file; else :class:`PathError`."""
    path = _as_path(path, field)
    info = _stat(path, field, missing_ok=False)
    if not stat.S_ISREG(info.st_mode):
        raise PathError(field, f"{path} is {_kind(info.st_mode)}", "a regular file")
    if info.st_size > MAX_INPUT_BYTES:
        raise PathError(field, f"{path} has {info.st_size / 2**20:.0f} MiB",
                        f"at most {MAX_INPUT_BYTES // 2**20} MiB")
    return path


def read_input_bytes(path: str | os.PathLike, field: str = "path") -> bytes:
    """The bytes of a regular file, checked with :func:`check_input_file` before opening.

    The file is opened non-blocking and checked again on its descriptor, so a path swapped
    for a named pipe between the check and the open cannot block either.
    """
    path = check_input_file(path, field)
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except OSError as error:
        raise PathError(field, f"{path} cannot be read ({error.strerror})",
                        "a readable file") from None
    with os.fdopen(descriptor, "rb") as handle:
        mode = os.fstat(handle.fileno()).st_mode
        if not stat.S_ISREG(mode):
            raise PathError(field, f"{path} is {_kind(mode)}", "a regular file")
        try:
            return handle.read(MAX_INPUT_BYTES + 1)
        except OSError as error:
            raise PathError(field, f"{path} cannot be read ({error.strerror})",
                            "a readable file") from None


def read_input_text(path: str | os.PathLike, field: str = "path") -> str:
    """The UTF-8 text of a regular file (see :func:`read_input_bytes`)."""
    data = read_input_bytes(path, field)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise PathError(field, f"{path} is not UTF-8 text (byte {error.start})",
                        "a UTF-8 text file") from None


def _existing_folder(folder: Path, field: str) -> Path:
    """The nearest existing ancestor of ``folder`` (itself included), which must be a folder."""
    folder = Path(os.path.abspath(folder))
    while True:
        info = _stat(folder, field, missing_ok=True)
        if info is not None:
            if not stat.S_ISDIR(info.st_mode):
                raise PathError(field, f"{folder} is {_kind(info.st_mode)}, not a folder",
                                "a path inside a writable folder")
            return folder
        folder = folder.parent


def _check_writable_folder(folder: Path, field: str, target: Path) -> None:
    read_only = bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    if read_only or not os.access(folder, os.W_OK | os.X_OK):
        where = "is on a read-only file system" if read_only else "is not writable"
        raise PathError(field, f"cannot write {target}: {folder} {where}",
                        "a path inside a writable folder")
    try:  # root passes os.access everywhere; only a real file tells (removed at once)
        handle, name = tempfile.mkstemp(dir=folder, prefix=".pinid-write-check.")
    except OSError as error:
        reason = error.strerror or str(error)
        if error.errno == errno.ENOSPC:
            reason = "no space left on the device"
        raise PathError(field, f"cannot write {target}: {folder}: {reason}",
                        "a path inside a writable folder") from None
    os.close(handle)
    os.unlink(name)


def check_output_file(path: str | os.PathLike, field: str = "output",
                      inputs: Iterable[str | os.PathLike] = ()) -> Path:
    """``path`` as a Path if a file can be written there (atomically), else :class:`PathError`.

    Refuses a path ending in a separator, a folder, a device, a pipe, a read-only file, a path
    whose folder is a file or cannot be written, and any of ``inputs`` (the files the command
    reads), so an output never replaces its own input.
    """
    text = os.fspath(path) if isinstance(path, str | os.PathLike) else path
    path = _as_path(path, field)
    if text.endswith(os.sep) or path.name in ("", ".", ".."):
        raise PathError(field, f"{text} names a folder", "a file name")
    info = _stat(path, field, missing_ok=True)
    if info is not None:
        if not stat.S_ISREG(info.st_mode):
            raise PathError(field, f"{path} is {_kind(info.st_mode)}", "a regular file to write")
        if not os.access(path, os.W_OK):
            raise PathError(field, f"{path} is read-only", "a writable file")
        for source in inputs:
            if _same_file(path, source):
                raise PathError(field, f"{path} is also an input of this command",
                                "an output that differs from the inputs")
    _check_writable_folder(_existing_folder(path.parent, field), field, path)
    return path


def check_output_folder(path: str | os.PathLike, field: str = "out_dir") -> Path:
    """``path`` as a Path if it is (or can be made) a writable folder, else :class:`PathError`."""
    path = _as_path(path, field)
    info = _stat(path, field, missing_ok=True)
    if info is not None and not stat.S_ISDIR(info.st_mode):
        raise PathError(field, f"{path} is {_kind(info.st_mode)}, not a folder",
                        "a folder to write into")
    _check_writable_folder(_existing_folder(path, field), field, path)
    return path


def _same_file(path: Path, other: str | os.PathLike) -> bool:
    try:
        return os.path.samefile(path, other)
    except (OSError, ValueError, TypeError):
        return False
