"""``rmgeco contexts sample``: draw a source and target context set and save it as JSON."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rmgeco.core.contexts import ContextSet
from rmgeco.core.task import parse_resolution
from rmgeco.registry import get_context_space


@dataclass(frozen=True)
class ContextsSampleConfig:
    """What to draw."""

    space: str = "obstacles"
    """Context space: obstacles, fixed-entities, changing-entities (Multi-Taxi), tasks, objects (Office)."""
    setting: str = "gn"
    """Task: gn, ap, pd, pdfc (Multi-Taxi) or office."""
    num_source: int = 10
    """Source contexts to draw."""
    num_target: int = 1
    """Target contexts to draw (disjoint from the sources)."""
    seed: int = 0
    """Seed of the draw."""
    sector_size: str = "1"
    """Sector side in cells of the contexts' reward machines, or 'whole'."""
    map: str | None = None
    """Built-in map name (default: the setting's map)."""
    observe_entities: bool | None = None
    """Override the space's default: are passenger cells and destinations observed?"""
    out: Path = Path("contexts.json")
    """Where to write the context set."""


def sample(config: ContextsSampleConfig) -> tuple[ContextSet, str]:
    """Draw, save, and return the set with a short report."""
    options: dict[str, object] = {} if config.map is None else {"domain_map": config.map}
    if config.observe_entities is not None:
        options["observe_entities"] = config.observe_entities
    space = get_context_space(config.space)
    contexts = space.sample(
        config.setting,
        config.num_source,
        config.num_target,
        config.seed,
        parse_resolution(config.sector_size),
        **options,
    )
    config.out.parent.mkdir(parents=True, exist_ok=True)
    contexts.save(config.out)
    lines = [
        f"{config.space} / {config.setting}: {len(contexts.source)} source and {len(contexts.target)} target contexts -> {config.out}"
    ]
    for which in ("source", "target"):
        for k, context in enumerate(contexts.contexts(which)):
            lines.append(
                f"  {which} {k}: {context.machine.num_states} RM states, {len(context.machine.edges)} edges"
            )
    return contexts, "\n".join(lines)
