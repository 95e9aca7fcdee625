"""What the worlds of the reward-machine literature (Office, Craft, Water) share: tasks that the
machine pays (1 on its final edge, 0 elsewhere) and machines shipped as reward_machines-format
files; for the grid worlds (Office, Craft), the exact optimum of a context by breadth-first
search over cells x machine states.
"""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Callable, Hashable, Iterable, Sequence
from importlib import resources
from typing import Any

import jax
import numpy as np

from rmgeco.core.context import Context
from rmgeco.core.task import ReturnBounds
from rmgeco.rm.falloff import with_failure_terminal
from rmgeco.rm.io import read_text
from rmgeco.rm.machine import RewardMachine


def shipped_machine(
    package: str, name: str, tasks: Sequence[str], what: str, propositions: Sequence[str],
    overlap: str = "strict",
) -> RewardMachine:  # fmt: skip
    """Task ``name``'s machine: ``machines/{name}.txt`` of ``package``, read over the whole
    alphabet ``propositions`` (a file mentions only the letters it needs), with the fall-off
    rule explicit: a label no edge accepts leads to a distinct failure terminal with reward 0
    (`rmgeco.rm.falloff`). A ValueError names ``what`` (e.g. "Office task") and ``tasks``
    unless ``name`` is one of them. Read once per process."""
    if not isinstance(name, str) or name not in tasks:  # checked before the (hashing) cache
        raise ValueError(f"unknown {what} {name!r}; allowed: {', '.join(tasks)}")
    return _read_machine(package, name, tuple(propositions), overlap)


@functools.cache
def _read_machine(
    package: str, name: str, propositions: tuple[str, ...], overlap: str
) -> RewardMachine:
    path = resources.files(package) / "machines" / f"{name}.txt"
    machine = read_text(path.read_text(encoding="utf-8"), source=f"{name}.txt", overlap=overlap)
    edges = [(e.source, e.target, e.formula, e.reward) for e in machine.edges]
    widened = RewardMachine.build(edges, machine.initial, machine.terminals, propositions,
                                  machine.num_states)  # fmt: skip
    return with_failure_terminal(widened)


def fewest_steps(
    start: Hashable,
    moves: Callable[[Any], Iterable[Hashable]],
    label: Callable[[Any], frozenset[str]],
    machine: RewardMachine,
) -> int | None:
    """The fewest steps from cell ``start`` to a rewarding terminal of ``machine``
    (breadth-first search over cells x machine states; ``moves(cell)``: the cell each action
    leads to, ``label(cell)``: its true propositions), or None if no path reaches one."""
    first = (start, machine.start_state(label(start)))
    seen, frontier = {first}, deque([(first, 0)])
    while frontier:
        (cell, u), depth = frontier.popleft()
        for after in moves(cell):
            v, reward = machine.step(u, label(after))
            if machine.is_terminal(v):
                if reward > 0:
                    return depth + 1
                continue  # the failure terminal (or an unrewarded end): a dead end
            if (after, v) not in seen:
                seen.add((after, v))
                frontier.append(((after, v), depth + 1))
    return None


class MachinePaid:
    """The success signal of a task the machine pays (``reward_source`` "rm")."""

    def success(
        self, info: dict[str, jax.Array], rm_reward: jax.Array, rm_done: jax.Array
    ) -> jax.Array:
        """The machine reached a terminal on a rewarding edge (not the failure terminal)."""
        del info
        return rm_done & (rm_reward > 0)


class MachinePaidTask(MachinePaid):
    """The methods of a task the machine pays and a search solves exactly, for a task class
    that gives ``solve(params, machine)`` (the fewest steps, or None) and ``options`` (its
    ``task`` option names the default task, ``t1``)."""

    options: Any

    def solve(self, params: Any, machine: RewardMachine) -> int | None:
        """The fewest steps to the rewarding terminal in the context ``params``."""
        raise NotImplementedError

    def optimal_steps(self, context: Context) -> int | None:
        """The fewest steps to the rewarding terminal (None: unreachable); learning studies
        score the reward per step by it."""
        return self.solve(context.params, context.machine)

    def return_bounds(self, context: Context) -> ReturnBounds:
        """Worst 0 (never rewarded); optimal 1 when the task can be done within the step
        limit (the optimal policy's undiscounted return), else 0."""
        steps = self.optimal_steps(context)
        limit = int(np.asarray(context.params.max_steps))
        return ReturnBounds(worst=0.0, optimal=float(steps is not None and steps <= limit))

    def describe_optimum(self, context: Context) -> str:
        """The optimal steps of the context's task (``rmgeco rm show``)."""
        steps = self.optimal_steps(context)
        task = context.description.get("task", self.options.get("task", "t1"))
        if steps is None:
            return f"{task}: no path reaches the rewarding terminal"
        return (
            f"{task}: optimal {steps} steps (return 1, discounted at 0.9: {0.9 ** (steps - 1):.4f})"
        )
