"""Initial states: pinned cells where the params give them, random free cells elsewhere."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from rmgeco.envs.taxi.state import NOT_IN_TAXI, EnvState
from rmgeco.envs.taxi.types import EnvParams, TaxiConfig


def _cell_mask(cells: jax.Array, shape: tuple[int, ...]) -> jax.Array:
    """bool[R, C] with the valid (non-negative) cells of ``cells`` int32[K, 2] set."""
    valid = cells[:, 0] >= 0
    mask = jnp.zeros(shape, dtype=bool)
    return mask.at[jnp.maximum(cells[:, 0], 0), jnp.maximum(cells[:, 1], 0)].max(valid)


def place_entities(
    uniforms: jax.Array,
    free: jax.Array,
    pins: jax.Array,
    distinct: jax.Array | bool,
    avoid: jax.Array | None = None,
) -> jax.Array:
    """Cells int32[K, 2] for K entities: ``pins[k]`` where pinned, else a random free cell.

    ``uniforms`` (float[K], in [0, 1)) pick each random cell uniformly among the allowed ones;
    one draw per entity keeps resets cheap inside batched training. With ``distinct``, random
    cells avoid each other and every pinned cell. ``avoid`` (int32[K, 2], optional) is one more
    cell per entity to stay off, ``-1`` for none (a passenger's start cell, for its destination;
    its pinned destination, for its start).
    """
    num_cols = free.shape[1]
    pinned = _cell_mask(pins, free.shape)
    taken = jnp.zeros_like(free)
    cells = []
    for k in range(pins.shape[0]):
        mask = free & ~(distinct & (taken | pinned))
        if avoid is not None:
            mask &= ~_cell_mask(avoid[k : k + 1], free.shape)
        allowed = mask.ravel()
        rank = jnp.floor(uniforms[k] * allowed.sum()).astype(jnp.int32)
        flat = jnp.argmax(jnp.cumsum(allowed) > rank)
        drawn = jnp.stack([flat // num_cols, flat % num_cols]).astype(jnp.int32)
        cell = jnp.where(pins[k, 0] >= 0, pins[k], drawn)
        taken = taken.at[cell[0], cell[1]].set(True)
        cells.append(cell)
    return jnp.stack(cells)


def reset_state(config: TaxiConfig, key: jax.Array, params: EnvParams) -> EnvState:
    """A fresh state: full tanks, engines on, no passenger aboard, step counters at zero."""
    num_taxis, num_passengers = config.num_taxis, config.num_passengers
    uniforms = jax.random.uniform(key, (num_taxis + 2 * num_passengers,))
    taxi_uniforms, start_uniforms = uniforms[:num_taxis], uniforms[num_taxis:-num_passengers]
    free = ~params.blocked
    taxi_distinct = config.distinct_taxi_starts | jnp.any(params.can_collide)
    taxi_cell = place_entities(taxi_uniforms, free, params.taxi_start, taxi_distinct)
    # A random start stays off the passenger's pinned destination (they must differ).
    start = place_entities(
        start_uniforms,
        free,
        params.passenger_start,
        config.distinct_passenger_starts,
        avoid=None if config.pickup_only else params.passenger_destination,
    )
    if config.pickup_only:
        destination = jnp.full_like(start, -1)
    else:
        destination = place_entities(
            uniforms[-num_passengers:],
            free,
            params.passenger_destination,
            config.distinct_destinations,
            avoid=start,
        )
    return EnvState(
        taxi_cell=taxi_cell,
        fuel=params.max_fuel,
        engine_on=jnp.ones(num_taxis, dtype=bool),
        steps=jnp.zeros(num_taxis, dtype=jnp.int32),
        collided=jnp.zeros(num_taxis, dtype=bool),
        stuck=jnp.zeros(num_taxis, dtype=bool),
        out_of_time=jnp.zeros(num_taxis, dtype=bool),
        passenger_cell=start,
        passenger_destination=destination,
        passenger_taxi=jnp.full(num_passengers, NOT_IN_TAXI, dtype=jnp.int32),
        arrived=jnp.zeros(num_passengers, dtype=bool),
        picked_up=jnp.zeros(num_passengers, dtype=bool),
        time=jnp.zeros((), dtype=jnp.int32),
    )
