"""Reading and writing reward machines: the reward_machines text format and JSON.

Text format (the reward_machines project of Toro Icarte et al.), one item per line::

    0      # initial state
    [3]    # terminal states
    (0, 0, '!a', 0)
    (0, 1, 'a & !b', ConstantRewardFunction(1))

Blank lines and ``#`` comments are allowed; a reward is a number or
``ConstantRewardFunction(number)``. Lines are read by a small tokenizer, never ``eval``.
That project's loader keeps one edge per state pair and merges terminal states; here several
edges per pair and several distinct terminals are kept. Fields the format has no place for
(an alphabet other than the sorted mentioned propositions, extra states, state names, the
no-match policy, state formulas) go on one ``# rmgeco: {json}`` comment line, written only
when needed, so a plain machine's file stays readable by that project (with
``wrap_rewards=True``: its loader needs ``ConstantRewardFunction``; its evaluator also
needs DNF formulas over single-letter propositions).

JSON format: every field, round trip exact (see :func:`to_json`).

Round trips are exact for formulas as :func:`rmgeco.rm.formula.parse` makes them.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rmgeco.rm.formula import Formula, FormulaError, parse, propositions
from rmgeco.rm.machine import Edge, NoMatch, RewardMachine, RewardMachineError

JSON_FORMAT, JSON_VERSION = "rmgeco.reward_machine", 1
_META_PREFIX = "# rmgeco:"
_META_KEYS = ("num_states", "propositions", "state_names", "no_match", "state_formulas")


class RewardMachineFormatError(RewardMachineError):
    """A file or JSON object that does not describe a reward machine; says where and why."""

    def __init__(
        self, problem: str, source: str = "", line: int | None = None, column: int | None = None
    ) -> None:
        where = [source] if source else []
        where += [f"line {line}"] if line is not None else []
        where += [f"column {column}"] if column is not None else []
        super().__init__(f"{', '.join(where)}: {problem}" if where else problem)
        self.problem, self.source, self.line, self.column = problem, source, line, column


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
    re.VERBOSE,
)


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

    def integer(self, what: str) -> int:
        return int(self.take(lambda t: t.kind == "number" and t.text.isdigit(), what).text)

    def number(self, what: str) -> float:
        return float(self.take(lambda t: t.kind == "number", what).text)

    def end(self) -> None:
        self.take(lambda t: t.kind == "end", "the end of the line")


def _terminals(line: _Line) -> list[int]:
    """``[3]``, ``[3, 4]`` or ``[]``."""
    line.punct("[", "the list of terminal states such as [3]")
    states = []
    while line.peek().text != "]":
        states.append(line.integer("a terminal state (an integer) or ']'"))
        if line.peek().text != "]":
            line.punct(",", "',' or ']'")
    line.punct("]")
    return states


def _reward(line: _Line) -> float:
    """A number or ``ConstantRewardFunction(number)``."""
    if line.peek().kind == "name":
        line.take(
            lambda t: t.text == "ConstantRewardFunction",
            "the reward (a number or ConstantRewardFunction(number))",
        )
        line.punct("(")
        reward = line.number("the constant reward (a number)")
        line.punct(")")
        return reward
    return line.number("the reward (a number or ConstantRewardFunction(number))")


def _edge(line: _Line) -> tuple[int, int, Formula, float]:
    """``(source, target, 'formula', reward)``."""
    line.punct("(", "an edge such as (0, 1, 'a & !b', 1)")
    source = line.integer("the source state (an integer)")
    line.punct(",", "',' after the source state")
    target = line.integer("the target state (an integer)")
    line.punct(",", "',' after the target state")
    quoted = line.take(lambda t: t.kind == "string", "the formula in quotes")
    try:
        formula = parse(quoted.text[1:-1])
    except FormulaError as error:
        raise line.fail(
            f"formula {quoted.text}: {error.problem}", quoted.column + 1 + error.position
        ) from error
    line.punct(",", "',' after the formula")
    reward = _reward(line)
    line.punct(")", "')' closing the edge")
    line.end()
    return source, target, formula, reward


def _meta(text: str, number: int, source: str) -> dict[str, Any]:
    try:
        meta = json.loads(text[len(_META_PREFIX) :])
    except json.JSONDecodeError as error:
        raise RewardMachineFormatError(
            f"bad JSON after '{_META_PREFIX}': {error.msg}", source, number
        ) from error
    if not isinstance(meta, dict):
        raise RewardMachineFormatError(
            f"expected a JSON object after '{_META_PREFIX}'", source, number
        )
    unknown = sorted(set(meta) - set(_META_KEYS))
    if unknown:
        raise RewardMachineFormatError(
            f"unknown fields {unknown}; known: {list(_META_KEYS)}", source, number
        )
    return meta


# ---------------------------------------------------------------- text: read and write


def read_text(text: str, *, source: str = "", skip_terminal_edges: bool = False) -> RewardMachine:
    """A machine from the text format (see the module docstring).

    ``source`` (a file name) prefixes error messages. Edges out of a terminal state are an
    error unless ``skip_terminal_edges`` (the reward_machines loader silently ignores them).
    Raises :class:`RewardMachineFormatError` naming the line and what was expected.
    """
    header: list[Any] = []
    edges: list[tuple[int, int, Formula, float]] = []
    meta: dict[str, Any] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        if raw.strip().startswith(_META_PREFIX):
            meta.update(_meta(raw.strip(), number, source))
            continue
        line = _Line(raw, number, source)
        if line.peek().kind == "end":
            continue  # blank or comment
        if not header:
            header.append(line.integer("the initial state (an integer)"))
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
    if len(header) < 2:
        missing = "the initial state" if not header else "the list of terminal states"
        raise RewardMachineFormatError(f"the text ends before {missing}", source)
    try:
        return RewardMachine.build(edges, initial=header[0], terminals=header[1], **meta)
    except (RewardMachineError, FormulaError, ValueError, TypeError) as error:
        raise RewardMachineFormatError(str(error), source) from error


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
        reward = _number(edge)
        reward = f"ConstantRewardFunction({reward})" if wrap_rewards else reward
        formula = str(edge.formula).replace(" ", "")
        lines.append(f"({edge.source},{edge.target},'{formula}',{reward})")
    return "\n".join(lines) + "\n"


def _number(edge: Edge) -> str:
    """The reward as the shortest text that reads back exactly (``1``, not ``1.0``)."""
    if not math.isfinite(edge.reward):
        raise RewardMachineFormatError(f"edge {edge}: reward {edge.reward} is not finite")
    if edge.reward.is_integer() and abs(edge.reward) < 2**53:
        return str(int(edge.reward))
    return repr(edge.reward)


def _text_meta(machine: RewardMachine) -> dict[str, Any]:
    """The fields that :func:`read_text` would not infer from the rest of the text."""
    formulas = [e.formula for e in machine.edges] + [
        f for f in machine.state_formulas if f is not None
    ]
    used = [machine.initial, *machine.terminals]
    used += [s for e in machine.edges for s in (e.source, e.target)]
    fields = _json_fields(machine)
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


# ---------------------------------------------------------------- JSON


def to_json(machine: RewardMachine) -> dict[str, Any]:
    """Every field of the machine as JSON-ready data; :func:`from_json` inverts it exactly."""
    for edge in machine.edges:
        _number(edge)  # refuses non-finite rewards, which JSON cannot hold
    return {
        "format": JSON_FORMAT,
        "version": JSON_VERSION,
        "num_states": machine.num_states,
        "initial": machine.initial,
        "terminals": sorted(machine.terminals),
        **_json_fields(machine),
        "edges": [
            {"source": e.source, "target": e.target, "formula": str(e.formula), "reward": e.reward}
            for e in machine.edges
        ],
    }


def _json_fields(machine: RewardMachine) -> dict[str, Any]:
    """The fields after the states (the text format's meta line holds some of them)."""
    return {
        "propositions": list(machine.propositions),
        "state_names": list(machine.state_names),
        "no_match": machine.no_match.value,
        "state_formulas": [None if f is None else str(f) for f in machine.state_formulas],
    }


def from_json(data: dict[str, Any]) -> RewardMachine:
    """A machine from :func:`to_json` data. Required: ``initial``, ``terminals``, ``edges``;
    the other fields default as in :meth:`RewardMachine.build`. Unknown fields are errors."""
    if not isinstance(data, dict):
        raise RewardMachineFormatError(f"expected a JSON object, found {type(data).__name__}")
    known = {"format", "version", "initial", "terminals", "edges", *_META_KEYS}
    unknown = sorted(set(data) - known)
    if unknown:
        raise RewardMachineFormatError(f"unknown fields {unknown}; known: {sorted(known)}")
    if data.get("format", JSON_FORMAT) != JSON_FORMAT or data.get("version", 1) != JSON_VERSION:
        raise RewardMachineFormatError(
            f"format {data.get('format')!r} version {data.get('version')!r}; expected {JSON_FORMAT!r} version {JSON_VERSION}"
        )
    for key in ("initial", "terminals", "edges"):
        if key not in data:
            raise RewardMachineFormatError(f"missing field {key!r}")
    edges = [_json_edge(edge, i) for i, edge in enumerate(_list(data["edges"], "edges"))]
    initial = _integer(data["initial"], "initial")
    terminals = [
        _integer(t, f"terminals[{i}]") for i, t in enumerate(_list(data["terminals"], "terminals"))
    ]
    optional = {key: data[key] for key in _META_KEYS if key in data}
    try:
        return RewardMachine.build(edges, initial=initial, terminals=terminals, **optional)
    except (RewardMachineError, FormulaError, ValueError, TypeError) as error:
        raise RewardMachineFormatError(str(error)) from error


def _list(value: Any, where: str) -> Sequence[Any]:
    if not isinstance(value, list):
        raise RewardMachineFormatError(f"{where}: expected a list, found {type(value).__name__}")
    return value


def _integer(value: Any, where: str) -> int:
    if not isinstance(value, int) or isinstance(value, bool):
        raise RewardMachineFormatError(f"{where}: expected an integer, found {value!r}")
    return value


def _json_edge(edge: Any, index: int) -> tuple[int, int, Formula, float]:
    where = f"edges[{index}]"
    if not isinstance(edge, dict) or set(edge) != {"source", "target", "formula", "reward"}:
        raise RewardMachineFormatError(
            f"{where}: expected an object with source, target, formula and reward, found {edge!r}"
        )
    source, target = (_integer(edge[key], f"{where}.{key}") for key in ("source", "target"))
    if not isinstance(edge["reward"], int | float) or isinstance(edge["reward"], bool):
        raise RewardMachineFormatError(
            f"{where}.reward: expected a number, found {edge['reward']!r}"
        )
    if not isinstance(edge["formula"], str):
        raise RewardMachineFormatError(
            f"{where}.formula: expected a string, found {edge['formula']!r}"
        )
    try:
        formula = parse(edge["formula"])
    except FormulaError as error:
        raise RewardMachineFormatError(f"{where}.formula: {error}") from error
    return source, target, formula, float(edge["reward"])


# ---------------------------------------------------------------- files


def load(path: str | os.PathLike[str], *, skip_terminal_edges: bool = False) -> RewardMachine:
    """A machine from a ``.txt`` (text format) or ``.json`` file."""
    path = Path(path)
    kind = _kind(path)
    text = path.read_text(encoding="utf-8")
    if kind == "text":
        return read_text(text, source=str(path), skip_terminal_edges=skip_terminal_edges)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise RewardMachineFormatError(error.msg, str(path), error.lineno, error.colno) from error
    try:
        return from_json(data)
    except RewardMachineFormatError as error:
        raise RewardMachineFormatError(error.problem, str(path)) from error


def save(machine: RewardMachine, path: str | os.PathLike[str]) -> None:
    """Write the machine to a ``.txt`` or ``.json`` file, atomically: the text is made
    first, then written to a temporary file beside ``path`` and moved over it, so an error
    never leaves a partial file."""
    path = Path(path)
    if _kind(path) == "text":
        text = write_text(machine)
    else:
        text = json.dumps(to_json(machine), indent=2, allow_nan=False) + "\n"
    _write_atomic(path, text)


def _kind(path: Path) -> str:
    kinds = {".txt": "text", ".json": "json"}
    if path.suffix.lower() not in kinds:
        raise ValueError(
            f"{path}: unknown reward machine file type {path.suffix!r}; use .txt or .json"
        )
    return kinds[path.suffix.lower()]


def _write_atomic(path: Path, text: str) -> None:
    # Keep an existing file's permissions; mkstemp alone would make the file owner-only.
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    descriptor, temporary = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"
    )
    try:
        with os.fdopen(descriptor, "w", encoding="utf-8") as file:
            file.write(text)
            file.flush()
            os.fsync(file.fileno())
        os.chmod(temporary, mode)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise
