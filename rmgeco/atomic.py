"""Atomic file writes: a temporary file beside the target, then a rename, so a crash or an
error never leaves a partial file behind."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder (named
    ``.<name>.<random>.tmp``), fsync, then ``os.replace``; an existing file's permissions are
    kept, and the temporary file is removed on any error. The folder must exist."""
    path = Path(path)
    # Keep an existing file's permissions; mkstemp alone would make the file owner-only.
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    descriptor, temporary = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"
    )
    try:
        with os.fdopen(descriptor, "wb") as file:
            file.write(data)
            file.flush()
            os.fsync(file.fileno())
        os.chmod(temporary, mode)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8), keeping an existing file's permissions."""
    write_bytes_atomic(path, text.encode("utf-8"))
