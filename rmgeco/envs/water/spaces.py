"""Water's context spaces: which task from a start state (``tasks``), or which start state for
a task (``maps``).

- ``tasks``: a context is one of t1-t10 from the start state of option ``map`` (default 1);
  the observation does not say which task is on, only the RM does. The space's own option
  ``tasks`` (a list of task names, default all ten) limits what is drawn: the published
  water-single protocol is ``tasks=["t10"]`` with one context per map.
- ``maps``: one task (option ``task``, default t10, the published single task) from one of
  the 11 published start states (0-10) per context.

Both take Water's task options (``max_steps``, and ``task`` or ``map``, whichever is not
drawn) and ``max_draws``. Draws are reproducible from the seed; targets are drawn first.
"""

from __future__ import annotations

from rmgeco.envs.drawn_space import MapChoiceSpace, TaskChoiceSpace
from rmgeco.envs.water.task import TASKS, water_task
from rmgeco.envs.water.world import WORLDS

TASKS_SPACE = TaskChoiceSpace(
    name="tasks", summary="Water: which of t1-t10 the agent must do; the start state is fixed",
    setting="water", factory=water_task, tasks=TASKS, world="Water",
)  # fmt: skip
MAPS_SPACE = MapChoiceSpace(
    name="maps", summary="Water: which of the 11 published start states; one task",
    setting="water", factory=water_task, maps=WORLDS, default_task="t10", world="Water",
)  # fmt: skip
