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

from rmgeco.envs.craft.grid import MAPS
from rmgeco.envs.craft.task import TASKS, craft_task
from rmgeco.envs.drawn_space import MapChoiceSpace, TaskChoiceSpace

TASKS_SPACE = TaskChoiceSpace(
    name="tasks", summary="Craft: which of t1-t10 the agent must do; the map is fixed",
    setting="craft", factory=craft_task, tasks=TASKS, world="Craft",
)  # fmt: skip
MAPS_SPACE = MapChoiceSpace(
    name="maps", summary="Craft: which of the 11 published maps; one task", setting="craft",
    factory=craft_task, maps=MAPS, default_task="t10", world="Craft",
)  # fmt: skip
