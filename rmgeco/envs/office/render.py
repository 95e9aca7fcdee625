"""Pictures of an Office state: ANSI text and an RGB array (pure JAX). No game logic.

Both draw y = 8 at the top, as the map is usually shown (y grows upward).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.office.grid import BLOCKED, DOWN, HEIGHT, LEFT, PROPOSITIONS, RIGHT, UP, WIDTH
from rmgeco.envs.office.state import OfficeParams, OfficeState

CELL_PIXELS = 16
FLOOR, GRID, WALL, AGENT = (235, 235, 235), (210, 210, 210), (40, 40, 40), (220, 40, 40)
OBJECT_COLOURS = (
    (90, 140, 230),  # a
    (90, 140, 230),  # b
    (90, 140, 230),  # c
    (90, 140, 230),  # d
    (240, 200, 60),  # e mail
    (150, 90, 40),  # f coffee
    (160, 80, 200),  # g office
    (60, 170, 70),  # n plant
)


def _wall_text() -> list[list[str]]:
    """The map's walls as characters: cell (x, y) at row 2 * (HEIGHT - 1 - y) + 1, column
    2 * x + 1; ``|`` and ``-`` between cells, ``+`` where walls meet."""
    rows, cols = 2 * HEIGHT + 1, 2 * WIDTH + 1
    text = [[" "] * cols for _ in range(rows)]
    for x in range(WIDTH):
        for y in range(HEIGHT):
            r, c = 2 * (HEIGHT - 1 - y) + 1, 2 * x + 1
            text[r][c] = "."
            if BLOCKED[x, y, UP]:
                text[r - 1][c] = "-"
            if BLOCKED[x, y, DOWN]:
                text[r + 1][c] = "-"
            if BLOCKED[x, y, LEFT]:
                text[r][c - 1] = "|"
            if BLOCKED[x, y, RIGHT]:
                text[r][c + 1] = "|"
    for r in range(0, rows, 2):
        for c in range(0, cols, 2):
            around = [text[i][j] for i, j in ((r - 1, c), (r + 1, c)) if 0 <= i < rows]
            around += [text[r][j] for j in (c - 1, c + 1) if 0 <= j < cols]
            if any(ch in "|-" for ch in around):
                text[r][c] = "+"
    return text


WALL_TEXT = tuple("".join(row) for row in _wall_text())
"""The empty map as text lines (``.`` marks a cell without an object)."""


def render_ansi(state: OfficeState, params: OfficeParams) -> str:
    """The map with object letters, the agent as ``A``, then a status line (cell, time and
    the letters on the agent's cell)."""
    grid_of = np.asarray(params.object_grid)
    x, y = (int(v) for v in np.asarray(state.position))
    text = [list(line) for line in WALL_TEXT]
    for cx, cy in zip(*np.nonzero(grid_of >= 0), strict=True):
        text[2 * (HEIGHT - 1 - cy) + 1][2 * cx + 1] = PROPOSITIONS[grid_of[cx, cy]]
    text[2 * (HEIGHT - 1 - y) + 1][2 * x + 1] = "A"
    here = PROPOSITIONS[grid_of[x, y]] if grid_of[x, y] >= 0 else "-"
    status = f"agent ({x}, {y}), time {int(state.time)}, labels {here}"
    return "\n".join(["".join(row) for row in text] + [status])


def _wall_pixels(size: int) -> np.ndarray:
    """bool[H, W]: the pixels of walls (each blocked side of a cell is its edge line)."""
    py, px = np.mgrid[0 : HEIGHT * size, 0 : WIDTH * size]
    x, y, dx, dy = px // size, HEIGHT - 1 - py // size, px % size, py % size
    sides = BLOCKED[x, y]
    return (
        (sides[..., UP] & (dy == 0))
        | (sides[..., DOWN] & (dy == size - 1))
        | (sides[..., LEFT] & (dx == 0))
        | (sides[..., RIGHT] & (dx == size - 1))
    )


def render_rgb(state: OfficeState, params: OfficeParams) -> jax.Array:
    """uint8[HEIGHT * 16, WIDTH * 16, 3] (jittable): light floor, dark walls, objects as
    coloured squares, the agent as a red dot."""
    size = CELL_PIXELS
    py, px = np.mgrid[0 : HEIGHT * size, 0 : WIDTH * size]
    x, y, dx, dy = px // size, HEIGHT - 1 - py // size, px % size, py % size
    grid_line = (dx == 0) | (dy == 0)
    image = jnp.where(grid_line[..., None], jnp.uint8(GRID), jnp.uint8(FLOOR))
    index = params.object_grid[x, y]
    inner = (dx >= 2) & (dx <= size - 3) & (dy >= 2) & (dy <= size - 3)
    colours = jnp.asarray(OBJECT_COLOURS, dtype=jnp.uint8)[jnp.maximum(index, 0)]
    image = jnp.where((inner & (index >= 0))[..., None], colours, image)
    image = jnp.where(_wall_pixels(size)[..., None], jnp.uint8(WALL), image)
    centre = (abs(2 * dx - (size - 1)) <= size // 2) & (abs(2 * dy - (size - 1)) <= size // 2)
    agent = centre & (x == state.position[0]) & (y == state.position[1])
    return jnp.where(agent[..., None], jnp.uint8(AGENT), image)
