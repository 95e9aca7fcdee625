"""The host bridge the Gymnasium, vector and PettingZoo adapters share.

Observation spaces, jitted reset/step programs that close over one context's params, and the
packing that brings a whole step back to the host as one int32 array (one transfer instead of
one per field).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, NamedTuple

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from rmgeco.envs.adapter_support import ParamsKey
from rmgeco.envs.taxi.multi_taxi import MultiTaxi
from rmgeco.envs.taxi.observe import symbolic_bounds
from rmgeco.envs.taxi.types import EVENT_NAMES, NUM_EVENTS, EnvParams, ObservationType, TaxiConfig

HostObservation = np.ndarray | dict[str, np.ndarray]


# ---------------------------------------------------------------------------------------------
# Spaces
# ---------------------------------------------------------------------------------------------


def image_shape(config: TaxiConfig) -> tuple[int, int, int]:
    """(H, W, 3) of one taxi's image observation."""
    rows = config.field_of_view or config.num_rows
    cols = config.field_of_view or config.num_cols
    return rows * config.cell_pixels, cols * config.cell_pixels, 3


def observation_space(env: MultiTaxi, params: EnvParams) -> spaces.Space:
    """One taxi's observation space; ``params`` may be batched (the largest tank bounds fuel).

    The symbolic part is ``MultiDiscrete`` with ``nvec = high + 1`` per entry, as the original
    declares it, so clients that one-hot ``MultiDiscrete`` observations (SB3, Gymnasium's
    ``flatten``) treat them as they did the original's; its dtype is the observation's int32.
    """
    config = env.config
    _, high = symbolic_bounds(config, int(np.max(np.asarray(params.max_fuel))))  # low is all 0
    symbolic = spaces.MultiDiscrete((high + 1).astype(np.int32), dtype=np.int32)
    image = spaces.Box(0, 255, image_shape(config), dtype=np.uint8)
    if config.observation_type == ObservationType.SYMBOLIC:
        return symbolic
    if config.observation_type == ObservationType.IMAGE:
        return image
    return spaces.Dict({"symbolic": symbolic, "image": image})


# ---------------------------------------------------------------------------------------------
# Packing a step into one int32 array per taxi
# ---------------------------------------------------------------------------------------------


def split_observation(
    config: TaxiConfig, obs: jax.Array | dict[str, jax.Array]
) -> tuple[jax.Array, jax.Array | None]:
    """(symbolic int32[..., D], image uint8[..., H, W, 3] or None); D is 0 for image obs."""
    if isinstance(obs, dict):
        return obs["symbolic"], obs["image"]
    if config.observation_type == ObservationType.IMAGE:
        return jnp.zeros((*obs.shape[:-3], 0), dtype=jnp.int32), obs
    return obs, None


def pack_step(
    config: TaxiConfig,
    obs: jax.Array | dict[str, jax.Array],
    reward: jax.Array,
    terminated: jax.Array,
    truncated: jax.Array,
    info: dict[str, jax.Array],
) -> tuple[jax.Array, jax.Array | None]:
    """int32[..., T, K] rows (see :class:`Layout`) and the image part of the observation.

    Leading batch axes are allowed: ``reward`` is [..., T] and the flags are [...].
    """
    symbolic, image = split_observation(config, obs)
    flag = lambda x: jnp.broadcast_to(x[..., None], reward.shape)[..., None]  # noqa: E731
    columns = [
        symbolic,
        jax.lax.bitcast_convert_type(reward.astype(jnp.float32), jnp.int32)[..., None],
        flag(terminated),
        flag(truncated),
        info["events"],
        info["performed_action"][..., None],
    ]
    return jnp.concatenate([c.astype(jnp.int32) for c in columns], axis=-1), image


class HostStep(NamedTuple):
    """One step on the host, numpy arrays with the leading axes of the packed rows."""

    obs: HostObservation
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    events: np.ndarray  # bool[..., NUM_EVENTS]
    performed_action: np.ndarray


@dataclass(frozen=True)
class Layout:
    """Unpacks rows of :func:`pack_step`: symbolic obs (D), reward bits, terminated,
    truncated, one flag per event, performed action."""

    observation_type: ObservationType
    symbolic_dim: int

    @classmethod
    def of(cls, env: MultiTaxi) -> Layout:
        """The layout of ``env``'s packed rows."""
        config = env.config
        has_symbolic = config.observation_type != ObservationType.IMAGE
        return cls(config.observation_type, len(env.observation_meanings()) if has_symbolic else 0)

    @property
    def width(self) -> int:
        """K, the number of int32 entries of one packed row."""
        return self.symbolic_dim + 4 + NUM_EVENTS

    def observation(self, symbolic: np.ndarray, image: np.ndarray | None) -> HostObservation:
        """The observation of the configured type from its symbolic and image parts."""
        if self.observation_type == ObservationType.SYMBOLIC:
            return symbolic
        assert image is not None
        if self.observation_type == ObservationType.IMAGE:
            return image
        return {"symbolic": symbolic, "image": image}

    def step(self, rows: np.ndarray, image: np.ndarray | None) -> HostStep:
        """Host views of the fields of packed rows int32[..., K]."""
        d = self.symbolic_dim
        return HostStep(
            obs=self.observation(rows[..., :d], image),
            reward=rows[..., d : d + 1].view(np.float32)[..., 0],
            terminated=rows[..., d + 1] != 0,
            truncated=rows[..., d + 2] != 0,
            events=rows[..., d + 3 : d + 3 + NUM_EVENTS] != 0,
            performed_action=rows[..., d + 3 + NUM_EVENTS],
        )


_EVENT_NAME_ARRAY = np.asarray(EVENT_NAMES, dtype=object)


def event_names(flags: np.ndarray) -> list[str]:
    """Names of the set flags of one taxi's bool[NUM_EVENTS] events."""
    return _EVENT_NAME_ARRAY[flags].tolist()


def to_host(image: jax.Array | None) -> np.ndarray | None:
    """``image`` as a numpy array (one transfer), or None."""
    return None if image is None else np.asarray(image)


# ---------------------------------------------------------------------------------------------
# Jitted programs, shared by every adapter instance of the same config and params
# ---------------------------------------------------------------------------------------------


def key_from_words(words: jax.Array) -> jax.Array:
    """A PRNG key from two uint32 words (``jax.random.key`` alone keeps only 32 bits)."""
    return jax.random.fold_in(jax.random.key(words[0]), words[1])


def split_raw(raw: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Split a key kept as raw key data: (next raw key data, a typed subkey).

    Adapters hold raw key data because a typed key returned by a jitted call is rebuilt and
    checked in Python on every call, which costs more than the whole step of a small map.
    """
    rng, sub = jax.random.split(jax.random.wrap_key_data(raw))
    return jax.random.key_data(rng), sub


class Programs(NamedTuple):
    """``reset(words) -> (raw_key, state, (symbolic, image))`` and
    ``step(raw_key, state, actions) -> (raw_key, state, (rows, image))``; the key is split
    inside."""

    reset: Any
    step: Any


@functools.lru_cache(maxsize=32)
def _programs(env: MultiTaxi, key: ParamsKey) -> Programs:
    params = key.params
    config = env.config

    def reset(words: jax.Array):
        rng, sub = jax.random.split(key_from_words(words))
        obs, state = env.reset(sub, params)
        return jax.random.key_data(rng), state, split_observation(config, obs)

    def step(rng: jax.Array, state: Any, actions: jax.Array):
        rng, sub = split_raw(rng)
        obs, state, reward, terminated, truncated, info = env.step(sub, state, actions, params)
        return rng, state, pack_step(config, obs, reward, terminated, truncated, info)

    return Programs(jax.jit(reset), jax.jit(step))


def programs(env: MultiTaxi, params: EnvParams) -> Programs:
    """Jitted reset and step of every taxi for one context (params are compile-time constants)."""
    return _programs(env, ParamsKey(params))


def seed_words(rng: np.random.Generator) -> np.ndarray:
    """Two uint32 words drawn from a numpy generator, to seed a jitted reset."""
    return rng.integers(0, 2**32, size=2, dtype=np.uint32)


def render_state(env: MultiTaxi, state: Any, params: EnvParams, mode: str | None):
    """``env.render`` of the state in ``mode``; None without a mode."""
    if mode is None:
        return None
    if state is None:
        raise gym.error.ResetNeeded("call reset() before render()")
    return env.render(state, params, mode)
