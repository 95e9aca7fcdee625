"""Sectors: the map cut into square blocks of cells, the positions a task's reward machine sees.

A map of R x C cells with ``sector_size`` s is cut into blocks of s x s cells, row-major from
the top-left corner; blocks at the right and bottom edges are smaller when s does not divide
the map (4 x 4 with s = 3 gives sectors of 3 x 3, 3 x 1, 1 x 3 and 1 x 1 cells).
``sector_size=None`` or ``"whole"`` is one sector holding the whole map. Sector k is named
``s{k}`` as a proposition (the taxi is in it) and ``S{k}`` as a reward-machine state.

Two sectors are adjacent when a taxi can cross their border in one move: some cell of one has
a move (by the environment's own rule, `rmgeco.envs.taxi.navigation.move_table`) that leads into
the other. Walls and X cells therefore cut sectors apart; vertical moves are never walled.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.maps import MAX_COLS, MAX_ROWS
from rmgeco.envs.taxi.navigation import move_table
from rmgeco.envs.taxi.types import EnvParams

SectorSize = int | str | None
"""An int s (sectors of s x s cells), or None / ``"whole"`` (the whole map is one sector)."""

Cell = tuple[int, int]
MAX_SECTOR_SIZE = max(MAX_ROWS, MAX_COLS)
"""Largest sector side: a larger one holds any allowed map in one sector, as ``"whole"``."""


def normalize_sector_size(sector_size: SectorSize) -> int | None:
    """The sector size as a positive int, or None for the whole map; ValueError otherwise."""
    if sector_size is None or sector_size == "whole":
        return None
    if isinstance(sector_size, bool) or not isinstance(sector_size, int | np.integer):
        raise ValueError(
            f"resolution: {sector_size!r}; give a sector side in cells (a positive int), None or "
            "'whole'"
        )
    if not 1 <= sector_size <= MAX_SECTOR_SIZE:
        raise ValueError(
            f"resolution: {sector_size}; allowed: 1 to {MAX_SECTOR_SIZE} cells per sector side "
            "(the largest map side)"
        )
    return int(sector_size)


def sector_index(num_rows: int, num_cols: int, sector_size: SectorSize) -> np.ndarray:
    """int32[R, C]: the sector of every cell (row-major over blocks of the sector size)."""
    size = normalize_sector_size(sector_size)
    if size is None:
        return np.zeros((num_rows, num_cols), dtype=np.int32)
    blocks_per_row = -(-num_cols // size)  # ceiling division: edge blocks may be narrower
    rows, cols = np.mgrid[0:num_rows, 0:num_cols]
    return ((rows // size) * blocks_per_row + cols // size).astype(np.int32)


def num_sectors(num_rows: int, num_cols: int, sector_size: SectorSize) -> int:
    """How many sectors an R x C map has at this sector size."""
    return int(sector_index(num_rows, num_cols, sector_size).max()) + 1


def sector_names(num_rows: int, num_cols: int, sector_size: SectorSize) -> list[str]:
    """Proposition names ``s0, s1, ...`` of the sectors."""
    return [f"s{k}" for k in range(num_sectors(num_rows, num_cols, sector_size))]


@dataclass(frozen=True, eq=False)
class Sectors:
    """The sectors of one map: cell -> sector, and which sectors a taxi can move between.

    ``moves`` is the environment's move table (int[R, C, 4, 2], see ``move_table``), kept so
    that reward-machine builders ask the same rule about single cells.
    """

    sector_size: int | None
    index: np.ndarray  # int32[R, C]
    adjacency: np.ndarray  # bool[S, S]: [i, j] a move leads from i into j; False on the diagonal
    moves: np.ndarray  # int[R, C, 4, 2]
    blocked: np.ndarray  # bool[R, C]

    @property
    def count(self) -> int:
        return int(self.adjacency.shape[0])

    @property
    def names(self) -> list[str]:
        return [f"s{k}" for k in range(self.count)]

    def of(self, cell: Cell) -> int:
        """The sector of a cell."""
        return int(self.index[cell])

    def cells(self, sector: int) -> list[Cell]:
        """The free (not X) cells of a sector, row-major."""
        rows, cols = np.nonzero((self.index == sector) & ~self.blocked)
        return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True)]

    def neighbours(self, sector: int) -> list[int]:
        """The sectors adjacent to ``sector``, ascending."""
        return [int(j) for j in np.flatnonzero(self.adjacency[sector])]

    def next_cells(self, cell: Cell) -> list[Cell]:
        """The distinct cells one move can reach from ``cell``, itself excluded."""
        targets = {(int(r), int(c)) for r, c in self.moves[cell]}
        return sorted(targets - {cell})

    def place(self, cells: list[Cell]) -> tuple[float, float] | None:
        """The cells' centre as (row, col) scaled to [0, 1] by the map's larger side (the
        padded map's, so every map of a task shares the frame); None for no cells."""
        if not cells:
            return None
        scale = max(max(self.blocked.shape) - 1, 1)
        rows, cols = zip(*cells, strict=True)
        return float(np.mean(rows)) / scale, float(np.mean(cols)) / scale

    @property
    def free_cells(self) -> list[Cell]:
        rows, cols = np.nonzero(~self.blocked)
        return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True)]


def make_sectors(params: EnvParams, sector_size: SectorSize) -> Sectors:
    """The sectors of the map in ``params`` (one context, unbatched) at ``sector_size``."""
    blocked = np.asarray(params.blocked, dtype=bool)
    if blocked.ndim != 2:
        raise ValueError(f"params.blocked has shape {blocked.shape}; pass one context's params")
    num_rows, num_cols = blocked.shape
    index = sector_index(num_rows, num_cols, sector_size)
    # move_table indexes with traced cells, so it needs JAX leaves (params may be numpy here).
    moves = move_table(jax.tree.map(jnp.asarray, params))
    count = int(index.max()) + 1
    adjacency = np.zeros((count, count), dtype=bool)
    for row in range(num_rows):
        for col in range(num_cols):
            for target in moves[row, col]:
                adjacency[index[row, col], index[target[0], target[1]]] = True
    np.fill_diagonal(adjacency, False)
    return Sectors(normalize_sector_size(sector_size), index, adjacency, moves, blocked)
