"""The interfaces of rmgeco: what an environment, a task and a context set are.

Nothing here knows any particular environment; ``rmgeco.registry`` finds the packages that
implement them (Multi-Taxi, Office, or yours: see ``docs/new-environment.md``).
"""

from rmgeco.core.contexts import Context, ContextSet, ContextSpace, make_set
from rmgeco.core.domain import Domain
from rmgeco.core.environment import Environment, observation_spec
from rmgeco.core.task import ReturnBounds, Task, TaskFactory

__all__ = [
    "Context",
    "ContextSet",
    "ContextSpace",
    "Domain",
    "Environment",
    "ReturnBounds",
    "Task",
    "TaskFactory",
    "make_set",
    "observation_spec",
]
