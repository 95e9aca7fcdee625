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


def check_can_write(folder: Path, role: str, files: tuple[str, ...] = ()) -> None:
    """ValueError, naming the path and ``role`` (what goes there), unless files can be
    written into ``folder`` (made if absent) and each of ``files`` in it is absent or a file
    (an atomic write cannot replace a folder). Tried with a temporary file in the nearest
    folder that exists, removed at once, so it holds for root, read-only mounts and full
    disks alike; leaves nothing behind."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ValueError(f"{existing} is a file, not a folder, where {role} go; remove it "
                         "or give another --out")  # fmt: skip
    for name in files:
        if (folder / name).is_dir():
            raise ValueError(f"{folder / name} is a folder, where one of {role} goes; remove "
                             "or rename it, or give another --out")  # fmt: skip
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as error:
        raise ValueError(f"cannot write {role} into {existing}: "
                         f"{error.strerror or error}") from None  # fmt: skip
