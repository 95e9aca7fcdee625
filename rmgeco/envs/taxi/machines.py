"""Reward machines of the task settings, at a resolution (``sector_size``, see `sectors`).

The construction (stages, sector states, edges and their formulas) is described in
:mod:`rmgeco.envs.taxi.machine_builder`; here are the settings' tasks.

Grid Navigation (exactly the paper's): states S0..S{n-1}, ``on_passenger``, ``picked_up``;
3 / 6 / 18 states on the 4x4 map for the whole map / 2 / 1. At 1x1 the edges are 16
self-loops + 38 between neighbouring cells (19 passable borders, both ways) + 2 per open
neighbour of the passenger's cell (both ways) + the ``on_passenger`` self-loop + the pickup
edge: 60 for a passenger cell with two open neighbours, as (0, 0), (0, 1), (0, 2), (0, 3),
(2, 2), (2, 3), (3, 2) or (3, 3) (the paper does not say which cell it used). The count
keeps the passenger's own 1x1 sector state with its self-loop and border edges, as the
sector graph is the same in every context: a taxi on that cell is ``on_passenger``, so in GN
those edges never fire.

Apple Picking: one stage per picked-up count (``S3``, ``on_apple``, ``picked1_S3``, ...,
terminal ``all_picked``), N (S + 1) + 1 states; counts forget which apples remain, so each
stage's on-apple state neighbours every apple cell. Pickup and Drop-off: stages "to the
passenger" (``S3``, ``on_passenger``) and "carrying" (``carrying_S3``,
``carrying_at_destination``), terminal ``delivered``; several passengers are served in turn
(``pickup_order`` 0, 1, ... and capacity 1); intermediate dropoffs must be off. An unpinned
entity cell makes every free cell a possible target.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import numpy as np

from rmgeco.envs.taxi.labels import passenger_suffix, propositions
from rmgeco.envs.taxi.machine_builder import MachineBuilder, Stage, Task, make_stage
from rmgeco.envs.taxi.sectors import Sectors, SectorSize, make_sectors
from rmgeco.envs.taxi.types import UNLIMITED, EnvParams
from rmgeco.rm.machine import RewardMachine


def _numpy(params: EnvParams) -> EnvParams:
    return jax.tree.map(np.asarray, params)


def _gn_task(params: Any, sectors: Sectors) -> Task:
    stage = make_stage(sectors, "", "on_passenger", params.passenger_start, "picked_up")
    return Task((stage,), "picked_up")


def _ap_task(params: Any, sectors: Sectors) -> Task:
    pins = params.passenger_start
    # A pickup empties the taxi's cell only when no two apples can share a cell.
    distinct = bool((pins >= 0).all()) and len({tuple(c) for c in pins.tolist()}) == len(pins)
    stages = []
    for g in range(len(pins)):
        prefix, progress = f"picked{g}_" if g else "", f"picked_ge{g + 1}"
        stages.append(make_stage(sectors, prefix, "on_apple", pins, progress, g > 0, distinct))
    return Task(tuple(stages), "all_picked")


def _pd_stages(params: Any, sectors: Sectors) -> tuple[Stage, ...]:
    num_passengers = len(params.passenger_start)
    if not bool(params.no_intermediate_dropoff):
        raise ValueError(
            "pd machines need no_intermediate_dropoff=True: an intermediate dropoff would leave "
            "the passenger away from the cell its stage expects"
        )
    in_turn = list(params.pickup_rank) == list(range(num_passengers))
    if num_passengers > 1 and not (in_turn and int(params.max_capacity[0]) == 1):
        raise ValueError(
            "pd machines with several passengers serve them in turn: give "
            f"pickup_order={tuple(range(num_passengers))} and max_capacity=1"
        )
    stages: list[Stage] = []
    for p in range(num_passengers):
        sfx = passenger_suffix(p, num_passengers)
        start, goal = params.passenger_start[p : p + 1], params.passenger_destination[p : p + 1]
        to = f"to{sfx}_" if p else ""
        stages.append(make_stage(sectors, to, f"on_passenger{sfx}", start, f"picked_up{sfx}"))
        stages.append(
            make_stage(sectors, f"carrying{sfx}_", f"at_destination{sfx}", goal, f"delivered{sfx}")
        )
    return tuple(stages)


def _pd_task(params: Any, sectors: Sectors) -> Task:
    return Task(_pd_stages(params, sectors), "delivered")


def _pdfc_task(params: Any, sectors: Sectors) -> Task:
    if int(params.max_fuel[0]) >= UNLIMITED:
        raise ValueError("pdfc machines need a finite max_fuel")
    stations = frozenset(
        (int(r), int(c)) for r, c in np.argwhere(params.station_type == params.fuel_type[0])
    )
    if not stations:
        raise ValueError("pdfc machines need a station of the taxi's fuel type on the map")
    return Task(_pd_stages(params, sectors), "delivered", stations)


TASKS: dict[str, Callable[[Any, Sectors], Task]] = {
    "gn": _gn_task, "ap": _ap_task, "pd": _pd_task, "pdfc": _pdfc_task,
}  # fmt: skip


def build_machine(setting: str, params: EnvParams, sector_size: SectorSize) -> RewardMachine:
    """The reward machine of one context (unbatched ``params``) at a sector size.

    Its alphabet is the setting's proposition list (`labels.propositions`); its state formulas
    put an episode's start in the taxi's start sector (or on the target). ``setting`` is a
    name: ``gn``, ``ap``, ``pd`` or ``pdfc``.
    """
    name = setting
    if name not in TASKS:
        raise ValueError(f"setting {name!r}; allowed: {', '.join(map(repr, TASKS))}")
    host: Any = _numpy(params)
    if host.taxi_start.shape[0] != 1:
        raise ValueError(f"{name} machines are single-taxi; got {host.taxi_start.shape[0]} taxis")
    sectors = make_sectors(host, sector_size)
    task = TASKS[name](host, sectors)
    num_rows, num_cols = host.blocked.shape
    alphabet = propositions(name, num_rows, num_cols, host.passenger_start.shape[0], sector_size)
    builder = MachineBuilder(task, sectors, alphabet)
    row, col = (int(v) for v in host.taxi_start[0])
    initial = 0
    if row >= 0:  # a pinned start: begin where the taxi is (state formulas agree)
        first = task.stages[0]
        due = (row, col) in first.cells and not first.may_be_empty
        initial = builder.classify(0, ((row, col), due))
    return builder.machine(initial)
