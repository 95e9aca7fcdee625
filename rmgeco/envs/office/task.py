"""Office's tasks t1-t4 as one :class:`rmgeco.core.task.Task`: ``office``.

The machines are the reward_machines-format files in ``machines/`` (read by
`rmgeco.rm.io`), over the whole Office alphabet, with the fall-off rule explicit: a label no
edge accepts (a plant) leads to a distinct failure terminal with reward 0
(`rmgeco.rm.falloff`). The task pays the RM's reward (1 on the final edge), so an episode's
return is 1 on success and 0 otherwise. Options: ``task`` (t1-t4, default t1), ``max_steps``
(default 1000) and ``objects`` (letter -> cells, default the published map); a context's
description may set ``task`` and ``objects`` (the context spaces in `spaces`).

The exact optimum of a (context, task) is a breadth-first search over the product of grid
cells and RM states (:func:`optimal_steps`): the fewest steps to the rewarding terminal,
never through the failure terminal.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import jax
import numpy as np

from rmgeco.core.context import Context
from rmgeco.core.task import Resolution, check_known
from rmgeco.envs.machine_paid import MachinePaidTask, fewest_steps, shipped_machine
from rmgeco.envs.office.env import (
    NO_OBJECT,
    Office,
    OfficeParams,
    object_grid,
    office_params,
)
from rmgeco.envs.office.grid import NEXT_CELL, PROPOSITIONS, START
from rmgeco.envs.step_limit import check_max_steps
from rmgeco.rm.machine import RewardMachine

TASKS = ("t1", "t2", "t3", "t4")
"""t1 coffee to the office, t2 mail to the office, t3 both (either order), t4 patrol a-d."""
OPTIONS = frozenset({"task", "max_steps", "objects"})
DESCRIPTION_KEYS = frozenset({"task", "objects"})


def task_machine(name: str) -> RewardMachine:
    """The machine of task ``name`` (t1-t4): the shipped file, the Office alphabet, and the
    explicit failure terminal."""
    return shipped_machine("rmgeco.envs.office", name, TASKS, "Office task", PROPOSITIONS)


def optimal_steps(params: OfficeParams, machine: RewardMachine) -> int | None:
    """The fewest steps from the start to a rewarding terminal of ``machine`` (breadth-first
    search over cells x RM states), or None if no such path exists."""
    grid = np.asarray(params.object_grid)

    def moves(cell: tuple[int, int]) -> list[tuple[int, int]]:
        x, y = cell
        return [(int(NEXT_CELL[x, y, a, 0]), int(NEXT_CELL[x, y, a, 1]))
                for a in range(NEXT_CELL.shape[2])]  # fmt: skip

    def label(cell: tuple[int, int]) -> frozenset[str]:
        index = int(grid[cell])
        return frozenset() if index == NO_OBJECT else frozenset({PROPOSITIONS[index]})

    return fewest_steps(START, moves, label, machine)


@dataclass(frozen=True, eq=False)
class OfficeTask(MachinePaidTask):
    """Office with one of its tasks (t1-t4) per context; see the module docstring."""

    options: Mapping[str, Any]
    name: str = "office"
    env: Office = field(default_factory=Office)
    propositions: tuple[str, ...] = PROPOSITIONS
    reward_source: Literal["env", "rm"] = "rm"

    def __post_init__(self) -> None:
        check_known("office", self.options, OPTIONS)
        # Name a bad option here, not at the first context.
        task_machine(self.options.get("task", "t1"))
        check_max_steps(self.options.get("max_steps", 1000))
        if self.options.get("objects") is not None:
            object_grid(self.options["objects"])

    def labels(self, state: Any, params: OfficeParams) -> jax.Array:
        """bool[8]: the letter of the object on the agent's cell."""
        return self.env.labels(state, params)

    def context(self, description: Mapping[str, Any]) -> Context:
        """A context from its description: ``task`` and/or ``objects`` over the options."""
        check_known("office context", description, DESCRIPTION_KEYS, "key(s)")
        merged = {**self.options, **description}
        params = office_params(merged.get("objects"), merged.get("max_steps", 1000))
        return Context(params, task_machine(merged.get("task", "t1")), dict(description))

    def solve(self, params: OfficeParams, machine: RewardMachine) -> int | None:
        """The fewest steps to the rewarding terminal (:func:`optimal_steps`)."""
        return optimal_steps(params, machine)


def office_task(options: Mapping[str, Any], resolution: Resolution) -> OfficeTask:
    """The :class:`rmgeco.core.task.TaskFactory` of ``office``: one RM resolution only (1)."""
    if resolution != 1:
        raise ValueError(f"resolution: {resolution!r}; allowed: 1 (office's machines have one "
                         "resolution)")  # fmt: skip
    return OfficeTask(dict(options))
