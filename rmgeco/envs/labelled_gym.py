"""The Gymnasium adapter that the worlds of the reward-machine literature (Office, Craft, Water)
share: the env's observation (a grid world's cell, Water's features), the true letters in
``info["labels"]``, no reward (a reward machine over the labels pays) and truncation at the
step limit."""

from __future__ import annotations

import functools
from typing import Any, NamedTuple, cast

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from rmgeco.core.environment import observation_spec
from rmgeco.envs.adapter_support import (
    RENDER_FPS,
    RENDER_MODES,
    ParamsKey,
    check_render_mode,
    discrete_action,
)


class _Programs(NamedTuple):
    """Jitted ``reset() -> (state, row)`` and ``step(state, action) -> (state, row)``; a row
    is the observation, truncated, then the labels, one vector (one transfer per call): int32
    for a grid world's cell, float32 for features."""

    reset: Any
    step: Any


@functools.lru_cache(maxsize=32)
def _programs(env: Any, key: ParamsKey) -> _Programs:
    params = key.params
    # These worlds draw no randomness: a constant key serves every call.
    rng = jax.random.key(0)

    def row(obs: jax.Array, state: Any, truncated: jax.Array) -> jax.Array:
        kind = jnp.float32 if jnp.issubdtype(obs.dtype, jnp.floating) else jnp.int32
        labels = env.labels(state, params)
        return jnp.concatenate([obs.reshape(-1).astype(kind), truncated.astype(kind)[None],
                                labels.astype(kind)])  # fmt: skip

    def reset():
        obs, state = env.reset(rng, params)
        return state, row(obs, state, jnp.bool_(False))

    def step(state: Any, action: jax.Array):
        obs, state, _, _, truncated, _ = env.step(rng, state, action, params)
        return state, row(obs, state, truncated)

    return _Programs(jax.jit(reset), jax.jit(step))


class LabelledGymEnv(gym.Env[np.ndarray, np.int64]):
    """A world ``env`` (frozen, hashable) in the context ``params`` as a Gymnasium env.

    The observation is a vector: a grid world's cell, int64[2] in
    ``MultiDiscrete(env.observation_sizes)``, or, for an env without ``observation_sizes``,
    its float32 features in ``Box(-1, 1)`` (every feature of Water is scaled to it); the reward is always 0.0 (a reward machine over ``info["labels"]``, the list of the true
    proposition letters, pays) and episodes are never terminated, only truncated at the
    params' ``max_steps``. Each ``step`` is one jitted call and one transfer to the host;
    adapters of equal params share their programs. ``render_mode``: None, ``"ansi"`` (a
    string) or ``"rgb_array"`` (uint8[H, W, 3])."""

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": RENDER_FPS}  # noqa: RUF012

    def __init__(self, env: Any, params: Any, render_mode: str | None = None) -> None:
        check_render_mode(render_mode)
        self.env, self.params = env, params
        self.render_mode = render_mode
        sizes = getattr(env, "observation_sizes", None)
        self.observation_space: spaces.Space = (
            spaces.MultiDiscrete(list(sizes)) if sizes is not None
            else spaces.Box(-1.0, 1.0, observation_spec(env, params).shape, np.float32)
        )  # fmt: skip
        self._obs_size = int(np.prod(self.observation_space.shape))
        self.action_space = spaces.Discrete(env.num_actions)
        # ParamsKey hashes any params pytree by value, though typed for Multi-Taxi's.
        self._programs = _programs(env, ParamsKey(cast(Any, params)))
        self._letters = np.asarray(env.propositions(), dtype=object)
        self._state: Any = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode from the context's start; ``info["labels"]`` lists the letters that
        hold there."""
        super().reset(seed=seed)
        self._state, row = self._programs.reset()
        obs, _, labels = self._unpack(np.asarray(row))
        return obs, {"labels": labels}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One step; ``info["labels"]`` lists the letters that hold after it."""
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        move = discrete_action(action, self.env.num_actions)
        # A Python int keeps one jit signature whatever integer type the caller passes.
        self._state, row = self._programs.step(self._state, move)
        obs, truncated, labels = self._unpack(np.asarray(row))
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

    def _unpack(self, row: np.ndarray) -> tuple[np.ndarray, bool, list[str]]:
        """(obs, truncated, true letters) of one packed row; the observation in the space's
        dtype (int64 cells, float32 features)."""
        size = self._obs_size
        obs = row[:size].astype(self.observation_space.dtype)
        return obs, bool(row[size]), self._letters[row[size + 1 :] != 0].tolist()


def register_once(env_id: str, entry_point: str) -> None:
    """Register ``env_id`` with Gymnasium unless it is already; idempotent."""
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=entry_point)
