"""Reading and writing reward machines as files: ``.txt`` (the reward_machines text format,
`rmgeco.rm.text_format`) or ``.json`` (`rmgeco.rm.json_format`), chosen by suffix; writes are
atomic."""

from __future__ import annotations

import json
import os
from pathlib import Path

from rmgeco.atomic import write_text_atomic
from rmgeco.rm.json_format import (
    JSON_FORMAT,
    JSON_VERSION,
    RewardMachineFormatError,
    from_json,
    to_json,
)
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.text_format import read_text, write_text

__all__ = [
    "JSON_FORMAT",
    "JSON_VERSION",
    "RewardMachineFormatError",
    "from_json",
    "load",
    "read_text",
    "save",
    "to_json",
    "write_text",
]


def load(path: str | os.PathLike[str], *, skip_terminal_edges: bool = False) -> RewardMachine:
    """A machine from a ``.txt`` (text format) or ``.json`` file."""
    path = Path(path)
    kind = _kind(path)
    text = path.read_text(encoding="utf-8")
    if kind == "text":
        return read_text(text, source=str(path), skip_terminal_edges=skip_terminal_edges)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise RewardMachineFormatError(error.msg, str(path), error.lineno, error.colno) from error
    try:
        return from_json(data)
    except RewardMachineFormatError as error:
        raise RewardMachineFormatError(error.problem, str(path)) from error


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
