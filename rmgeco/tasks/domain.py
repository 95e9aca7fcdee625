"""Multi-Taxi's registration: its four settings as tasks and its three context spaces."""

from rmgeco.core.domain import Domain
from rmgeco.tasks.contexts import CONTEXT_SPACES
from rmgeco.tasks.settings import SETTINGS
from rmgeco.tasks.task import taxi_task

DOMAIN = Domain(
    name="taxi",
    summary="Multi-Taxi (the paper's grid world): gn, ap, pd, pdfc",
    tasks={name: taxi_task(name) for name in SETTINGS},
    context_spaces=CONTEXT_SPACES,
)
