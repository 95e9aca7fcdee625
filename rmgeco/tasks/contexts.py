"""Context spaces and seeded, distinct source / target context sets (see ``docs/contexts.md``).

A :class:`Context` is one MDP of the contextual MDP: full :class:`EnvParams` plus its reward
machine. A :class:`ContextSpace` says what varies between contexts (the walls, or the
passengers' pinned cells) and whether the observation shows it; ``space.sample`` draws a
:class:`ContextSet`. The paper does not define its spaces precisely; ours follow its
experiment code where it has any, and ``docs/contexts.md`` says where we chose.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from rmgeco.atomic import write_text_atomic
from rmgeco.env.config import EnvParams
from rmgeco.env.multi_taxi import MultiTaxi, make_env, stack_params
from rmgeco.env.options import TaxiOptions
from rmgeco.rm.machine import RewardMachine
from rmgeco.tasks import draws as walls
from rmgeco.tasks.machines import build_machine
from rmgeco.tasks.sectors import SectorSize
from rmgeco.tasks.settings import TaskSetting, get_setting

FORMAT = "rmgeco.contexts/1"
Which = Literal["source", "target"]
Description = walls.Description
ENV_FIELDS = frozenset(f.name for f in dataclasses.fields(TaxiOptions))
# The spaces set these themselves: pins per context, the observation from observe_entities.
SPACE_CONTROLLED = frozenset(
    {"observe_passenger_cells", "observe_destinations"}
    | {"passenger_start_cells", "passenger_destinations"}
)


@dataclass(frozen=True, eq=False)
class Context:
    """One context: its full env params, its reward machine, and ``description``, the env
    options that vary between contexts (``domain_map`` rows, or pinned passenger cells).
    ``make_env(**{**set.env_options, **description})`` rebuilds ``params``."""

    params: EnvParams
    machine: RewardMachine
    description: Description


@dataclass(frozen=True, eq=False)
class ContextSet:
    """Source and target contexts drawn from one space, sharing one static env config."""

    space: str
    setting: str
    sector_size: SectorSize
    seed: int
    options: dict[str, Any]
    """The keyword options ``sample`` was called with."""
    env_options: dict[str, Any]
    """Env options shared by every context (the setting's, the space's and the overrides)."""
    source: tuple[Context, ...]
    target: tuple[Context, ...]

    def contexts(self, which: Which = "source") -> tuple[Context, ...]:
        if which not in ("source", "target"):
            raise ValueError(f"which: {which!r}; allowed: 'source', 'target'")
        return self.source if which == "source" else self.target

    def params(self, which: Which = "source") -> EnvParams:
        """One batched EnvParams, leading axis = the contexts, for ``jax.vmap`` / indexing."""
        contexts = self.contexts(which)
        if not contexts:
            raise ValueError(f"this set has no {which} contexts")
        return stack_params([c.params for c in contexts])

    def machines(self, which: Which = "source") -> list[RewardMachine]:
        return [c.machine for c in self.contexts(which)]

    def env(self) -> MultiTaxi:
        """The environment (static config) every context of the set runs in."""
        return make_env(**{**self.env_options, **self.source[0].description})[0]

    def to_json(self) -> str:
        """A readable JSON text of the set: the shared options and each context's varying
        parts; machines and params are rebuilt from them on load."""
        data = {
            "format": FORMAT,
            "space": self.space,
            "setting": self.setting,
            "sector_size": self.sector_size,
            "seed": self.seed,
            "options": self.options,
            "env_options": self.env_options,
            "source": [c.description for c in self.source],
            "target": [c.description for c in self.target],
        }
        return _dumps(_encode(data)) + "\n"

    @classmethod
    def from_json(cls, text: str) -> ContextSet:
        data = _decode(json.loads(text))
        if data.get("format") != FORMAT:
            raise ValueError(f"not a context set: format {data.get('format')!r}, need {FORMAT!r}")
        sector = data["sector_size"]
        build = lambda ds: build_contexts(data["setting"], data["env_options"], ds, sector)  # noqa: E731
        return cls(
            data["space"], data["setting"], sector, int(data["seed"]), data["options"],
            data["env_options"], build(data["source"]), build(data["target"]),
        )  # fmt: skip

    def save(self, path: str | Path) -> None:
        """Write atomically: a temporary file in the same folder, then a rename."""
        write_text_atomic(path, self.to_json())

    @classmethod
    def load(cls, path: str | Path) -> ContextSet:
        return cls.from_json(Path(path).read_text())


def _encode(value: Any) -> Any:
    """JSON-ready: tuples as lists, infinity as the string "inf" (JSON has no infinity)."""
    if isinstance(value, dict):
        return {str(k): _encode(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_encode(v) for v in value]
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, np.generic):
        return value.item()
    return value


def _dumps(value: Any, level: int = 0) -> str:
    """Indented JSON that keeps cells and other short lists of numbers on one line, and puts
    each map row on its own line, so that a saved set reads like the maps it holds."""
    pad, end = "  " * (level + 1), "  " * level
    if isinstance(value, dict) and value:
        items = [f"{pad}{json.dumps(k)}: {_dumps(v, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + f"\n{end}}}"
    if isinstance(value, list) and any(isinstance(v, dict | str) for v in value):
        return "[\n" + ",\n".join(pad + _dumps(v, level + 1) for v in value) + f"\n{end}]"
    return json.dumps(value)


def _decode(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _decode(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v) for v in value]
    return float(value) if value in ("inf", "-inf") else value


def build_contexts(
    setting: str,
    env_options: dict[str, Any],
    descriptions: Sequence[Description],
    sector_size: SectorSize,
) -> tuple[Context, ...]:
    """One Context per description: params from ``make_env``, machine from ``build_machine``.

    Raises ValueError if the descriptions would give different static configs (the whole set
    must run in one compiled program).
    """
    contexts, config = [], None
    for description in descriptions:
        env, params = make_env(**{**env_options, **description})
        if config is not None and env.config != config:
            raise ValueError(f"context {description} changes the static env config")
        config = env.config
        machine = build_machine(setting, params, sector_size)
        contexts.append(Context(params, machine, dict(description)))
    return tuple(contexts)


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
        sector_size: SectorSize = 1,
        **options: Any,
    ) -> ContextSet:
        """Draw ``num_target`` target contexts, then ``num_source`` source contexts, all
        distinct (so the targets are disjoint from the sources), reproducibly from ``seed``.

        The targets are drawn first, so for one seed they do not depend on ``num_source``,
        and the sources of a smaller request are a prefix of a larger request's. ``setting``
        is a name or a registered `TaskSetting` (a saved set refers to it by name).
        """
        setting = get_setting(setting).name
        if num_source < 1 or num_target < 0:
            raise ValueError(f"num_source={num_source}, num_target={num_target}: need >= 1, >= 0")
        space_opts, overrides = self._split(options)
        rng = np.random.default_rng(seed)
        env_options = self.env_options(setting, space_opts.get("observe_entities"), **overrides)
        candidates, env_options = self._candidates(rng, env_options, space_opts)
        needed = num_source + num_target
        max_draws = space_opts.get("max_draws") or max(1000, 100 * needed)
        found = walls.draw_distinct(rng, candidates, needed, int(max_draws), self.name)
        build = lambda ds: build_contexts(setting, env_options, ds, sector_size)  # noqa: E731
        return ContextSet(
            self.name, setting, sector_size, int(seed), dict(options), env_options,
            build(found[num_target:]), build(found[:num_target]),
        )  # fmt: skip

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


CONTEXT_SPACES: dict[str, ContextSpace] = {
    space.name: space
    for space in (
        ObstacleSpace("obstacles", "walls vary; passenger cells fixed", observe_entities=True),
        EntitySpace("fixed-entities", "passenger cells vary, hidden from the obs", False),
        EntitySpace("changing-entities", "passenger cells vary, in the obs", True),
    )
}
"""The named context spaces (see ``docs/contexts.md``)."""


def get_context_space(name: str) -> ContextSpace:
    """The space called ``name``; ValueError naming the allowed names otherwise."""
    if name not in CONTEXT_SPACES:
        raise ValueError(f"unknown context space {name!r}; allowed: {', '.join(CONTEXT_SPACES)}")
    return CONTEXT_SPACES[name]
