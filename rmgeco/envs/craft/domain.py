"""Craft's registration: its task and its two context spaces."""

from rmgeco.core.domain import Domain, TaskDefaults
from rmgeco.envs.craft.spaces import MAPS_SPACE, TASKS_SPACE
from rmgeco.envs.craft.task import craft_task

DOMAIN = Domain(
    name="craft",
    summary="the Craft world of the reward-machine literature: tasks t1-t10 on 11 maps",
    tasks={"craft": craft_task},
    context_spaces={space.name: space for space in (TASKS_SPACE, MAPS_SPACE)},
    defaults={"craft": TaskDefaults("tasks", ("1",))},
)
