"""Reward machines: finite-state machines over propositions that pay rewards on transitions.

A machine has states ``0..num_states-1``, one initial state, any number of distinct terminal
states (they are never merged), and edges ``(source, target, formula, reward)``; several edges
may join the same pair of states. At each step the label (the set of true propositions)
selects the one edge out of the current state whose formula holds.

Determinism is checked on the formulas' DNFs, each refused (:class:`RewardMachineError`)
past :data:`rmgeco.rm.formula.MAX_DNF_TERMS` terms, pair by pair of the edges out of a state,
which are at most :data:`MAX_EDGES_PER_STATE`: the check's time is bounded by the machine's
size (it is quadratic in the edges out of a state).
"""

from __future__ import annotations

import enum
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from rmgeco.rm.formula import (
    MAX_DNF_TERMS,
    Formula,
    FormulaError,
    Term,
    evaluate,
    parse,
    terms_overlap,
    to_dnf,
)
from rmgeco.rm.formula import propositions as propositions_of

MAX_EDGES_PER_STATE = 256
"""Edges out of one state (the literature's machines have at most a dozen)."""


class RewardMachineError(ValueError):
    """A machine that is not well formed, or a label no edge accepts."""


class NoMatch(enum.StrEnum):
    """What a label that matches no edge out of the current state does."""

    ERROR = "error"
    """Raise :class:`RewardMachineError` (the default: a missing edge is a modelling bug)."""
    SELF_LOOP = "self_loop"
    """Stay in the state with reward 0."""


@dataclass(frozen=True)
class Edge:
    source: int
    target: int
    formula: Formula
    reward: float

    def __str__(self) -> str:
        return f"({self.source}, {self.target}, '{self.formula}', {self.reward:g})"


@dataclass(frozen=True)
class RewardMachine:
    """An immutable, validated reward machine (see the module docstring).

    ``propositions`` is the alphabet in a fixed order (the order of label vectors in compiled
    form); ``state_names`` are for people (pictures, printing). ``state_formulas`` (optional,
    one per state, None for "never") say which label places the machine in a state when an
    episode starts: :meth:`start_state` gives the first non-terminal state whose formula holds
    for the first label, else ``initial``. Task machines use it so that the machine starts in
    the sector where the taxi starts. ``state_places`` (optional, one per state, None for a
    state with no place) put states on the world's map as ``(row, col)`` scaled to [0, 1]:
    Multi-Taxi's sector states sit at their sectors' centres. They describe, never decide:
    two machines that differ only in places are equal; the GNN's ``placed`` features and
    ``successors`` readout read them (:mod:`rmgeco.rm.graph`).
    """

    num_states: int
    initial: int
    terminals: frozenset[int]
    edges: tuple[Edge, ...]
    propositions: tuple[str, ...]
    state_names: tuple[str, ...] = ()
    no_match: NoMatch = NoMatch.ERROR
    state_formulas: tuple[Formula | None, ...] = ()
    state_places: tuple[tuple[float, float] | None, ...] = field(default=(), compare=False)
    _outgoing: dict[int, tuple[Edge, ...]] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    @classmethod
    def build(
        cls,
        edges: Iterable[tuple[int, int, str | Formula, float]],
        initial: int = 0,
        terminals: Iterable[int] = (),
        propositions: Sequence[str] | None = None,
        num_states: int | None = None,
        state_names: Sequence[str] = (),
        no_match: NoMatch | str = NoMatch.ERROR,
        state_formulas: Sequence[str | Formula | None] = (),
        state_places: Sequence[tuple[float, float] | None] = (),
    ) -> RewardMachine:
        """A machine from ``(source, target, formula, reward)`` tuples; formulas may be text.

        The alphabet defaults to every proposition the formulas (edges' and states') mention,
        sorted; the number of states to one more than the largest state index used.
        """
        parsed = tuple(
            Edge(int(u), int(v), parse(f) if isinstance(f, str) else f, float(r))
            for u, v, f, r in edges
        )
        terminals = frozenset(int(t) for t in terminals)
        where = tuple(parse(f) if isinstance(f, str) else f for f in state_formulas)
        if propositions is None:
            mentioned = [
                propositions_of(f) for f in (*(e.formula for e in parsed), *where) if f is not None
            ]
            propositions = sorted(frozenset().union(*mentioned))
        if num_states is None:
            used = [initial, *terminals, *(e.source for e in parsed), *(e.target for e in parsed)]
            num_states = max(used) + 1
        return cls(
            num_states,
            initial,
            terminals,
            parsed,
            tuple(propositions),
            tuple(state_names),
            NoMatch(no_match),
            where,
            tuple(None if p is None else (float(p[0]), float(p[1])) for p in state_places),
        )

    def __post_init__(self) -> None:
        _validate(self)
        outgoing: dict[int, list[Edge]] = {u: [] for u in range(self.num_states)}
        for edge in self.edges:
            outgoing[edge.source].append(edge)
        self._outgoing.update({u: tuple(es) for u, es in outgoing.items()})
        unreachable = sorted(set(range(self.num_states)) - self.reachable_states())
        if unreachable:
            warnings.warn(
                f"reward machine states {unreachable} cannot be reached from the initial state {self.initial}",
                stacklevel=3,
            )

    def name(self, state: int) -> str:
        return self.state_names[state] if self.state_names else f"u{state}"

    def outgoing(self, state: int) -> tuple[Edge, ...]:
        return self._outgoing[state]

    def is_terminal(self, state: int) -> bool:
        return state in self.terminals

    def reachable_states(self) -> set[int]:
        seen, frontier = {self.initial}, [self.initial]
        while frontier:
            for edge in self._outgoing[frontier.pop()]:
                if edge.target not in seen:
                    seen.add(edge.target)
                    frontier.append(edge.target)
        return seen

    def start_state(self, label: Iterable[str]) -> int:
        """The state an episode starts in, given its first label (see ``state_formulas``)."""
        true_props = set(label)
        for state, formula in enumerate(self.state_formulas):
            if (
                formula is not None
                and state not in self.terminals
                and evaluate(formula, true_props)
            ):
                return state
        return self.initial

    def step(self, state: int, label: Iterable[str]) -> tuple[int, float]:
        """``(next state, reward)`` for the label (the set of true propositions)."""
        if self.is_terminal(state):
            raise RewardMachineError(f"state {self.name(state)} is terminal; the episode has ended")
        true_props = set(label)
        unknown = true_props - set(self.propositions)
        if unknown:
            raise RewardMachineError(
                f"label has propositions {sorted(unknown)} outside the alphabet {list(self.propositions)}"
            )
        for edge in self._outgoing[state]:
            if evaluate(edge.formula, true_props):
                return edge.target, edge.reward
        if self.no_match == NoMatch.SELF_LOOP:
            return state, 0.0
        raise RewardMachineError(
            f"no edge out of state {self.name(state)} accepts the label {sorted(true_props)}; edges: {', '.join(str(e) for e in self._outgoing[state]) or 'none'}"
        )

    def run(self, labels: Iterable[Iterable[str]]) -> list[tuple[int, int, float]]:
        """``(state, next state, reward)`` per label, from the initial state; stops at a terminal."""
        state, trace = self.initial, []
        for label in labels:
            if self.is_terminal(state):
                break
            target, reward = self.step(state, label)
            trace.append((state, target, reward))
            state = target
        return trace

    def __str__(self) -> str:
        lines = [
            f"RewardMachine: {self.num_states} states, initial {self.name(self.initial)}, terminals {[self.name(t) for t in sorted(self.terminals)]}"
        ]
        lines += [
            f"  {self.name(e.source)} -> {self.name(e.target)}  [{e.formula}]  reward {e.reward:g}"
            for e in self.edges
        ]
        return "\n".join(lines)


def _props(edge: Edge) -> frozenset[str]:
    return propositions_of(edge.formula)


def _validate(machine: RewardMachine) -> None:
    n = machine.num_states
    if n < 1:
        raise RewardMachineError(f"num_states: {n}; a machine needs at least one state")
    for what, state in [
        ("initial state", machine.initial),
        *(("terminal state", t) for t in machine.terminals),
    ]:
        if not 0 <= state < n:
            raise RewardMachineError(f"{what} {state} is not a state (states are 0..{n - 1})")
    if machine.initial in machine.terminals:
        raise RewardMachineError(f"the initial state {machine.initial} is also terminal")
    if machine.state_names and len(machine.state_names) != n:
        raise RewardMachineError(f"state_names: {len(machine.state_names)} names for {n} states")
    if machine.state_places and len(machine.state_places) != n:
        raise RewardMachineError(f"state_places: {len(machine.state_places)} places for {n} states")
    if machine.state_formulas and len(machine.state_formulas) != n:
        raise RewardMachineError(
            f"state_formulas: {len(machine.state_formulas)} formulas for {n} states"
        )
    alphabet = set(machine.propositions)
    if len(alphabet) != len(machine.propositions):
        repeated = sorted({p for p in machine.propositions if machine.propositions.count(p) > 1})
        raise RewardMachineError(f"propositions {repeated} appear more than once in the alphabet")
    for state, formula in enumerate(machine.state_formulas):
        unknown_props = propositions_of(formula) - alphabet if formula is not None else set()
        if unknown_props:
            raise RewardMachineError(
                f"state_formulas[{state}] '{formula}': propositions {sorted(unknown_props)} are not in the alphabet {sorted(alphabet)}"
            )
    for edge in machine.edges:
        for state in (edge.source, edge.target):
            if not 0 <= state < n:
                raise RewardMachineError(
                    f"edge {edge}: unknown state {state} (states are 0..{n - 1})"
                )
        if edge.source in machine.terminals:
            raise RewardMachineError(f"edge {edge} leaves the terminal state {edge.source}")
        unknown = _props(edge) - alphabet
        if unknown:
            raise RewardMachineError(
                f"edge {edge}: propositions {sorted(unknown)} are not in the alphabet {sorted(alphabet)}"
            )
    _check_deterministic(machine)


def bounded_dnf(edge: Edge) -> list[Term]:
    """The edge's DNF, refused past :data:`MAX_DNF_TERMS` terms as a RewardMachineError."""
    try:
        return to_dnf(edge.formula, MAX_DNF_TERMS)
    except FormulaError as error:
        raise RewardMachineError(f"edge {edge}: {error.problem}") from error


def _check_deterministic(machine: RewardMachine) -> None:
    by_source: dict[int, list[Edge]] = {}
    for edge in machine.edges:
        by_source.setdefault(edge.source, []).append(edge)
    for source, edges in by_source.items():
        if len(edges) > MAX_EDGES_PER_STATE:
            raise RewardMachineError(f"{len(edges)} edges leave state {source}; at most "
                                     f"MAX_EDGES_PER_STATE = {MAX_EDGES_PER_STATE}")  # fmt: skip
        if len({(e.target, e.reward) for e in edges}) < 2:
            continue  # one outcome: overlaps are harmless
        dnfs = [bounded_dnf(e) for e in edges]  # once per edge, not once per pair
        # Edges of one outcome may overlap: only outcomes' term sets need comparing, and
        # edges pair by pair only to name the first clash in file order.
        outcomes: dict[tuple[int, float], set[Term]] = {}
        for edge, dnf in zip(edges, dnfs, strict=True):
            outcomes.setdefault((edge.target, edge.reward), set()).update(dnf)
        terms = [list(t) for t in outcomes.values()]
        if not any(terms_overlap(terms[a], terms[b])
                   for a in range(len(terms)) for b in range(a + 1, len(terms))):  # fmt: skip
            continue
        for i, first in enumerate(edges):
            for j in range(i + 1, len(edges)):
                second = edges[j]
                differ = (first.target, first.reward) != (second.target, second.reward)
                if differ and terms_overlap(dnfs[i], dnfs[j]):
                    raise RewardMachineError(
                        f"non-deterministic: edges {first} and {second} can both hold for one label but lead to different states or rewards"
                    )
