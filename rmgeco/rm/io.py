"""Reading and writing reward machines as files: ``.txt`` (the reward_machines text format,
`rmgeco.rm.text_format`) or ``.json`` (`rmgeco.rm.json_format`), chosen by suffix; writes are
atomic.

Whatever a file holds, :func:`load` gives a machine or raises
:class:`RewardMachineFormatError` (a :class:`rmgeco.rm.machine.RewardMachineError`) naming
the file, where in it, and what is allowed; the limits on states, formulas and nesting are
in the format modules (``MAX_STATES``, ``MAX_FILE_CHARS``) and `rmgeco.rm.formula` (``MAX_FORMULA_DEPTH``,
``MAX_DNF_TERMS``)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from rmgeco.atomic import write_text_atomic
from rmgeco.rm.json_format import (
    JSON_FORMAT,
    JSON_VERSION,
    MAX_FILE_CHARS,
    MAX_STATES,
    RewardMachineFormatError,
    check_length,
    from_json,
    read_json,
    to_json,
)
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.text_format import Overlap, overlap_mode, read_text, write_text

__all__ = [
    "JSON_FORMAT",
    "JSON_VERSION",
    "MAX_FILE_CHARS",
    "MAX_STATES",
    "Overlap",
    "RewardMachineFormatError",
    "from_json",
    "load",
    "read_json",
    "read_text",
    "save",
    "to_json",
    "write_text",
]


def load(
    path: str | os.PathLike[str],
    *,
    skip_terminal_edges: bool = False,
    overlap: Overlap | str = Overlap.STRICT,
) -> RewardMachine:
    """A machine from a ``.txt`` (text format) or ``.json`` file.

    ``skip_terminal_edges`` and ``overlap`` are :func:`read_text`'s options; JSON files are
    rmgeco's own and always strict, so ``overlap="first-match"`` is refused for them."""
    path = Path(path)
    kind = _kind(path)
    mode = overlap_mode(overlap)
    if kind == "json" and mode != Overlap.STRICT:
        raise ValueError(f"{path}: overlap={overlap!r} is for .txt files; JSON files are strict")
    size = path.stat().st_size
    if size > 4 * MAX_FILE_CHARS:  # more characters than allowed, whatever the encoding
        check_length(size, str(path))
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        problem = f"not UTF-8 text ({error.reason} at byte {error.start})"
        raise RewardMachineFormatError(problem, str(path)) from error
    if kind == "text":
        return read_text(
            text, source=str(path), skip_terminal_edges=skip_terminal_edges, overlap=mode
        )
    return read_json(text, source=str(path))


def save(machine: RewardMachine, path: str | os.PathLike[str]) -> None:
    """Write the machine to a ``.txt`` or ``.json`` file, atomically: the text is made
    first, then written to a temporary file beside ``path`` and moved over it, so an error
    never leaves a partial file."""
    path = Path(path)
    if _kind(path) == "text":
        text = write_text(machine)
    else:
        text = json.dumps(to_json(machine), indent=2, allow_nan=False) + "\n"
    write_text_atomic(path, text)


def _kind(path: Path) -> str:
    kinds = {".txt": "text", ".json": "json"}
    if path.suffix.lower() not in kinds:
        raise ValueError(
            f"{path}: unknown reward machine file type {path.suffix!r}; use .txt or .json"
        )
    return kinds[path.suffix.lower()]
