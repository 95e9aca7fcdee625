"""The JSON format of reward machines: every field, round trip exact."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from rmgeco.rm.formula import Formula, FormulaError, parse
from rmgeco.rm.machine import Edge, RewardMachine, RewardMachineError

JSON_FORMAT, JSON_VERSION = "rmgeco.reward_machine", 1
# Fields past the states and edges (the text format keeps them on its meta line).
OPTIONAL_KEYS = ("num_states", "propositions", "state_names", "no_match", "state_formulas")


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


def from_json(data: dict[str, Any]) -> RewardMachine:
    """A machine from :func:`to_json` data. Required: ``initial``, ``terminals``, ``edges``;
    the other fields default as in :meth:`RewardMachine.build`. Unknown fields are errors."""
    if not isinstance(data, dict):
        raise RewardMachineFormatError(f"expected a JSON object, found {type(data).__name__}")
    known = {"format", "version", "initial", "terminals", "edges", *OPTIONAL_KEYS}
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
    optional = {key: data[key] for key in OPTIONAL_KEYS if key in data}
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
