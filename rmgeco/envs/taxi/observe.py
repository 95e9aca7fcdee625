"""Observations: symbolic vectors (the original's layout), images, or both.

Symbolic layout for taxi ``i`` (only the parts that apply): its row, col, (fuel), (engine on),
(is dead); then the same fields of every other taxi when ``can_see_other_taxi_info``; then per
passenger: (row, col) and, when ``pickup_only``, a picked-up flag (in a taxi now), otherwise
(destination row, col), an arrived flag and one in-taxi flag per taxi. Parentheses mark parts
that exist only with the matching option; ``observe_passenger_cells`` and
``observe_destinations`` leave the passenger cells or destinations out.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.render import field_of_view, render_rgb
from rmgeco.envs.taxi.state import NOT_IN_TAXI, EnvState
from rmgeco.envs.taxi.types import UNLIMITED, EnvParams, ObservationType, TaxiConfig


def _taxi_fields(config: TaxiConfig) -> list[str]:
    fields = ["row", "col"]
    fields += ["fuel"] if config.has_fuel else []
    fields += ["engine_on"] if config.has_engine_control else []
    fields += ["is_dead"] if config.observe_is_dead else []
    return fields


def _passenger_fields(config: TaxiConfig) -> list[str]:
    fields = ["row", "col"] if config.observe_passenger_cells else []
    if config.pickup_only:
        return [*fields, "picked_up"]
    fields += ["destination_row", "destination_col"] if config.observe_destinations else []
    return fields + ["arrived"] + [f"in_taxi{t}" for t in range(config.num_taxis)]


def observation_meanings(config: TaxiConfig, taxi: int = 0) -> list[str]:
    """Name of every entry of taxi ``taxi``'s symbolic observation, in order."""
    names = [f"taxi_{field}" for field in _taxi_fields(config)]
    if config.can_see_other_taxi_info:
        others = [t for t in range(config.num_taxis) if t != taxi]
        names += [f"taxi{t}_{field}" for t in others for field in _taxi_fields(config)]
    passengers = range(config.num_passengers)
    return names + [
        f"passenger{p}_{field}" for p in passengers for field in _passenger_fields(config)
    ]


def symbolic_bounds(config: TaxiConfig, max_fuel: int) -> tuple[np.ndarray, np.ndarray]:
    """Inclusive (low, high) of every symbolic entry, for observation spaces."""
    meanings = observation_meanings(config)
    high = []
    for name in meanings:
        if name.endswith("row"):
            high.append(config.num_rows - 1)
        elif name.endswith("col"):
            high.append(config.num_cols - 1)
        elif name.endswith("fuel"):
            high.append(min(max_fuel, UNLIMITED))
        else:
            high.append(1)
    return np.zeros(len(meanings), dtype=np.int64), np.asarray(high, dtype=np.int64)


def _taxi_values(config: TaxiConfig, state: EnvState) -> jax.Array:
    """int32[T, F]: the taxi fields of every taxi."""
    values = [state.taxi_cell[:, 0], state.taxi_cell[:, 1]]
    values += [state.fuel] if config.has_fuel else []
    values += [state.engine_on] if config.has_engine_control else []
    values += [state.dead] if config.observe_is_dead else []
    return jnp.stack([v.astype(jnp.int32) for v in values], axis=1)


def _passenger_values(config: TaxiConfig, state: EnvState) -> jax.Array:
    """int32[P * F]: the passenger fields, passenger after passenger."""
    in_taxi = state.passenger_taxi != NOT_IN_TAXI
    values = (
        [state.passenger_cell[:, 0], state.passenger_cell[:, 1]]
        if config.observe_passenger_cells
        else []
    )
    if config.pickup_only:
        values.append(in_taxi)
    else:
        if config.observe_destinations:
            values += [state.passenger_destination[:, 0], state.passenger_destination[:, 1]]
        values.append(state.arrived)
        values += [state.passenger_taxi == t for t in range(config.num_taxis)]
    return jnp.stack([v.astype(jnp.int32) for v in values], axis=1).reshape(-1)


def symbolic(config: TaxiConfig, state: EnvState) -> jax.Array:
    """int32[T, D]: every taxi's symbolic observation."""
    taxis = _taxi_values(config, state)
    passengers = _passenger_values(config, state)
    rows = []
    for t in range(config.num_taxis):
        parts = [taxis[t]]
        if config.can_see_other_taxi_info:
            parts += [taxis[o] for o in range(config.num_taxis) if o != t]
        rows.append(jnp.concatenate([*parts, passengers]))
    return jnp.stack(rows)


def image(config: TaxiConfig, state: EnvState, params: EnvParams) -> jax.Array:
    """uint8[T, H, W, 3]: the whole map, or each taxi's field-of-view window."""
    picture = render_rgb(config, state, params)
    if config.field_of_view is None:
        return jnp.broadcast_to(picture, (config.num_taxis, *picture.shape))
    return jnp.stack(
        [field_of_view(config, picture, state.taxi_cell[t]) for t in range(config.num_taxis)]
    )


def observe(
    config: TaxiConfig, state: EnvState, params: EnvParams
) -> jax.Array | dict[str, jax.Array]:
    """Every taxi's observation, of the configured type (leading axis: taxis)."""
    if config.observation_type == ObservationType.SYMBOLIC:
        return symbolic(config, state)
    if config.observation_type == ObservationType.IMAGE:
        return image(config, state, params)
    return {"symbolic": symbolic(config, state), "image": image(config, state, params)}
