"""The interfaces of rmgeco: what an environment, a task and a context set are.

Nothing here knows any particular environment; ``rmgeco.core.registry`` finds the packages that
implement them (Multi-Taxi, Office, or yours: see ``docs/new-environment.md``).
"""

from rmgeco.core.context import Context
from rmgeco.core.context_sets import context_set_from_json, load_context_set, make_set
from rmgeco.core.contexts import ContextSet, ContextSpace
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
    "context_set_from_json",
    "load_context_set",
    "make_set",
    "observation_spec",
]
