"""Multi-Taxi's registration: its four settings as tasks and its three context spaces."""

from rmgeco.core.domain import Domain, TaskDefaults
from rmgeco.envs.taxi.settings import SETTINGS
from rmgeco.envs.taxi.spaces import CONTEXT_SPACES
from rmgeco.envs.taxi.task import taxi_task

DOMAIN = Domain(
    name="taxi",
    summary="Multi-Taxi (the paper's grid world): gn, ap, pd, pdfc",
    tasks={name: taxi_task(name) for name in SETTINGS},
    context_spaces=CONTEXT_SPACES,
    # the paper's panels: the whole map as one sector, 2x2 and 1x1 sectors (3 / 6 / 18 states
    # for Grid Navigation on the 4x4 map)
    defaults={name: TaskDefaults("obstacles", ("whole", "2", "1")) for name in SETTINGS},
)
