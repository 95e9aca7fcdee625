"""Every option of the original Multi-Taxi environment, as one frozen dataclass.

Per-taxi options take one value for all taxis or a list with one value per taxi. Options that
define the action set or the observation layout (standby, engine control, passenger-specific
pickup / dropoff, observation type, other-taxi info, field of view) must be the same for every
taxi, since all taxis share one action space and one observation layout here.
`check_options` checks each value's type and range; `rmgeco.envs.taxi.build.build` validates the
options against the map into a static config and params.
"""

from __future__ import annotations

import math
import numbers
import reprlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rmgeco.envs.taxi.maps import FUEL_TYPES, MAX_COLS, MAX_ROWS
from rmgeco.envs.taxi.types import EVENT_NAMES, UNLIMITED, ObservationType

Cell = tuple[int, int] | None


@dataclass(frozen=True)
class TaxiOptions:
    """Options of the Multi-Taxi world (defaults as in the original, version 0.5.0)."""

    num_taxis: int = 1
    """Number of taxis."""
    num_passengers: int = 1
    """Number of passengers."""
    domain_map: str | Sequence[str] = "DEFAULT_MAP"
    """A built-in map name (see `rmgeco.envs.taxi.maps.map_names()`) or the ASCII rows of a map."""
    pickup_only: bool = False
    """The objective is to pick every passenger up; there is no dropoff action."""
    no_intermediate_dropoff: bool = False
    """A dropoff away from the passenger's destination is refused (a bad dropoff)."""
    intermediate_dropoff_reward_by_distance: bool = False
    """An intermediate dropoff pays minus the Manhattan distance to the destination."""
    pickup_order: Sequence[int] = ()
    """Passenger indices that must be picked up in this order (others at any time)."""
    dropoff_order: Sequence[int] = ()
    """Passenger indices that must arrive in this order (others at any time)."""
    distinct_taxi_starts: bool = True
    """Random taxi start cells differ from each other (always, when taxis can collide)."""
    distinct_passenger_starts: bool = True
    """Random passenger start cells differ from each other."""
    distinct_destinations: bool = True
    """Random passenger destinations differ from each other."""
    taxi_start_cells: Sequence[Cell] | None = None
    """Per taxi, a pinned start cell (row, col) or None for a random one at every reset."""
    passenger_start_cells: Sequence[Cell] | None = None
    """Per passenger, a pinned start cell or None for random."""
    passenger_destinations: Sequence[Cell] | None = None
    """Per passenger, a pinned destination or None for random (never its start cell)."""
    max_steps: float | Sequence[float] = math.inf
    """Per taxi: actions before the taxi is out of time (the episode is then truncated)."""
    max_capacity: float | Sequence[float] = math.inf
    """Per taxi: passengers it can carry at once."""
    max_fuel: float | Sequence[float] = math.inf
    """Per taxi: tank size; finite fuel adds the refuel action and the fuel observation."""
    fuel_type: str | Sequence[str] = "F"
    """Per taxi: the station type it refuels at, 'F' or 'G'."""
    has_standby_action: bool | Sequence[bool] = False
    """Add the standby action (do nothing)."""
    has_engine_control: bool | Sequence[bool] = False
    """Add engine_on and engine_off actions; a taxi with the engine off cannot move."""
    engine_off_on_empty_tank: bool | Sequence[bool] = False
    """Per taxi: the engine turns off when the tank runs empty (needs engine control)."""
    can_refuel_without_fuel: bool | Sequence[bool] = False
    """Per taxi: an empty taxi on its own station type is not dead and may refuel."""
    can_collide: bool | Sequence[bool] = False
    """Per taxi: collidable taxis on one cell (or swapping cells) both die."""
    passenger_fumble: bool | Sequence[bool] = False
    """Per taxi: when the taxi dies, its passengers are dropped where it stands."""
    specify_passenger_pickup: bool | Sequence[bool] = False
    """One pickup action per passenger (pickup0, pickup1, ...) instead of a generic one."""
    specify_passenger_dropoff: bool | Sequence[bool] = False
    """One dropoff action per passenger instead of a generic one."""
    reward_table: Mapping[str, float] | Sequence[Mapping[str, float]] | None = None
    """Per taxi: rewards by event name, merged over the default table."""
    stochastic_actions: (
        Mapping[str, Mapping[str, float]] | Sequence[Mapping[str, Mapping[str, float]]] | None
    ) = None
    """Per taxi: {desired: {actual: probability}}; each row must sum to 1."""
    observation_type: str | Sequence[str] = "symbolic"
    """'symbolic', 'image' or 'mixed' (a dict of both)."""
    can_see_other_taxi_info: bool | Sequence[bool] = False
    """Symbolic observations also hold every other taxi's fields."""
    field_of_view: int | Sequence[int | None] | None = None
    """Image observations show this many cells square around the taxi (None: the whole map)."""
    observe_passenger_cells: bool = True
    """Put the passengers' cells in the symbolic observation."""
    observe_destinations: bool = True
    """Put the passengers' destinations in the symbolic observation."""
    cell_pixels: int = 8
    """Pixels per cell side in images and rgb_array renders."""


# ---------------------------------------------------------------- checks of each value

MIN_CELL_PIXELS, MAX_CELL_PIXELS = 4, 64
"""Allowed ``cell_pixels`` (at 64, a 100 x 100 map renders 6400 x 6400 pixels)."""
MAX_FIELD_OF_VIEW = 2 * max(MAX_ROWS, MAX_COLS) + 1
"""Largest ``field_of_view``: a wider window over any allowed map only adds black."""
MAX_REWARD = float(np.finfo(np.float32).max)
"""Largest reward magnitude: rewards are float32, larger values would become infinite."""
MAX_LIMIT = UNLIMITED - 1
"""Largest finite ``max_steps`` / ``max_capacity`` / ``max_fuel`` (int32-safe)."""

FLAGS = ("pickup_only", "no_intermediate_dropoff", "intermediate_dropoff_reward_by_distance",
         "distinct_taxi_starts", "distinct_passenger_starts", "distinct_destinations",
         "observe_passenger_cells", "observe_destinations")  # fmt: skip
PER_TAXI_FLAGS = ("has_standby_action", "has_engine_control", "engine_off_on_empty_tank",
                  "can_refuel_without_fuel", "can_collide", "passenger_fumble",
                  "specify_passenger_pickup", "specify_passenger_dropoff",
                  "can_see_other_taxi_info")  # fmt: skip
LIMITS = ("max_steps", "max_capacity", "max_fuel")
CELL_LISTS = ("taxi_start_cells", "passenger_start_cells", "passenger_destinations")


_show = reprlib.repr  # a bad value in a message, cut short


def is_int(value: object) -> bool:
    """A whole number of an integer type (Python or NumPy); bool is not one."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_real(value: object) -> bool:
    """A real number (int or float, Python or NumPy); bool is not one."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def per_taxi(name: str, value: Any) -> list[tuple[str, Any]]:
    """(label, value) of each entry of a per-taxi option: ``name[k]`` for a list's entries."""
    if isinstance(value, list | tuple):
        return [(f"{name}[{k}]", v) for k, v in enumerate(value)]
    return [(name, value)]


OPTION_NAMES = frozenset(TaxiOptions.__dataclass_fields__)
"""The option names: the fields of :class:`TaxiOptions`."""


def taxi_options(options: Mapping[str, Any]) -> TaxiOptions:
    """Options from keywords, naming the unknown ones (a typo would otherwise be a bare
    ``TypeError`` without the allowed names)."""
    unknown = sorted(set(options) - OPTION_NAMES)
    if unknown:
        raise TypeError(
            f"unknown option(s) {unknown}; the options are the fields of rmgeco.TaxiOptions: {', '.join(sorted(OPTION_NAMES))}"
        )
    return TaxiOptions(**options)


def check_options(options: TaxiOptions) -> None:
    """Check the type, range and finiteness of every option that needs no map.

    Raises ValueError naming the option (and entry), the bad value and what is allowed; the
    map-dependent checks (cells on the map, enough free cells) are `build`'s.
    """
    for name in ("num_taxis", "num_passengers"):
        _whole(name, getattr(options, name), 1, None)
    for name in FLAGS:
        _flag(name, getattr(options, name))
    for name in PER_TAXI_FLAGS:
        for label, v in per_taxi(name, getattr(options, name)):
            _flag(label, v)
    for name in LIMITS:
        for label, v in per_taxi(name, getattr(options, name)):
            _limit(label, v)
    for label, v in per_taxi("fuel_type", options.fuel_type):
        _choice(label, v, FUEL_TYPES, "a station type")
    for label, v in per_taxi("observation_type", options.observation_type):
        _choice(label, v, [o.value for o in ObservationType], "an observation type")
    for label, v in per_taxi("field_of_view", options.field_of_view):
        if v is not None:
            _whole(label, v, 1, MAX_FIELD_OF_VIEW, "a number of cells", "or None")
    _whole("cell_pixels", options.cell_pixels, MIN_CELL_PIXELS, MAX_CELL_PIXELS)
    for name in ("pickup_order", "dropoff_order"):
        _int_list(name, getattr(options, name))
    for name in CELL_LISTS:
        _cell_list(name, getattr(options, name))
    for label, table in per_taxi("reward_table", options.reward_table):
        _reward_table(label, table)
    for label, spec in per_taxi("stochastic_actions", options.stochastic_actions):
        _noise_spec(label, spec)


def _whole(name: str, value: Any, low: int, high: int | None, what: str = "a whole number",
           extra: str = "") -> None:  # fmt: skip
    if not is_int(value) or value < low or (high is not None and value > high):
        allowed = f"from {low} to {high}" if high is not None else f">= {low}"
        raise ValueError(
            f"{name}: {_show(value)}; give {what} (an int) {allowed}{' ' + extra if extra else ''}"
        )


def _flag(name: str, value: Any) -> None:
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name}: {_show(value)} is not a bool; give True or False")


def _limit(name: str, value: Any) -> None:
    if value is None or (is_real(value) and value == math.inf):
        return  # unlimited
    if (
        not is_real(value)
        or not math.isfinite(value)
        or value != int(value)
        or not (1 <= value <= MAX_LIMIT)
    ):
        raise ValueError(
            f"{name}: {_show(value)} is not allowed; give a positive whole number up to "
            f"{MAX_LIMIT} or math.inf"
        )


def _choice(name: str, value: Any, allowed: Any, what: str) -> None:
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name}: {_show(value)} is not {what}; allowed: {', '.join(allowed)}")


def _int_list(name: str, value: Any) -> None:
    if not isinstance(value, list | tuple) or not all(is_int(v) for v in value):
        raise ValueError(f"{name}: {_show(value)}; give a list of passenger indices (ints)")


def _cell_list(name: str, cells: Any) -> None:
    if cells is None:
        return
    if not isinstance(cells, list | tuple):
        raise ValueError(
            f"{name}: {_show(cells)}; give a list of (row, col) cells or None per entity"
        )
    for k, cell in enumerate(cells):
        pair = isinstance(cell, list | tuple | np.ndarray) and len(cell) == 2
        if cell is not None and not (pair and all(is_int(v) for v in cell)):
            raise ValueError(
                f"{name}[{k}]: {_show(cell)} is not a cell; give (row, col) of two ints, or None"
            )


def _mapping(name: str, value: Any, what: str) -> Mapping[Any, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"{name}: {_show(value)}; give {what}")
    for key in value:
        if not isinstance(key, str):
            raise ValueError(f"{name}: key {_show(key)} is not a string; give {what}")
    return value


def _reward_table(name: str, table: Any) -> None:
    if table is None:
        return
    for event, value in _mapping(name, table, "a mapping event name -> reward").items():
        if event not in EVENT_NAMES:
            raise ValueError(
                f"{name}: unknown event {_show(event)}; events are: {', '.join(EVENT_NAMES)}"
            )
        if not is_real(value) or not math.isfinite(value) or abs(value) > MAX_REWARD:
            raise ValueError(
                f"{name}[{_show(event)}]: {_show(value)} is not allowed; give a finite number "
                f"(|reward| <= {MAX_REWARD:.3g})"
            )


def _noise_spec(name: str, spec: Any) -> None:
    if spec is None:
        return
    what = "a mapping desired action -> {actual action: probability}"
    for desired, outcomes in _mapping(name, spec, what).items():
        row = f"{name}[{_show(desired)}]"
        for actual, p in _mapping(row, outcomes, "a mapping actual action -> probability").items():
            if not is_real(p) or not 0 <= p <= 1:  # NaN fails the range check too
                raise ValueError(
                    f"{row}[{_show(actual)}]: {_show(p)} is not allowed; a probability must "
                    "be >= 0 and <= 1"
                )
