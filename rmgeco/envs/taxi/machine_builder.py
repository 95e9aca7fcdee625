"""How a task setting's reward machine is built from its stages, on a map's sectors.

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

:class:`MachineBuilder` does it for a :class:`Task`; the settings' tasks are in
:mod:`rmgeco.envs.taxi.machines`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rmgeco.envs.taxi.sectors import Cell, Sectors
from rmgeco.rm.machine import RewardMachine

__all__ = ["Literals", "MachineBuilder", "Situation", "Stage", "Task", "make_stage"]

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
    """A setting's task on one map: its stages in order, the terminal state's name and,
    with fuel, the stations of the taxi's fuel type."""

    stages: tuple[Stage, ...]
    terminal: str
    stations: frozenset[Cell] | None = None  # PDFC: stations of the taxi's type; None: no fuel


class MachineBuilder:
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

    def place(self, state: int) -> tuple[float, float] | None:
        """Where a state sits on the map (:attr:`RewardMachine.state_places`): a sector
        state at its sector's centre; the special state at its one target cell (or station),
        None where it has several; the terminal state nowhere."""
        if state == self.terminal:
            return None
        sector = self.sector_of(state)
        if sector is not None:
            return self.sectors.place(self.sectors.cells(sector))
        g, low = self.families[state // self.width]
        cells = sorted(self.task.stations or ()) if low else sorted(self.task.stages[g].cells)
        return self.sectors.place(cells) if len(cells) == 1 else None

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
            state_places=[self.place(u) for u in range(self.terminal + 1)],
        )


def make_stage(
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
