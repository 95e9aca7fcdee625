"""Labelling functions: an env state -> the vector of true propositions, in JAX.

Every setting has a proposition list fixed by the map size, the number of passengers and the
sector size (static), and a labelling function ``labels(state, params) -> bool[P]`` in that
order, pure, jittable and vmappable (over states and over params). Only taxi 0 is labelled:
the settings are single-taxi.

Propositions (``s{k}`` first, one per sector: the taxi is in sector k; see `sectors`):

- Grid Navigation (``gn``): ``on_passenger`` (the taxi is on the passenger's cell and the
  passenger is not picked up), ``picked_up`` (the passenger has been picked up).
- Apple Picking (``ap``), count-based: ``on_apple`` (the taxi is on the cell of an apple that
  is still waiting), ``picked_ge{k}`` for k = 1..N (at least k apples are picked up). Counts
  rather than one flag per apple keep the machine linear in N (one stage per count).
- Pickup and Drop-off (``pd``), per passenger p (no suffix with one passenger, ``_{p}`` with
  several): ``on_passenger`` (on its cell, waiting), ``picked_up`` (picked up at least once),
  ``carrying`` (in the taxi), ``at_destination`` (the taxi is on its destination while
  carrying it), ``delivered`` (it arrived).
- PD with fuel (``pdfc``): the PD propositions, then ``fuel_low`` (fuel <= half the tank,
  ``max_fuel // 2``: from here the taxi should plan a refuel) and ``at_station`` (the taxi is
  on a station of its own fuel type).
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.sectors import SectorSize, sector_index, sector_names
from rmgeco.envs.taxi.state import NOT_IN_TAXI, EnvState
from rmgeco.envs.taxi.types import EnvParams

LabelFn = Callable[[EnvState, EnvParams], jax.Array]
"""``labels(state, params) -> bool[P]``."""


def passenger_suffix(passenger: int, num_passengers: int) -> str:
    """``""`` with one passenger, else ``"_{p}"``: names stay short in the common case."""
    return "" if num_passengers == 1 else f"_{passenger}"


def _check_one_passenger(setting: str, num_passengers: int) -> None:
    if num_passengers != 1:
        raise ValueError(
            f"{setting}: needs exactly one passenger, got num_passengers={num_passengers}"
        )


def gn_propositions(
    num_rows: int, num_cols: int, num_passengers: int, sector_size: SectorSize
) -> tuple[str, ...]:
    """Grid Navigation: ``s0..``, ``on_passenger``, ``picked_up``."""
    _check_one_passenger("gn", num_passengers)
    return (*sector_names(num_rows, num_cols, sector_size), "on_passenger", "picked_up")


def ap_propositions(
    num_rows: int, num_cols: int, num_passengers: int, sector_size: SectorSize
) -> tuple[str, ...]:
    """Apple Picking: ``s0..``, ``on_apple``, ``picked_ge1..picked_ge{N}``."""
    counts = [f"picked_ge{k}" for k in range(1, num_passengers + 1)]
    return (*sector_names(num_rows, num_cols, sector_size), "on_apple", *counts)


PD_PASSENGER_PROPS = ("on_passenger", "picked_up", "carrying", "at_destination", "delivered")


def pd_propositions(
    num_rows: int, num_cols: int, num_passengers: int, sector_size: SectorSize
) -> tuple[str, ...]:
    """Pickup and Drop-off: ``s0..``, then the five passenger propositions per passenger."""
    per_passenger = [
        f"{name}{passenger_suffix(p, num_passengers)}"
        for p in range(num_passengers)
        for name in PD_PASSENGER_PROPS
    ]
    return (*sector_names(num_rows, num_cols, sector_size), *per_passenger)


def pdfc_propositions(
    num_rows: int, num_cols: int, num_passengers: int, sector_size: SectorSize
) -> tuple[str, ...]:
    """PD with fuel: the PD propositions, ``fuel_low``, ``at_station``."""
    pd = pd_propositions(num_rows, num_cols, num_passengers, sector_size)
    return (*pd, "fuel_low", "at_station")


def _in_sector(state: EnvState, index: np.ndarray) -> jax.Array:
    """bool[S]: one-hot sector of taxi 0 (``index`` is static: it depends on the shape only)."""
    sector = jnp.asarray(index)[state.taxi_cell[0, 0], state.taxi_cell[0, 1]]
    return jnp.arange(int(index.max()) + 1) == sector


def _on_cells(state: EnvState, cells: jax.Array) -> jax.Array:
    """bool[K]: taxi 0 stands on each of ``cells`` int[K, 2]."""
    return (cells == state.taxi_cell[0]).all(axis=1)


def _pd_passengers(state: EnvState) -> jax.Array:
    """bool[P * 5]: the PD propositions, passenger-major."""
    waiting = (state.passenger_taxi == NOT_IN_TAXI) & ~state.arrived
    carrying = state.passenger_taxi == 0
    on_destination = _on_cells(state, state.passenger_destination)
    props = [
        _on_cells(state, state.passenger_cell) & waiting,
        state.picked_up,
        carrying,
        carrying & on_destination,
        state.arrived,
    ]
    return jnp.stack(props, axis=1).reshape(-1)


def _fuel(state: EnvState, params: EnvParams) -> jax.Array:
    """bool[2]: fuel_low, at_station."""
    low = state.fuel[0] <= params.max_fuel[0] // 2
    station = params.station_type[state.taxi_cell[0, 0], state.taxi_cell[0, 1]]
    return jnp.stack([low, station == params.fuel_type[0]])


def make_labeller(
    setting: str, num_rows: int, num_cols: int, num_passengers: int, sector_size: SectorSize
) -> LabelFn:
    """The labelling function of a setting (``gn``, ``ap``, ``pd``, ``pdfc``) for this map
    size, passenger count and sector size; its output follows ``propositions(...)``."""
    index = sector_index(num_rows, num_cols, sector_size)
    if setting == "gn":
        _check_one_passenger("gn", num_passengers)

        def gn(state: EnvState, params: EnvParams) -> jax.Array:
            on = _on_cells(state, state.passenger_cell)[0] & ~state.picked_up[0]
            return jnp.concatenate([_in_sector(state, index), jnp.stack([on, state.picked_up[0]])])

        return gn
    if setting == "ap":

        def ap(state: EnvState, params: EnvParams) -> jax.Array:
            on_apple = (_on_cells(state, state.passenger_cell) & ~state.picked_up).any()
            picked = state.picked_up.sum() >= jnp.arange(1, num_passengers + 1)
            return jnp.concatenate([_in_sector(state, index), on_apple[None], picked])

        return ap
    if setting == "pd":
        return lambda state, params: jnp.concatenate(
            [_in_sector(state, index), _pd_passengers(state)]
        )
    if setting == "pdfc":
        return lambda state, params: jnp.concatenate(
            [_in_sector(state, index), _pd_passengers(state), _fuel(state, params)]
        )
    raise ValueError(f"setting {setting!r}; allowed: 'gn', 'ap', 'pd', 'pdfc'")


PROPOSITIONS: dict[str, Callable[[int, int, int, SectorSize], tuple[str, ...]]] = {
    "gn": gn_propositions,
    "ap": ap_propositions,
    "pd": pd_propositions,
    "pdfc": pdfc_propositions,
}


def propositions(
    setting: str, num_rows: int, num_cols: int, num_passengers: int, sector_size: SectorSize
) -> tuple[str, ...]:
    """The proposition names of a setting, in label-vector order."""
    if setting not in PROPOSITIONS:
        raise ValueError(f"setting {setting!r}; allowed: {', '.join(map(repr, PROPOSITIONS))}")
    return PROPOSITIONS[setting](num_rows, num_cols, num_passengers, sector_size)


def true_propositions(names: tuple[str, ...], label: jax.Array | np.ndarray) -> set[str]:
    """The names of the true entries of one label vector (for the Python reward machine)."""
    values = np.asarray(label).tolist()
    return {name for name, value in zip(names, values, strict=True) if value}
