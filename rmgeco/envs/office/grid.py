"""The Office map as static numpy tables: walls, moves, objects, start (y grows upward).

Twelve 3 x 3 rooms (4 across, 3 high), each walled on all sides, joined by the doors of the
reference implementation (RodrigoToroIcarte/reward_machines, ``office_world.py``). Nothing
here depends on a context: the tables are compile-time constants of every program.
"""

from __future__ import annotations

import numpy as np

WIDTH, HEIGHT = 12, 9
"""Columns (x = 0..11, left to right) and rows (y = 0..8, bottom to top)."""
ROOM = 3
"""Side of a room in cells."""
START = (2, 1)
"""The agent's cell at every reset."""

UP, RIGHT, DOWN, LEFT = range(4)
ACTION_NAMES = ("up", "right", "down", "left")
"""Action index -> name: up y+1, right x+1, down y-1, left x-1."""
MOVES = np.array([(0, 1), (1, 0), (0, -1), (-1, 0)], dtype=np.int32)
"""MOVES[action] = (dx, dy)."""

PROPOSITIONS = ("a", "b", "c", "d", "e", "f", "g", "n")
"""The labels, in the order of ``labels``' vector: corner marks a-d, e mail, f coffee,
g office, n plant."""
DEFAULT_OBJECTS: dict[str, tuple[tuple[int, int], ...]] = {
    "a": ((1, 1),),
    "b": ((1, 7),),
    "c": ((10, 7),),
    "d": ((10, 1),),
    "e": ((7, 4),),
    "f": ((8, 2), (3, 6)),
    "g": ((4, 4),),
    "n": ((4, 1), (7, 1), (4, 7), (7, 7), (1, 4), (10, 4)),
}
"""The objects of the published map: letter -> its cells (x, y)."""

HORIZONTAL_DOORS = tuple((x, y) for y in (1, 7) for x in (2, 5, 8))
"""Open (x, y) <-> (x + 1, y) edges across a room wall."""
VERTICAL_DOORS = (*((x, 5) for x in (1, 4, 7, 10)), (1, 2), (10, 2))
"""Open (x, y) <-> (x, y + 1) edges across a room wall."""


def _blocked() -> np.ndarray:
    """bool[WIDTH, HEIGHT, 4]: whether each move from each cell hits a wall."""
    blocked = np.zeros((WIDTH, HEIGHT, 4), dtype=bool)
    x, y = np.arange(WIDTH), np.arange(HEIGHT)
    # Every room is closed on its four sides; the outer border is a room side too.
    blocked[x % ROOM == ROOM - 1, :, RIGHT] = True
    blocked[x % ROOM == 0, :, LEFT] = True
    blocked[:, y % ROOM == ROOM - 1, UP] = True
    blocked[:, y % ROOM == 0, DOWN] = True
    for dx, dy in HORIZONTAL_DOORS:
        blocked[dx, dy, RIGHT] = blocked[dx + 1, dy, LEFT] = False
    for dx, dy in VERTICAL_DOORS:
        blocked[dx, dy, UP] = blocked[dx, dy + 1, DOWN] = False
    return blocked


BLOCKED = _blocked()
"""BLOCKED[x, y, action]: the move hits a wall (the agent stays)."""


def _next_cell() -> np.ndarray:
    """int32[WIDTH, HEIGHT, 4, 2]: the cell (x, y) each move leads to."""
    cells = np.stack(np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT), indexing="ij"), axis=-1)
    moved = cells[:, :, None, :] + MOVES[None, None, :, :]
    return np.where(BLOCKED[..., None], cells[:, :, None, :], moved).astype(np.int32)


NEXT_CELL = _next_cell()
"""NEXT_CELL[x, y, action] = (x', y'): one gather is the whole transition."""
BLOCKED.flags.writeable = False
NEXT_CELL.flags.writeable = False
