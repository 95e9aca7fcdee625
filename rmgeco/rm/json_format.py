"""The JSON format of reward machines: every field, round trip exact.

Every field is checked before a machine is built, so that a wrong file gets a
:class:`RewardMachineFormatError` naming the field, what it holds and what is allowed:

- types are exact: integers are JSON integers (not ``true`` or ``1.0``), lists are lists,
  strings are strings, ``state_formulas`` items are strings or ``null``;
- state ids (``initial``, ``terminals``, each edge's ``source`` and ``target``) are in
  ``0..MAX_STATES - 1`` and ``num_states`` in ``1..MAX_STATES``: a machine's tables are as
  long as its number of states, so a small file cannot ask for gigabytes;
- rewards are finite (``1e999`` reads as infinity);
- formulas parse (:data:`rmgeco.rm.formula.MAX_FORMULA_DEPTH`), and the machine's
  determinism check refuses DNFs past :data:`rmgeco.rm.formula.MAX_DNF_TERMS` terms;
- ``no_match`` is one of :class:`rmgeco.rm.machine.NoMatch`'s values.

:func:`read_json` also turns JSON syntax errors, nesting too deep for Python's parser and
numbers too long for it into that error, with the file's name.
"""

from __future__ import annotations

import json
import math
import reprlib
from collections.abc import Sequence
from typing import Any

from rmgeco.rm.formula import Formula, FormulaError, parse
from rmgeco.rm.machine import Edge, NoMatch, RewardMachine, RewardMachineError

JSON_FORMAT, JSON_VERSION = "rmgeco.reward_machine", 1
# Fields past the states and edges (the text format keeps them on its meta line).
OPTIONAL_KEYS = ("num_states", "propositions", "state_names", "no_match", "state_formulas")
MAX_STATES = 10_000
"""State ids that files may use are ``0..MAX_STATES - 1`` (both formats)."""
MAX_FILE_CHARS = 1_000_000
"""Machine texts (both formats) are at most this long, checked before parsing, whose time
grows with the length."""
EDGE_KEYS = ("source", "target", "formula", "reward")

_repr = reprlib.Repr()  # short, depth-limited values in messages
_repr.maxstring, _repr.maxother, _repr.maxlevel = 40, 40, 2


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


def reward_text(edge: Edge) -> str:
    """The reward as the shortest text that reads back exactly (``1``, not ``1.0``)."""
    if not math.isfinite(edge.reward):
        raise RewardMachineFormatError(f"edge {edge}: reward {edge.reward} is not finite")
    if edge.reward.is_integer() and abs(edge.reward) < 2**53:
        return str(int(edge.reward))
    return repr(edge.reward)


def to_json(machine: RewardMachine) -> dict[str, Any]:
    """Every field of the machine as JSON-ready data; :func:`from_json` inverts it exactly."""
    for edge in machine.edges:
        reward_text(edge)  # refuses non-finite rewards, which JSON cannot hold
    return {
        "format": JSON_FORMAT,
        "version": JSON_VERSION,
        "num_states": machine.num_states,
        "initial": machine.initial,
        "terminals": sorted(machine.terminals),
        **optional_fields(machine),
        "edges": [
            {"source": e.source, "target": e.target, "formula": str(e.formula), "reward": e.reward}
            for e in machine.edges
        ],
    }


def optional_fields(machine: RewardMachine) -> dict[str, Any]:
    """The fields after the states (the text format's meta line holds some of them)."""
    return {
        "propositions": list(machine.propositions),
        "state_names": list(machine.state_names),
        "no_match": machine.no_match.value,
        "state_formulas": [None if f is None else str(f) for f in machine.state_formulas],
    }


def read_json(text: str, *, source: str = "") -> RewardMachine:
    """A machine from JSON text; ``source`` (a file name) prefixes error messages."""
    check_length(len(text), source)
    return from_json(decode_json(text, source), source=source)


def check_length(chars: int, source: str = "") -> None:
    """Refuse a machine text longer than :data:`MAX_FILE_CHARS`, before parsing it."""
    if chars > MAX_FILE_CHARS:
        raise RewardMachineFormatError(
            f"{chars:,} characters; a machine file is at most MAX_FILE_CHARS = {MAX_FILE_CHARS:,}",
            source,
        )


def decode_json(text: str, source: str = "", line: int | None = None, what: str = "JSON") -> Any:
    """``json.loads``, with every failure a :class:`RewardMachineFormatError`; ``line``: the
    text is that line of a file (else errors give the JSON's own line and column)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        where = (error.lineno, error.colno) if line is None else (line, None)
        raise RewardMachineFormatError(f"bad {what}: {error.msg}", source, *where) from error
    except RecursionError as error:  # Python's parser recurses once per level of nesting
        problem = f"bad {what}: nested too deeply (a reward machine needs 3 levels)"
        raise RewardMachineFormatError(problem, source, line) from error
    except ValueError as error:  # an integer of more digits than int() converts
        problem = f"bad {what}: {str(error).split(';')[0]}"
        raise RewardMachineFormatError(problem, source, line) from error


def from_json(data: Any, *, source: str = "") -> RewardMachine:
    """A machine from :func:`to_json` data. Required: ``initial``, ``terminals``, ``edges``;
    the other fields default as in :meth:`RewardMachine.build`. Unknown fields are errors,
    and so are wrong types and ranges (see the module docstring)."""
    try:
        return _from_json(data)
    except RewardMachineFormatError as error:
        raise RewardMachineFormatError(error.problem, source) from error
    except RewardMachineError as error:
        raise RewardMachineFormatError(str(error), source) from error


def _from_json(data: Any) -> RewardMachine:
    if not isinstance(data, dict):
        raise RewardMachineFormatError(f"expected a JSON object, found {_type(data)}")
    known = {"format", "version", "initial", "terminals", "edges", *OPTIONAL_KEYS}
    unknown = sorted(set(data) - known, key=str)
    if unknown:
        raise RewardMachineFormatError(f"unknown fields {_show(unknown)}; known: {sorted(known)}")
    form, version = data.get("format", JSON_FORMAT), data.get("version", JSON_VERSION)
    if form != JSON_FORMAT or not _is_int(version) or version != JSON_VERSION:
        raise RewardMachineFormatError(
            f"format {_show(form)} version {_show(version)}; expected {JSON_FORMAT!r} version {JSON_VERSION}"
        )
    for key in ("initial", "terminals", "edges"):
        if key not in data:
            raise RewardMachineFormatError(f"missing field {key!r}")
    edges = [_json_edge(edge, i) for i, edge in enumerate(_list(data["edges"], "edges"))]
    initial = state_id(data["initial"], "initial")
    terminals = [
        state_id(t, f"terminals[{i}]") for i, t in enumerate(_list(data["terminals"], "terminals"))
    ]
    repeated = sorted({t for t in terminals if terminals.count(t) > 1})
    if repeated:
        raise RewardMachineFormatError(f"terminals: {repeated} listed more than once")
    optional = optional_from_json(data)
    return RewardMachine.build(edges, initial=initial, terminals=terminals, **optional)


def optional_from_json(data: dict[str, Any]) -> dict[str, Any]:
    """The :data:`OPTIONAL_KEYS` present in ``data``, checked, as arguments of
    :meth:`RewardMachine.build` (the text format's meta line uses it too)."""
    out: dict[str, Any] = {}
    if "num_states" in data:
        value = data["num_states"]
        if not _is_int(value) or not 1 <= value <= MAX_STATES:
            raise RewardMachineFormatError(
                f"num_states: expected an integer from 1 to MAX_STATES = {MAX_STATES}, found {_show(value)}"
            )
        out["num_states"] = value
    for key in ("propositions", "state_names"):
        if key in data:
            out[key] = [_string(v, f"{key}[{i}]") for i, v in enumerate(_list(data[key], key))]
    if "no_match" in data:
        allowed = [m.value for m in NoMatch]
        if data["no_match"] not in allowed:  # also refuses non-strings
            raise RewardMachineFormatError(
                f"no_match: {_show(data['no_match'])} is not a valid NoMatch; allowed: {', '.join(map(repr, allowed))}"
            )
        out["no_match"] = NoMatch(data["no_match"])
    if "state_formulas" in data:
        items = _list(data["state_formulas"], "state_formulas")
        out["state_formulas"] = [
            None if f is None else _formula(f, f"state_formulas[{i}]", "a string or null")
            for i, f in enumerate(items)
        ]
    return out


def state_id(value: Any, where: str) -> int:
    """A state id: an integer in ``0..MAX_STATES - 1``."""
    if not _is_int(value):
        raise RewardMachineFormatError(f"{where}: expected an integer, found {_show(value)}")
    if not 0 <= value < MAX_STATES:
        raise RewardMachineFormatError(
            f"{where}: {_show(value)} is not a state id; state ids are 0 to MAX_STATES - 1 = {MAX_STATES - 1}"
        )
    return int(value)


def _show(value: Any) -> str:
    """A short repr of a value from a file (values may be long or deeply nested)."""
    return _repr.repr(value)


def _type(value: Any) -> str:
    kinds = {dict: "an object", list: "a list", str: "a string", bool: "a boolean"}
    return "null" if value is None else f"{kinds.get(type(value), 'a number')} {_show(value)}"


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _list(value: Any, where: str) -> Sequence[Any]:
    if not isinstance(value, list):
        raise RewardMachineFormatError(f"{where}: expected a list, found {_type(value)}")
    return value


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise RewardMachineFormatError(f"{where}: expected a string, found {_show(value)}")
    return value


def _formula(value: Any, where: str, expected: str = "a string") -> Formula:
    if not isinstance(value, str):
        raise RewardMachineFormatError(f"{where}: expected {expected}, found {_show(value)}")
    try:
        return parse(value)
    except FormulaError as error:
        raise RewardMachineFormatError(f"{where}: {error}") from error


def _json_edge(edge: Any, index: int) -> tuple[int, int, Formula, float]:
    where = f"edges[{index}]"
    if not isinstance(edge, dict):
        raise RewardMachineFormatError(
            f"{where}: expected an object with source, target, formula and reward, found {_show(edge)}"
        )
    if set(edge) != set(EDGE_KEYS):
        missing = [k for k in EDGE_KEYS if k not in edge]
        unknown = sorted(set(edge) - set(EDGE_KEYS))
        problems = [f"missing {missing}"] * bool(missing) + [f"unknown {_show(unknown)}"] * bool(
            unknown
        )
        raise RewardMachineFormatError(
            f"{where}: expected an object with source, target, formula and reward; {', '.join(problems)}"
        )
    source, target = (state_id(edge[key], f"{where}.{key}") for key in ("source", "target"))
    formula = _formula(edge["formula"], f"{where}.formula")
    return source, target, formula, finite_reward(edge["reward"], f"{where}.reward")


def finite_reward(value: Any, where: str) -> float:
    """A reward: a finite number (a JSON integer too large for a float is not)."""
    is_number = isinstance(value, int | float) and not isinstance(value, bool)
    try:
        reward = float(value) if is_number else math.nan
    except OverflowError:
        reward = math.inf
    if not math.isfinite(reward):
        raise RewardMachineFormatError(f"{where}: expected a finite number, found {_show(value)}")
    return reward
