"""The task interface: what the agent is asked to do in an environment, as reward machines.

A :class:`Task` is one environment with a fixed static config and a fixed RM resolution
(e.g. Multi-Taxi Grid Navigation on the 4x4 map with 1x1 sectors, or Office). It names the
propositions its reward machines read, labels env states with them (in JAX), builds each
context (params + reward machine) from a JSON-able description, and says when an episode
succeeded. A :class:`TaskFactory` makes a Task from its registered name's options and a
resolution; ``rmgeco.core.registry`` holds the factories.

Contexts of one set share the Task, so they share the env's static config and the
propositions; the reward machines of a set may differ (Office's ``tasks`` space gives each
context another machine on the same map).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol, runtime_checkable

import jax

from rmgeco.core.context import Context
from rmgeco.core.environment import Environment

RewardSource = Literal["env", "rm"]
"""Which reward a task pays: the environment's own, or its reward machine's (unshaped)."""
Resolution = int | str | None
"""An RM resolution: a sector side in cells, or None (or "whole") for one sector
(Multi-Taxi); tasks with a single resolution accept 1 only."""


@dataclass(frozen=True)
class ReturnBounds:
    """The worst and the optimal return of a context: scores are normalised between them."""

    worst: float
    """The return of an episode that earns nothing until the step limit."""
    optimal: float
    """The exact optimal return (mean over start states where the start is random)."""


@runtime_checkable
class Task(Protocol):
    """An environment, propositions, labels, contexts and a success signal."""

    @property
    def name(self) -> str:
        """The registered name (a context set's ``setting``)."""
        ...

    @property
    def env(self) -> Environment:
        """The environment every context runs in (static config)."""
        ...

    @property
    def propositions(self) -> tuple[str, ...]:
        """The propositions, in the order of ``labels``' vector; every machine's alphabet."""
        ...

    @property
    def reward_source(self) -> RewardSource:
        """``"env"``: the env's reward is the task's; ``"rm"``: the RM's reward is (Office)."""
        ...

    def labels(self, state: Any, params: Any) -> jax.Array:
        """``bool[P]``: which propositions hold in an env state; jittable and vmappable."""
        ...

    def context(self, description: Mapping[str, Any]) -> Context:
        """One context (params and reward machine) from its JSON-able description."""
        ...

    def success(
        self, info: dict[str, jax.Array], rm_reward: jax.Array, rm_done: jax.Array
    ) -> jax.Array:
        """bool: whether this step met the task's objective (jittable)."""
        ...

    def return_bounds(self, context: Context) -> ReturnBounds | None:
        """The context's worst and exact optimal return; None if the task has no solver."""
        ...


TaskFactory = Callable[[Mapping[str, Any], Resolution], Task]
"""``factory(options, resolution) -> Task``: ``options`` are the registered task's own (e.g.
Multi-Taxi's env options), validated by the factory."""


def check_known(
    what: str, given: Iterable[str], allowed: Collection[str], kind: str = "option(s)",
    allowed_text: str | None = None,
) -> None:  # fmt: skip
    """ValueError unless every key of ``given`` is in ``allowed``: "``what``: unknown ``kind``
    'a', 'b'; allowed: ..." (the sorted ``allowed``, or ``allowed_text``), as a task says of
    its options (``kind`` "option(s)") and of a context's description ("key(s)")."""
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        named = allowed_text if allowed_text is not None else ", ".join(sorted(allowed))
        raise ValueError(f"{what}: unknown {kind} {', '.join(map(repr, unknown))}; "
                         f"allowed: {named}")  # fmt: skip


def parse_resolution(text: str) -> Resolution:
    """An RM resolution from the command line: 'whole' (or 'none') -> None, else a positive
    number of cells (a sector's side)."""
    if text.lower() in {"whole", "none"}:
        return None
    if not text.isdigit() or int(text) < 1:
        raise ValueError(f"resolution {text!r}; give a positive number or 'whole'")
    return int(text)


def parse_task_options(items: Sequence[str]) -> dict[str, Any]:
    """``--task-option`` values as keywords: each ``KEY=VALUE`` (VALUE read as JSON when it
    parses, else kept as text) or one JSON object; the task and its space check them."""
    options: dict[str, Any] = {}
    for item in items:
        text = item.strip()
        if text.startswith("{"):
            try:
                given = json.loads(text)
            except json.JSONDecodeError as error:
                raise ValueError(f"--task-option {item!r}: not a JSON object ({error})") from None
            options.update(given)
            continue
        key, sep, value = text.partition("=")
        if not sep or not key.strip().isidentifier():
            raise ValueError(f"--task-option {item!r}: give KEY=VALUE (e.g. max_steps=500) "
                             "or a JSON object")  # fmt: skip
        try:
            options[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            options[key.strip()] = value
    return options
