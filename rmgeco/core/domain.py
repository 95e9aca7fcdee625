"""A domain: one environment package's registered tasks and context spaces.

Every environment package exposes one :class:`Domain` (``rmgeco.tasks.domain.DOMAIN`` for
Multi-Taxi, ``rmgeco.envs.office.domain.DOMAIN`` for Office); ``rmgeco.registry`` lists
them, one line each.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from rmgeco.core.contexts import ContextSpace
from rmgeco.core.task import TaskFactory


@dataclass(frozen=True)
class Domain:
    """An environment's tasks (by registered name) and context spaces (by name)."""

    name: str
    """Short name, as ``--env`` takes it (``taxi``, ``office``)."""
    summary: str
    """One line for listings."""
    tasks: Mapping[str, TaskFactory]
    """Registered task names (unique over all domains) -> factories."""
    context_spaces: Mapping[str, ContextSpace]
    """Context space names (unique over all domains) -> spaces."""
