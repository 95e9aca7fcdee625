"""Gymnasium vector adapter: N single-taxi Multi-Taxi envs stepped in one jitted, vmapped call."""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from rmgeco.envs.adapter_support import (
    RENDER_FPS,
    RENDER_MODES,
    ParamsKey,
    check_render_mode,
    discrete_actions,
)
from rmgeco.envs.taxi.bridge import (
    HostObservation,
    Layout,
    Programs,
    key_from_words,
    pack_step,
    seed_words,
    split_observation,
    split_raw,
)
from rmgeco.envs.taxi.bridge import observation_space as taxi_observation_space
from rmgeco.envs.taxi.multi_taxi import AutoReset, MultiTaxi, make_env
from rmgeco.envs.taxi.options import taxi_options
from rmgeco.envs.taxi.types import EnvParams


def _params_axis(params: EnvParams, default: EnvParams, num_envs: int) -> int | None:
    """0 when ``params`` has a leading context axis of size ``num_envs``, None when it is one
    context for all envs; anything else is an error that names the mismatch."""
    shapes = [np.shape(leaf) for leaf in jax.tree.leaves(params)]
    expected = [np.shape(leaf) for leaf in jax.tree.leaves(default)]
    if shapes == expected:
        return None
    if all(s == (num_envs, *e) for s, e in zip(shapes, expected, strict=True)):
        return 0
    raise ValueError(
        f"params leaves have shapes {shapes}; the options give {expected} for one context, "
        f"or with a leading axis of num_envs={num_envs} for one context per env (see stack_params)"
    )


@functools.lru_cache(maxsize=16)
def _vector_programs(env: MultiTaxi, key: ParamsKey) -> Programs:
    params, (num_envs, axis) = key.params, key.extra
    config, auto = env.config, AutoReset(env)
    reset_all = jax.vmap(env.reset, in_axes=(0, axis))
    step_all = jax.vmap(auto.step, in_axes=(0, 0, 0, axis))

    def reset(words: jax.Array):
        rng, sub = jax.random.split(key_from_words(words))
        obs, states = reset_all(jax.random.split(sub, num_envs), params)
        symbolic, image = split_observation(config, obs)
        taxi0 = (symbolic[:, 0], None if image is None else image[:, 0])
        return jax.random.key_data(rng), states, taxi0

    def step(rng: jax.Array, states: Any, actions: jax.Array):
        rng, sub = split_raw(rng)
        obs, states, reward, terminated, truncated, info = step_all(
            jax.random.split(sub, num_envs), states, actions, params
        )
        rows, image = pack_step(config, obs, reward, terminated, truncated, info)
        final_symbolic, final_image = split_observation(config, info["final_obs"])
        # One int32 row per env: the step's fields, then the final observation's symbolic part.
        rows = jnp.concatenate([rows[:, 0], final_symbolic[:, 0]], axis=-1)
        images = None
        if image is not None and final_image is not None:
            images = (image[:, 0], final_image[:, 0])
        return rng, states, (rows, images)

    return Programs(jax.jit(reset), jax.jit(step))


class MultiTaxiVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` single-taxi Multi-Taxi envs (see :class:`rmgeco.envs.taxi.multi_taxi.MultiTaxi`)
    stepped together in one jitted, vmapped call, with same-step autoreset.

    Options are the fields of :class:`rmgeco.envs.taxi.options.TaxiOptions` (``num_taxis`` must be 1).
    ``params`` is None (the options' own context for every env), one ``EnvParams`` for all envs,
    or one per env stacked on a leading axis (``stack_params``: different maps in one call); it
    must fit the static config the options give (same map size and counts).

    Autoreset follows Gymnasium's ``AutoresetMode.SAME_STEP`` (``SyncVectorEnv`` layout): when an
    env's episode ends, ``step`` returns the new episode's first observation; ``info["final_obs"]``
    (an object array, None for the others) holds the observation the episode ended on and
    ``info["final_info"]`` that step's info, each with a ``_``-prefixed bool mask. The step's own
    info keys (``events`` bool[N, NUM_EVENTS] with columns ``EVENT_NAMES``, and
    ``performed_action``) are masked out (``_events`` False) for the envs that were reset, whose
    info is the reset's (empty).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "autoreset_mode": AutoresetMode.SAME_STEP,
        "render_modes": list(RENDER_MODES),
        "render_fps": RENDER_FPS,
    }

    def __init__(
        self,
        num_envs: int = 8,
        params: EnvParams | None = None,
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        check_render_mode(render_mode)
        taxi = taxi_options(options)
        if taxi.num_taxis != 1:
            raise ValueError(
                f"num_taxis={taxi.num_taxis}: MultiTaxiVectorEnv runs single-taxi envs; for several taxis use rmgeco.multi_taxi_parallel_env"
            )
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r}; give a positive whole number")
        self.env, default = make_env(taxi)
        self.params = default if params is None else params
        self.params_axis = _params_axis(self.params, default, num_envs)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.single_observation_space = taxi_observation_space(self.env, self.params)
        self.single_action_space = spaces.Discrete(self.env.num_actions)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._programs = _vector_programs(
            self.env, ParamsKey(self.params, self.num_envs, self.params_axis)
        )
        self._layout = Layout.of(self.env)
        self._key: jax.Array | None = None
        self._states: Any = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[HostObservation, dict[str, Any]]:
        """Reset every env; the PRNG key is drawn from ``self.np_random`` (seeded by ``seed``)."""
        super().reset(seed=seed)
        self._key, self._states, (symbolic, image) = self._programs.reset(
            seed_words(self.np_random)
        )
        image = None if image is None else np.asarray(image)
        return self._layout.observation(np.asarray(symbolic), image), {}

    def step(
        self, actions: Any
    ) -> tuple[HostObservation, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every env with ``actions`` int[num_envs]; see the class docstring for infos."""
        if self._states is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        actions = discrete_actions(actions, self.env.num_actions, self.num_envs)
        self._key, self._states, (rows, images) = self._programs.step(
            self._key, self._states, actions
        )
        rows = np.asarray(rows)
        image, final_image = (None, None) if images is None else map(np.asarray, images)
        width = self._layout.width
        out = self._layout.step(rows[:, :width], image)
        final_obs = self._layout.observation(rows[:, width:], final_image)
        infos = self._infos(out.terminated | out.truncated, out.events, out.performed_action)
        if "_final_obs" in infos:
            infos["final_obs"] = _object_rows(final_obs, infos["_final_obs"])
        return out.obs, out.reward, out.terminated, out.truncated, infos

    def _infos(self, done: np.ndarray, events: np.ndarray, performed: np.ndarray):
        """SyncVectorEnv's SAME_STEP info layout, built from whole arrays at once."""
        step_info = {"events": events, "performed_action": performed}
        infos: dict[str, Any] = {}
        if not done.all():
            infos = _masked(step_info, ~done)
        if done.any():
            infos["_final_obs"] = done
            infos["final_info"], infos["_final_info"] = _masked(step_info, done), done
        return infos

    def render(self) -> tuple[Any, ...] | None:
        """One frame per env (ANSI strings or RGB arrays), per ``render_mode``."""
        if self.render_mode is None:
            return None
        if self._states is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        frames = []
        for i in range(self.num_envs):
            state = jax.tree.map(lambda x, i=i: x[i], self._states)
            params = (
                self.params
                if self.params_axis is None
                else jax.tree.map(lambda x, i=i: x[i], self.params)
            )
            frames.append(self.env.render(state, params, self.render_mode))
        return tuple(frames)


def _masked(info: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    """Each entry zeroed where ``mask`` is False, plus its ``_key`` mask (Gymnasium's layout)."""
    out: dict[str, np.ndarray] = {}
    for key, value in info.items():
        shaped = mask.reshape(mask.shape + (1,) * (value.ndim - 1))
        out[key], out[f"_{key}"] = np.where(shaped, value, np.zeros_like(value)), mask.copy()
    return out


def _object_rows(obs: HostObservation, mask: np.ndarray) -> np.ndarray:
    """Object array: env i's observation where ``mask[i]``, else None (``final_obs`` layout)."""
    rows = np.full(mask.shape[0], None, dtype=object)
    for i in np.flatnonzero(mask):
        rows[i] = (
            {k: v[i].copy() for k, v in obs.items()} if isinstance(obs, dict) else obs[i].copy()
        )
    return rows
