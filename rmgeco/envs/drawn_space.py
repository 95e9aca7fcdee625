"""What the context spaces of the grid worlds of the reward-machine literature (Office,
Craft) share: a space draws one key of its task's context description (which task, which
map, where the objects are), distinct contexts from a seed, targets first."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rmgeco.core.context_sets import make_set
from rmgeco.core.contexts import ContextSet
from rmgeco.core.sampling import Candidates, check_request, draw_distinct, max_draws
from rmgeco.core.task import Resolution, Task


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
