"""``rmgeco rm show``: print a task's reward machine (states, edges, formulas, rewards and
shaped rewards) for one context, and write its picture."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rmgeco.core.contexts import Context
from rmgeco.core.task import Task, parse_resolution
from rmgeco.registry import get_context_space, get_domain, make_task
from rmgeco.rm.draw import draw
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials, shaped_edges


@dataclass(frozen=True)
class RMShowConfig:
    """Which reward machine to show."""

    env: str = "taxi"
    """Environment: taxi (Multi-Taxi) or office."""
    setting: str | None = None
    """Task: gn, ap, pd, pdfc (Multi-Taxi) or office; default: the environment's first."""
    task: str | None = None
    """Office: which of its tasks, t1-t4 (default t1)."""
    map: str | None = None
    """Multi-Taxi: built-in map name (default: the setting's map)."""
    sector_size: str = "1"
    """Sector side in cells, or 'whole' for the whole map as one sector (Multi-Taxi)."""
    context_space: str | None = None
    """Draw the context from this space (obstacles, fixed-entities, changing-entities,
    tasks, objects); without one the task's own options are used."""
    seed: int = 0
    """Seed of the context draw."""
    index: int = 0
    """Which source context of the draw to show."""
    gamma: float = 0.9
    """Discount of the shaping potentials."""
    out: Path | None = None
    """Write the picture here (.png, .pdf or .svg)."""


def _options(config: RMShowConfig) -> dict[str, Any]:
    options: dict[str, Any] = {}
    if config.map is not None:
        options["domain_map"] = config.map
    if config.task is not None:
        options["task"] = config.task
    return options


def task_and_context(config: RMShowConfig) -> tuple[Task, Context]:
    """The task and the chosen context."""
    domain = get_domain(config.env)
    setting = config.setting or next(iter(domain.tasks))
    if setting not in domain.tasks:
        raise ValueError(
            f"{config.env} has no task {setting!r}; allowed: {', '.join(domain.tasks)}"
        )
    resolution = parse_resolution(config.sector_size)
    if config.context_space is None:
        task = make_task(setting, _options(config), resolution)
        return task, task.context({})
    if config.index < 0:
        raise ValueError(f"index {config.index}; give 0 or more")
    space = get_context_space(config.context_space)
    contexts = space.sample(setting, config.index + 1, 0, config.seed, resolution,
                            **_options(config))  # fmt: skip
    return contexts.task, contexts.source[config.index]


def machine_for(config: RMShowConfig) -> RewardMachine:
    """The machine of the chosen context."""
    return task_and_context(config)[1].machine


def describe(machine: RewardMachine, gamma: float) -> str:
    """The machine as text, with each edge's shaped reward and each state's potential."""
    phi = potentials(machine, gamma)
    shaped = shaped_edges(machine, gamma)
    terminals = ", ".join(machine.name(t) for t in sorted(machine.terminals))
    lines = [
        f"{machine.num_states} states, {len(machine.edges)} edges; initial {machine.name(machine.initial)}; terminal {terminals}",
        f"propositions: {', '.join(machine.propositions)}",
        f"potentials (gamma {gamma:g}): "
        + ", ".join(f"{machine.name(u)}={phi[u]:.3f}" for u in range(machine.num_states)),
    ]
    for edge, value in zip(machine.edges, shaped, strict=True):
        lines.append(
            f"  {machine.name(edge.source)} -> {machine.name(edge.target)}  [{edge.formula}]  "
            f"reward {edge.reward:g}  shaped {value:+.3f}"
        )
    return "\n".join(lines)


def show(config: RMShowConfig) -> str:
    task, context = task_and_context(config)
    machine = context.machine
    text = describe(machine, config.gamma)
    optimum = getattr(task, "describe_optimum", None)  # optional in the Task protocol
    if optimum is not None:
        text += "\n" + optimum(context)
    if config.out is not None:
        config.out.parent.mkdir(parents=True, exist_ok=True)
        draw(machine, config.out, gamma=config.gamma)
        text += f"\npicture: {config.out}"
    return text
