"""Craft's tasks t1-t10 as one :class:`rmgeco.core.task.Task`: ``craft``.

The machines are the reward_machines-format files in ``machines/`` (read by `rmgeco.rm.io`
with ``overlap="first-match"``, as the reference reads them: an edge is beaten by the edges
before it out of its state, which matters only for labels of two letters, never seen in
Craft), over the whole Craft alphabet, with the fall-off rule explicit (`rmgeco.rm.falloff`):
a label no edge accepts would lead to a failure terminal with reward 0 (with one letter per
label every state is complete, so it is never reached). The task pays the RM's reward (1 on
the final edge), so an episode's return is 1 on success and 0 otherwise. Options: ``task``
(t1-t10, default t1), ``map`` (0-10, default 1) and ``max_steps`` (default 1000); a context's
description may set ``task`` and ``map``.

The exact optimum of a (map, task) is a breadth-first search over grid cells x machine
states (:func:`optimal_steps`): the fewest steps to the rewarding terminal.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import jax
import numpy as np

from rmgeco.core.context import Context
from rmgeco.core.task import Resolution, check_known
from rmgeco.envs.craft.env import DEFAULT_MAX_STEPS, Craft, craft_params
from rmgeco.envs.craft.grid import MAPS, NO_OBJECT, PROPOSITIONS, load_map
from rmgeco.envs.craft.state import CraftParams
from rmgeco.envs.machine_paid import MachinePaidTask, fewest_steps, shipped_machine
from rmgeco.envs.step_limit import check_max_steps
from rmgeco.rm.machine import RewardMachine

TASKS = tuple(f"t{i}" for i in range(1, 11))
"""t1 plank, t2 stick, t3 cloth, t4 rope, t5 bridge, t6 bed, t7 axe, t8 shears, t9 gold,
t10 gem (the machine files say which letters, in which order)."""
OPTIONS = frozenset({"task", "map", "max_steps"})
DESCRIPTION_KEYS = frozenset({"task", "map"})


def task_machine(name: str) -> RewardMachine:
    """The machine of task ``name`` (t1-t10): the shipped file, the Craft alphabet, and the
    explicit failure terminal."""
    return shipped_machine(
        "rmgeco.envs.craft", name, TASKS, "Craft task", PROPOSITIONS, overlap="first-match"
    )


def optimal_steps(params: CraftParams, machine: RewardMachine) -> int | None:
    """The fewest steps from the start to a rewarding terminal of ``machine`` (breadth-first
    search over cells x RM states), or None if no such path exists."""
    next_cell, objects = np.asarray(params.next_cell), np.asarray(params.object_grid)

    def moves(cell: tuple[int, int]) -> list[tuple[int, int]]:
        return [(int(row), int(col)) for row, col in next_cell[cell]]  # the env's own moves

    def label(cell: tuple[int, int]) -> frozenset[str]:
        index = int(objects[cell])
        return frozenset() if index == NO_OBJECT else frozenset({PROPOSITIONS[index]})

    start = tuple(int(v) for v in np.asarray(params.start))
    return fewest_steps(start, moves, label, machine)


def _map_number(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value not in MAPS:
        raise ValueError(f"map: {value!r}; allowed: {MAPS[0]}-{MAPS[-1]} (the shipped maps)")
    return value


@dataclass(frozen=True, eq=False)
class CraftTask(MachinePaidTask):
    """Craft with one of its tasks (t1-t10) on one of its maps per context; see the module
    docstring."""

    options: Mapping[str, Any]
    name: str = "craft"
    env: Craft = field(default_factory=Craft)
    propositions: tuple[str, ...] = PROPOSITIONS
    reward_source: Literal["env", "rm"] = "rm"

    def __post_init__(self) -> None:
        check_known("craft", self.options, OPTIONS)
        # Name a bad option here, not at the first context.
        task_machine(self.options.get("task", "t1"))
        _map_number(self.options.get("map", 1))
        check_max_steps(self.options.get("max_steps", DEFAULT_MAX_STEPS))

    def labels(self, state: Any, params: CraftParams) -> jax.Array:
        """bool[8]: the letter of the agent's cell."""
        return self.env.labels(state, params)

    def context(self, description: Mapping[str, Any]) -> Context:
        """A context from its description: ``task`` and/or ``map`` over the options."""
        check_known("craft context", description, DESCRIPTION_KEYS, "key(s)")
        merged = {**self.options, **description}
        world = load_map(_map_number(merged.get("map", 1)))
        params = craft_params(world, merged.get("max_steps", DEFAULT_MAX_STEPS))
        return Context(params, task_machine(merged.get("task", "t1")), dict(description))

    def solve(self, params: CraftParams, machine: RewardMachine) -> int | None:
        """The fewest steps to the rewarding terminal (:func:`optimal_steps`)."""
        return optimal_steps(params, machine)


def craft_task(options: Mapping[str, Any], resolution: Resolution) -> CraftTask:
    """The :class:`rmgeco.core.task.TaskFactory` of ``craft``: one RM resolution only (1)."""
    if resolution != 1:
        raise ValueError(f"resolution: {resolution!r}; allowed: 1 (craft's machines have one "
                         "resolution)")  # fmt: skip
    return CraftTask(dict(options))
