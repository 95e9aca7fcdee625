"""Reward machines of the task settings, at a resolution (``sector_size``, see `sectors`).

Every machine is built the same way. A task is a sequence of *stages*; a stage has target
cells (the passenger, its destination, the apples) and a *progress* proposition that turns
true when the stage is done (``picked_up``, ``delivered``, ``picked_ge{k}``). Its states are
one per sector (``S{k}``: the taxi is in sector k, not on a due target) and one on-target
state; one terminal state ends the task, and only the edge into it pays reward 1. With fuel
(PDFC) every stage also has a *low-fuel* copy (names with ``low_``), entered when
``fuel_low`` turns true, whose special state is ``at_station`` instead of the on-target
state; a refuel (only possible there) leads back. Progress can happen in either copy.

Edges are the union of (1) the sector graph in every stage: a self-loop on every sector state
and an edge between sectors that share a passable border (`Sectors.adjacency`), and (2) every
transition one env step can make between the situations a state stands for (a move, a stay,
progress on a due target, fuel turning low, a refuel), found with the env's move table, so no
label the env can produce lacks an edge. Edge formulas are the target state's defining
literals, plus ``!s_i`` for the sectors of the source's other sector successors (so that
sector edges exclude each other), minus the literals shared by all the source's edges (they
decide nothing). Each (source, target) pair has one edge.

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
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import jax
import numpy as np

from rmgeco.env.config import UNLIMITED, EnvParams
from rmgeco.rm.machine import RewardMachine
from rmgeco.tasks.labels import passenger_suffix, propositions
from rmgeco.tasks.sectors import Cell, Sectors, SectorSize, make_sectors

if TYPE_CHECKING:
    from rmgeco.tasks.settings import TaskSetting

Literals = dict[str, bool]
Situation = tuple[Cell, bool]  # (taxi cell, whether a due target is on it)


@dataclass(frozen=True)
class Stage:
    """One step of a task: get to a due target, then make progress there."""

    prefix: str  # state-name prefix ("" for the first stage)
    target: str  # proposition: the taxi is on a due target
    cells: frozenset[Cell]  # where targets can be
    progress: str  # monotone proposition that turns true when the stage is done
    may_be_empty: bool  # a target cell may hold no due target (served apple, unpinned entity)
    consumes: bool  # after progress the taxi's cell holds no due target of the next stage


@dataclass(frozen=True)
class Task:
    stages: tuple[Stage, ...]
    terminal: str
    stations: frozenset[Cell] | None = None  # PDFC: stations of the taxi's type; None: no fuel


def _numpy(params: EnvParams) -> EnvParams:
    return jax.tree.map(np.asarray, params)


class _Builder:
    """Turns a Task on a map into a RewardMachine (see the module docstring)."""

    def __init__(self, task: Task, sectors: Sectors, alphabet: tuple[str, ...]) -> None:
        self.task, self.sectors, self.alphabet = task, sectors, alphabet
        lows = (False, True) if task.stations is not None else (False,)
        self.families = [(g, low) for g in range(len(task.stages)) for low in lows]
        self.width = sectors.count + 1  # sector states, then the special state
        self.terminal = len(self.families) * self.width
        self.allowed = [set(self.situations(stage)) for stage in task.stages]

    def state(self, family: int, sector: int | None) -> int:
        return family * self.width + (self.sectors.count if sector is None else sector)

    def family_index(self, stage: int, low: bool) -> int:
        return self.families.index((stage, low))

    def classify(self, family: int, situation: Situation) -> int:
        """The state for a situation: the special state (on a due target; at a station when
        fuel is low) or the sector state of the cell."""
        (cell, due), (_, low) = situation, self.families[family]
        special = cell in (self.task.stations or ()) if low else due
        return self.state(family, None if special else self.sectors.of(cell))

    def situations(self, stage: Stage) -> list[Situation]:
        """Every (cell, due) the taxi can be in during a stage."""
        out = []
        for cell in self.sectors.free_cells:
            if cell in stage.cells:
                out.append((cell, True))
            if cell not in stage.cells or stage.may_be_empty:
                out.append((cell, False))
        return out

    def moves(self, g: int, situation: Situation) -> list[Situation]:
        """Same-stage situations one step leads to: a stay, or a move to a next cell."""
        out = [situation]
        for cell in self.sectors.next_cells(situation[0]):
            out += [(cell, due) for due in (True, False) if (cell, due) in self.allowed[g]]
        return out

    def landing(self, stage: int, cell: Cell) -> list[tuple[int, Situation | None]]:
        """(next stage, situation) right after progress at ``cell``; None at the end."""
        stages = self.task.stages
        if stage + 1 == len(stages):
            return [(stage + 1, None)]
        after = stages[stage + 1]
        dues = [True] if cell in after.cells and not stages[stage].consumes else []
        if cell not in after.cells or after.may_be_empty or stages[stage].consumes:
            dues.append(False)
        return [(stage + 1, (cell, due)) for due in dues]

    def successors(self, family: int, situation: Situation) -> set[int]:
        """RM states one env step can lead to from this family and situation."""
        g, low = self.families[family]
        nexts: list[tuple[int, Situation | None]] = [(g, s) for s in self.moves(g, situation)]
        if situation[1]:
            nexts += self.landing(g, situation[0])
        # Fuel can turn low on any step; only a refuel (on a station, in place) ends it.
        lows = {low, True} if self.task.stations is not None else {low}
        out = {
            self.terminal if s is None else self.classify(self.family_index(h, lo), s)
            for h, s in nexts
            for lo in lows
        }
        if low and situation[0] in (self.task.stations or ()):
            out.add(self.classify(self.family_index(g, False), situation))
        return out

    def edges(self) -> dict[int, set[int]]:
        out: dict[int, set[int]] = {u: set() for u in range(self.terminal)}
        for family, (g, _) in enumerate(self.families):
            for k in range(self.sectors.count):
                out[self.state(family, k)] |= {
                    self.state(family, j) for j in [k, *self.sectors.neighbours(k)]
                }
            for situation in self.situations(self.task.stages[g]):
                out[self.classify(family, situation)] |= self.successors(family, situation)
        return out

    def sector_of(self, state: int) -> int | None:
        if state == self.terminal or state % self.width == self.sectors.count:
            return None
        return state % self.width

    def literals(self, state: int) -> Literals:
        """The literals that define a state: which label puts the machine there."""
        stages = self.task.stages
        if state == self.terminal:
            return {s.progress: True for s in stages}
        g, low = self.families[state // self.width]
        lits = {s.progress: True for s in stages[:g]} | {stages[g].progress: False}
        if self.task.stations is not None:
            lits["fuel_low"] = low
        special = "at_station" if low else stages[g].target
        sector = self.sector_of(state)
        if sector is None:
            return lits | {special: True}
        return lits | {f"s{sector}": True, special: False}

    def names(self) -> list[str]:
        out = []
        for g, low in self.families:
            stage = self.task.stages[g]
            prefix = stage.prefix + ("low_" if low else "")
            special = "at_station" if low else stage.target
            out += [f"{prefix}S{k}" for k in range(self.sectors.count)]
            out.append(f"{prefix}{special}" if low or prefix else special)
        return [*out, self.task.terminal]

    def formula(self, literals: Literals) -> str:
        order = [p for p in self.alphabet if p in literals]
        text = " & ".join(p if literals[p] else f"!{p}" for p in order)
        return text or "True"

    def edge_literals(self, source: int, targets: set[int]) -> dict[int, Literals]:
        out = {}
        for v in sorted(targets):
            lits = self.literals(v)
            if self.sector_of(v) is not None:
                for w in targets:
                    sector = self.sector_of(w)
                    if sector is not None and sector != self.sector_of(v):
                        lits[f"s{sector}"] = False
            out[v] = lits
        # A literal on every edge out of the source cannot tell the edges apart: drop it.
        common = set.intersection(*(set(lits.items()) for lits in out.values()))
        return {
            v: {p: b for p, b in lits.items() if (p, b) not in common} for v, lits in out.items()
        }

    def machine(self, initial: int) -> RewardMachine:
        edges = []
        for u, targets in self.edges().items():
            for v, lits in self.edge_literals(u, targets).items():
                edges.append((u, v, self.formula(lits), 1.0 if v == self.terminal else 0.0))
        start = [self.formula(self.literals(u)) for u in range(self.terminal)]
        return RewardMachine.build(
            edges,
            initial=initial,
            terminals=[self.terminal],
            propositions=self.alphabet,
            num_states=self.terminal + 1,
            state_names=self.names(),
            state_formulas=[*start, None],
        )


def _stage(
    sectors: Sectors,
    prefix: str,
    target: str,
    pins: Any,
    progress: str,
    may_be_empty: bool = False,
    consumes: bool = False,
) -> Stage:
    """A stage whose targets are the pinned cells ``pins`` (int[K, 2]); an unpinned one makes
    every free cell a possible target."""
    unpinned = bool((pins < 0).any())
    cells = sectors.free_cells if unpinned else [(int(r), int(c)) for r, c in pins.tolist()]
    return Stage(prefix, target, frozenset(cells), progress, may_be_empty or unpinned, consumes)


def _gn_task(params: Any, sectors: Sectors) -> Task:
    stage = _stage(sectors, "", "on_passenger", params.passenger_start, "picked_up")
    return Task((stage,), "picked_up")


def _ap_task(params: Any, sectors: Sectors) -> Task:
    pins = params.passenger_start
    # A pickup empties the taxi's cell only when no two apples can share a cell.
    distinct = bool((pins >= 0).all()) and len({tuple(c) for c in pins.tolist()}) == len(pins)
    stages = []
    for g in range(len(pins)):
        prefix, progress = f"picked{g}_" if g else "", f"picked_ge{g + 1}"
        stages.append(_stage(sectors, prefix, "on_apple", pins, progress, g > 0, distinct))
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
        stages.append(_stage(sectors, to, f"on_passenger{sfx}", start, f"picked_up{sfx}"))
        stages.append(
            _stage(sectors, f"carrying{sfx}_", f"at_destination{sfx}", goal, f"delivered{sfx}")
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


def build_machine(
    setting: str | TaskSetting, params: EnvParams, sector_size: SectorSize
) -> RewardMachine:
    """The reward machine of one context (unbatched ``params``) at a sector size.

    Its alphabet is the setting's proposition list (`labels.propositions`); its state formulas
    put an episode's start in the taxi's start sector (or on the target). ``setting`` is a
    name (``gn``, ``ap``, ``pd``, ``pdfc``) or a `TaskSetting`.
    """
    name = setting if isinstance(setting, str) else setting.name
    if name not in TASKS:
        raise ValueError(f"setting {name!r}; allowed: {', '.join(map(repr, TASKS))}")
    host: Any = _numpy(params)
    if host.taxi_start.shape[0] != 1:
        raise ValueError(f"{name} machines are single-taxi; got {host.taxi_start.shape[0]} taxis")
    sectors = make_sectors(host, sector_size)
    task = TASKS[name](host, sectors)
    num_rows, num_cols = host.blocked.shape
    alphabet = propositions(name, num_rows, num_cols, host.passenger_start.shape[0], sector_size)
    builder = _Builder(task, sectors, alphabet)
    row, col = (int(v) for v in host.taxi_start[0])
    initial = 0
    if row >= 0:  # a pinned start: begin where the taxi is (state formulas agree)
        first = task.stages[0]
        due = (row, col) in first.cells and not first.may_be_empty
        initial = builder.classify(0, ((row, col), due))
    return builder.machine(initial)
