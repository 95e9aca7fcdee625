"""Options -> (static config, params), with errors that name the option and the bad value."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.maps import FUEL_TYPES, MapArrays, MapError, parse_map, resolve_map
from rmgeco.envs.taxi.options import Cell, TaxiOptions, check_options
from rmgeco.envs.taxi.types import (
    DEFAULT_REWARDS,
    EVENT_NAMES,
    PICKUP_ONLY_REWARDS,
    RANDOM_CELL,
    UNLIMITED,
    EnvParams,
    ObservationType,
    TaxiConfig,
)


def _per_taxi(name: str, value: Any, num_taxis: int) -> list[Any]:
    if isinstance(value, list | tuple):
        if len(value) != num_taxis:
            raise ValueError(
                f"{name}: got {len(value)} values for {num_taxis} taxis; give one value or one per taxi"
            )
        return list(value)
    return [value] * num_taxis


def _shared(name: str, value: Any, num_taxis: int) -> Any:
    values = _per_taxi(name, value, num_taxis)
    if any(v != values[0] for v in values):
        raise ValueError(
            f"{name}: per-taxi values {values} differ; all taxis share one action space and one observation layout, so give one value"
        )
    return values[0]


def _limit(values: list[float | None]) -> np.ndarray:
    """Checked limits (`check_options`) as int32; None and math.inf are unlimited."""
    limits = [UNLIMITED if v is None or v == math.inf else int(v) for v in values]
    return np.asarray(limits, dtype=np.int32)


def _cells(name: str, cells: Sequence[Cell] | None, count: int, arrays: MapArrays) -> np.ndarray:
    if cells is None:
        return np.full((count, 2), RANDOM_CELL, dtype=np.int32)
    if len(cells) != count:
        raise ValueError(
            f"{name}: got {len(cells)} cells for {count} entities; give one (row, col) or None each"
        )
    out = np.full((count, 2), RANDOM_CELL, dtype=np.int32)
    num_rows, num_cols = arrays.shape
    for k, cell in enumerate(cells):  # each None or two ints (`check_options`)
        if cell is None or tuple(cell) == (RANDOM_CELL, RANDOM_CELL):
            continue
        row, col = (int(v) for v in cell)
        if not (0 <= row < num_rows and 0 <= col < num_cols):
            raise ValueError(f"{name}[{k}]: cell {cell} is outside the {num_rows}x{num_cols} map")
        if arrays.blocked[row, col]:
            raise ValueError(f"{name}[{k}]: cell {cell} is an X (blocked) cell; pick a free cell")
        out[k] = (row, col)
    return out


def _reward_rows(options: TaxiOptions) -> np.ndarray:
    default = PICKUP_ONLY_REWARDS if options.pickup_only else DEFAULT_REWARDS
    rows = []
    for table in _per_taxi("reward_table", options.reward_table, options.num_taxis):
        merged = {**default, **(table or {})}  # known events, finite values: `check_options`
        rows.append([float(merged.get(name, 0.0)) for name in EVENT_NAMES])
    return np.asarray(rows, dtype=np.float32)


def _noise_rows(options: TaxiOptions, action_names: list[str]) -> np.ndarray:
    """float32[T, A, A]: P(performed | desired); identity where nothing is given."""
    num_actions = len(action_names)
    rows = []
    for spec in _per_taxi("stochastic_actions", options.stochastic_actions, options.num_taxis):
        matrix = np.eye(num_actions, dtype=np.float64)
        for desired, outcomes in (spec or {}).items():
            for name in (desired, *outcomes):
                if name not in action_names:
                    raise ValueError(
                        f"stochastic_actions: unknown action {name!r}; actions are: {', '.join(action_names)}"
                    )
            total = sum(outcomes.values())
            if abs(total - 1.0) > 1e-6 or any(p < 0 for p in outcomes.values()):
                raise ValueError(
                    f"stochastic_actions[{desired!r}]: probabilities {dict(outcomes)} must be >= 0 and sum to 1 (they sum to {total:g})"
                )
            row = np.zeros(num_actions)
            for name, prob in outcomes.items():
                row[action_names.index(name)] = prob
            matrix[action_names.index(desired)] = row
        rows.append(matrix)
    return np.asarray(rows, dtype=np.float32)


def _ranks(name: str, order: Sequence[int], num_passengers: int) -> np.ndarray:
    ranks = np.full(num_passengers, -1, dtype=np.int32)
    for position, passenger in enumerate(order):
        if not 0 <= passenger < num_passengers or ranks[passenger] >= 0:
            raise ValueError(
                f"{name}: {list(order)} must list distinct passenger indices in 0..{num_passengers - 1}"
            )
        ranks[passenger] = position
    return ranks


def _fuel_types(values: list[str]) -> np.ndarray:
    return np.asarray([FUEL_TYPES[v] for v in values], dtype=np.int32)


def _static_config(
    options: TaxiOptions, arrays: MapArrays, limits: dict[str, np.ndarray]
) -> TaxiConfig:
    t = options.num_taxis
    observation = _shared("observation_type", options.observation_type, t)
    view = _shared("field_of_view", options.field_of_view, t)
    can_collide = np.asarray(_per_taxi("can_collide", options.can_collide, t), dtype=bool)
    can_die = (
        (can_collide.sum() > 1)
        or (limits["fuel"] < UNLIMITED).any()
        or (limits["steps"] < UNLIMITED).any()
    )
    return TaxiConfig(
        num_rows=arrays.shape[0],
        num_cols=arrays.shape[1],
        num_taxis=t,
        num_passengers=options.num_passengers,
        pickup_only=options.pickup_only,
        has_standby_action=bool(_shared("has_standby_action", options.has_standby_action, t)),
        has_engine_control=bool(_shared("has_engine_control", options.has_engine_control, t)),
        has_fuel=bool((limits["fuel"] < UNLIMITED).any()),
        specify_passenger_pickup=bool(
            _shared("specify_passenger_pickup", options.specify_passenger_pickup, t)
        ),
        specify_passenger_dropoff=bool(
            _shared("specify_passenger_dropoff", options.specify_passenger_dropoff, t)
        ),
        stochastic_actions=options.stochastic_actions is not None,
        distinct_taxi_starts=options.distinct_taxi_starts,
        distinct_passenger_starts=options.distinct_passenger_starts,
        distinct_destinations=options.distinct_destinations,
        observation_type=ObservationType(observation),
        can_see_other_taxi_info=bool(
            _shared("can_see_other_taxi_info", options.can_see_other_taxi_info, t)
        ),
        observe_is_dead=bool(can_die),
        observe_passenger_cells=options.observe_passenger_cells,
        observe_destinations=options.observe_destinations,
        field_of_view=None if view is None else int(view),
        cell_pixels=options.cell_pixels,
    )


def _check_counts(options: TaxiOptions, arrays: MapArrays) -> None:
    free = len(arrays.free_cells)
    needed = max(options.num_taxis, options.num_passengers + (0 if options.pickup_only else 1))
    if needed > free:
        raise ValueError(
            f"num_taxis={options.num_taxis}, num_passengers={options.num_passengers}: the map has {free} free cells, too few for {options.num_taxis} taxis and {options.num_passengers} passengers"
        )


def _check_pins(name: str, cells: np.ndarray, distinct: bool) -> None:
    pinned = [tuple(c) for c in cells.tolist() if c[0] >= 0]
    if distinct and len(set(pinned)) < len(pinned):
        raise ValueError(
            f"{name}: pinned cells {pinned} repeat a cell, but distinct cells are required"
        )


def domain_arrays(domain_map: Any) -> MapArrays:
    """The parsed ``domain_map`` option (a name or rows); MapError naming the option."""
    try:
        return parse_map(resolve_map(domain_map))
    except MapError as error:
        raise MapError(f"domain_map: {error}") from None


def build(options: TaxiOptions) -> tuple[TaxiConfig, EnvParams]:
    """Validate the options; return the static config and the params of one context.

    Raises ValueError (MapError for the map) naming the option, the bad value and what is
    allowed.
    """
    check_options(options)
    arrays = domain_arrays(options.domain_map)
    _check_counts(options, arrays)
    t, p = options.num_taxis, options.num_passengers
    limits = {
        "steps": _limit(_per_taxi("max_steps", options.max_steps, t)),
        "capacity": _limit(_per_taxi("max_capacity", options.max_capacity, t)),
        "fuel": _limit(_per_taxi("max_fuel", options.max_fuel, t)),
    }
    config = _static_config(options, arrays, limits)
    can_collide = np.asarray(_per_taxi("can_collide", options.can_collide, t), dtype=bool)
    can_collide &= can_collide.sum() > 1  # one collidable taxi cannot collide with anything
    engine_off = np.asarray(
        _per_taxi("engine_off_on_empty_tank", options.engine_off_on_empty_tank, t), dtype=bool
    )
    taxi_start = _cells("taxi_start_cells", options.taxi_start_cells, t, arrays)
    start = _cells("passenger_start_cells", options.passenger_start_cells, p, arrays)
    destination = _cells("passenger_destinations", options.passenger_destinations, p, arrays)
    _check_pins(
        "taxi_start_cells", taxi_start, options.distinct_taxi_starts or bool(can_collide.any())
    )
    _check_pins("passenger_start_cells", start, options.distinct_passenger_starts)
    _check_pins("passenger_destinations", destination, options.distinct_destinations)
    for k in range(p):
        if start[k, 0] >= 0 and (start[k] == destination[k]).all():
            raise ValueError(
                f"passenger_start_cells[{k}] and passenger_destinations[{k}]: passenger {k} has start and destination both {tuple(int(v) for v in start[k])}; they must differ"
            )
    params = EnvParams(
        blocked=jnp.asarray(arrays.blocked),
        wall_east=jnp.asarray(arrays.wall_east),
        station_type=jnp.asarray(arrays.station_type),
        taxi_start=jnp.asarray(taxi_start),
        passenger_start=jnp.asarray(start),
        passenger_destination=jnp.asarray(destination),
        reward_table=jnp.asarray(_reward_rows(options)),
        action_noise=jnp.asarray(_noise_rows(options, config.action_names())),
        max_steps=jnp.asarray(limits["steps"]),
        max_capacity=jnp.asarray(limits["capacity"]),
        max_fuel=jnp.asarray(limits["fuel"]),
        fuel_type=jnp.asarray(_fuel_types(_per_taxi("fuel_type", options.fuel_type, t))),
        can_collide=jnp.asarray(can_collide),
        passenger_fumble=jnp.asarray(
            _per_taxi("passenger_fumble", options.passenger_fumble, t), dtype=bool
        ),
        engine_off_on_empty_tank=jnp.asarray(engine_off & config.has_engine_control),
        can_refuel_without_fuel=jnp.asarray(
            _per_taxi("can_refuel_without_fuel", options.can_refuel_without_fuel, t), dtype=bool
        ),
        pickup_rank=jnp.asarray(_ranks("pickup_order", options.pickup_order, p)),
        dropoff_rank=jnp.asarray(_ranks("dropoff_order", options.dropoff_order, p)),
        no_intermediate_dropoff=jnp.asarray(options.no_intermediate_dropoff),
        intermediate_dropoff_reward_by_distance=jnp.asarray(
            options.intermediate_dropoff_reward_by_distance
        ),
    )
    return config, params
