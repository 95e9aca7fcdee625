"""Water's tasks t1-t10 as one :class:`rmgeco.core.task.Task`: ``water``.

The machines are the reference's reward_machines-format files in ``machines/`` (read by
`rmgeco.rm.io` with ``overlap="first-match"``, as the reference reads them; no state of them
has two edges that accept one label), over the six colours, with the fall-off rule explicit
(`rmgeco.rm.falloff`): a label no edge accepts leads to a failure terminal with reward 0. t1-t8
accept every label in every state, so only t9 and t10 fall off: there, touching a wrong ball
(or the right one together with another) fails. The reference merges that failure with its
goal terminal and pays 1 for a wrong ball touched from the last state; ``docs/water.md`` says
what that changes. The task pays the RM's reward (1 on the final edge), so an episode's
return is 1 on success and 0 otherwise. Options: ``task`` (t1-t10, default t1), ``map`` (the
start state, 0-10, default 1) and ``max_steps`` (default 600); a context's description may
set ``task`` and ``map``.

The world is continuous, so no search gives an exact optimum: ``return_bounds`` is None (the
published protocol normalises by the best episode of any run instead).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import jax

from rmgeco.core.context import Context
from rmgeco.core.task import Resolution, ReturnBounds, check_known
from rmgeco.envs.machine_paid import MachinePaid, shipped_machine
from rmgeco.envs.step_limit import check_max_steps
from rmgeco.envs.water.env import DEFAULT_MAX_STEPS, Water, water_params
from rmgeco.envs.water.state import WaterParams
from rmgeco.envs.water.world import PROPOSITIONS, WORLDS
from rmgeco.rm.machine import RewardMachine

TASKS = tuple(f"t{i}" for i in range(1, 11))
"""t1-t3 two colours in order; t4-t6 two such pairs interleaved; t7 three pairs; t8 two
triples; t9 and t10 a strict triple (t10 the published single task)."""
OPTIONS = frozenset({"task", "map", "max_steps"})
DESCRIPTION_KEYS = frozenset({"task", "map"})


def task_machine(name: str) -> RewardMachine:
    """The machine of task ``name`` (t1-t10): the shipped file, the six colours, and the
    explicit failure terminal."""
    return shipped_machine(
        "rmgeco.envs.water", name, TASKS, "Water task", PROPOSITIONS, overlap="first-match"
    )


def map_number(value: object) -> int:
    """``value`` if it names a shipped start state (0-10), else ValueError."""
    if isinstance(value, bool) or not isinstance(value, int) or value not in WORLDS:
        raise ValueError(f"map: {value!r}; allowed: {WORLDS[0]}-{WORLDS[-1]} (the shipped "
                         "start states)")  # fmt: skip
    return value


@dataclass(frozen=True, eq=False)
class WaterTask(MachinePaid):
    """Water with one of its tasks (t1-t10) from one of its start states per context; see
    the module docstring."""

    options: Mapping[str, Any]
    name: str = "water"
    env: Water = field(default_factory=Water)
    propositions: tuple[str, ...] = PROPOSITIONS
    reward_source: Literal["env", "rm"] = "rm"

    def __post_init__(self) -> None:
        check_known("water", self.options, OPTIONS)
        # Name a bad option here, not at the first context.
        task_machine(self.options.get("task", "t1"))
        map_number(self.options.get("map", 1))
        check_max_steps(self.options.get("max_steps", DEFAULT_MAX_STEPS))

    def labels(self, state: Any, params: WaterParams) -> jax.Array:
        """bool[6]: the colours of the balls that began to touch the agent."""
        return self.env.labels(state, params)

    def context(self, description: Mapping[str, Any]) -> Context:
        """A context from its description: ``task`` and/or ``map`` over the options."""
        check_known("water context", description, DESCRIPTION_KEYS, "key(s)")
        merged = {**self.options, **description}
        params = water_params(map_number(merged.get("map", 1)),
                              merged.get("max_steps", DEFAULT_MAX_STEPS))  # fmt: skip
        return Context(params, task_machine(merged.get("task", "t1")), dict(description))

    def return_bounds(self, context: Context) -> ReturnBounds | None:
        """None: a continuous world has no exact optimum here (see the module docstring)."""
        del context
        return None

    def describe_optimum(self, context: Context) -> str:
        """What ``rmgeco rm show`` says of the optimum: that there is none to search."""
        task = context.description.get("task", self.options.get("task", "t1"))
        return (f"{task}: no exact optimum (a continuous world; the published protocol "
                "normalises by the best episode of any run)")  # fmt: skip


def water_task(options: Mapping[str, Any], resolution: Resolution) -> WaterTask:
    """The :class:`rmgeco.core.task.TaskFactory` of ``water``: one RM resolution only (1)."""
    if resolution != 1:
        raise ValueError(f"resolution: {resolution!r}; allowed: 1 (water's machines have one "
                         "resolution)")  # fmt: skip
    return WaterTask(dict(options))
