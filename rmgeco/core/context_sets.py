"""Building context sets through the registry: :func:`make_set` (a space's draw),
:func:`context_set_from_json` and :func:`load_context_set` (a saved set).

A set's contexts are rebuilt by its task from their descriptions, so these sit above
:mod:`rmgeco.core.registry`; :class:`rmgeco.core.contexts.ContextSet` itself (data, saving)
needs no registry.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rmgeco.core.context import Context, Description
from rmgeco.core.context_file import (
    MAX_TEXT_CHARS,
    check_fields,
    file_error,
    located,
    read_tree,
    resolution_of,
)
from rmgeco.core.contexts import ContextSet
from rmgeco.core.registry import make_task, task_names
from rmgeco.core.task import Resolution


def make_set(
    space: str, setting: str, resolution: Resolution, seed: int, options: dict[str, Any],
    task_options: dict[str, Any], source: Sequence[Description], target: Sequence[Description],
) -> ContextSet:  # fmt: skip
    """A ContextSet whose contexts the task ``setting`` builds from their descriptions."""
    task = make_task(setting, task_options, resolution)
    built = [tuple(task.context(d) for d in ds) for ds in (source, target)]
    return ContextSet(space, setting, resolution, seed, dict(options), dict(task_options),
                      built[0], built[1], task)  # fmt: skip


def context_set_from_json(text: str | bytes, name: str = "context set") -> ContextSet:
    """The set a :meth:`ContextSet.to_json` text holds; ``name`` (e.g. the file) heads each
    error.

    Raises:
        ContextSetError: for any text that is not a valid context set (not JSON, too deep,
            NaN, a missing key, a field of the wrong type, a context the task refuses).
    """
    data = read_tree(text, name)
    check_fields(data, name, task_names())
    resolution = resolution_of(data)
    fields = _decode({k: data[k] for k in ("options", "env_options", "source", "target")})
    try:
        task = make_task(data["setting"], fields["env_options"], resolution)
    except ValueError as error:  # a factory names the resolution when it is at fault
        if str(error).startswith("resolution: "):
            problem = str(error).removeprefix("resolution: ")
            raise file_error(name, "resolution", problem) from error
        raise located(name, "env_options", fields["env_options"], error) from error
    built: list[tuple[Context, ...]] = []
    for which in ("source", "target"):
        contexts = []
        for i, description in enumerate(fields[which]):
            try:
                contexts.append(task.context(description))
            except ValueError as error:
                raise located(name, f"{which}[{i}]", description, error) from error
        built.append(tuple(contexts))
    return ContextSet(data["space"], data["setting"], resolution, data["seed"],
                      fields["options"], fields["env_options"], built[0], built[1],
                      task)  # fmt: skip


def load_context_set(path: str | Path) -> ContextSet:
    """The set saved at ``path``: ContextSetError naming the file for a bad file, an
    OSError naming it for a missing or unreadable one."""
    path = Path(path)
    size = path.stat().st_size
    if size > MAX_TEXT_CHARS * 4:  # UTF-8: at most 4 bytes a character
        raise file_error(str(path), "(file)", f"{size} bytes; allowed: at most "
                         f"{MAX_TEXT_CHARS} characters")  # fmt: skip
    return context_set_from_json(path.read_bytes(), name=str(path))


def _decode(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _decode(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v) for v in value]
    return float(value) if value in ("inf", "-inf") else value
