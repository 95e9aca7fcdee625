"""Craft's context spaces: which task on a map (``tasks``), or which map for a task (``maps``).

- ``tasks``: a context is one of t1-t10 on the map of option ``map`` (default 1); the
  observation (row, col) does not say which task is on, only the RM does. The space's own
  option ``tasks`` (a list of task names, default all ten) limits what is drawn: the
  published craft-single protocol is ``tasks=["t10"]`` with one context per map.
- ``maps``: one task (option ``task``, default t10, the published single task) on one of the
  11 published maps (0-10) per context.

Both take Craft's task options (``max_steps``, and ``task`` or ``map``, whichever is not
drawn) and ``max_draws``. Draws are reproducible from the seed; targets are drawn first.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rmgeco.core.sampling import Candidates
from rmgeco.core.task import Resolution, Task
from rmgeco.envs.craft.grid import MAPS
from rmgeco.envs.craft.task import TASKS, CraftTask, craft_task
from rmgeco.envs.drawn_space import DrawnKeySpace


def _task_names(value: object) -> tuple[str, ...]:
    if (isinstance(value, str) or not isinstance(value, Sequence) or not value
            or any(name not in TASKS for name in value) or len(set(value)) < len(value)):  # fmt: skip
        raise ValueError(f"tasks: {value!r}; give a list of distinct task names out of "
                         f"{', '.join(TASKS)}")  # fmt: skip
    return tuple(value)


@dataclass(frozen=True)
class _CraftSpace:
    """What both spaces share: the Craft task."""

    setting: str = "craft"

    def make_task(self, options: Mapping[str, Any], resolution: Resolution) -> CraftTask:
        return craft_task(options, resolution)


@dataclass(frozen=True)
class CraftTasksSpace(_CraftSpace, DrawnKeySpace):
    """``tasks``: a context is one of t1-t10 on one map (see the module docstring)."""

    name: str = "tasks"
    summary: str = "Craft: which of t1-t10 the agent must do; the map is fixed"
    drawn: str = "task"

    def space_options(self) -> frozenset[str]:
        return frozenset({"tasks"})

    def candidates(
        self, task: Task, options: Mapping[str, Any], own: Mapping[str, Any]
    ) -> Candidates:
        names = _task_names(own.get("tasks", TASKS))
        return Candidates(draw=lambda rng: {"task": str(rng.choice(names))},
                          valid=lambda _: True, count=len(names),
                          what=f"Craft tasks {', '.join(names)}")  # fmt: skip


@dataclass(frozen=True)
class CraftMapsSpace(_CraftSpace, DrawnKeySpace):
    """``maps``: one task on one of the published maps per context (module docstring)."""

    name: str = "maps"
    summary: str = "Craft: which of the 11 published maps; one task"
    drawn: str = "map"

    def defaults(self) -> dict[str, Any]:
        return {"task": "t10"}

    def candidates(
        self, task: Task, options: Mapping[str, Any], own: Mapping[str, Any]
    ) -> Candidates:
        return Candidates(draw=lambda rng: {"map": int(rng.choice(MAPS))},
                          valid=lambda _: True, count=len(MAPS),
                          what=f"Craft maps {MAPS[0]}-{MAPS[-1]}")  # fmt: skip
