"""The Multi-Taxi state: everything that changes from step to step."""

from __future__ import annotations

import jax
from flax import struct

NOT_IN_TAXI = -1


class EnvState(struct.PyTreeNode):
    """One world state. T taxis, P passengers; cells are ``(row, col)``.

    A passenger in a taxi has ``passenger_cell`` equal to its taxi's cell. ``passenger_taxi`` is
    the index of the carrying taxi or ``-1``. ``picked_up`` records that a passenger has been
    picked up at least once (the pickup-only objective and pickup orders use it).
    """

    taxi_cell: jax.Array  # int32[T, 2]
    fuel: jax.Array  # int32[T]
    engine_on: jax.Array  # bool[T]
    steps: jax.Array  # int32[T]: actions taken by each taxi
    collided: jax.Array  # bool[T]
    stuck: jax.Array  # bool[T]: empty tank off a usable station
    out_of_time: jax.Array  # bool[T]: steps reached max_steps
    passenger_cell: jax.Array  # int32[P, 2]
    passenger_destination: jax.Array  # int32[P, 2]
    passenger_taxi: jax.Array  # int32[P]
    arrived: jax.Array  # bool[P]
    picked_up: jax.Array  # bool[P]
    time: jax.Array  # int32[]: steps since reset

    @property
    def dead(self) -> jax.Array:
        """bool[T]: the taxi can no longer act."""
        return self.collided | self.stuck | self.out_of_time
