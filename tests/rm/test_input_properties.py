"""Property tests of the readers: any input (formula text, reward_machines text, JSON
value or text) either loads or raises the documented error class, within a time bound, and
what loads round-trips exactly; valid formulas and machines, generated, round-trip too."""

import itertools
import json
from typing import Any

import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from rmgeco.rm.formula import (
    FALSE,
    MAX_DNF_TERMS,
    TRUE,
    And,
    Formula,
    FormulaError,
    Not,
    Or,
    Prop,
    evaluate,
    parse,
    to_dnf,
)
from rmgeco.rm.formula import propositions as propositions_of
from rmgeco.rm.io import (
    RewardMachineFormatError,
    from_json,
    read_json,
    read_text,
    to_json,
    write_text,
)
from rmgeco.rm.machine import NoMatch, RewardMachine, RewardMachineError

# No deadline (a shared machine's speed varies several-fold), few examples, no example
# database on disk.
BOUNDED = settings(
    deadline=None,
    max_examples=150,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
pytestmark = pytest.mark.filterwarnings("ignore:reward machine states:UserWarning")

# ---------------------------------------------------------------- strategies

PROPS = ("a", "b", "c", "d")


def _operands(children: st.SearchStrategy[Formula]) -> st.SearchStrategy[tuple[Formula, ...]]:
    return st.lists(children, min_size=2, max_size=3).map(tuple)


def formulas(props: tuple[str, ...] = PROPS, max_leaves: int = 12) -> st.SearchStrategy[Formula]:
    """Formula trees as :func:`parse` makes them (And and Or of two or more operands)."""
    return st.recursive(
        st.sampled_from([*(Prop(p) for p in props), TRUE, FALSE]),
        lambda children: st.one_of(
            children.map(Not), _operands(children).map(And), _operands(children).map(Or)
        ),
        max_leaves=max_leaves,
    )


FORMULAS = formulas()
# Pieces of formula text, so that random text often parses (random characters rarely do).
FORMULA_TEXT = st.one_of(
    st.text(max_size=30),
    st.lists(
        st.sampled_from(["a", "b", "c1", "_x", "True", "False", "!", "&", "|", "(", ")", " "]),
        max_size=30,
    ).map("".join),
    st.integers(0, 300).map(lambda n: "(" * n + "a" + ")" * n),
    st.integers(0, 300).map(lambda n: "!" * n + "a"),
)
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=20,
)


def _depth(formula: Formula) -> int:
    match formula:
        case Not(operand):
            return 1 + _depth(operand)
        case And(operands) | Or(operands):
            return 1 + max(map(_depth, operands))
    return 0


@st.composite
def machines(draw: st.DrawFn) -> RewardMachine:
    """A valid machine with every field drawn: edges out of a state are made exclusive by
    selector literals over s0, s1 (one pattern per edge), and have random formulas besides."""
    n = draw(st.integers(1, 5))
    terminals = draw(st.sets(st.integers(0, n - 1), max_size=2))
    initial = draw(st.sampled_from([s for s in range(n) if s not in terminals] or [n]))
    n = max(n, initial + 1)
    patterns = list(itertools.product([False, True], repeat=2))
    edges = []
    for state in range(n):
        if state in terminals:
            continue
        for s0, s1 in draw(st.lists(st.sampled_from(patterns), unique=True, max_size=4)):
            selector = (
                Prop("s0") if s0 else Not(Prop("s0")),
                Prop("s1") if s1 else Not(Prop("s1")),
            )
            formula = draw(FORMULAS.filter(lambda f: _depth(f) <= 15))
            target = draw(st.integers(0, n - 1))
            reward = draw(st.floats(allow_nan=False, allow_infinity=False) | st.integers(-3, 3))
            edges.append((state, target, And((*selector, formula)), float(reward)))
    num_states = n + draw(st.integers(0, 2))
    formulas = [e[2] for e in edges]
    state_formulas: list[Formula | None] = []
    if draw(st.booleans()):
        state_formulas = draw(
            st.lists(st.none() | FORMULAS, min_size=num_states, max_size=num_states)
        )
        formulas += [f for f in state_formulas if f is not None]
    mentioned = sorted(frozenset().union(*map(propositions_of, formulas)))
    alphabet = None
    if draw(st.booleans()):
        alphabet = draw(
            st.permutations([*mentioned, *draw(st.sets(st.sampled_from(["z", "q_1"])))])
        )
    names = draw(
        st.none() | st.lists(st.text(max_size=6), min_size=num_states, max_size=num_states)
    )
    return RewardMachine.build(
        edges,
        initial=initial,
        terminals=terminals,
        propositions=alphabet,
        num_states=num_states,
        state_names=names or (),
        no_match=draw(st.sampled_from(NoMatch)),
        state_formulas=state_formulas,
    )


def _edge_line(draw: st.DrawFn) -> str:
    state = st.sampled_from(["0", "1", "2", "3", "-1", "10000", "007", "x", "1.5"])
    reward = st.sampled_from(
        ["0", "1", "-2.5", "1e999", "nan", "ConstantRewardFunction(1)", "RewardControl()", "1e-400"]
    )
    formula = draw(FORMULA_TEXT).replace("'", "").replace("\n", " ")
    return f"({draw(state)},{draw(state)},'{formula}',{draw(reward)})"


@st.composite
def machine_texts(draw: st.DrawFn) -> str:
    """Text near the format: header, edges and meta lines from pieces, some of them wrong."""
    lines = [
        draw(st.sampled_from(["0", "1", "x", "", "# c"])),
        draw(st.sampled_from(["[1]", "[1, 2]", "[]", "[3", "2"])),
    ]
    for _ in range(draw(st.integers(0, 6))):
        kind = draw(st.sampled_from(["edge", "edge", "edge", "meta", "junk"]))
        if kind == "edge":
            lines.append(_edge_line(draw))
        elif kind == "meta":
            meta = draw(
                st.dictionaries(
                    st.sampled_from(["num_states", "propositions", "no_match", "x"]),
                    JSON_VALUES,
                    max_size=2,
                )
            )
            lines.append("# rmgeco: " + json.dumps(meta))
        else:
            lines.append(draw(st.text(max_size=20)))
    return "\n".join(lines) + "\n"


@st.composite
def mutated_texts(draw: st.DrawFn) -> str:
    """A valid machine's text with a few characters replaced."""
    text = write_text(draw(machines()), wrap_rewards=draw(st.booleans()))
    start = draw(st.integers(0, len(text)))
    end = draw(st.integers(start, min(len(text), start + 8)))
    pieces = st.sampled_from(["", "9999", "10000", "1e999", "-", "'", "(", "&", "!", ",", "\n"])
    return text[:start] + draw(pieces | st.text(max_size=4)) + text[end:]


@st.composite
def mutated_json(draw: st.DrawFn) -> Any:
    """A valid machine's JSON data with at most one field removed or replaced."""
    data = to_json(draw(machines()))
    wrong = JSON_VALUES | st.integers(-1, 10_001) | FORMULA_TEXT
    place = draw(st.sampled_from(["none", "field", "edge"]))
    if place == "field":
        key = draw(st.sampled_from([*sorted(data), "extra"]))
        if draw(st.booleans()):
            data.pop(key, None)
        else:
            data[key] = draw(wrong)
    elif place == "edge" and data["edges"]:
        edge = draw(st.sampled_from(data["edges"]))
        edge[draw(st.sampled_from(["source", "target", "formula", "reward", "extra"]))] = draw(
            wrong
        )
    return data


STATES = st.integers(-1, 5) | JSON_VALUES
EDGE_DATA = st.fixed_dictionaries(
    {
        "source": STATES,
        "target": STATES,
        "formula": FORMULA_TEXT | JSON_VALUES,
        "reward": st.floats() | st.integers() | JSON_VALUES,
    }
)
MACHINE_DATA = st.fixed_dictionaries(
    {
        "initial": STATES,
        "terminals": st.lists(STATES, max_size=3) | JSON_VALUES,
        "edges": st.lists(EDGE_DATA | JSON_VALUES, max_size=4) | JSON_VALUES,
    },
    optional={
        "format": st.just("rmgeco.reward_machine") | JSON_VALUES,
        "version": st.just(1) | JSON_VALUES,
        "num_states": st.integers(-1, 8) | JSON_VALUES,
        "propositions": st.lists(st.sampled_from(PROPS) | JSON_VALUES, max_size=5) | JSON_VALUES,
        "state_names": st.lists(st.text(max_size=3) | JSON_VALUES, max_size=6) | JSON_VALUES,
        "no_match": st.sampled_from(["error", "self_loop"]) | JSON_VALUES,
        "state_formulas": st.lists(st.none() | FORMULA_TEXT | JSON_VALUES, max_size=6)
        | JSON_VALUES,
        "extra": JSON_VALUES,
    },
)


def _assert_round_trips(machine: RewardMachine) -> None:
    assert read_text(write_text(machine)) == machine
    assert read_text(write_text(machine, wrap_rewards=True)) == machine
    assert read_json(json.dumps(to_json(machine), allow_nan=False)) == machine  # as save/load


# ---------------------------------------------------------------- formulas


@BOUNDED
@given(FORMULA_TEXT)
def test_formula_text_parses_or_raises_formula_error(text: str):
    try:
        formula = parse(text)
    except FormulaError as error:
        assert error.text == text
        event("refused")
        return
    event("parsed")
    assert parse(str(formula)) == formula


@BOUNDED
@given(FORMULAS)
def test_generated_formulas_round_trip_and_dnf_agrees(formula: Formula):
    assume(_depth(formula) <= 20)  # str() nests at most twice as deep: within the limit
    assert parse(str(formula)) == formula
    terms = to_dnf(formula, MAX_DNF_TERMS)  # four propositions: at most 81 terms
    assert terms == to_dnf(formula)
    for bits in itertools.product([False, True], repeat=len(PROPS)):
        label = frozenset(p for p, bit in zip(PROPS, bits, strict=True) if bit)
        holds = any(pos <= label and not (neg & label) for pos, neg in terms)
        assert holds == evaluate(formula, label)
    assert all(not (pos & neg) for pos, neg in terms)
    assert not any(s != t and s[0] <= t[0] and s[1] <= t[1] for s in terms for t in terms)


# ---------------------------------------------------------------- reward_machines text


def _text_loads_or_raises(text: str, overlap: str) -> None:
    try:
        machine = read_text(text, source="task.txt", overlap=overlap)
    except RewardMachineFormatError as error:
        assert str(error).startswith("task.txt")
        event("refused")
        return
    event("loaded")
    _assert_round_trips(machine)


@BOUNDED
@given(st.text(max_size=200) | machine_texts(), st.sampled_from(["strict", "first-match"]))
def test_text_loads_or_raises_the_format_error(text: str, overlap: str):
    _text_loads_or_raises(text, overlap)


@BOUNDED
@given(mutated_texts(), st.sampled_from(["strict", "first-match"]))
def test_mutated_text_loads_or_raises_the_format_error(text: str, overlap: str):
    _text_loads_or_raises(text, overlap)


@BOUNDED
@given(machines())
def test_generated_machines_round_trip(machine: RewardMachine):
    _assert_round_trips(machine)


@st.composite
def overlapping_files(draw: st.DrawFn) -> tuple[str, list[tuple[int, int, Formula, int]]]:
    """reward_machines text whose edges out of states 0-2 overlap freely (terminal 3)."""
    edges = []
    for _ in range(draw(st.integers(1, 8))):
        formula = draw(formulas(("a", "b", "c"), max_leaves=5))
        edges.append(
            (draw(st.integers(0, 2)), draw(st.integers(0, 3)), formula, draw(st.integers(0, 2)))
        )
    lines = [f"({u},{v},'{str(f).replace(' ', '')}',{r})" for u, v, f, r in edges]
    return "0\n[3]\n" + "\n".join(lines) + "\n", edges


@BOUNDED
@given(overlapping_files())
def test_first_match_steps_like_the_file_order(case: tuple[str, list[Any]]):
    text, edges = case
    machine = read_text(text, overlap="first-match")
    alphabet = machine.propositions
    for state in range(3):
        for bits in itertools.product([False, True], repeat=len(alphabet)):
            label = {p for p, bit in zip(alphabet, bits, strict=True) if bit}
            first = next((e for e in edges if e[0] == state and evaluate(e[2], label)), None)
            if first is None:
                with pytest.raises(RewardMachineError, match="no edge"):
                    machine.step(state, label)
            else:
                assert machine.step(state, label) == (first[1], float(first[3]))
    _assert_round_trips(machine)


# ---------------------------------------------------------------- JSON


@BOUNDED
@given(st.one_of(MACHINE_DATA, JSON_VALUES, mutated_json()))
def test_json_values_load_or_raise_the_format_error(data: Any):
    try:
        machine = from_json(data, source="task.json")
    except RewardMachineFormatError as error:
        assert str(error).startswith("task.json: ")
        event("refused")
        return
    event("loaded")
    _assert_round_trips(machine)
    assert from_json(json.loads(json.dumps(to_json(machine)))) == machine


@BOUNDED
@given(
    st.one_of(
        st.text(max_size=100),
        MACHINE_DATA.map(json.dumps),
        JSON_VALUES.map(json.dumps),
        mutated_json().map(json.dumps),
    )
)
def test_json_text_loads_or_raises_the_format_error(text: str):
    try:
        machine = read_json(text, source="task.json")
    except RewardMachineFormatError as error:
        assert str(error).startswith("task.json")
        event("refused")
        return
    event("loaded")
    _assert_round_trips(machine)
