"""Gymnasium adapter: the Office world as a ``gymnasium.Env`` (``rmgeco/Office-v0``)."""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, cast

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from rmgeco.envs.adapter_support import (
    RENDER_FPS,
    RENDER_MODES,
    ParamsKey,
    check_render_mode,
    discrete_action,
)
from rmgeco.envs.office.env import Cell, Office, OfficeParams, OfficeState, make_office
from rmgeco.envs.office.grid import HEIGHT, PROPOSITIONS, WIDTH

ENV_ID = "rmgeco/Office-v0"
_LETTERS = np.asarray(PROPOSITIONS, dtype=object)


class _Programs(NamedTuple):
    """Jitted ``reset() -> (state, row)`` and ``step(state, action) -> (state, row)``; a row
    is int32[3 + 8]: x, y, truncated, then the labels (one transfer per call)."""

    reset: Any
    step: Any


@functools.lru_cache(maxsize=32)
def _programs(key: ParamsKey) -> _Programs:
    env, params = Office(), cast(OfficeParams, key.params)
    # The Office world draws no randomness: a constant key serves every call.
    rng = jax.random.key(0)

    def row(state: OfficeState, truncated: jax.Array) -> jax.Array:
        labels = env.labels(state, params).astype(jnp.int32)
        return jnp.concatenate([state.position, truncated.astype(jnp.int32)[None], labels])

    def reset():
        _, state = env.reset(rng, params)
        return state, row(state, jnp.bool_(False))

    def step(state: OfficeState, action: jax.Array):
        _, state, _, _, truncated, _ = env.step(rng, state, action, params)
        return state, row(state, truncated)

    return _Programs(jax.jit(reset), jax.jit(step))


class OfficeGymEnv(gym.Env[np.ndarray, np.int64]):
    """The Office world as a Gymnasium env (``rmgeco/Office-v0``).

    Rules, actions, observations and truncation are those of
    :class:`rmgeco.envs.office.env.Office` (see its docstring). The observation is the
    agent's cell, int64[2] in ``MultiDiscrete([12, 9])``; the reward is always 0.0 (a reward
    machine over ``info["labels"]``, the list of the true proposition letters, pays) and
    episodes are never terminated, only truncated at ``max_steps``.

    Options: ``objects`` (letter -> cells, default the published map) and ``max_steps``
    (default 1000). Each ``step`` is one jitted call and one transfer to the host.
    ``render_mode``: None, ``"ansi"`` (a string) or ``"rgb_array"`` (uint8[144, 192, 3]).

    >>> env = OfficeGymEnv(max_steps=100)
    >>> obs, info = env.reset(seed=0)
    """

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": RENDER_FPS}  # noqa: RUF012

    def __init__(
        self,
        render_mode: str | None = None,
        objects: Mapping[str, Sequence[Cell]] | None = None,
        max_steps: int = 1000,
    ) -> None:
        check_render_mode(render_mode)
        self.env, self.params = make_office(objects, max_steps)
        self.render_mode = render_mode
        self.observation_space = spaces.MultiDiscrete([WIDTH, HEIGHT])
        self.action_space = spaces.Discrete(self.env.num_actions)
        # ParamsKey hashes any params pytree by value, though typed for Multi-Taxi's.
        self._programs = _programs(ParamsKey(cast(Any, self.params)))
        self._state: OfficeState | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode at (2, 1); ``info["labels"]`` lists the letters there."""
        super().reset(seed=seed)
        self._state, row = self._programs.reset()
        obs, _, labels = _unpack(np.asarray(row))
        return obs, {"labels": labels}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One move; ``info["labels"]`` lists the letters on the new cell."""
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        move = discrete_action(action, self.env.num_actions)
        # A Python int keeps one jit signature whatever integer type the caller passes.
        self._state, row = self._programs.step(self._state, move)
        obs, truncated, labels = _unpack(np.asarray(row))
        return obs, 0.0, False, truncated, {"labels": labels}

    def render(self) -> str | np.ndarray | None:  # type: ignore[override]
        """The ANSI string or the RGB array of the current state, per ``render_mode``."""
        if self.render_mode is None:
            return None
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        return self.env.render(self._state, self.params, self.render_mode)

    def action_names(self) -> list[str]:
        """Name of every action index."""
        return self.env.action_names()


def _unpack(row: np.ndarray) -> tuple[np.ndarray, bool, list[str]]:
    """(obs int64[2], truncated, true letters) of one packed row."""
    return row[:2].astype(np.int64), bool(row[2]), _LETTERS[row[3:] != 0].tolist()


def register_office_env() -> None:
    """Register ``rmgeco/Office-v0`` with Gymnasium; idempotent."""
    if ENV_ID in gym.registry:
        return
    gym.register(id=ENV_ID, entry_point="rmgeco.envs.office.gym_env:OfficeGymEnv")
