"""Contexts and context sets, for any registered task (see ``docs/contexts.md``).

A :class:`Context` is one MDP of the contextual MDP: env params plus its reward machine, and
the JSON-able ``description`` it was built from. A :class:`ContextSet` holds the source and
target contexts of one draw; it names its task (``setting``), the task's options and the RM
resolution, so that saving it keeps only the descriptions and loading rebuilds params and
machines through the task. A :class:`ContextSpace` says how contexts differ and draws sets.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.atomic import write_text_atomic
from rmgeco.core.context_file import (
    FORMAT,
    MAX_TEXT_CHARS,
    check_fields,
    file_error,
    located,
    read_tree,
)
from rmgeco.core.context_file import ContextSetError as ContextSetError  # re-exported
from rmgeco.rm.machine import RewardMachine

if TYPE_CHECKING:
    from rmgeco.core.task import Resolution, Task

Which = Literal["source", "target"]
Description = dict[str, Any]


@dataclass(frozen=True, eq=False)
class Context:
    """One context: its env params, its reward machine, and the ``description`` (JSON-able)
    that the task rebuilds both from."""

    params: Any
    machine: RewardMachine
    description: Description


def stack_params(params: Sequence[Any]) -> Any:
    """One batched params pytree (leading axis: contexts) from several of one static config."""
    return jax.tree.map(lambda *leaves: jnp.stack(leaves), *params)


@dataclass(frozen=True, eq=False)
class ContextSet:
    """Source and target contexts drawn from one space, sharing one task."""

    space: str
    setting: str
    """The registered task's name (``gn``, ``ap``, ``pd``, ``pdfc``, ``office``, ...)."""
    sector_size: Resolution
    """The RM resolution (a sector side in cells, or None for the whole map)."""
    seed: int
    options: dict[str, Any]
    """The keyword options ``sample`` was called with."""
    env_options: dict[str, Any]
    """The task's options shared by every context (for Multi-Taxi: the env options)."""
    source: tuple[Context, ...]
    target: tuple[Context, ...]

    @functools.cached_property
    def task(self) -> Task:
        """The task every context of the set runs (built once per set)."""
        from rmgeco.registry import make_task

        return make_task(self.setting, self.env_options, self.sector_size)

    def contexts(self, which: Which = "source") -> tuple[Context, ...]:
        if which not in ("source", "target"):
            raise ValueError(f"which: {which!r}; allowed: 'source', 'target'")
        return self.source if which == "source" else self.target

    def params(self, which: Which = "source") -> Any:
        """One batched params pytree, leading axis = the contexts, for indexing or vmap."""
        contexts = self.contexts(which)
        if not contexts:
            raise ValueError(f"this set has no {which} contexts")
        return stack_params([c.params for c in contexts])

    def machines(self, which: Which = "source") -> list[RewardMachine]:
        return [c.machine for c in self.contexts(which)]

    def env(self) -> Any:
        """The environment (static config) every context of the set runs in."""
        return self.task.env

    def to_json(self) -> str:
        """A readable JSON text of the set: the shared options and each context's
        description; machines and params are rebuilt from them on load."""
        data = {
            "format": FORMAT,
            "space": self.space,
            "setting": self.setting,
            "sector_size": self.sector_size,
            "seed": self.seed,
            "options": self.options,
            "env_options": self.env_options,
            "source": [c.description for c in self.source],
            "target": [c.description for c in self.target],
        }
        return _dumps(_encode(data)) + "\n"

    @classmethod
    def from_json(cls, text: str | bytes, name: str = "context set") -> ContextSet:
        """The set a :meth:`to_json` text holds; ``name`` (e.g. the file) heads each error.

        Raises:
            ContextSetError: for any text that is not a valid context set (not JSON, too deep,
                NaN, a missing key, a field of the wrong type, a context the task refuses).
        """
        data = read_tree(text, name)
        check_fields(data, name)
        from rmgeco.registry import make_task

        fields = {k: data[k] for k in ("options", "env_options", "source", "target")}
        fields = _decode(fields)
        try:
            task = make_task(data["setting"], fields["env_options"], data["sector_size"])
        except ValueError as error:  # a factory names the resolution when it is at fault
            if "sector" in str(error):
                problem = str(error).removeprefix("sector_size: ")
                raise file_error(name, "sector_size", problem) from error
            raise located(name, "env_options", fields["env_options"], error) from error
        built = []
        for which in ("source", "target"):
            contexts = []
            for i, description in enumerate(fields[which]):
                try:
                    contexts.append(task.context(description))
                except ValueError as error:
                    raise located(name, f"{which}[{i}]", description, error) from error
            built.append(tuple(contexts))
        return _assemble(task, data["space"], data["setting"], data["sector_size"], data["seed"],
                         fields["options"], fields["env_options"], built)  # fmt: skip

    def save(self, path: str | Path) -> None:
        """Write atomically: a temporary file in the same folder, then a rename."""
        write_text_atomic(path, self.to_json())

    @classmethod
    def load(cls, path: str | Path) -> ContextSet:
        """The set saved at ``path``: ContextSetError naming the file for a bad file, an
        OSError naming it for a missing or unreadable one."""
        path = Path(path)
        size = path.stat().st_size
        if size > MAX_TEXT_CHARS * 4:  # UTF-8: at most 4 bytes a character
            raise file_error(str(path), "(file)", f"{size} bytes; allowed: at most "
                         f"{MAX_TEXT_CHARS} characters")  # fmt: skip
        return cls.from_json(path.read_bytes(), name=str(path))


def make_set(
    space: str, setting: str, resolution: Resolution, seed: int, options: dict[str, Any],
    task_options: dict[str, Any], source: Sequence[Description], target: Sequence[Description],
) -> ContextSet:  # fmt: skip
    """A ContextSet whose contexts the task ``setting`` builds from their descriptions."""
    from rmgeco.registry import make_task

    task = make_task(setting, task_options, resolution)
    built = [tuple(task.context(d) for d in ds) for ds in (source, target)]
    return _assemble(task, space, setting, resolution, seed, options, task_options, built)


def _assemble(
    task: Task, space: str, setting: str, resolution: Resolution, seed: int,
    options: dict[str, Any], task_options: dict[str, Any], built: list[tuple[Context, ...]],
) -> ContextSet:  # fmt: skip
    contexts = ContextSet(space, setting, resolution, seed, dict(options), dict(task_options),
                          built[0], built[1])  # fmt: skip
    contexts.__dict__["task"] = task  # the cached_property: the same task, not a second one
    return contexts


class ContextSpace(Protocol):
    """A named way in which contexts differ; ``sample`` draws a :class:`ContextSet`.

    ``sample`` draws ``num_target`` target contexts, then ``num_source`` source contexts,
    all distinct, reproducibly from ``seed``; the targets first, so that for one seed they
    do not depend on ``num_source``."""

    @property
    def name(self) -> str: ...

    @property
    def summary(self) -> str: ...

    def supports(self, setting: str) -> bool:
        """Whether the space draws contexts of this registered task."""
        ...

    def sample(
        self, setting: str, num_source: int, num_target: int = 1, seed: int = 0,
        sector_size: Resolution = 1, **options: Any,
    ) -> ContextSet:  # fmt: skip
        ...


def _encode(value: Any) -> Any:
    """JSON-ready: tuples as lists, infinity as the string "inf" (JSON has no infinity)."""
    if isinstance(value, dict):
        return {str(k): _encode(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_encode(v) for v in value]
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, np.generic):
        return value.item()
    return value


def _dumps(value: Any, level: int = 0) -> str:
    """Indented JSON that keeps cells and other short lists of numbers on one line, and puts
    each map row on its own line, so that a saved set reads like the maps it holds."""
    pad, end = "  " * (level + 1), "  " * level
    if isinstance(value, dict) and value:
        items = [f"{pad}{json.dumps(k)}: {_dumps(v, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + f"\n{end}}}"
    if isinstance(value, list) and any(isinstance(v, dict | str) for v in value):
        return "[\n" + ",\n".join(pad + _dumps(v, level + 1) for v in value) + f"\n{end}]"
    return json.dumps(value)


def _decode(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _decode(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v) for v in value]
    return float(value) if value in ("inf", "-inf") else value
