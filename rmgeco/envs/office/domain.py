"""Office's registration: its task and its two context spaces."""

from rmgeco.core.domain import Domain, TaskDefaults
from rmgeco.envs.office.spaces import TASKS_SPACE, OfficeObjectsSpace
from rmgeco.envs.office.task import office_task

DOMAIN = Domain(
    name="office",
    summary="the Office domain of the reward-machine literature: tasks t1-t4",
    tasks={"office": office_task},
    context_spaces={space.name: space for space in (TASKS_SPACE, OfficeObjectsSpace())},
    defaults={"office": TaskDefaults("tasks", ("1",))},
)
