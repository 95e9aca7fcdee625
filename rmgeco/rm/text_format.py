"""The reward_machines text format of reward machines.

Text format (the reward_machines project of Toro Icarte et al.), one item per line::

    0      # initial state
    [3]    # terminal states
    (0, 0, '!a', 0)
    (0, 1, 'a & !b', ConstantRewardFunction(1))

Blank lines and ``#`` comments are allowed; a reward is a finite number or
``ConstantRewardFunction(number)`` (other reward functions, such as the MuJoCo tasks'
``RewardControl()``, are refused: rewards here are constants). States are integers below
:data:`rmgeco.rm.json_format.MAX_STATES` (10,000), so that a short file cannot make a huge
machine, and a text is at most :data:`rmgeco.rm.json_format.MAX_FILE_CHARS` long (checked
before parsing). A terminal state listed twice is an error. Lines are read by a small ASCII tokenizer, never ``eval``.
That project's loader keeps one edge per state pair and merges terminal states; here several
edges per pair and several distinct terminals are kept, and a repeated one is refused. Fields the format has no place for
(an alphabet other than the sorted mentioned propositions, extra states, state names, the
no-match policy, state formulas) go on one ``# rmgeco: {json}`` comment line, written only
when needed, so a plain machine's file stays readable by that project (with
``wrap_rewards=True``: its loader needs ``ConstantRewardFunction``; its evaluator also
needs DNF formulas over single-letter propositions).

That project's machines take the first edge, in file order, whose formula holds; several of
its files (Craft t5-t10) have edges out of one state that overlap, which this reader refuses
as non-deterministic unless asked for ``overlap="first-match"`` (see :class:`Overlap`).

Round trips are exact for formulas as :func:`rmgeco.rm.formula.parse` makes them.
"""

from __future__ import annotations

import enum
import json
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rmgeco.rm.formula import (
    MAX_DNF_TERMS,
    TRUE,
    And,
    Formula,
    FormulaError,
    Not,
    Term,
    parse,
    propositions,
    terms_overlap,
    to_dnf,
)
from rmgeco.rm.json_format import (
    MAX_STATES,
    OPTIONAL_KEYS,
    RewardMachineFormatError,
    check_length,
    decode_json,
    optional_fields,
    optional_from_json,
    reward_text,
)
from rmgeco.rm.machine import NoMatch, RewardMachine, RewardMachineError

_META_PREFIX = "# rmgeco:"
_META_KEYS = OPTIONAL_KEYS
_RawEdge = tuple[int, int, Formula, float]


class Overlap(enum.StrEnum):
    """What :func:`read_text` does with edges out of one state that can hold for one label
    but lead to different states or rewards."""

    STRICT = "strict"
    """Refuse the file as non-deterministic (the default)."""
    FIRST_MATCH = "first-match"
    """The reward_machines semantics: the first such edge in file order wins. Each edge's
    formula is conjoined with the negations of the earlier edges out of its state that can
    hold with it and differ in target or reward (the others change no transition)."""


def overlap_mode(value: Overlap | str) -> Overlap:
    """``value`` as an :class:`Overlap`; ValueError naming the allowed values otherwise."""
    allowed = [mode.value for mode in Overlap]
    if value not in allowed:
        raise ValueError(f"overlap={value!r}; allowed: {', '.join(map(repr, allowed))}")
    return Overlap(value)


# ---------------------------------------------------------------- text: tokens and lines


@dataclass(frozen=True)
class _Token:
    kind: str  # "number", "string", "name", "punct" or "end"
    text: str
    column: int  # 1-based


_TOKEN = re.compile(
    r"""(?P<space>\s+)
    |(?P<comment>\#.*)
    |(?P<number>[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)
    |(?P<string>'[^'\n]*'|"[^"\n]*")
    |(?P<name>[A-Za-z_]\w*)
    |(?P<punct>[()\[\],])""",
    re.VERBOSE | re.ASCII,  # no other scripts' digits or spaces (Python's eval refuses them)
)


def _clip(text: str, width: int = 40) -> str:
    return text if len(text) <= width else text[:width] + "..."


class _Line:
    """One line's tokens, consumed left to right; errors name the line and column."""

    def __init__(self, text: str, number: int, source: str) -> None:
        self.line_number, self.source, self.index = number, source, 0
        self.tokens = self._tokenize(text)

    def fail(self, problem: str, column: int) -> RewardMachineFormatError:
        return RewardMachineFormatError(problem, self.source, self.line_number, column)

    def _tokenize(self, text: str) -> list[_Token]:
        tokens, position = [], 0
        while position < len(text):
            match = _TOKEN.match(text, position)
            if match is None:
                char = text[position]
                problem = "unclosed quote" if char in "'\"" else f"unexpected character {char!r}"
                raise self.fail(problem, position + 1)
            if match.lastgroup not in ("space", "comment"):
                tokens.append(_Token(str(match.lastgroup), match.group(), position + 1))
            position = match.end()
        return [*tokens, _Token("end", "", len(text) + 1)]

    def peek(self) -> _Token:
        return self.tokens[self.index]

    def take(self, accept: Callable[[_Token], bool], expected: str) -> _Token:
        token = self.peek()
        if not accept(token):
            found = "the end of the line" if token.kind == "end" else repr(token.text)
            raise self.fail(f"expected {expected}, found {found}", token.column)
        self.index += 1
        return token

    def punct(self, char: str, expected: str = "") -> None:
        self.take(lambda t: t.text == char and t.kind == "punct", expected or f"{char!r}")

    def state(self, what: str) -> int:
        """A state id below MAX_STATES (checked on the digits: int() refuses very long ones)."""
        token = self.take(lambda t: t.kind == "number" and t.text.isdigit(), what)
        digits = token.text.lstrip("0") or "0"
        if len(digits) > len(str(MAX_STATES)) or int(digits) >= MAX_STATES:
            raise self.fail(
                f"state {_clip(token.text)}: state ids are 0 to MAX_STATES - 1 = {MAX_STATES - 1}",
                token.column,
            )
        return int(digits)

    def reward(self, what: str) -> float:
        token = self.take(lambda t: t.kind == "number", what)
        if not math.isfinite(value := float(token.text)):
            raise self.fail(f"reward {_clip(token.text)} is not a finite number", token.column)
        return value

    def end(self) -> None:
        self.take(lambda t: t.kind == "end", "the end of the line")


def _terminals(line: _Line) -> list[int]:
    """``[3]``, ``[3, 4]`` or ``[]``."""
    line.punct("[", "the list of terminal states such as [3]")
    states: list[int] = []
    while line.peek().text != "]":
        column = line.peek().column
        state = line.state("a terminal state (an integer) or ']'")
        if state in states:
            raise line.fail(f"terminal state {state} is listed twice", column)
        states.append(state)
        if line.peek().text != "]":
            line.punct(",", "',' or ']'")
    line.punct("]")
    return states


def _reward(line: _Line) -> float:
    """A number or ``ConstantRewardFunction(number)``."""
    if line.peek().kind == "name":
        name = line.peek()
        if name.text != "ConstantRewardFunction":
            raise line.fail(
                f"expected the reward (a number or ConstantRewardFunction(number)), found {name.text!r}; only constant rewards are supported",
                name.column,
            )
        line.index += 1  # the name, checked above
        line.punct("(")
        reward = line.reward("the constant reward (a number)")
        line.punct(")")
        return reward
    return line.reward("the reward (a number or ConstantRewardFunction(number))")


def _edge(line: _Line) -> _RawEdge:
    """``(source, target, 'formula', reward)``."""
    line.punct("(", "an edge such as (0, 1, 'a & !b', 1)")
    source = line.state("the source state (an integer)")
    line.punct(",", "',' after the source state")
    target = line.state("the target state (an integer)")
    line.punct(",", "',' after the target state")
    quoted = line.take(lambda t: t.kind == "string", "the formula in quotes")
    try:
        formula = parse(quoted.text[1:-1])
    except FormulaError as error:
        raise line.fail(
            f"formula {_clip(quoted.text)}: {error.problem}",
            quoted.column + 1 + (error.position or 0),
        ) from error
    line.punct(",", "',' after the formula")
    reward = _reward(line)
    line.punct(")", "')' closing the edge")
    line.end()
    return source, target, formula, reward


def _meta(text: str, number: int, source: str) -> dict[str, Any]:
    meta = decode_json(text[len(_META_PREFIX) :], source, number, f"JSON after '{_META_PREFIX}'")
    if not isinstance(meta, dict):
        raise RewardMachineFormatError(
            f"expected a JSON object after '{_META_PREFIX}'", source, number
        )
    unknown = sorted(set(meta) - set(_META_KEYS))
    if unknown:
        raise RewardMachineFormatError(
            f"unknown fields {unknown}; known: {list(_META_KEYS)}", source, number
        )
    try:
        return optional_from_json(meta)
    except RewardMachineFormatError as error:
        raise RewardMachineFormatError(error.problem, source, number) from error


def _first_match(edges: list[_RawEdge], lines: list[int], source: str) -> list[_RawEdge]:
    """The edges with the reward_machines semantics (see :attr:`Overlap.FIRST_MATCH`)."""
    out = []
    earlier: dict[int, list[tuple[int, float, Formula, list[Term]]]] = {}  # by source state
    for (u, v, formula, reward), number in zip(edges, lines, strict=True):
        try:
            terms = to_dnf(formula, MAX_DNF_TERMS)
        except FormulaError as error:
            problem = f"formula '{_clip(str(formula))}': {error.problem}"
            raise RewardMachineFormatError(problem, source, number) from error
        beaten_by = [
            f.operand if isinstance(f, Not) else Not(f)  # !!x is written x
            for t, r, f, f_terms in earlier.setdefault(u, [])
            if (t, r) != (v, reward) and terms_overlap(f_terms, terms)
        ]
        earlier[u].append((v, reward, formula, terms))
        out.append((u, v, _conjoin(formula, beaten_by), reward))
    return out


def _conjoin(formula: Formula, extra: Sequence[Formula]) -> Formula:
    """``formula & extra...``, flat (so that it prints without needless parentheses)."""
    if not extra:
        return formula
    own = formula.operands if isinstance(formula, And) else () if formula == TRUE else (formula,)
    operands = (*own, *extra)
    return operands[0] if len(operands) == 1 else And(operands)


# ---------------------------------------------------------------- text: read and write


def read_text(
    text: str,
    *,
    source: str = "",
    skip_terminal_edges: bool = False,
    overlap: Overlap | str = Overlap.STRICT,
) -> RewardMachine:
    """A machine from the text format (see the module docstring).

    ``source`` (a file name) prefixes error messages. Edges out of a terminal state are an
    error unless ``skip_terminal_edges`` (the reward_machines loader silently ignores them).
    ``overlap`` is ``"strict"`` (overlapping edges with different outcomes are an error) or
    ``"first-match"`` (the first in file order wins; see :class:`Overlap`). Raises
    :class:`RewardMachineFormatError` naming the line and what was expected.
    """
    mode = overlap_mode(overlap)
    check_length(len(text), source)
    header: list[Any] = []
    edges: list[_RawEdge] = []
    edge_lines: list[int] = []
    meta: dict[str, Any] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        if raw.strip().startswith(_META_PREFIX):
            meta.update(_meta(raw.strip(), number, source))
            continue
        line = _Line(raw, number, source)
        if line.peek().kind == "end":
            continue  # blank or comment
        if not header:
            header.append(line.state("the initial state (an integer)"))
            line.end()
        elif len(header) == 1:
            header.append(_terminals(line))
            line.end()
        else:
            edge = _edge(line)
            if edge[0] in header[1] and not skip_terminal_edges:
                raise line.fail(
                    f"the edge leaves the terminal state {edge[0]} (pass skip_terminal_edges=True to ignore such edges)",
                    1,
                )
            if edge[0] not in header[1]:
                edges.append(edge)
                edge_lines.append(number)
    if len(header) < 2:
        missing = "the initial state" if not header else "the list of terminal states"
        raise RewardMachineFormatError(f"the text ends before {missing}", source)
    if mode == Overlap.FIRST_MATCH:
        edges = _first_match(edges, edge_lines, source)
    try:
        return RewardMachine.build(edges, initial=header[0], terminals=header[1], **meta)
    except RewardMachineError as error:
        hint = ""
        if mode == Overlap.STRICT and str(error).startswith("non-deterministic"):
            hint = " (overlap='first-match' reads them as reward_machines does: the first edge in file order wins)"
        raise RewardMachineFormatError(str(error) + hint, source) from error


def write_text(machine: RewardMachine, *, wrap_rewards: bool = False) -> str:
    """The machine in the text format; :func:`read_text` gives back an equal machine.

    Formulas are written without spaces (the reward_machines evaluator splits on ``|`` and
    ``&`` and would keep spaces); ``wrap_rewards`` writes ``ConstantRewardFunction(r)``.
    """
    lines = []
    meta = _text_meta(machine)
    if meta:
        lines.append(f"{_META_PREFIX} {json.dumps(meta)}")
    lines.append(f"{machine.initial}  # initial state")
    lines.append(f"[{', '.join(str(t) for t in sorted(machine.terminals))}]  # terminal states")
    for edge in machine.edges:
        reward = reward_text(edge)
        reward = f"ConstantRewardFunction({reward})" if wrap_rewards else reward
        formula = str(edge.formula).replace(" ", "")
        lines.append(f"({edge.source},{edge.target},'{formula}',{reward})")
    return "\n".join(lines) + "\n"


def _text_meta(machine: RewardMachine) -> dict[str, Any]:
    """The fields that :func:`read_text` would not infer from the rest of the text."""
    formulas = [e.formula for e in machine.edges] + [
        f for f in machine.state_formulas if f is not None
    ]
    used = [machine.initial, *machine.terminals]
    used += [s for e in machine.edges for s in (e.source, e.target)]
    fields = optional_fields(machine)
    meta = {
        "num_states": machine.num_states if machine.num_states != max(used) + 1 else None,
        "propositions": fields["propositions"]
        if list(machine.propositions) != sorted(frozenset().union(*map(propositions, formulas)))
        else None,
        "state_names": fields["state_names"] or None,
        "no_match": fields["no_match"] if machine.no_match != NoMatch.ERROR else None,
        "state_formulas": fields["state_formulas"] or None,
    }
    return {key: value for key, value in meta.items() if value is not None}
