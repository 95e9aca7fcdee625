"""Craft world maps as numpy tables: walls, objects, the start; read from the shipped files.

The 11 maps of the reference implementation (RodrigoToroIcarte/reward_machines,
``envs/grids/maps/map_0..10.txt``) ship in ``maps/`` verbatim: one line per row (row 0 at the
top), one character per column: ``X`` a wall, a space an empty cell, ``A`` the empty cell where
the agent starts, a letter of :data:`PROPOSITIONS` an empty cell labelled with it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources

import numpy as np

PROPOSITIONS = ("a", "b", "c", "d", "e", "f", "g", "h")
"""The labels, in the order of ``labels``' vector (after Andreas et al. 2017's sketches):
a wood, b toolshed, c workbench, d grass, e factory, f iron, g bridge, h axe."""
NO_OBJECT = -1
"""``objects`` entry of a cell without a letter."""
WALL, EMPTY, START = "X", " ", "A"

ACTION_NAMES = ("up", "right", "down", "left")
"""Action index -> name: up row-1, right col+1, down row+1, left col-1."""
MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)], dtype=np.int32)
"""MOVES[action] = (d_row, d_col)."""

MAPS = tuple(range(11))
"""The shipped maps, by number; the published runs use 1-10 (map 0 is unused there)."""


@dataclass(frozen=True)
class CraftMap:
    """One map: ``walls`` bool[rows, cols], ``objects`` int32[rows, cols] (index into
    :data:`PROPOSITIONS`, or :data:`NO_OBJECT`) and the agent's ``start`` cell (row, col)."""

    walls: np.ndarray
    objects: np.ndarray
    start: tuple[int, int]

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return self.walls.shape  # type: ignore[return-value]

    def next_cells(self) -> np.ndarray:
        """int32[rows, cols, 4, 2]: the cell each action (:data:`MOVES`) leads to from each
        cell; a move into a wall or off the grid stays where it is."""
        rows, cols = self.shape
        cells = np.stack(np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij"), -1)
        target = cells[:, :, None, :] + np.asarray(MOVES)[None, None]
        inside = np.all((target >= 0) & (target < (rows, cols)), axis=-1)
        clipped = np.clip(target, 0, (rows - 1, cols - 1))
        free = inside & ~self.walls[clipped[..., 0], clipped[..., 1]]
        return np.where(free[..., None], clipped, cells[:, :, None, :]).astype(np.int32)


def parse_map(text: str, source: str = "<map>") -> CraftMap:
    """A map from its text (see the module docstring); a ValueError naming the file, row and
    column of what is wrong."""
    rows = [line for line in (raw.rstrip("\r") for raw in text.split("\n")) if line]
    if not rows:
        raise ValueError(f"{source}: no rows; give one line of {WALL!r}, spaces, {START!r} "
                         "and letters per row")  # fmt: skip
    width = len(rows[0])
    walls = np.zeros((len(rows), width), dtype=bool)
    objects = np.full((len(rows), width), NO_OBJECT, dtype=np.int32)
    starts = []
    for i, row in enumerate(rows):
        if len(row) != width:
            raise ValueError(f"{source}: row {i} has {len(row)} columns, row 0 has {width}; "
                             "every row must be as wide")  # fmt: skip
        for j, char in enumerate(row):
            if char == WALL:
                walls[i, j] = True
            elif char == START:
                starts.append((i, j))
            elif char in PROPOSITIONS:
                objects[i, j] = PROPOSITIONS.index(char)
            elif char != EMPTY:
                allowed = f"{WALL!r}, a space, {START!r}, {', '.join(PROPOSITIONS)}"
                raise ValueError(f"{source}: row {i}, column {j}: {char!r}; allowed: {allowed}")
    if len(starts) != 1:
        raise ValueError(f"{source}: {len(starts)} start cells ({START!r}); give exactly one")
    return CraftMap(walls, objects, starts[0])


def load_map(number: int) -> CraftMap:
    """Shipped map ``number`` (0-10)."""
    if isinstance(number, bool) or not isinstance(number, int | np.integer) or number not in MAPS:
        raise ValueError(f"Craft map {number!r}; allowed: {MAPS[0]}-{MAPS[-1]}")
    return _load_map(int(number))


@functools.cache
def _load_map(number: int) -> CraftMap:
    path = resources.files("rmgeco.envs.craft") / "maps" / f"map_{number}.txt"
    return parse_map(path.read_text(encoding="utf-8"), source=f"map_{number}.txt")
