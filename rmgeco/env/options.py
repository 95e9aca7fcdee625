"""Every option of the original Multi-Taxi environment, as one frozen dataclass.

Per-taxi options take one value for all taxis or a list with one value per taxi. Options that
define the action set or the observation layout (standby, engine control, passenger-specific
pickup / dropoff, observation type, other-taxi info, field of view) must be the same for every
taxi, since all taxis share one action space and one observation layout here.
`rmgeco.env.build.build` validates options into a static config and params.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

Cell = tuple[int, int] | None


@dataclass(frozen=True)
class TaxiOptions:
    """Options of the Multi-Taxi world (defaults as in the original, version 0.5.0)."""

    num_taxis: int = 1
    """Number of taxis."""
    num_passengers: int = 1
    """Number of passengers."""
    domain_map: str | Sequence[str] = "DEFAULT_MAP"
    """A built-in map name (see `rmgeco.env.maps.map_names()`) or the ASCII rows of a map."""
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
