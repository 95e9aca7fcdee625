"""What the context spaces of the worlds of the reward-machine literature (Office, Craft,
Water) share: a space draws one key of its task's context description (which task, which
map, where the objects are), distinct contexts from a seed, targets first. Craft and Water
draw alike (which task on a map, which map for a task): :class:`TaskChoiceSpace` and
:class:`MapChoiceSpace`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rmgeco.core.context_sets import make_set
from rmgeco.core.contexts import ContextSet
from rmgeco.core.sampling import Candidates, check_request, draw_distinct, max_draws
from rmgeco.core.task import Resolution, Task, TaskFactory


@dataclass(frozen=True)
class DrawnKeySpace:
    """A space that draws the description key ``drawn`` of the task ``setting``'s contexts.

    Subclasses give the task (:meth:`make_task`), what is drawn (:meth:`candidates`) and the
    task options the space sets unless given (:meth:`defaults`). Options the space itself
    reads (``max_draws``, and those in :meth:`space_options`) are recorded with the set but
    not passed to the task."""

    name: str
    summary: str
    drawn: str
    """The description key the space draws (refused as an option)."""
    setting: str
    """The task whose contexts it draws."""

    def supports(self, setting: str) -> bool:
        return setting == self.setting

    def sample(
        self, setting: str, num_source: int, num_target: int = 1, seed: int = 0,
        resolution: Resolution = 1, **options: Any,
    ) -> ContextSet:  # fmt: skip
        """Draw the targets, then the sources, distinct, from ``seed``."""
        if setting != self.setting:
            raise ValueError(f"{self.name}: draws {self.setting} contexts; setting "
                             f"{setting!r}, allowed: {self.setting}")  # fmt: skip
        check_request(num_source, num_target, seed)
        if self.drawn in options:
            raise ValueError(f"{self.name}: option {self.drawn!r} is what this space draws; "
                             "leave it out")  # fmt: skip
        recorded, needed = dict(options), num_source + num_target
        draws = max_draws(options.pop("max_draws", None), needed)
        own = {key: options.pop(key) for key in self.space_options() if key in options}
        options = self.defaults() | options
        task = self.make_task(options, resolution)  # names a bad option before drawing
        candidates = self.candidates(task, options, own)
        found = draw_distinct(np.random.default_rng(seed), candidates, needed, draws, self.name)
        return make_set(self.name, setting, resolution, int(seed), recorded, options,
                        found[num_target:], found[:num_target])  # fmt: skip

    def make_task(self, options: Mapping[str, Any], resolution: Resolution) -> Task:
        raise NotImplementedError

    def defaults(self) -> dict[str, Any]:
        """Task options the space sets unless given."""
        return {}

    def space_options(self) -> frozenset[str]:
        """Options the space reads itself (besides ``max_draws``)."""
        return frozenset()

    def candidates(
        self, task: Task, options: Mapping[str, Any], own: Mapping[str, Any]
    ) -> Candidates:
        """What is drawn, for ``task`` made from ``options``; ``own``: the space's options."""
        raise NotImplementedError


def task_names(value: object, tasks: tuple[str, ...]) -> tuple[str, ...]:
    """``value`` as a tuple of distinct names out of ``tasks``, else ValueError."""
    if (isinstance(value, str) or not isinstance(value, Sequence) or not value
            or any(name not in tasks for name in value) or len(set(value)) < len(value)):  # fmt: skip
        raise ValueError(f"tasks: {value!r}; give a list of distinct task names out of "
                         f"{', '.join(tasks)}")  # fmt: skip
    return tuple(value)


@dataclass(frozen=True, kw_only=True)
class TaskChoiceSpace(DrawnKeySpace):
    """A context is one of the world's tasks (description key ``task``) on the map of the
    task's option ``map``. Its own option ``tasks`` (a list of names, default all of
    ``tasks``) limits what is drawn: one task with one context per map is a single-task
    protocol."""

    drawn: str = "task"
    factory: TaskFactory
    """The task ``setting``'s factory."""
    tasks: tuple[str, ...]
    """Every task name of the world."""
    world: str
    """The world's name in messages (e.g. "Craft")."""

    def make_task(self, options: Mapping[str, Any], resolution: Resolution) -> Task:
        return self.factory(options, resolution)

    def space_options(self) -> frozenset[str]:
        return frozenset({"tasks"})

    def candidates(
        self, task: Task, options: Mapping[str, Any], own: Mapping[str, Any]
    ) -> Candidates:
        names = task_names(own.get("tasks", self.tasks), self.tasks)
        return Candidates(draw=lambda rng: {"task": str(rng.choice(names))},
                          valid=lambda _: True, count=len(names),
                          what=f"{self.world} tasks {', '.join(names)}")  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class MapChoiceSpace(DrawnKeySpace):
    """A context is one task (the option ``task``, default ``default_task``) on one of the
    world's shipped maps (description key ``map``)."""

    drawn: str = "map"
    factory: TaskFactory
    """The task ``setting``'s factory."""
    maps: tuple[int, ...]
    """The shipped maps' numbers."""
    default_task: str
    """The task unless the option ``task`` says another."""
    world: str
    """The world's name in messages (e.g. "Craft")."""

    def make_task(self, options: Mapping[str, Any], resolution: Resolution) -> Task:
        return self.factory(options, resolution)

    def defaults(self) -> dict[str, Any]:
        return {"task": self.default_task}

    def candidates(
        self, task: Task, options: Mapping[str, Any], own: Mapping[str, Any]
    ) -> Candidates:
        maps = self.maps
        return Candidates(draw=lambda rng: {"map": int(rng.choice(maps))},
                          valid=lambda _: True, count=len(maps),
                          what=f"{self.world} maps {maps[0]}-{maps[-1]}")  # fmt: skip
