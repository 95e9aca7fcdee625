"""Pictures of a state: an RGB array (pure JAX, also the image observation) and ANSI text.

No game logic lives here: only what a state looks like.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.maps import MapArrays, format_map
from rmgeco.envs.taxi.state import NOT_IN_TAXI, EnvState
from rmgeco.envs.taxi.types import EnvParams, TaxiConfig

FREE, BLOCKED, GRID, WALL = (235, 235, 235), (70, 70, 70), (205, 205, 205), (0, 0, 0)
STATION_COLOURS = [FREE, (250, 205, 90), (130, 205, 130)]  # none, F, G
TAXI_COLOURS = [(255, 190, 0), (220, 50, 50), (50, 110, 230), (160, 60, 200), (0, 160, 160)]
DEAD_TAXI = (120, 120, 120)
PASSENGER_COLOURS = [(30, 60, 200), (200, 30, 120), (20, 140, 60), (140, 80, 20), (90, 90, 90)]


def _palette(colours: list[tuple[int, int, int]], count: int) -> jnp.ndarray:
    return jnp.asarray([colours[k % len(colours)] for k in range(count)], dtype=jnp.uint8)


def _occupant(cells: jax.Array, present: jax.Array, shape: tuple[int, int]) -> jax.Array:
    """int32[R, C]: index of the (last) present entity on each cell, or -1."""
    index = jnp.where(present, jnp.arange(cells.shape[0]), -1)
    rows, cols = jnp.maximum(cells[:, 0], 0), jnp.maximum(cells[:, 1], 0)
    return jnp.full(shape, -1, dtype=jnp.int32).at[rows, cols].max(index)


def render_rgb(config: TaxiConfig, state: EnvState, params: EnvParams) -> jax.Array:
    """uint8[R * S, C * S, 3] picture of the whole map, S = ``config.cell_pixels`` (jittable).

    Cells: light grey free, dark grey ``X``, yellow F and green G stations; walls black.
    Taxis are filled squares (grey when dead) with a dot in the colour of a carried passenger;
    a waiting passenger is a dot, its destination a ring in the same colour.
    """
    size, (num_rows, num_cols) = config.cell_pixels, params.blocked.shape
    y, x = np.mgrid[0 : num_rows * size, 0 : num_cols * size]
    row, col, dy, dx = y // size, x // size, y % size, x % size
    image = jnp.asarray(STATION_COLOURS, dtype=jnp.uint8)[params.station_type[row, col]]
    image = jnp.where(params.blocked[row, col][..., None], jnp.uint8(BLOCKED), image)
    image = jnp.where(((dy == 0) | (dx == 0))[..., None], jnp.uint8(GRID), image)
    wall = (params.wall_east[row, col] & (dx == size - 1)) | (
        params.wall_east[row, np.maximum(col - 1, 0)] & (dx == 0) & (col > 0)
    )
    frame = (y == 0) | (x == 0) | (y == num_rows * size - 1) | (x == num_cols * size - 1)
    image = jnp.where((wall | frame)[..., None], jnp.uint8(WALL), image)

    shape, lo, hi = (num_rows, num_cols), 1, size - 2
    ring = ((dy == lo) | (dy == hi) | (dx == lo) | (dx == hi)) & (dy >= lo) & (dy <= hi)
    ring &= (dx >= lo) & (dx <= hi)
    dot = (abs(2 * dy - (size - 1)) <= size // 4) & (abs(2 * dx - (size - 1)) <= size // 4)
    fill = (dy >= 2) & (dy <= size - 3) & (dx >= 2) & (dx <= size - 3)
    passengers = _palette(PASSENGER_COLOURS, config.num_passengers)
    waiting = (state.passenger_taxi == NOT_IN_TAXI) & ~state.arrived
    if not config.pickup_only:
        goal = _occupant(state.passenger_destination, ~state.arrived, shape)[row, col]
        image = jnp.where((ring & (goal >= 0))[..., None], passengers[goal], image)
    waits = _occupant(state.passenger_cell, waiting, shape)[row, col]
    image = jnp.where((dot & (waits >= 0))[..., None], passengers[waits], image)
    taxi = _occupant(state.taxi_cell, jnp.ones(config.num_taxis, bool), shape)[row, col]
    colours = jnp.where(
        state.dead[:, None], jnp.uint8(DEAD_TAXI), _palette(TAXI_COLOURS, config.num_taxis)
    )
    image = jnp.where((fill & (taxi >= 0))[..., None], colours[taxi], image)
    carried = _occupant(state.passenger_cell, state.passenger_taxi != NOT_IN_TAXI, shape)[row, col]
    return jnp.where((dot & (carried >= 0))[..., None], passengers[carried], image)


def field_of_view(config: TaxiConfig, image: jax.Array, cell: jax.Array) -> jax.Array:
    """The ``field_of_view`` x ``field_of_view`` cell window centred on ``cell``; the
    outside of the map is black."""
    assert config.field_of_view is not None
    size, view = config.cell_pixels, config.field_of_view
    pad = (view // 2) * size
    padded = jnp.pad(image, ((pad, pad), (pad, pad), (0, 0)))
    corner = (cell[0] * size, cell[1] * size, 0)
    return jax.lax.dynamic_slice(padded, corner, (view * size, view * size, 3))


ANSI_TAXI, ANSI_DEAD, ANSI_CARRY = "\x1b[30;43m", "\x1b[30;41m", "\x1b[30;42m"
ANSI_PASSENGER, ANSI_DESTINATION, ANSI_RESET = "\x1b[1;34m", "\x1b[1;35m", "\x1b[0m"


def render_ansi(config: TaxiConfig, state: EnvState, params: EnvParams) -> str:
    """The ASCII map with taxis (digits; yellow, green when carrying, red when dead),
    waiting passengers ``P``, destinations ``D``, then one status line per taxi and passenger."""
    s = jax.device_get(state)
    arrays = MapArrays(
        blocked=np.asarray(params.blocked),
        wall_east=np.asarray(params.wall_east),
        station_type=np.asarray(params.station_type),
    )
    grid = [list(row) for row in format_map(arrays)]

    def put(cell: np.ndarray, text: str) -> None:
        grid[int(cell[0]) + 1][2 * int(cell[1]) + 1] = text

    for p in range(config.num_passengers):
        if not config.pickup_only and not s.arrived[p]:
            put(s.passenger_destination[p], f"{ANSI_DESTINATION}D{ANSI_RESET}")
    for p in range(config.num_passengers):
        if s.passenger_taxi[p] == NOT_IN_TAXI and not s.arrived[p]:
            put(s.passenger_cell[p], f"{ANSI_PASSENGER}P{ANSI_RESET}")
    dead = s.collided | s.stuck | s.out_of_time
    for t in range(config.num_taxis):
        colour = (
            ANSI_DEAD if dead[t] else ANSI_CARRY if (s.passenger_taxi == t).any() else ANSI_TAXI
        )
        put(s.taxi_cell[t], f"{colour}{t}{ANSI_RESET}")
    lines = ["".join(row) for row in grid]
    lines += [_taxi_status(config, s, t) for t in range(config.num_taxis)]
    lines += [_passenger_status(config, s, p) for p in range(config.num_passengers)]
    return "\n".join(lines)


def _taxi_status(config: TaxiConfig, s: EnvState, t: int) -> str:
    parts = [f"taxi {t}: cell ({s.taxi_cell[t, 0]}, {s.taxi_cell[t, 1]})", f"steps {s.steps[t]}"]
    if config.has_fuel:
        parts.append(f"fuel {s.fuel[t]}")
    if config.has_engine_control:
        parts.append("engine on" if s.engine_on[t] else "engine off")
    carrying = [int(p) for p in np.nonzero(s.passenger_taxi == t)[0]]
    parts.append(f"carrying {carrying}" if carrying else "empty")
    causes = (("collided", s.collided), ("no fuel", s.stuck), ("out of time", s.out_of_time))
    reasons = [name for name, flag in causes if flag[t]]
    if reasons:
        parts.append("dead: " + ", ".join(reasons))
    return ", ".join(parts)


def _passenger_status(config: TaxiConfig, s: EnvState, p: int) -> str:
    cell = f"({s.passenger_cell[p, 0]}, {s.passenger_cell[p, 1]})"
    if s.arrived[p]:
        where = f"arrived at {cell}"
    elif s.passenger_taxi[p] != NOT_IN_TAXI:
        where = f"in taxi {s.passenger_taxi[p]}"
    else:
        where = f"waiting at {cell}"
    if config.pickup_only:
        return f"passenger {p}: {where}"
    destination = f"({s.passenger_destination[p, 0]}, {s.passenger_destination[p, 1]})"
    return f"passenger {p}: {where}, destination {destination}"
