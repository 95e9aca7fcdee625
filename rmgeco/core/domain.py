"""A domain: one environment package's registered tasks and context spaces.

Every environment package exposes one :class:`Domain` (``rmgeco.envs.taxi.domain.DOMAIN`` for
Multi-Taxi, ``rmgeco.envs.office.domain.DOMAIN`` for Office); ``rmgeco.core.registry`` lists
them, one line each.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from rmgeco.core.contexts import ContextSpace
from rmgeco.core.task import TaskFactory


@dataclass(frozen=True)
class TaskDefaults:
    """What the commands use for a task when the user names none (``--context-space``,
    ``--resolution``, a study's ``--resolutions``)."""

    context_space: str
    """The context space drawn from by default."""
    resolutions: tuple[str, ...] = ("1",)
    """The RM resolutions a study compares, coarse to fine, as the command line spells them;
    the last (the finest) is a single run's default."""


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
    """Context space names (this domain's own: another may use the same) -> spaces."""
    defaults: Mapping[str, TaskDefaults] = field(default_factory=dict)
    """Per task, what the commands use when the user names nothing; a task left out gets the
    first of this domain's spaces that draws it and resolution ``1``."""
