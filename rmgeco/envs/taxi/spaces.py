"""Multi-Taxi's context spaces: seeded, distinct source / target sets (``docs/contexts.md``).

A :class:`ContextSpace` says what varies between Multi-Taxi contexts (the walls, or the
passengers' pinned cells) and whether the observation shows it; ``space.sample`` draws a
:class:`rmgeco.core.contexts.ContextSet` of a Multi-Taxi task. The paper does not define its
spaces precisely; ours follow its experiment code where it has any, and ``docs/contexts.md``
says where we chose.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from rmgeco.core.context import Context
from rmgeco.core.context_sets import make_set
from rmgeco.core.contexts import ContextSet
from rmgeco.core.sampling import check_request, draw_distinct, max_draws
from rmgeco.envs.taxi import draws as walls
from rmgeco.envs.taxi.options import TaxiOptions, check_options
from rmgeco.envs.taxi.sectors import SectorSize
from rmgeco.envs.taxi.settings import SETTINGS, TaskSetting, get_setting

__all__ = [
    "CONTEXT_SPACES", "Context", "ContextSet", "ContextSpace", "EntitySpace", "ObstacleSpace",
    "WorldSpace",
    "get_context_space",
]  # fmt: skip

Description = walls.Description
ENV_FIELDS = frozenset(f.name for f in dataclasses.fields(TaxiOptions))
# The spaces set these themselves: pins per context, the observation from observe_entities.
SPACE_CONTROLLED = frozenset(
    {"observe_passenger_cells", "observe_destinations"}
    | {"passenger_start_cells", "passenger_destinations"}
)


@dataclass(frozen=True)
class ContextSpace:
    """A named way in which contexts differ; ``sample`` draws a :class:`ContextSet`.

    Options every space takes: ``observe_entities`` (override the space's default: are the
    passengers' cells and destinations in the symbolic observation?) and ``max_draws`` (the
    bound on candidate draws; default ``max(1000, 100 * needed)``). Any other keyword must be
    an env option (e.g. ``domain_map``, ``max_steps``), merged over the setting's.
    """

    name: str
    summary: str
    observe_entities: bool

    def supports(self, setting: str) -> bool:
        """Multi-Taxi's spaces draw contexts of its four settings."""
        return setting in SETTINGS

    """Default of the ``observe_entities`` option."""

    space_options = frozenset({"observe_entities", "max_draws"})

    def env_options(
        self, setting: str, observe_entities: bool | None = None, **overrides: Any
    ) -> dict[str, Any]:
        """The env options every context of a set shares: the setting's, then ``overrides``,
        then the observation switches. The static env config (obs layout included) follows
        from these alone, so it is the same for every context."""
        observe = self.observe_entities if observe_entities is None else bool(observe_entities)
        return {
            **get_setting(setting).env_options,
            **overrides,
            "observe_passenger_cells": observe,
            "observe_destinations": observe,
        }

    def sample(
        self,
        setting: str | TaskSetting,
        num_source: int,
        num_target: int = 1,
        seed: int = 0,
        resolution: SectorSize = 1,
        **options: Any,
    ) -> ContextSet:
        """Draw ``num_target`` target contexts, then ``num_source`` source contexts, all
        distinct (so the targets are disjoint from the sources), reproducibly from ``seed``.

        The targets are drawn first, so for one seed they do not depend on ``num_source``,
        and the sources of a smaller request are a prefix of a larger request's. ``setting``
        is a name or a registered `TaskSetting` (a saved set refers to it by name).
        """
        if isinstance(setting, str) and setting not in SETTINGS:
            raise ValueError(f"{self.name}: draws Multi-Taxi contexts; setting {setting!r}, "
                             f"allowed: {', '.join(SETTINGS)}")  # fmt: skip
        setting = get_setting(setting).name
        check_request(num_source, num_target, seed)
        space_opts, overrides = self._split(options)
        needed = num_source + num_target
        draws = max_draws(space_opts.get("max_draws"), needed)
        observe = space_opts.get("observe_entities")
        if observe is not None and not isinstance(observe, bool):
            raise ValueError(f"observe_entities: {observe!r}; give True, False or None")
        rng = np.random.default_rng(seed)
        env_options = self.env_options(setting, observe, **overrides)
        check_options(TaxiOptions(**env_options))  # before the draws read them
        candidates, env_options = self._candidates(rng, env_options, space_opts)
        found = draw_distinct(rng, candidates, needed, draws, self.name)
        return make_set(self.name, setting, resolution, int(seed), dict(options), env_options,
                        found[num_target:], found[:num_target])  # fmt: skip

    def _split(self, options: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        space = {k: v for k, v in options.items() if k in self.space_options}
        env = {k: v for k, v in options.items() if k not in self.space_options}
        for key in env:
            if key not in ENV_FIELDS or key in SPACE_CONTROLLED:
                raise ValueError(
                    f"{self.name}: option {key!r} is not allowed; space options: "
                    f"{', '.join(sorted(self.space_options))}; or any env option except "
                    f"{', '.join(sorted(SPACE_CONTROLLED))}, which the space sets"
                )
        return space, env

    def _candidates(
        self, rng: np.random.Generator, env_options: dict[str, Any], space_opts: dict[str, Any]
    ) -> tuple[walls.Candidates, dict[str, Any]]:
        """What to draw from, and the shared env options (a space may pin cells there)."""
        raise NotImplementedError


@dataclass(frozen=True)
class ObstacleSpace(ContextSpace):
    """Walls vary (the original's "changing map"); the passengers' cells are the same in
    every context. Options: ``passenger_start_cells`` / ``passenger_destinations`` (pin
    them), else ``entity_placement``: ``"first-free"`` (default: the first free cells in
    reading order for starts, the last ones backwards for destinations) or ``"drawn"`` (drawn
    once per set from the seed, as the original did)."""

    space_options = ContextSpace.space_options | {
        "passenger_start_cells",
        "passenger_destinations",
        "entity_placement",
    }

    def _candidates(
        self, rng: np.random.Generator, env_options: dict[str, Any], space_opts: dict[str, Any]
    ) -> tuple[walls.Candidates, dict[str, Any]]:
        placement = space_opts.get("entity_placement", "first-free")
        given = {k: space_opts.get(k) for k in ("passenger_start_cells", "passenger_destinations")}
        return walls.obstacle_candidates(rng, env_options, placement, given, self.name)


@dataclass(frozen=True)
class EntitySpace(ContextSpace):
    """The map is fixed; each context pins every passenger's start cell and, unless the
    setting is pickup-only, its destination, drawn from the free cells."""

    def _candidates(
        self, rng: np.random.Generator, env_options: dict[str, Any], space_opts: dict[str, Any]
    ) -> tuple[walls.Candidates, dict[str, Any]]:
        return walls.entity_candidates(env_options, self.name), env_options


@dataclass(frozen=True)
class WorldSpace(ContextSpace):
    """Walls and passenger cells both vary, each context drawing its own (many distinct
    contexts on a larger map: the zero-shot protocol, ``docs/zero-shot.md``); the
    passengers' cells are hidden from the observation."""

    def _candidates(
        self, rng: np.random.Generator, env_options: dict[str, Any], space_opts: dict[str, Any]
    ) -> tuple[walls.Candidates, dict[str, Any]]:
        return walls.world_candidates(env_options, self.name), env_options


CONTEXT_SPACES: dict[str, ContextSpace] = {
    space.name: space
    for space in (
        ObstacleSpace("obstacles", "walls vary; passenger cells fixed", observe_entities=True),
        EntitySpace("fixed-entities", "passenger cells vary, hidden from the obs", False),
        EntitySpace("changing-entities", "passenger cells vary, in the obs", True),
        WorldSpace("walls-entities", "walls and passenger cells vary, cells hidden", False),
    )
}
"""The named context spaces (see ``docs/contexts.md``)."""


def get_context_space(name: str) -> ContextSpace:
    """The space called ``name``; ValueError naming the allowed names otherwise."""
    if name not in CONTEXT_SPACES:
        raise ValueError(f"unknown context space {name!r}; allowed: {', '.join(CONTEXT_SPACES)}")
    return CONTEXT_SPACES[name]
