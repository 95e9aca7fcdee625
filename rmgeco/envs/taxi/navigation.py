"""Shortest paths on a map, from the environment's own move rule (no second copy of it)."""

from __future__ import annotations

from collections import deque

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.dynamics import move_target
from rmgeco.envs.taxi.types import ActionKind, EnvParams

MOVES = (ActionKind.SOUTH, ActionKind.NORTH, ActionKind.EAST, ActionKind.WEST)


def move_table(params: EnvParams) -> np.ndarray:
    """int[R, C, 4, 2]: the cell each move (south, north, east, west) leads to; a blocked
    move leads back to the cell itself. X cells get their own cell everywhere."""
    params = jax.tree.map(jnp.asarray, params)  # numpy leaves (host copies) work too
    num_rows, num_cols = params.blocked.shape
    rows, cols = np.mgrid[0:num_rows, 0:num_cols]
    cells = np.stack([rows, cols], axis=-1).reshape(-1, 2).astype(np.int32)
    table = np.array(_move_targets(params, cells)).reshape(num_rows, num_cols, 4, 2)
    blocked = np.asarray(params.blocked)
    table[blocked] = np.stack([rows, cols], axis=-1)[blocked][:, None, :]
    return table


@jax.jit  # one program per map size: drawing a context set builds many tables
def _move_targets(params: EnvParams, cells: jax.Array) -> jax.Array:
    def targets(cell: jax.Array) -> jax.Array:
        def one(kind: int) -> jax.Array:
            target, passable = move_target(params, cell, jnp.int32(kind))
            return jnp.where(passable, target, cell)

        return jnp.stack([one(int(kind)) for kind in MOVES])

    return jax.vmap(targets)(cells)


def shortest_path(table: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[int]:
    """Move actions (0 south, 1 north, 2 east, 3 west) of a shortest path; ValueError if none."""
    previous: dict[tuple[int, int], tuple[tuple[int, int], int] | None] = {start: None}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        if cell == goal:
            break
        for move in range(4):
            nxt = (int(table[cell][move][0]), int(table[cell][move][1]))
            if nxt not in previous:
                previous[nxt] = (cell, move)
                queue.append(nxt)
    if goal not in previous:
        raise ValueError(f"no path from {start} to {goal} on this map")
    path: list[int] = []
    step = previous[goal]
    while step is not None:
        cell, move = step
        path.append(move)
        step = previous[cell]
    return path[::-1]
