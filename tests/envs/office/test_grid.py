"""The Office map: every door of the facts, every wall, the border, connectivity."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from rmgeco.envs.office import BLOCKED, HEIGHT, NEXT_CELL, START, WIDTH
from rmgeco.envs.office.grid import ACTION_NAMES, MOVES

from .conftest import DOWN, LEFT, RIGHT, UP, move, walk

# The doors as the facts list them: (x, y) <-> (x + 1, y) and (x, y) <-> (x, y + 1).
FACT_HORIZONTAL = {(2, 1), (5, 1), (8, 1), (2, 7), (5, 7), (8, 7)}
FACT_VERTICAL = {(1, 5), (4, 5), (7, 5), (10, 5), (1, 2), (10, 2)}


def _room(x: int, y: int) -> tuple[int, int]:
    return x // 3, y // 3


def _open_edges() -> set[tuple[tuple[int, int], tuple[int, int]]]:
    """Unordered pairs of adjacent cells one move joins (read from NEXT_CELL)."""
    edges = set()
    for x in range(WIDTH):
        for y in range(HEIGHT):
            for action in range(4):
                target = tuple(int(v) for v in NEXT_CELL[x, y, action])
                if target != (x, y):
                    edges.add(tuple(sorted([(x, y), target])))
    return edges  # type: ignore[return-value]


def test_shapes_and_action_order():
    assert BLOCKED.shape == (12, 9, 4) and BLOCKED.dtype == bool
    assert NEXT_CELL.shape == (12, 9, 4, 2) and NEXT_CELL.dtype == np.int32
    assert ACTION_NAMES == ("up", "right", "down", "left")
    assert MOVES.tolist() == [[0, 1], [1, 0], [0, -1], [-1, 0]]
    assert START == (2, 1)


def test_first_moves_from_the_start():
    assert walk([UP]) == [(2, 2)]
    assert walk([UP, UP]) == [(2, 2), (2, 2)]  # the 2|3 row wall at x = 2 has no door
    assert walk([RIGHT, LEFT]) == [(3, 1), (2, 1)]  # the door at y = 1
    assert walk([DOWN, DOWN]) == [(2, 0), (2, 0)]  # the outer border
    assert walk([LEFT, LEFT, LEFT]) == [(1, 1), (0, 1), (0, 1)]


@pytest.mark.parametrize("door", sorted(FACT_HORIZONTAL))
def test_horizontal_door_both_ways(door):
    x, y = door
    assert move(x, y, RIGHT) == (x + 1, y)
    assert move(x + 1, y, LEFT) == (x, y)
    # The same wall one row below the door is closed.
    assert move(x, y - 1, RIGHT) == (x, y - 1)
    assert move(x + 1, y - 1, LEFT) == (x + 1, y - 1)


@pytest.mark.parametrize("door", sorted(FACT_VERTICAL))
def test_vertical_door_both_ways(door):
    x, y = door
    assert move(x, y, UP) == (x, y + 1)
    assert move(x, y + 1, DOWN) == (x, y)
    neighbour = x + 1 if x % 3 != 2 else x - 1  # the next column of the same room
    assert move(neighbour, y, UP) == (neighbour, y)
    assert move(neighbour, y + 1, DOWN) == (neighbour, y + 1)


def test_walls_without_doors():
    assert move(2, 4, RIGHT) == (2, 4)  # the middle row of rooms has no side doors
    assert move(5, 3, RIGHT) == (5, 3)
    assert move(4, 2, UP) == (4, 2)  # rows 2|3: doors only at x = 1 and 10
    assert move(7, 3, DOWN) == (7, 3)
    assert move(3, 5, UP) == (3, 5)  # rows 5|6: doors at x = 1, 4, 7, 10 only
    assert move(4, 4, UP) == (4, 5)  # inside a room every move is open
    assert move(4, 4, LEFT) == (3, 4)


def test_outer_border_is_a_wall():
    for y in range(HEIGHT):
        assert move(0, y, LEFT) == (0, y)
        assert move(11, y, RIGHT) == (11, y)
    for x in range(WIDTH):
        assert move(x, 0, DOWN) == (x, 0)
        assert move(x, 8, UP) == (x, 8)


def test_moves_are_unit_steps_and_reversible():
    opposite = {UP: DOWN, DOWN: UP, LEFT: RIGHT, RIGHT: LEFT}
    for x in range(WIDTH):
        for y in range(HEIGHT):
            for action in range(4):
                tx, ty = (int(v) for v in NEXT_CELL[x, y, action])
                if BLOCKED[x, y, action]:
                    assert (tx, ty) == (x, y)
                else:
                    assert (tx - x, ty - y) == tuple(MOVES[action])
                    assert not BLOCKED[tx, ty, opposite[action]]


def test_door_pairs_are_exactly_those_of_the_facts():
    crossing = {edge for edge in _open_edges() if _room(*edge[0]) != _room(*edge[1])}
    horizontal = {a for a, b in crossing if b == (a[0] + 1, a[1])}
    vertical = {a for a, b in crossing if b == (a[0], a[1] + 1)}
    assert len(crossing) == 12
    assert horizontal == FACT_HORIZONTAL and vertical == FACT_VERTICAL
    # Inside the twelve rooms every one of the 12 adjacencies of a 3 x 3 block is open.
    assert len(_open_edges()) == 12 * 12 + 12


def test_every_cell_is_reachable_from_the_start():
    seen, frontier = {START}, deque([START])
    while frontier:
        x, y = frontier.popleft()
        for action in range(4):
            target = tuple(int(v) for v in NEXT_CELL[x, y, action])
            if target not in seen:
                seen.add(target)
                frontier.append(target)
    assert len(seen) == 108 == WIDTH * HEIGHT
