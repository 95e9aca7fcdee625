"""``rmgeco contexts sample``: draw a source and target context set and save it as JSON."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from rmgeco.core.contexts import ContextSet
from rmgeco.core.registry import get_context_space, task_defaults
from rmgeco.core.task import parse_resolution, parse_task_options


@dataclass(frozen=True)
class ContextsSampleConfig:
    """What to draw."""

    space: str | None = None
    """Context space (the list is under the usage line); None: the task's default."""
    setting: str = "gn"
    """Task: a registered task's name (the list is under the usage line)."""
    num_source: int = 10
    """Source contexts to draw."""
    num_target: int = 1
    """Target contexts to draw (disjoint from the sources)."""
    seed: int = 0
    """Seed of the draw."""
    resolution: str | None = None
    """RM resolution, as the task reads it (Multi-Taxi: a sector side in cells, or 'whole');
    None: the task's finest default."""
    task_options: Annotated[tuple[str, ...], tyro.conf.arg(name="task-option"),
                            tyro.conf.UseAppendAction] = ()  # fmt: skip
    """The task's and the space's options, each KEY=VALUE (VALUE read as JSON when it is) or
    one JSON object; repeat the flag (Multi-Taxi: domain_map=small, observe_entities=true;
    Office: max_steps=500). The space and the task check them and name what is allowed."""
    out: Path = Path("contexts.json")
    """Where to write the context set."""


def sample(config: ContextsSampleConfig) -> tuple[ContextSet, str]:
    """Draw, save, and return the set with a short report."""
    defaults = task_defaults(config.setting)
    space_name = config.space or defaults.context_space
    resolution = config.resolution or defaults.resolutions[-1]
    contexts = get_context_space(space_name, config.setting).sample(
        config.setting, config.num_source, config.num_target, config.seed,
        parse_resolution(resolution), **parse_task_options(config.task_options),
    )  # fmt: skip
    config.out.parent.mkdir(parents=True, exist_ok=True)
    contexts.save(config.out)
    lines = [
        f"{space_name} / {config.setting}: {len(contexts.source)} source and {len(contexts.target)} target contexts -> {config.out}"
    ]
    for which in ("source", "target"):
        for k, context in enumerate(contexts.contexts(which)):
            lines.append(
                f"  {which} {k}: {context.machine.num_states} RM states, {len(context.machine.edges)} edges"
            )
    return contexts, "\n".join(lines)
