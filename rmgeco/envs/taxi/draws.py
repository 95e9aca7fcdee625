"""What the context spaces draw: wall patterns, pinned passenger cells, distinct draws.

Wall patterns (the ``obstacles`` space): a *slot* is an inner separator of the map (between
horizontally adjacent cells) that a wall can occupy. Slot ``(r, c)`` is the separator east
of cell ``(r, c)``, so it is stored in ``wall_east[r, c]``. Vertical moves are never walled
in the map format, so separators are the only walls there are. Connectivity is checked with
breadth-first search over :func:`rmgeco.envs.taxi.navigation.move_table`, the environment's own
move rule.

Pinned cells (the entity spaces): every passenger's start cell and, unless pickup-only, its
destination, under the env's own distinctness rules, and how many assignments exist.
:func:`draw_distinct` turns any such draw into a list of distinct valid contexts.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Iterable, Sequence
from typing import Any

import jax.numpy as jnp
import numpy as np

from rmgeco.core.sampling import Candidates
from rmgeco.envs.taxi.build import domain_arrays
from rmgeco.envs.taxi.maps import MapArrays, format_map, parse_map
from rmgeco.envs.taxi.multi_taxi import make_env
from rmgeco.envs.taxi.navigation import move_table
from rmgeco.envs.taxi.options import TaxiOptions
from rmgeco.envs.taxi.types import EnvParams

Cell = tuple[int, int]
Description = dict[str, Any]


def wall_slots(arrays: MapArrays) -> list[Cell]:
    """The inner separators a wall can occupy, in reading order.

    A separator beside an ``X`` cell is no slot: a wall there changes no move, so it would
    only make two contexts with the same dynamics look different.
    """
    num_rows, num_cols = arrays.shape
    return [
        (r, c)
        for r in range(num_rows)
        for c in range(num_cols - 1)
        if not (arrays.blocked[r, c] or arrays.blocked[r, c + 1])
    ]


def with_walls(arrays: MapArrays, walls: Iterable[Cell]) -> MapArrays:
    """The map with every inner separator cleared, then a wall east of each cell in ``walls``.

    The last column keeps ``wall_east`` True: that is the right border.
    """
    wall_east = np.zeros_like(arrays.wall_east)
    wall_east[:, -1] = True
    for r, c in walls:
        wall_east[r, c] = True
    return dataclasses.replace(arrays, wall_east=wall_east)


def separator_columns(slots: Iterable[Cell]) -> dict[int, list[Cell]]:
    """Slots grouped by separator column ``c`` (the separator between cell columns c, c+1)."""
    columns: dict[int, list[Cell]] = {}
    for r, c in slots:
        columns.setdefault(c, []).append((r, c))
    return columns


def repair_full_columns(rng: np.random.Generator, walls: set[Cell], slots: list[Cell]) -> set[Cell]:
    """Remove one uniformly drawn wall from every separator column whose slots are all walls.

    A fully walled separator column cuts the map in two (no horizontal move crosses it and
    vertical moves stay inside a cell column), so the original repaired it this way.
    """
    walls = set(walls)
    for _, column in sorted(separator_columns(slots).items()):
        if all(slot in walls for slot in column):
            walls.remove(column[int(rng.integers(len(column)))])
    return walls


def draw_walls(rng: np.random.Generator, slots: list[Cell]) -> list[Cell]:
    """The original's draw: a number of walls uniform in ``0..S-1`` (S slots), then which
    slots uniformly without replacement, then :func:`repair_full_columns`. Sorted."""
    if not slots:
        return []
    count = int(rng.integers(0, len(slots)))
    chosen = rng.choice(len(slots), size=count, replace=False)
    return sorted(repair_full_columns(rng, {slots[int(i)] for i in chosen}, slots))


def count_wall_patterns(arrays: MapArrays, slots: list[Cell]) -> int | None:
    """How many distinct connected wall patterns exist, when that is known exactly.

    Without ``X`` cells every cell column is one vertical corridor, so a pattern is connected
    exactly when no separator column is fully walled: ``(2**R - 1) ** (C - 1)``; every such
    pattern can be drawn. With ``X`` cells connectivity depends on the cells too and no count
    is given (None): sampling then relies on its bounded number of draws.
    """
    if arrays.blocked.any():
        return None
    count = 1
    for column in separator_columns(slots).values():
        count *= 2 ** len(column) - 1
    return count


def _reach(neighbours: dict[Cell, set[Cell]], start: Cell) -> set[Cell]:
    seen, queue = {start}, deque([start])
    while queue:
        for nxt in neighbours[queue.popleft()]:
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen


def is_connected(params: EnvParams) -> bool:
    """Every free cell can reach every other free cell (so every pinned entity is reachable
    from wherever the taxi starts). BFS forwards and backwards over the move table, so the
    check does not assume that moves are symmetric."""
    table = move_table(params)
    blocked = np.asarray(params.blocked)
    free = [(int(r), int(c)) for r, c in zip(*np.nonzero(~blocked), strict=True)]
    forward: dict[Cell, set[Cell]] = {cell: set() for cell in free}
    backward: dict[Cell, set[Cell]] = {cell: set() for cell in free}
    for cell in free:
        for move in range(4):
            target = (int(table[cell][move][0]), int(table[cell][move][1]))
            forward[cell].add(target)
            backward[target].add(cell)
    everything = set(free)
    return _reach(forward, free[0]) == everything and _reach(backward, free[0]) == everything


def cell_list(cells: Sequence[Sequence[int]]) -> list[list[int]]:
    """Cells as JSON-ready ``[row, col]`` lists of plain ints."""
    return [[int(r), int(c)] for r, c in cells]


def draw_pins(
    rng: np.random.Generator, free: list[Cell], options: TaxiOptions
) -> Description | None:
    """Pinned start (and, unless pickup-only, destination) cells for every passenger, under
    the env's own distinctness rules; None when the rules leave no cell."""
    num = options.num_passengers
    chosen = rng.choice(len(free), num, replace=not options.distinct_passenger_starts)
    starts = [free[int(i)] for i in chosen]
    pins: Description = {"passenger_start_cells": cell_list(starts)}
    if options.pickup_only:
        return pins
    destinations: list[Cell] = []
    for start in starts:
        taken = set(destinations) if options.distinct_destinations else set()
        allowed = [cell for cell in free if cell != start and cell not in taken]
        if not allowed:
            return None
        destinations.append(allowed[int(rng.integers(len(allowed)))])
    pins["passenger_destinations"] = cell_list(destinations)
    return pins


def count_pins(num_free: int, options: TaxiOptions) -> int | None:
    """How many distinct pin assignments exist (None where we have no closed form)."""
    num = options.num_passengers
    starts = math.perm(num_free, num) if options.distinct_passenger_starts else num_free**num
    if options.pickup_only:
        return starts
    if not options.distinct_destinations:
        return starts * (num_free - 1) ** num
    if options.distinct_passenger_starts:
        # Injective destinations that avoid each passenger's own (distinct) start cell:
        # inclusion-exclusion over the passengers sent to their own start.
        avoid = sum(
            (-1) ** j * math.comb(num, j) * math.perm(num_free - j, num - j) for j in range(num + 1)
        )
        return starts * avoid
    return None


def shared_pins(
    rng: np.random.Generator,
    free: list[Cell],
    options: TaxiOptions,
    placement: str,
    given: dict[str, Sequence[Sequence[int]] | None],
) -> Description:
    """The pinned passenger cells every context of an ``obstacles`` set shares.

    ``placement="first-free"``: starts on the first free cells in reading order, destinations
    (unless pickup-only) on the last ones, backwards; ``"drawn"``: drawn once from ``rng``, as
    the original did. A cell list in ``given`` (not None) replaces the placement's.
    """
    num = options.num_passengers
    if placement == "drawn":
        pins = draw_pins(rng, free, options)
        if pins is None:
            raise ValueError("entity_placement='drawn': the map has too few free cells")
    elif placement == "first-free":
        pins = {"passenger_start_cells": cell_list(free[:num])}
        pins["passenger_destinations"] = cell_list(free[::-1][:num])
    else:
        raise ValueError(f"entity_placement: {placement!r}; allowed: 'first-free', 'drawn'")
    pins.update({key: cell_list(cells) for key, cells in given.items() if cells is not None})
    if options.pickup_only:
        pins.pop("passenger_destinations", None)  # pickup-only passengers have none
    return pins


def _with_walls_of(params: EnvParams, arrays: MapArrays) -> EnvParams:
    return params.replace(wall_east=jnp.asarray(arrays.wall_east))


def _base_map(env_options: dict[str, Any]) -> MapArrays:
    return domain_arrays(env_options.get("domain_map", TaxiOptions.domain_map))


def obstacle_candidates(
    rng: np.random.Generator,
    env_options: dict[str, Any],
    placement: str,
    given: dict[str, Sequence[Sequence[int]] | None],
    space: str,
) -> tuple[Candidates, dict[str, Any]]:
    """The ``obstacles`` draw: wall patterns on the setting's map, and the shared env options
    with the passenger cells pinned (see :func:`shared_pins`)."""
    base = _base_map(env_options)
    pins = shared_pins(rng, base.free_cells, TaxiOptions(**env_options), placement, given)
    env_options = {**env_options, **pins}
    params = make_env(**env_options)[1]  # also validates the pins
    if not is_connected(_with_walls_of(params, with_walls(base, []))):
        raise ValueError(f"{space}: the map is not connected even with no inner walls")
    slots = wall_slots(base)

    def draw(rng: np.random.Generator) -> Description:
        return {"domain_map": format_map(with_walls(base, draw_walls(rng, slots)))}

    def valid(description: Description) -> bool:
        return is_connected(_with_walls_of(params, parse_map(description["domain_map"])))

    what = f"connected wall patterns on {len(slots)} slots"
    return Candidates(draw, valid, count_wall_patterns(base, slots), what), env_options


def world_candidates(env_options: dict[str, Any], space: str) -> Candidates:
    """The ``walls-entities`` draw: a wall pattern as ``obstacles`` draws it and the
    passenger cells as the entity spaces draw them, both per context; connected maps only."""
    base = _base_map(env_options)
    params = make_env(**env_options)[1]
    if not is_connected(_with_walls_of(params, with_walls(base, []))):
        raise ValueError(f"{space}: the map is not connected even with no inner walls")
    slots, options = wall_slots(base), TaxiOptions(**env_options)

    def draw(rng: np.random.Generator) -> Description | None:
        pins = draw_pins(rng, base.free_cells, options)
        walled = {"domain_map": format_map(with_walls(base, draw_walls(rng, slots)))}
        return None if pins is None else walled | pins

    def valid(description: Description) -> bool:
        return is_connected(_with_walls_of(params, parse_map(description["domain_map"])))

    patterns, pins = count_wall_patterns(base, slots), count_pins(len(base.free_cells), options)
    count = None if patterns is None or pins is None else patterns * pins
    what = f"connected wall patterns on {len(slots)} slots x {len(base.free_cells)} free cells"
    return Candidates(draw, valid, count, what)


def entity_candidates(env_options: dict[str, Any], space: str) -> Candidates:
    """The entity spaces' draw: pinned passenger cells on the setting's (connected) map."""
    if not is_connected(make_env(**env_options)[1]):
        raise ValueError(f"{space}: the map is not connected, a pinned cell could be unreachable")
    free, options = _base_map(env_options).free_cells, TaxiOptions(**env_options)
    what = f"{len(free)} free cells, {options.num_passengers} passenger(s)"
    draw = lambda rng: draw_pins(rng, free, options)  # noqa: E731
    return Candidates(draw, lambda _: True, count_pins(len(free), options), what)
