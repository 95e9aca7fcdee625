"""``rmgeco rm show``: print a task's reward machine (states, edges, formulas, rewards and
shaped rewards) for one context, and write its picture."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rmgeco.env.multi_taxi import make_env
from rmgeco.rm.draw import draw
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials, shaped_edges
from rmgeco.tasks.contexts import get_context_space
from rmgeco.tasks.machines import build_machine
from rmgeco.tasks.sectors import SectorSize
from rmgeco.tasks.settings import get_setting


@dataclass(frozen=True)
class RMShowConfig:
    """Which reward machine to show."""

    setting: str = "gn"
    """Task setting: gn, ap, pd or pdfc."""
    map: str | None = None
    """Built-in map name (default: the setting's map)."""
    sector_size: str = "1"
    """Sector side in cells, or 'whole' for the whole map as one sector."""
    context_space: str | None = None
    """Draw the context from this space (obstacles, fixed-entities, changing-entities);
    without one the setting's own options are used (random entity cells)."""
    seed: int = 0
    """Seed of the context draw."""
    index: int = 0
    """Which source context of the draw to show."""
    gamma: float = 0.9
    """Discount of the shaping potentials."""
    out: Path | None = None
    """Write the picture here (.png, .pdf or .svg)."""


def parse_sector_size(text: str) -> SectorSize:
    """'whole' (or 'none') -> None, else a positive number of cells."""
    if text.lower() in {"whole", "none"}:
        return None
    if not text.isdigit() or int(text) < 1:
        raise ValueError(f"sector size {text!r}; give a positive number of cells or 'whole'")
    return int(text)


def machine_for(config: RMShowConfig) -> RewardMachine:
    """The machine of the chosen context."""
    setting = get_setting(config.setting)
    sector_size = parse_sector_size(config.sector_size)
    overrides = {} if config.map is None else {"domain_map": config.map}
    if config.context_space is None:
        _, params = make_env(**{**setting.env_options, **overrides})
        return build_machine(setting, params, sector_size)
    if config.index < 0:
        raise ValueError(f"index {config.index}; give 0 or more")
    space = get_context_space(config.context_space)
    contexts = space.sample(setting, config.index + 1, 0, config.seed, sector_size, **overrides)
    return contexts.source[config.index].machine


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
    machine = machine_for(config)
    text = describe(machine, config.gamma)
    if config.out is not None:
        config.out.parent.mkdir(parents=True, exist_ok=True)
        draw(machine, config.out, gamma=config.gamma)
        text += f"\npicture: {config.out}"
    return text
