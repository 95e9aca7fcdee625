"""The Multi-Taxi environment as pure functions over (state, params), in the gymnax style."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.build import build
from rmgeco.envs.taxi.dynamics import step_state
from rmgeco.envs.taxi.observe import observation_meanings, observe
from rmgeco.envs.taxi.options import TaxiOptions, taxi_options
from rmgeco.envs.taxi.render import render_ansi, render_rgb
from rmgeco.envs.taxi.reset import reset_state
from rmgeco.envs.taxi.state import EnvState
from rmgeco.envs.taxi.types import EVENT_NAMES, EnvParams, TaxiConfig

Observation = jax.Array | dict[str, jax.Array]


@dataclass(frozen=True)
class MultiTaxi:
    """Multi-Taxi: taxis pick up passengers and drive them to their destinations.

    Description:
        A grid world of R x C cells with walls between some horizontally adjacent cells,
        blocked ``X`` cells and fuel stations of type F and G (see `rmgeco.envs.taxi.maps`). T taxis
        and P passengers; each passenger waits on a cell and, unless ``pickup_only``, has a
        destination. Several taxis act at once, in index order within a step. The object holds
        only the static :class:`TaxiConfig`; everything a context changes is an
        :class:`EnvParams`, so ``jax.jit(env.step)`` serves any batch of maps without
        recompiling. ``reset`` and ``step`` are pure.

    Actions (per taxi, ``Discrete(num_actions)``, see ``action_names()``):
        0 south, 1 north, 2 east, 3 west, then pickup (or pickup0..pickup{P-1} with
        ``specify_passenger_pickup``), dropoff (absent when ``pickup_only``; or dropoff0.. with
        ``specify_passenger_dropoff``), standby (``has_standby_action``), engine_on and
        engine_off (``has_engine_control``), refuel (any finite ``max_fuel``). With
        ``stochastic_actions`` the performed action is drawn from P(actual | desired).

    Observation (per taxi; leading axis T):
        ``symbolic``: int32 vector named by ``observation_meanings()`` (taxi row, col, fuel,
        engine, is_dead; other taxis if visible; per passenger its cell, and picked-up flag, or
        destination, arrived flag and in-taxi flags). ``image``: uint8 RGB of the whole map or
        of a ``field_of_view`` window around the taxi (the same renderer as ``rgb_array``).
        ``mixed``: ``{"symbolic": ..., "image": ...}``.

    Rewards (per taxi, float32[T]):
        The sum of the reward-table entries of the step's events (``EVENT_NAMES``). Default:
        step -1, final dropoff +100, collision -100, stuck without fuel -100, a dead taxi -1
        instead of the step reward, everything else 0; with ``pickup_only`` pickup is +100.
        ``info["events"]`` (bool[T, NUM_EVENTS]) says which events happened.

    Termination:
        ``terminated`` when the objective is met (every passenger arrived, or with
        ``pickup_only`` every passenger in a taxi) or every taxi is dead from a collision or
        an empty tank. ``truncated`` when every taxi is dead and at least one only because it
        reached ``max_steps``. Unlike the original, which reported running out of steps as
        done, this follows Gymnasium: a time limit is a truncation, not a terminal state.

    Options:
        See :class:`rmgeco.envs.taxi.options.TaxiOptions`; every field has a one-line description.

    Version history:
        v0: first release; the original Multi-Taxi 0.5.0 rules, with the fixes listed in
        ``docs/env.md``.
    """

    config: TaxiConfig

    @property
    def num_actions(self) -> int:
        return self.config.num_actions

    def action_names(self) -> list[str]:
        return self.config.action_names()

    def observation_meanings(self, taxi: int = 0) -> list[str]:
        return observation_meanings(self.config, taxi)

    def event_names(self) -> list[str]:
        return list(EVENT_NAMES)

    def reset(self, key: jax.Array, params: EnvParams) -> tuple[Observation, EnvState]:
        """A new episode: ``(observations, state)``."""
        state = reset_state(self.config, key, params)
        return observe(self.config, state, params), state

    def step(
        self, key: jax.Array, state: EnvState, actions: jax.Array, params: EnvParams
    ) -> tuple[Observation, EnvState, jax.Array, jax.Array, jax.Array, dict[str, jax.Array]]:
        """One step: ``(obs, state, reward[T], terminated, truncated, info)``.

        ``actions`` is int[T] (a scalar is used for every taxi).
        """
        state, reward, terminated, truncated, info = step_state(
            self.config, key, state, actions, params
        )
        return observe(self.config, state, params), state, reward, terminated, truncated, info

    def observe(self, state: EnvState, params: EnvParams) -> Observation:
        return observe(self.config, state, params)

    def render_text(self, state: EnvState, params: EnvParams) -> str:
        """The ANSI text picture with one status line per taxi and passenger."""
        return render_ansi(self.config, state, params)

    def render(self, state: EnvState, params: EnvParams, mode: str = "ansi") -> str | np.ndarray:
        """``"ansi"``: text with status lines; ``"rgb_array"``: uint8[H, W, 3]."""
        if mode == "ansi":
            return render_ansi(self.config, state, params)
        if mode == "rgb_array":
            return np.asarray(_jit_rgb(self.config, state, params))
        raise ValueError(f"render mode {mode!r}; allowed: 'ansi', 'rgb_array'")


@jax.jit(static_argnums=0)
def _jit_rgb(config: TaxiConfig, state: EnvState, params: EnvParams) -> jax.Array:
    return render_rgb(config, state, params)


@dataclass(frozen=True)
class AutoReset:
    """Wraps an env so that ``step`` starts a new episode when the last one ended.

    The returned observation and state are then the new episode's; ``info["final_obs"]``
    holds the observation the finished episode ended on (as Gymnasium's same-step autoreset).
    """

    env: MultiTaxi

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def reset(self, key: jax.Array, params: EnvParams) -> tuple[Observation, EnvState]:
        return self.env.reset(key, params)

    def step(self, key: jax.Array, state: EnvState, actions: jax.Array, params: EnvParams):
        # The step only draws randomness for stochastic actions; otherwise the reset may use
        # the key alone, which saves a split per env and step in batched training.
        step_key, reset_key = (
            jax.random.split(key) if self.env.config.stochastic_actions else (key, key)
        )
        obs, state, reward, terminated, truncated, step_info = self.env.step(
            step_key, state, actions, params
        )
        new_obs, new_state = self.env.reset(reset_key, params)
        done = terminated | truncated
        pick = lambda fresh, old: jax.lax.select(done, fresh, old)  # noqa: E731
        info: dict[str, Any] = {**step_info, "final_obs": obs}
        obs = jax.tree.map(pick, new_obs, obs)
        state = jax.tree.map(pick, new_state, state)
        return obs, state, reward, terminated, truncated, info


def make_env(options: TaxiOptions | None = None, **kwargs: Any) -> tuple[MultiTaxi, EnvParams]:
    """Build the env and the params of one context from options (a TaxiOptions or keywords).

    >>> env, params = make_env(domain_map="SMALL_4X4_RMGECO", pickup_only=True, max_steps=100)
    >>> obs, state = env.reset(jax.random.key(0), params)
    """
    if options is None:
        options = taxi_options(kwargs)
    elif kwargs:
        taxi_options(kwargs)  # names an unknown keyword
        options = dataclasses.replace(options, **kwargs)
    config, params = build(options)
    return MultiTaxi(config), params


def stack_params(params: list[EnvParams]) -> EnvParams:
    """One batched EnvParams (leading axis: contexts) from several of the same static config."""
    return jax.tree.map(lambda *leaves: jnp.stack(leaves), *params)
