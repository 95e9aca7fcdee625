"""Static configuration, batchable parameters, events and actions of the Multi-Taxi world.

What fixes array shapes or the meaning of an action index is *static* (:class:`TaxiConfig`,
hashable, part of the compiled program). What a context may change is an :class:`EnvParams`
leaf (walls, blocked cells, stations, pinned entity cells, rewards, action noise, limits), so
one jitted ``step`` serves a whole batch of different maps.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import jax
import numpy as np
from flax import struct

# Large stand-in for "unlimited" (max_steps, capacity, fuel); int32-safe with headroom.
UNLIMITED = 2**30
RANDOM_CELL = -1


class Event(enum.IntEnum):
    """Things that can happen to a taxi in one step; each has an entry in the reward table."""

    STEP = 0
    DEAD = enum.auto()
    MOVE = enum.auto()
    HIT_OBSTACLE = enum.auto()
    USE_ENGINE_WHILE_OFF = enum.auto()
    USE_ENGINE_WHILE_NO_FUEL = enum.auto()
    PICKUP = enum.auto()
    BAD_PICKUP = enum.auto()
    FINAL_DROPOFF = enum.auto()
    INTERMEDIATE_DROPOFF = enum.auto()
    BAD_DROPOFF = enum.auto()
    STANDBY_ENGINE_ON = enum.auto()
    STANDBY_ENGINE_OFF = enum.auto()
    TURN_ENGINE_ON = enum.auto()
    TURN_ENGINE_OFF = enum.auto()
    ENGINE_ALREADY_ON = enum.auto()
    REFUEL = enum.auto()
    BAD_REFUEL = enum.auto()
    BAD_FUEL = enum.auto()
    COLLISION = enum.auto()
    STUCK_WITHOUT_FUEL = enum.auto()
    OUT_OF_TIME = enum.auto()
    OBJECTIVE = enum.auto()


NUM_EVENTS = len(Event)
EVENT_NAMES = [e.name.lower() for e in Event]

DEFAULT_REWARDS: dict[str, float] = {
    "step": -1.0,
    "dead": -1.0,
    "final_dropoff": 100.0,
    "collision": -100.0,
    "stuck_without_fuel": -100.0,
}
"""The original's general reward table; every event not listed pays 0."""

PICKUP_ONLY_REWARDS: dict[str, float] = {**DEFAULT_REWARDS, "pickup": 100.0}
"""The original's pickup-only table: the general one with pickup +100."""


class ActionKind(enum.IntEnum):
    """What an action index does; passenger-specific actions carry a passenger index too."""

    SOUTH = 0
    NORTH = 1
    EAST = 2
    WEST = 3
    PICKUP = 4
    DROPOFF = 5
    STANDBY = 6
    ENGINE_ON = 7
    ENGINE_OFF = 8
    REFUEL = 9


# Row and column change of each move, indexed by ActionKind (south is +1 row).
MOVE_DELTAS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]], dtype=np.int32)


class ObservationType(enum.StrEnum):
    SYMBOLIC = "symbolic"
    IMAGE = "image"
    MIXED = "mixed"


@dataclass(frozen=True)
class TaxiConfig:
    """Static configuration: array sizes and which actions and observation parts exist."""

    num_rows: int
    num_cols: int
    num_taxis: int = 1
    num_passengers: int = 1
    pickup_only: bool = False
    has_standby_action: bool = False
    has_engine_control: bool = False
    has_fuel: bool = False
    specify_passenger_pickup: bool = False
    specify_passenger_dropoff: bool = False
    stochastic_actions: bool = False
    distinct_taxi_starts: bool = True
    distinct_passenger_starts: bool = True
    distinct_destinations: bool = True
    observation_type: ObservationType = ObservationType.SYMBOLIC
    can_see_other_taxi_info: bool = False
    observe_is_dead: bool = False
    observe_passenger_cells: bool = True
    observe_destinations: bool = True
    field_of_view: int | None = None
    cell_pixels: int = 8

    def action_names(self) -> list[str]:
        """Action names in index order (shared by every taxi)."""
        return [name for name, _, _ in self.action_table()]

    def action_table(self) -> list[tuple[str, ActionKind, int]]:
        """(name, kind, passenger index or -1) per action index, in the original's order."""
        table = [(k.name.lower(), k, -1) for k in list(ActionKind)[:4]]
        passengers = range(self.num_passengers)
        if self.specify_passenger_pickup:
            table += [(f"pickup{p}", ActionKind.PICKUP, p) for p in passengers]
        else:
            table.append(("pickup", ActionKind.PICKUP, -1))
        if not self.pickup_only:
            if self.specify_passenger_dropoff:
                table += [(f"dropoff{p}", ActionKind.DROPOFF, p) for p in passengers]
            else:
                table.append(("dropoff", ActionKind.DROPOFF, -1))
        if self.has_standby_action:
            table.append(("standby", ActionKind.STANDBY, -1))
        if self.has_engine_control:
            table += [
                ("engine_on", ActionKind.ENGINE_ON, -1),
                ("engine_off", ActionKind.ENGINE_OFF, -1),
            ]
        if self.has_fuel:
            table.append(("refuel", ActionKind.REFUEL, -1))
        return table

    @property
    def num_actions(self) -> int:
        return len(self.action_table())


class EnvParams(struct.PyTreeNode):
    """Batchable parameters of one context. Shapes: R rows, C cols, T taxis, P passengers.

    Cells are ``(row, col)``; ``-1`` in a pinned cell means "random at every reset".
    """

    blocked: jax.Array  # bool[R, C]: X cells
    wall_east: jax.Array  # bool[R, C]: a move east from the cell is blocked
    station_type: jax.Array  # int32[R, C]: 0 none, 1 F, 2 G
    taxi_start: jax.Array  # int32[T, 2]
    passenger_start: jax.Array  # int32[P, 2]
    passenger_destination: jax.Array  # int32[P, 2]
    reward_table: jax.Array  # float32[T, NUM_EVENTS]
    action_noise: jax.Array  # float32[T, A, A]: P(actual | desired)
    max_steps: jax.Array  # int32[T]
    max_capacity: jax.Array  # int32[T]
    max_fuel: jax.Array  # int32[T]
    fuel_type: jax.Array  # int32[T]: 1 F, 2 G
    can_collide: jax.Array  # bool[T]
    passenger_fumble: jax.Array  # bool[T]
    engine_off_on_empty_tank: jax.Array  # bool[T]
    can_refuel_without_fuel: jax.Array  # bool[T]
    pickup_rank: jax.Array  # int32[P]: position in pickup_order, -1 = unordered
    dropoff_rank: jax.Array  # int32[P]: position in dropoff_order, -1 = unordered
    no_intermediate_dropoff: jax.Array  # bool[]
    intermediate_dropoff_reward_by_distance: jax.Array  # bool[]
