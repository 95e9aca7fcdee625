"""Context sets and context spaces, for any registered task (see ``docs/contexts.md``).

A :class:`ContextSet` holds the source and target contexts (:class:`rmgeco.core.context.Context`)
of one draw and the task they share; it names its task (``setting``), the task's options and
the RM resolution, so that saving it keeps only the descriptions and loading
(:mod:`rmgeco.core.context_sets`) rebuilds params and machines through the task. A
:class:`ContextSpace` says how contexts differ and draws sets.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np

from rmgeco.atomic import write_text_atomic
from rmgeco.core.context import Context, stack_params
from rmgeco.core.context_file import CHECKSUM, FORMAT, content_checksum
from rmgeco.core.task import Resolution, Task
from rmgeco.rm.machine import RewardMachine

Which = Literal["source", "target"]


@dataclass(frozen=True, eq=False)
class ContextSet:
    """Source and target contexts drawn from one space, sharing one task."""

    space: str
    setting: str
    """The registered task's name (``gn``, ``ap``, ``pd``, ``pdfc``, ``office``, ...)."""
    resolution: Resolution
    """The RM resolution, in the task's own terms (Multi-Taxi: a sector side in cells, or
    None for the whole map)."""
    seed: int
    options: dict[str, Any]
    """The keyword options ``sample`` was called with."""
    env_options: dict[str, Any]
    """The task's options shared by every context (for Multi-Taxi: the env options)."""
    source: tuple[Context, ...]
    target: tuple[Context, ...]
    task: Task = field(repr=False)
    """The task every context of the set runs (built once, by whoever built the set)."""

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

    def to_json(self, checksum: bool = False) -> str:
        """A readable JSON text of the set: the shared options and each context's
        description; machines and params are rebuilt from them on load. With ``checksum``
        (as :meth:`save` writes files), a digest of the rest, so that a reader notices a
        file edited by hand."""
        data = {
            "format": FORMAT,
            "space": self.space,
            "setting": self.setting,
            "resolution": self.resolution,
            "seed": self.seed,
            "options": self.options,
            "env_options": self.env_options,
            "source": [c.description for c in self.source],
            "target": [c.description for c in self.target],
        }
        encoded = _encode(data)
        if checksum:  # of the tree as a reader gets it back
            encoded[CHECKSUM] = content_checksum(json.loads(_dumps(encoded)))
        return _dumps(encoded) + "\n"

    def save(self, path: str | Path) -> None:
        """Write atomically (a temporary file in the same folder, then a rename), with the
        checksum."""
        write_text_atomic(path, self.to_json(checksum=True))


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
        resolution: Resolution = 1, **options: Any,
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
