"""Rendering: ANSI text with entities and status lines, RGB pixels of walls, cells and taxis."""

from __future__ import annotations

import functools
import re
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.envs.taxi import MultiTaxi, make_env, named_map
from rmgeco.envs.taxi.render import (
    ANSI_CARRY,
    ANSI_DEAD,
    ANSI_RESET,
    ANSI_TAXI,
    BLOCKED,
    DEAD_TAXI,
    FREE,
    GRID,
    PASSENGER_COLOURS,
    STATION_COLOURS,
    TAXI_COLOURS,
    WALL,
)

SOUTH, NORTH, EAST, WEST, PICKUP, DROPOFF = range(6)
ANSI_CODE = re.compile(r"\x1b\[[0-9;]*m")


@functools.cache
def _jitted(env: MultiTaxi) -> tuple[Any, Any]:
    return jax.jit(env.reset), jax.jit(env.step)


def _reset(env: MultiTaxi, params: Any) -> Any:
    return _jitted(env)[0](jax.random.key(0), params)[1]


def _step(env: MultiTaxi, state: Any, actions: list[int], params: Any) -> Any:
    return _jitted(env)[1](jax.random.key(0), state, jnp.asarray(actions, jnp.int32), params)[1]


def _ansi(env: MultiTaxi, state: Any, params: Any) -> str:
    text = env.render(state, params, "ansi")
    assert isinstance(text, str)
    return text


def _rgb(env: MultiTaxi, state: Any, params: Any) -> np.ndarray:
    picture = env.render(state, params, "rgb_array")
    assert isinstance(picture, np.ndarray)
    return picture


def _plain(text: str) -> list[str]:
    return ANSI_CODE.sub("", text).split("\n")


def _with(rows: list[str], *marks: tuple[tuple[int, int], str]) -> list[str]:
    """The map rows with ``char`` written at grid cell ``(row, col)`` for each mark."""
    grid = [list(row) for row in rows]
    for (row, col), char in marks:
        grid[row + 1][2 * col + 1] = char
    return ["".join(row) for row in grid]


def _delivery(**kwargs: Any) -> tuple[MultiTaxi, Any]:
    options: dict[str, Any] = {
        "domain_map": "SMALL_4X4_RMGECO",
        "taxi_start_cells": [(0, 0)],
        "passenger_start_cells": [(2, 1)],
        "passenger_destinations": [(3, 3)],
    }
    return make_env(**{**options, **kwargs})


# ---------------------------------------------------------------- ANSI


def test_ansi_shows_map_taxi_passenger_destination_and_status() -> None:
    env, params = _delivery(max_fuel=10)
    state = _reset(env, params)
    text = _ansi(env, state, params)
    assert isinstance(text, str)
    lines = _plain(text)
    rows = named_map("SMALL_4X4_RMGECO")
    assert lines[:6] == _with(rows, ((0, 0), "0"), ((2, 1), "P"), ((3, 3), "D"))
    assert lines[6:] == [
        "taxi 0: cell (0, 0), steps 0, fuel 10, empty",
        "passenger 0: waiting at (2, 1), destination (3, 3)",
    ]
    assert f"{ANSI_TAXI}0{ANSI_RESET}" in text


def test_ansi_after_pickup_shows_the_carrying_taxi() -> None:
    env, params = _delivery(max_fuel=10, passenger_start_cells=[(0, 0)])
    state = _step(env, _reset(env, params), [PICKUP], params)
    text = _ansi(env, state, params)
    lines = _plain(text)
    assert lines[:6] == _with(named_map("SMALL_4X4_RMGECO"), ((0, 0), "0"), ((3, 3), "D"))
    assert lines[6:] == [
        "taxi 0: cell (0, 0), steps 1, fuel 9, carrying [0]",
        "passenger 0: in taxi 0, destination (3, 3)",
    ]
    assert f"{ANSI_CARRY}0{ANSI_RESET}" in text


def test_ansi_without_finite_fuel_has_no_fuel_and_marks_dead_taxis() -> None:
    env, params = _delivery(max_steps=1)
    state = _reset(env, params)
    assert "fuel" not in _ansi(env, state, params)
    state = _step(env, state, [EAST], params)
    text = _ansi(env, state, params)
    lines = _plain(text)
    assert lines[:6] == _with(
        named_map("SMALL_4X4_RMGECO"), ((0, 1), "0"), ((2, 1), "P"), ((3, 3), "D")
    )
    assert lines[6] == "taxi 0: cell (0, 1), steps 1, empty, dead: out of time"
    assert f"{ANSI_DEAD}0{ANSI_RESET}" in text


def test_ansi_dead_without_fuel() -> None:
    env, params = _delivery(max_fuel=1)
    state = _step(env, _reset(env, params), [SOUTH], params)
    lines = _plain(_ansi(env, state, params))
    assert lines[6] == "taxi 0: cell (1, 0), steps 1, fuel 0, empty, dead: no fuel"


def test_ansi_pickup_only_and_several_taxis() -> None:
    env, params = make_env(
        domain_map="HOURGLASS",
        pickup_only=True,
        num_taxis=2,
        num_passengers=2,
        taxi_start_cells=[(0, 0), (6, 11)],
        passenger_start_cells=[(1, 5), (5, 6)],
    )
    state = _reset(env, params)
    lines = _plain(_ansi(env, state, params))
    marks = (((0, 0), "0"), ((6, 11), "1"), ((1, 5), "P"), ((5, 6), "P"))
    assert lines[:9] == _with(named_map("HOURGLASS"), *marks)
    assert "D" not in "".join(lines[:9])
    assert lines[9:] == [
        "taxi 0: cell (0, 0), steps 0, empty",
        "taxi 1: cell (6, 11), steps 0, empty",
        "passenger 0: waiting at (1, 5)",
        "passenger 1: waiting at (5, 6)",
    ]


# ---------------------------------------------------------------- RGB


def _pixel(picture: np.ndarray, cell: tuple[int, int], dy: int, dx: int, size: int = 8) -> tuple:
    return tuple(int(v) for v in picture[cell[0] * size + dy, cell[1] * size + dx])


def test_rgb_walls_cells_and_taxi_colours() -> None:
    env, params = _delivery(max_steps=1)
    state = _reset(env, params)
    picture = _rgb(env, state, params)
    assert isinstance(picture, np.ndarray)
    assert picture.shape == (32, 32, 3) and picture.dtype == np.uint8
    # Wall east of (0, 1): the last pixel column of (0, 1) and the first of (0, 2) are black.
    assert _pixel(picture, (0, 1), 3, 7) == WALL
    assert _pixel(picture, (0, 2), 3, 0) == WALL
    # No wall east of (1, 1): a free pixel there, a grid line on the neighbour's edge.
    assert _pixel(picture, (1, 1), 3, 7) == FREE
    assert _pixel(picture, (1, 2), 3, 0) == GRID
    # The outer frame is black.
    assert _pixel(picture, (0, 2), 0, 3) == WALL and _pixel(picture, (3, 3), 7, 3) == WALL
    # The taxi at (0, 0) is a filled square in its colour; a waiting passenger a dot;
    # the destination a ring.
    assert _pixel(picture, (0, 0), 2, 2) == TAXI_COLOURS[0]
    assert _pixel(picture, (0, 0), 5, 5) == TAXI_COLOURS[0]
    assert _pixel(picture, (2, 1), 3, 4) == PASSENGER_COLOURS[0]
    assert _pixel(picture, (2, 1), 1, 1) == FREE
    assert _pixel(picture, (3, 3), 1, 1) == PASSENGER_COLOURS[0]
    assert _pixel(picture, (3, 3), 3, 3) == FREE

    # After the single allowed step the taxi is dead: grey.
    state = _step(env, state, [EAST], params)
    picture = _rgb(env, state, params)
    assert _pixel(picture, (0, 1), 2, 2) == DEAD_TAXI
    assert _pixel(picture, (0, 0), 2, 2) == FREE


def test_rgb_blocked_cells_and_stations() -> None:
    env, params = make_env(
        domain_map="HOURGLASS",
        taxi_start_cells=[(1, 3)],
        passenger_start_cells=[(5, 0)],
        passenger_destinations=[(6, 0)],
    )
    picture = _rgb(env, _reset(env, params), params)
    assert picture.shape == (7 * 8, 12 * 8, 3)
    assert _pixel(picture, (2, 0), 3, 3) == BLOCKED
    assert _pixel(picture, (4, 11), 5, 2) == BLOCKED
    assert _pixel(picture, (2, 4), 3, 3) == FREE
    assert _pixel(picture, (0, 2), 3, 3) == STATION_COLOURS[1]  # F
    assert _pixel(picture, (0, 10), 3, 3) == STATION_COLOURS[2]  # G
    assert _pixel(picture, (1, 3), 3, 3) == TAXI_COLOURS[0]


def test_rgb_carried_passenger_is_a_dot_on_the_taxi_and_taxis_have_colours() -> None:
    env, params = make_env(
        domain_map="SMALL_NO_OBS_MAP",
        num_taxis=2,
        taxi_start_cells=[(0, 0), (4, 4)],
        passenger_start_cells=[(0, 0)],
        passenger_destinations=[(2, 2)],
    )
    state = _step(env, _reset(env, params), [PICKUP, NORTH], params)
    picture = _rgb(env, state, params)
    assert _pixel(picture, (0, 0), 2, 2) == TAXI_COLOURS[0]
    assert _pixel(picture, (0, 0), 3, 3) == PASSENGER_COLOURS[0]
    assert _pixel(picture, (3, 4), 2, 2) == TAXI_COLOURS[1]
    assert _pixel(picture, (3, 4), 3, 3) == TAXI_COLOURS[1]


def test_render_mode_human_raises_naming_allowed_modes() -> None:
    env, params = _delivery()
    state = _reset(env, params)
    with pytest.raises(ValueError, match=r"'human'.*'ansi', 'rgb_array'"):
        env.render(state, params, "human")
