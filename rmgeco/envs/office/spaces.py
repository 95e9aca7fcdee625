"""Office's context spaces: which task (``tasks``), or where coffee, mail and office are
(``objects``).

- ``tasks``: a context is one of t1-t4 on the published map; train on some, transfer to a
  held-out one. The observation (x, y) does not say which task is on, only the RM does.
  The space's own option ``tasks`` (a list of task names, default all four) limits what is
  drawn: the published office-single protocol is ``tasks=["t3"]`` with one context.
- ``objects``: one task (option ``task``, default t3) on maps whose coffee (two cells), mail
  and office cells are drawn per context from the cells that hold no other object and are
  not the start; contexts whose task cannot be done within ``max_steps`` are drawn again.

Both take the Office task's options (``max_steps``; ``objects`` for ``tasks``) and
``max_draws``. Draws are reproducible from the seed; targets are drawn first.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rmgeco.core.sampling import Candidates, Description
from rmgeco.core.task import Resolution, Task
from rmgeco.envs.drawn_space import DrawnKeySpace, TaskChoiceSpace
from rmgeco.envs.office.grid import DEFAULT_OBJECTS, HEIGHT, START, WIDTH
from rmgeco.envs.office.task import TASKS, OfficeTask, office_task, optimal_steps

DRAWN = ("f", "f", "e", "g")
"""The objects the ``objects`` space places: two coffee cells, the mail, the office."""
FIXED = {k: v for k, v in DEFAULT_OBJECTS.items() if k not in set(DRAWN)}


def _free_cells() -> list[tuple[int, int]]:
    taken = {tuple(c) for cells in FIXED.values() for c in cells} | {START}
    return [(x, y) for x in range(WIDTH) for y in range(HEIGHT) if (x, y) not in taken]


@dataclass(frozen=True)
class _OfficeSpace(DrawnKeySpace):
    """An Office space: the Office task and its ``max_steps``."""

    setting: str = "office"

    def make_task(self, options: Mapping[str, Any], resolution: Resolution) -> OfficeTask:
        return office_task(options, resolution)


TASKS_SPACE = TaskChoiceSpace(
    name="tasks", summary="Office: which of t1-t4 the agent must do; the map is fixed",
    setting="office", factory=office_task, tasks=TASKS, world="Office",
)  # fmt: skip


@dataclass(frozen=True)
class OfficeObjectsSpace(_OfficeSpace):
    """``objects``: coffee, mail and office cells drawn per context (module docstring)."""

    name: str = "objects"
    summary: str = "Office: coffee, mail and office cells vary; one task"
    drawn: str = "objects"

    def defaults(self) -> dict[str, Any]:
        return {"task": "t3"}

    def candidates(
        self, task: Task, options: Mapping[str, Any], own: Mapping[str, Any]
    ) -> Candidates:
        free, max_steps = _free_cells(), int(options.get("max_steps", 1000))

        def draw(rng: np.random.Generator) -> Description:
            cells = [list(free[i]) for i in rng.choice(len(free), size=len(DRAWN), replace=False)]
            fixed = {k: [list(c) for c in v] for k, v in FIXED.items()}
            return {"objects": {**fixed, "e": [cells[2]], "f": sorted(cells[:2]), "g": [cells[3]]}}

        def valid(description: Description) -> bool:
            context = task.context(description)
            steps = optimal_steps(context.params, context.machine)
            return steps is not None and steps <= max_steps

        return Candidates(draw, valid, count=None, what=f"placements on {len(free)} free cells")
