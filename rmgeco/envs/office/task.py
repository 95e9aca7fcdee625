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

import functools
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Literal

import jax
import numpy as np

from rmgeco.core.context import Context
from rmgeco.core.task import Resolution, ReturnBounds
from rmgeco.envs.office.env import (
    NO_OBJECT,
    Office,
    OfficeParams,
    check_max_steps,
    object_grid,
    office_params,
)
from rmgeco.envs.office.grid import NEXT_CELL, PROPOSITIONS, START
from rmgeco.rm.falloff import with_failure_terminal
from rmgeco.rm.io import read_text
from rmgeco.rm.machine import RewardMachine

TASKS = ("t1", "t2", "t3", "t4")
"""t1 coffee to the office, t2 mail to the office, t3 both (either order), t4 patrol a-d."""
OPTIONS = frozenset({"task", "max_steps", "objects"})
DESCRIPTION_KEYS = frozenset({"task", "objects"})


def task_machine(name: str) -> RewardMachine:
    """The machine of task ``name`` (t1-t4): the shipped file, the Office alphabet, and the
    explicit failure terminal."""
    if not isinstance(name, str) or name not in TASKS:  # checked before the (hashing) cache
        raise ValueError(f"unknown Office task {name!r}; allowed: {', '.join(TASKS)}")
    return _task_machine(name)


@functools.cache
def _task_machine(name: str) -> RewardMachine:
    path = resources.files("rmgeco.envs.office") / "machines" / f"{name}.txt"
    machine = read_text(path.read_text(encoding="utf-8"), source=f"{name}.txt")
    edges = [(e.source, e.target, e.formula, e.reward) for e in machine.edges]
    # The file mentions only the letters it needs; every Office machine reads all eight.
    widened = RewardMachine.build(edges, machine.initial, machine.terminals, PROPOSITIONS,
                                  machine.num_states)  # fmt: skip
    return with_failure_terminal(widened)


def _label(grid: np.ndarray, cell: tuple[int, int]) -> frozenset[str]:
    index = int(grid[cell])
    return frozenset() if index == NO_OBJECT else frozenset({PROPOSITIONS[index]})


def optimal_steps(params: OfficeParams, machine: RewardMachine) -> int | None:
    """The fewest steps from the start to a rewarding terminal of ``machine`` (breadth-first
    search over cells x RM states), or None if no such path exists."""
    grid = np.asarray(params.object_grid)
    start = (START, machine.start_state(_label(grid, START)))
    seen, frontier = {start}, deque([(start, 0)])
    while frontier:
        ((x, y), u), depth = frontier.popleft()
        for action in range(NEXT_CELL.shape[2]):
            cell = (int(NEXT_CELL[x, y, action, 0]), int(NEXT_CELL[x, y, action, 1]))
            v, reward = machine.step(u, _label(grid, cell))
            if machine.is_terminal(v):
                if reward > 0:
                    return depth + 1
                continue  # the failure terminal (or an unrewarded end): a dead end
            if (cell, v) not in seen:
                seen.add((cell, v))
                frontier.append(((cell, v), depth + 1))
    return None


@dataclass(frozen=True, eq=False)
class OfficeTask:
    """Office with one of its tasks (t1-t4) per context; see the module docstring."""

    options: Mapping[str, Any]
    name: str = "office"
    env: Office = field(default_factory=Office)
    propositions: tuple[str, ...] = PROPOSITIONS
    reward_source: Literal["env", "rm"] = "rm"

    def __post_init__(self) -> None:
        unknown = sorted(set(self.options) - OPTIONS)
        if unknown:
            raise ValueError(f"office: unknown option(s) {', '.join(map(repr, unknown))}; "
                             f"allowed: {', '.join(sorted(OPTIONS))}")  # fmt: skip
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
        unknown = sorted(set(description) - DESCRIPTION_KEYS)
        if unknown:
            raise ValueError(f"office context: unknown key(s) {', '.join(map(repr, unknown))}; "
                             f"allowed: {', '.join(sorted(DESCRIPTION_KEYS))}")  # fmt: skip
        merged = {**self.options, **description}
        params = office_params(merged.get("objects"), merged.get("max_steps", 1000))
        return Context(params, task_machine(merged.get("task", "t1")), dict(description))

    def success(
        self, info: dict[str, jax.Array], rm_reward: jax.Array, rm_done: jax.Array
    ) -> jax.Array:
        """The machine reached a terminal on a rewarding edge (not the failure terminal)."""
        del info
        return rm_done & (rm_reward > 0)

    def optimal_steps(self, context: Context) -> int | None:
        """The fewest steps to the rewarding terminal (None: unreachable); learning studies
        score the reward per step by it."""
        return optimal_steps(context.params, context.machine)

    def return_bounds(self, context: Context) -> ReturnBounds:
        """Worst 0 (never rewarded); optimal 1 when the task can be done within the step
        limit (the optimal policy's undiscounted return), else 0."""
        steps = optimal_steps(context.params, context.machine)
        limit = int(np.asarray(context.params.max_steps))
        return ReturnBounds(worst=0.0, optimal=float(steps is not None and steps <= limit))

    def describe_optimum(self, context: Context) -> str:
        """The optimal steps of the context's task (``rmgeco rm show``)."""
        steps = optimal_steps(context.params, context.machine)
        task = context.description.get("task", self.options.get("task", "t1"))
        if steps is None:
            return f"{task}: no path reaches the rewarding terminal"
        return (
            f"{task}: optimal {steps} steps (return 1, discounted at 0.9: {0.9 ** (steps - 1):.4f})"
        )


def office_task(options: Mapping[str, Any], resolution: Resolution) -> OfficeTask:
    """The :class:`rmgeco.core.task.TaskFactory` of ``office``: one RM resolution only (1)."""
    if resolution != 1:
        raise ValueError(f"resolution: {resolution!r}; allowed: 1 (office's machines have one "
                         "resolution)")  # fmt: skip
    return OfficeTask(dict(options))
