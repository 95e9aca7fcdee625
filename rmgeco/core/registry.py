"""The one place where environments are registered: a domain per line of :data:`DOMAINS`.

The training loop, experiments and commands find tasks here by name, and a task's context
spaces by the space's name and the task (space names are the environment's own: Office and
Craft both have a ``tasks`` space), and never import an environment package themselves. Adding an environment is one package
that exposes a :class:`rmgeco.core.domain.Domain` and one line below
(``docs/new-environment.md``). Packages are imported on first use only.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Mapping
from typing import Any

from rmgeco.core.contexts import ContextSpace
from rmgeco.core.domain import Domain, TaskDefaults
from rmgeco.core.task import Resolution, Task

DOMAINS: dict[str, str] = {
    "taxi": "rmgeco.envs.taxi.domain",  # Multi-Taxi: gn, ap, pd, pdfc
    "office": "rmgeco.envs.office.domain",  # the Office domain of the RM literature
    "craft": "rmgeco.envs.craft.domain",  # the Craft world of the RM literature
    "water": "rmgeco.envs.water.domain",  # the Water world of the RM literature
}
"""Domain name -> the module whose ``DOMAIN`` it is."""
_REGISTERED: dict[str, Domain] = {}
"""Domains added at run time with :func:`register` (a user's own, outside this package)."""


@functools.cache
def _shipped() -> dict[str, Domain]:
    found = {name: importlib.import_module(module).DOMAIN for name, module in DOMAINS.items()}
    _check_unique(found)  # the shipped domains too, not only those registered later
    return found


def _check_unique(found: Mapping[str, Domain]) -> None:
    seen: dict[str, str] = {}
    for domain in found.values():
        for name in domain.tasks:
            if name in seen:
                raise ValueError(f"{name!r} is registered by both {seen[name]} and {domain.name}")
            seen[name] = domain.name


def domains() -> dict[str, Domain]:
    """Every domain: the shipped ones (imported on first use) and those registered."""
    return {**_shipped(), **_REGISTERED}


def register(domain: Domain) -> None:
    """Add a domain of your own for this process (``docs/new-environment.md``): its tasks and
        context spaces become usable by name, e.g. in a saved context set. Registering a domain
        of the same name again replaces it; a task name another domain has is refused (space names
    are per domain)."""
    if domain.name in _shipped():
        raise ValueError(f"environment {domain.name!r} is shipped; choose another name")
    _check_unique({**domains(), domain.name: domain})
    _REGISTERED[domain.name] = domain


def get_domain(name: str) -> Domain:
    """The domain called ``name``; ValueError naming the allowed ones otherwise."""
    found = domains()
    if name not in found:
        raise ValueError(f"unknown environment {name!r}; allowed: {', '.join(found)}")
    return found[name]


def task_names() -> list[str]:
    """Every registered task name, domain by domain."""
    return [name for domain in domains().values() for name in domain.tasks]


def domain_of(task: str) -> Domain:
    """The domain that registers the task ``task``."""
    for domain in domains().values():
        if task in domain.tasks:
            return domain
    raise ValueError(f"unknown task {task!r}; allowed: {', '.join(task_names())}")


def make_task(name: str, options: Mapping[str, Any], resolution: Resolution) -> Task:
    """The task ``name`` with its options at an RM resolution, checked against the
    protocol (``rmgeco.core.checks.check_task``)."""
    from rmgeco.core.checks import check_task

    task = domain_of(name).tasks[name](options, resolution)
    check_task(task)
    return task


def get_context_space(name: str, task: str) -> ContextSpace:
    """The context space called ``name`` of ``task``'s environment, which must draw
    ``task``'s contexts; ValueError naming the spaces that do otherwise."""
    space = domain_of(task).context_spaces.get(name)
    allowed = ", ".join(spaces_for(task)) or "none"
    if space is None:
        raise ValueError(f"unknown context space {name!r} for task {task!r}; allowed: "
                         f"{allowed}")  # fmt: skip
    if not space.supports(task):
        raise ValueError(f"context space {name!r} does not draw {task!r} contexts; spaces "
                         f"of {task!r}: {allowed}")  # fmt: skip
    return space


def task_defaults(task: str) -> TaskDefaults:
    """What the commands use for ``task`` when the user names nothing (its domain's
    :attr:`Domain.defaults`, else the domain's first space that draws it, resolution 1)."""
    domain = domain_of(task)
    if task in domain.defaults:
        return domain.defaults[task]
    for name, space in domain.context_spaces.items():
        if space.supports(task):
            return TaskDefaults(context_space=name)
    raise ValueError(f"task {task!r}: environment {domain.name!r} registers no context space "
                     "that draws it (docs/new-environment.md)")  # fmt: skip


def spaces_for(task: str) -> list[str]:
    """The context spaces of ``task``'s environment that draw ``task``'s contexts."""
    spaces = domain_of(task).context_spaces
    return [name for name, space in spaces.items() if space.supports(task)]


def listing() -> str:
    """The registered tasks and context spaces, one line each, for ``--help``."""
    lines = []
    for domain in domains().values():
        tasks = ", ".join(domain.tasks)
        spaces = ", ".join(domain.context_spaces)
        lines.append(f"{domain.name} ({domain.summary}): tasks {tasks}; context spaces {spaces}")
    return "Registered environments: " + " | ".join(lines) + "."
