"""Office's context spaces: which task (``tasks``), or where coffee, mail and office are
(``objects``).

- ``tasks``: a context is one of t1-t4 on the published map; train on some, transfer to a
  held-out one. The observation (x, y) does not say which task is on, only the RM does.
- ``objects``: one task (option ``task``, default t3) on maps whose coffee (two cells), mail
  and office cells are drawn per context from the cells that hold no other object and are
  not the start; contexts whose task cannot be done within ``max_steps`` are drawn again.

Both take the Office task's options (``max_steps``; ``objects`` for ``tasks``) and
``max_draws``. Draws are reproducible from the seed; targets are drawn first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rmgeco.core.contexts import ContextSet, make_set
from rmgeco.core.sampling import Candidates, Description, draw_distinct
from rmgeco.core.task import Resolution
from rmgeco.envs.office.grid import DEFAULT_OBJECTS, HEIGHT, START, WIDTH
from rmgeco.envs.office.task import TASKS, office_task, optimal_steps

DRAWN = ("f", "f", "e", "g")
"""The objects the ``objects`` space places: two coffee cells, the mail, the office."""
FIXED = {k: v for k, v in DEFAULT_OBJECTS.items() if k not in set(DRAWN)}


def _check(setting: str, num_source: int, num_target: int, space: str) -> None:
    if setting != "office":
        raise ValueError(f"{space}: draws Office contexts; setting {setting!r}, allowed: office")
    if num_source < 1 or num_target < 0:
        raise ValueError(f"num_source={num_source}, num_target={num_target}: need >= 1, >= 0")


@dataclass(frozen=True)
class OfficeTasksSpace:
    """``tasks``: a context is one of t1-t4 (see the module docstring)."""

    name: str = "tasks"
    summary: str = "Office: which of t1-t4 the agent must do; the map is fixed"

    def supports(self, setting: str) -> bool:
        return setting == "office"

    def sample(
        self, setting: str, num_source: int, num_target: int = 1, seed: int = 0,
        sector_size: Resolution = 1, **options: Any,
    ) -> ContextSet:  # fmt: skip
        _check(setting, num_source, num_target, self.name)
        recorded, options = dict(options), dict(options)
        max_draws = int(options.pop("max_draws", None) or 1000)
        if "task" in options:
            raise ValueError("tasks: option 'task' is what this space draws; leave it out")
        office_task(options, sector_size)  # names a bad option before drawing
        rng = np.random.default_rng(seed)
        candidates = Candidates(
            draw=lambda r: {"task": str(r.choice(TASKS))}, valid=lambda _: True,
            count=len(TASKS), what="Office tasks t1-t4",
        )  # fmt: skip
        found = draw_distinct(rng, candidates, num_source + num_target, max_draws, self.name)
        return make_set(self.name, setting, sector_size, int(seed), recorded, options,
                        found[num_target:], found[:num_target])  # fmt: skip


def _free_cells() -> list[tuple[int, int]]:
    taken = {tuple(c) for cells in FIXED.values() for c in cells} | {START}
    return [(x, y) for x in range(WIDTH) for y in range(HEIGHT) if (x, y) not in taken]


@dataclass(frozen=True)
class OfficeObjectsSpace:
    """``objects``: coffee, mail and office cells drawn per context (module docstring)."""

    name: str = "objects"
    summary: str = "Office: coffee, mail and office cells vary; one task"

    def supports(self, setting: str) -> bool:
        return setting == "office"

    def sample(
        self, setting: str, num_source: int, num_target: int = 1, seed: int = 0,
        sector_size: Resolution = 1, **options: Any,
    ) -> ContextSet:  # fmt: skip
        _check(setting, num_source, num_target, self.name)
        recorded, options = dict(options), dict(options)
        max_draws = int(
            options.pop("max_draws", None) or max(1000, 100 * (num_source + num_target))
        )
        if "objects" in options:
            raise ValueError("objects: option 'objects' is what this space draws; leave it out")
        options = {"task": "t3", **options}
        task = office_task(options, sector_size)
        free = _free_cells()

        def draw(rng: np.random.Generator) -> Description:
            picks = rng.choice(len(free), size=len(DRAWN), replace=False)
            cells = [list(free[i]) for i in picks]
            return {"objects": {**{k: [list(c) for c in v] for k, v in FIXED.items()},
                                "e": [cells[2]], "f": sorted(cells[:2]), "g": [cells[3]]}}  # fmt: skip

        def valid(description: Description) -> bool:
            context = task.context(description)
            steps = optimal_steps(context.params, context.machine)
            return steps is not None and steps <= int(options.get("max_steps", 1000))

        rng = np.random.default_rng(seed)
        n = len(free)
        candidates = Candidates(draw, valid, count=None, what=f"placements on {n} free cells")
        found = draw_distinct(rng, candidates, num_source + num_target, max_draws, self.name)
        return make_set(self.name, setting, sector_size, int(seed), recorded, options,
                        found[num_target:], found[:num_target])  # fmt: skip
