"""Atomic file writes: a file is either absent, the old version or complete — never half-written.

Each writer writes to a temporary name in the target's own folder (same file system), then
renames it over the target. Nothing is left behind when writing fails.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .paths import check_output_file


@contextlib.contextmanager
def atomic_target(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it to ``path``.

    ``suffix`` is the temporary file's extension, for writers that infer the format from it
    (``np.savez`` wants ``.npz``, matplotlib ``.png``). The file gets the user's normal rights
    (mkstemp makes 0600).
    """
    path = check_output_file(path, "path")  # never over a folder or a device, even from Python
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    with atomic_target(path) as temporary:
        temporary.write_bytes(data)
    return Path(path)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` (LF line ends) to ``path`` atomically and return the path."""
    return write_bytes_atomic(path, text.encode("utf-8"))
