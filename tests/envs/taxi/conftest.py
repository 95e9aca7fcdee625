"""Shared helpers for the env tests: small maps, jitted step/reset, scenario runs.

``jax.jit`` is applied once to the unbound ``MultiTaxi.step`` / ``reset`` with the env as a
static argument, so every env of equal static config (map shape, action set, ...) reuses one
compiled program; options that only change params (rewards, limits, orders, pins) are free.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.multi_taxi import MultiTaxi, make_env
from rmgeco.envs.taxi.state import NOT_IN_TAXI, EnvState
from rmgeco.envs.taxi.types import EnvParams, Event

# 3 x 4 cells: G station at (0, 0), a wall between (0, 1) and (0, 2), X at (2, 2), F at (2, 3).
MAP_A = [
    "+-------+",
    "|G: | : |",
    "| : : : |",
    "| : :X:F|",
    "+-------+",
]

STEP = jax.jit(MultiTaxi.step, static_argnums=0)
RESET = jax.jit(MultiTaxi.reset, static_argnums=0)
KEY = jax.random.key(0)


class Outcome(NamedTuple):
    """One step's result, pulled to the host."""

    state: EnvState
    reward: np.ndarray  # float32[T]
    terminated: bool
    truncated: bool
    events: np.ndarray  # bool[T, NUM_EVENTS]
    info: dict[str, np.ndarray]

    def happened(self, taxi: int = 0) -> set[Event]:
        """The events flagged for ``taxi``."""
        return {Event(int(e)) for e in np.flatnonzero(self.events[taxi])}


def env_on(domain_map: Sequence[str] | str = tuple(MAP_A), **options: Any):
    """``make_env`` on MAP_A (or another map) with one passenger pinned unless given."""
    return make_env(
        domain_map=domain_map if isinstance(domain_map, str) else list(domain_map), **options
    )


def scenario(env: MultiTaxi, params: EnvParams, **fields: Any) -> EnvState:
    """A fresh state built from the pinned cells of ``params``, then ``fields`` replaced.

    Unpinned cells default to (0, 0); pass them in ``fields`` (lists are turned into arrays).
    """
    config = env.config
    passenger_start = jnp.maximum(params.passenger_start, 0)
    destination = jnp.maximum(params.passenger_destination, 0)
    if config.pickup_only:
        destination = jnp.full_like(destination, -1)
    state = EnvState(
        taxi_cell=jnp.maximum(params.taxi_start, 0),
        fuel=params.max_fuel,
        engine_on=jnp.ones(config.num_taxis, dtype=bool),
        steps=jnp.zeros(config.num_taxis, dtype=jnp.int32),
        collided=jnp.zeros(config.num_taxis, dtype=bool),
        stuck=jnp.zeros(config.num_taxis, dtype=bool),
        out_of_time=jnp.zeros(config.num_taxis, dtype=bool),
        passenger_cell=passenger_start,
        passenger_destination=destination,
        passenger_taxi=jnp.full(config.num_passengers, NOT_IN_TAXI, dtype=jnp.int32),
        arrived=jnp.zeros(config.num_passengers, dtype=bool),
        picked_up=jnp.zeros(config.num_passengers, dtype=bool),
        time=jnp.zeros((), dtype=jnp.int32),
    )
    current = {name: getattr(state, name) for name in fields}
    cast = {
        name: jnp.asarray(value, dtype=current[name].dtype).reshape(current[name].shape)
        for name, value in fields.items()
    }
    return state.replace(**cast)


def action_ids(env: MultiTaxi, action: str | int | Sequence[str | int]) -> jax.Array:
    """Action names (one, or one per taxi) as an int32[T] array."""
    names = env.action_names()
    items = [action] if isinstance(action, str | int) else list(action)
    ids = [names.index(a) if isinstance(a, str) else int(a) for a in items]
    return jnp.asarray(np.broadcast_to(ids, (env.config.num_taxis,)), dtype=jnp.int32)


def step(env: MultiTaxi, params: EnvParams, state: EnvState, action: Any, key=KEY) -> Outcome:
    """One jitted ``env.step`` with actions given by name."""
    _, state, reward, terminated, truncated, info = STEP(
        env, key, state, action_ids(env, action), params
    )
    host = {k: np.asarray(v) for k, v in info.items()}
    return Outcome(
        state, np.asarray(reward), bool(terminated), bool(truncated), host["events"], host
    )


def run(env: MultiTaxi, params: EnvParams, state: EnvState, actions: Sequence[Any]):
    """Step through ``actions`` (one entry per step); the outcome of every step."""
    outcomes = []
    for action in actions:
        outcome = step(env, params, state, action)
        outcomes.append(outcome)
        state = outcome.state
    return outcomes


def cells(array: jax.Array) -> list[tuple[int, int]]:
    """int[K, 2] cells as a list of tuples."""
    return [(int(r), int(c)) for r, c in np.asarray(array).tolist()]
