"""The four Multi-Taxi settings as :class:`rmgeco.core.task.Task` objects.

:class:`SingleTaxi` is Multi-Taxi seen as a single-agent :class:`Environment` (taxi 0's
observation and reward; the settings are single-taxi). :class:`TaxiTask` is one setting with
its env options and sector size: labels, a context's params and sector RM from its
description (env options that vary, e.g. ``domain_map`` rows or pinned cells), the success
signal (``Event.OBJECTIVE``) and the exact optimum (`rmgeco.envs.taxi.optimum`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import jax
import numpy as np

from rmgeco.core.context import Context
from rmgeco.core.task import ReturnBounds, check_known
from rmgeco.envs.taxi.labels import LabelFn
from rmgeco.envs.taxi.multi_taxi import MultiTaxi, make_env
from rmgeco.envs.taxi.optimum import optimal_return
from rmgeco.envs.taxi.options import OPTION_NAMES
from rmgeco.envs.taxi.sectors import SectorSize
from rmgeco.envs.taxi.settings import TaskSetting, get_setting
from rmgeco.envs.taxi.state import EnvState
from rmgeco.envs.taxi.types import EnvParams, Event


def _taxi0(tree: Any) -> Any:
    return jax.tree.map(lambda leaf: leaf[0], tree)


@dataclass(frozen=True)
class SingleTaxi:
    """Multi-Taxi with one taxi as a single-agent environment: taxi 0's observation and
    reward, a scalar action; state, params and ``info`` are Multi-Taxi's own. Anything
    else (``config``, ``action_names``, ``observation_meanings``, ``render``) is the
    Multi-Taxi env's."""

    taxi: MultiTaxi

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name == "taxi":  # copies and pickles ask before init
            raise AttributeError(name)
        return getattr(self.taxi, name)

    @property
    def num_actions(self) -> int:
        return self.taxi.num_actions

    def reset(self, key: jax.Array, params: EnvParams) -> tuple[Any, EnvState]:
        obs, state = self.taxi.reset(key, params)
        return _taxi0(obs), state

    def step(self, key: jax.Array, state: EnvState, action: jax.Array, params: EnvParams):
        obs, state, reward, terminated, truncated, info = self.taxi.step(key, state, action, params)
        return _taxi0(obs), state, reward[0], terminated, truncated, info

    def max_steps(self, params: EnvParams) -> jax.Array:
        return params.max_steps[0]


@dataclass(frozen=True, eq=False)
class TaxiTask:
    """One Multi-Taxi setting (``gn``, ``ap``, ``pd``, ``pdfc``) on one static env config at
    one sector size. ``options`` are `make_env` keywords shared by every context; a
    context's description adds the ones that vary."""

    setting: TaskSetting
    options: Mapping[str, Any]
    sector_size: SectorSize
    env: SingleTaxi = field(init=False)
    propositions: tuple[str, ...] = field(init=False)
    labels: LabelFn = field(init=False)
    reward_source: Literal["env", "rm"] = "env"

    def __post_init__(self) -> None:
        taxi, _ = make_env(**self.options)
        if taxi.config.num_taxis != 1:
            raise ValueError(
                f"{self.name}: num_taxis={taxi.config.num_taxis}; the settings are single-taxi"
            )
        object.__setattr__(self, "env", SingleTaxi(taxi))
        object.__setattr__(
            self, "propositions", self.setting.propositions(taxi.config, self.sector_size)
        )
        object.__setattr__(self, "labels", self.setting.labels(taxi.config, self.sector_size))

    @property
    def name(self) -> str:
        return self.setting.name

    @property
    def region_propositions(self) -> tuple[str, ...]:
        """The propositions that say where the taxi is: its sector ``s<k>`` (latent pictures
        colour visited states by them)."""
        return tuple(p for p in self.propositions if re.fullmatch(r"s\d+", p))

    def context(self, description: Mapping[str, Any]) -> Context:
        """The context of these env options plus ``description``: params and sector RM."""
        check_known(f"{self.name} context", description, OPTION_NAMES, "key(s)",
                    "the fields of rmgeco.envs.taxi.options.TaxiOptions")  # fmt: skip
        taxi, params = make_env(**{**self.options, **description})
        if taxi.config != self.env.taxi.config:
            raise ValueError(f"context {dict(description)} changes the static env config")
        machine = self.setting.machine(params, self.sector_size)
        return Context(params, machine, dict(description))

    def success(
        self, info: dict[str, jax.Array], rm_reward: jax.Array, rm_done: jax.Array
    ) -> jax.Array:
        """The env's objective (every passenger delivered, or picked up) was met."""
        del rm_reward, rm_done
        return info["events"][0, Event.OBJECTIVE]

    def describe_optimum(self, context: Context) -> str:
        """The exact optimum of the context, in one line (``rmgeco rm show``)."""
        try:
            result = optimal_return(dict(self.options), context.params)
        except ValueError as error:  # the solver's limits (e.g. random passenger cells)
            return f"optimum: none ({error})"
        return (f"optimal return {result.mean:.2f} (mean over {len(result.per_start)} start "
                f"cells; worst start {result.worst:.2f})")  # fmt: skip

    def return_bounds(self, context: Context) -> ReturnBounds:
        """Optimal: the exact solver's mean over start cells; worst: the step cost until
        ``max_steps``, then the out-of-time penalty."""
        params = jax.tree.map(np.asarray, context.params)
        optimal = optimal_return(dict(self.options), context.params).mean
        step = float(params.reward_table[0][Event.STEP])
        worst = int(params.max_steps[0]) * step + float(params.reward_table[0][Event.OUT_OF_TIME])
        return ReturnBounds(worst=worst, optimal=optimal)


def taxi_task(setting: str):
    """The :class:`rmgeco.core.task.TaskFactory` of a setting: options default to its preset."""

    def factory(options: Mapping[str, Any], resolution: SectorSize) -> TaxiTask:
        chosen = get_setting(setting)
        check_known(setting, options, OPTION_NAMES,
                    allowed_text="the fields of rmgeco.envs.taxi.options.TaxiOptions")  # fmt: skip
        return TaxiTask(chosen, {**chosen.env_options, **options}, resolution)

    return factory
