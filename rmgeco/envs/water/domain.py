"""Water's registration: its task and its two context spaces."""

from rmgeco.core.domain import Domain, TaskDefaults
from rmgeco.envs.water.spaces import MAPS_SPACE, TASKS_SPACE
from rmgeco.envs.water.task import water_task

DOMAIN = Domain(
    name="water",
    summary="the Water world of the reward-machine literature: tasks t1-t10 from 11 start states",
    tasks={"water": water_task},
    context_spaces={space.name: space for space in (TASKS_SPACE, MAPS_SPACE)},
    defaults={"water": TaskDefaults("tasks", ("1",))},
)
