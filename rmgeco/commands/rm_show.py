"""``rmgeco rm show``: print a task's reward machine (states, edges, formulas, rewards and
shaped rewards) for one context, and write its picture."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from rmgeco.core.context import Context
from rmgeco.core.registry import (
    domain_of,
    get_context_space,
    get_domain,
    make_task,
    task_defaults,
    task_names,
)
from rmgeco.core.task import Task, parse_resolution, parse_task_options
from rmgeco.rm.draw import draw
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials, shaped_edges


@dataclass(frozen=True)
class RMShowConfig:
    """Which reward machine to show."""

    env: str | None = None
    """Environment (the list is under the usage line); its first task unless --setting."""
    setting: str | None = None
    """Task: a registered task's name; default: the environment's first (gn without --env)."""
    resolution: str | None = None
    """RM resolution, as the task reads it (Multi-Taxi: a sector side in cells, or 'whole');
    None: the task's finest default."""
    context_space: str | None = None
    """Draw the context from this space (the list is under the usage line); without one the
    task's own options make the context (Office: task=t3)."""
    task_options: Annotated[tuple[str, ...], tyro.conf.arg(name="task-option"),
                            tyro.conf.UseAppendAction] = ()  # fmt: skip
    """The task's and the space's options, each KEY=VALUE (VALUE read as JSON when it is) or
    one JSON object; repeat the flag (Multi-Taxi: domain_map=small, observe_entities=true;
    Office: max_steps=500). The space and the task check them and name what is allowed."""
    seed: int | None = None
    """Seed of the context draw (with --context-space); None: 0."""
    index: int | None = None
    """Which source context of the draw to show (with --context-space); None: the first."""
    gamma: float = 0.9
    """Discount of the shaping potentials."""
    out: Path | None = None
    """Write the picture here (.png, .pdf or .svg)."""


def task_and_context(config: RMShowConfig) -> tuple[Task, Context]:
    """The task and the chosen context."""
    if config.env is not None:
        domain = get_domain(config.env)
    else:
        domain = domain_of(config.setting or task_names()[0])
    setting = config.setting or next(iter(domain.tasks))
    if setting not in domain.tasks:
        raise ValueError(
            f"{domain.name} has no task {setting!r}; allowed: {', '.join(domain.tasks)}"
        )
    resolution = parse_resolution(config.resolution or task_defaults(setting).resolutions[-1])
    options = parse_task_options(config.task_options)
    if config.context_space is None:
        draw_options = [
            f"--{name} {value}"
            for name, value in (("seed", config.seed), ("index", config.index))
            if value is not None
        ]
        if draw_options:  # they pick a drawn context; without a space nothing is drawn
            raise ValueError(f"{', '.join(draw_options)}: pick a context drawn by "
                             "--context-space; give one, or drop them")  # fmt: skip
        task = make_task(setting, options, resolution)
        return task, task.context({})
    index = config.index or 0
    if index < 0:
        raise ValueError(f"--index {index}: give 0 or more")
    space = get_context_space(config.context_space, setting)
    contexts = space.sample(setting, index + 1, 0, config.seed or 0, resolution,
                            **options)  # fmt: skip
    return contexts.task, contexts.source[index]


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
