"""Reward machines: runs over label sequences, validation, no-match policy, start states."""

import warnings

import pytest

from rmgeco.rm.formula import parse
from rmgeco.rm.machine import Edge, NoMatch, RewardMachine, RewardMachineError


def coffee_machine() -> RewardMachine:
    """Get coffee (c), then reach the office (o); breaking a decoration (d) fails.

    Two distinct terminal states: 2 (success, reward 1) and 3 (failure, reward -1)."""
    return RewardMachine.build(
        [
            (0, 0, "!c & !d", 0),
            (0, 1, "c & !d", 0),
            (0, 3, "d", -1),
            (1, 1, "!o & !d", 0),
            (1, 2, "o & !d", 1),
            (1, 3, "d", -1),
        ],
        initial=0,
        terminals=[2, 3],
        state_names=["start", "has_coffee", "delivered", "broken"],
    )


def test_run_pays_on_delivery():
    machine = coffee_machine()
    trace = machine.run([set(), {"c"}, set(), {"c"}, {"o"}])
    assert trace == [(0, 0, 0.0), (0, 1, 0.0), (1, 1, 0.0), (1, 1, 0.0), (1, 2, 1.0)]


def test_run_stops_at_a_terminal_state():
    machine = coffee_machine()
    assert machine.run([{"c"}, {"o"}, {"d"}, {"c"}]) == [(0, 1, 0.0), (1, 2, 1.0)]
    assert machine.run([{"d", "c"}, {"o"}]) == [(0, 3, -1.0)]
    assert machine.run([]) == []


def test_terminal_states_stay_distinct():
    machine = coffee_machine()
    assert machine.terminals == frozenset({2, 3})
    assert machine.step(1, {"o"}) == (2, 1.0)
    assert machine.step(1, {"o", "d"}) == (3, -1.0)
    assert machine.is_terminal(2) and machine.is_terminal(3) and not machine.is_terminal(1)
    with pytest.raises(RewardMachineError, match="state delivered is terminal"):
        machine.step(2, set())


def test_default_alphabet_states_and_names():
    machine = coffee_machine()
    assert machine.propositions == ("c", "d", "o")  # sorted mentioned propositions
    assert machine.num_states == 4
    assert machine.name(1) == "has_coffee"
    assert RewardMachine.build([(0, 1, "a", 1)], terminals=[1]).name(1) == "u1"
    assert [e.target for e in machine.outgoing(0)] == [0, 1, 3]


def test_default_alphabet_includes_state_formula_propositions():
    machine = RewardMachine.build([(0, 1, "b", 0)], terminals=[1], state_formulas=["z", None])
    assert machine.propositions == ("b", "z")


def test_several_edges_between_one_pair_of_states():
    machine = RewardMachine.build(
        [(0, 1, "a", 1), (0, 1, "b & !a", 2), (0, 0, "!a & !b", 0)], terminals=[1]
    )
    assert len(machine.outgoing(0)) == 3
    assert machine.step(0, {"a", "b"}) == (1, 1.0)
    assert machine.step(0, {"b"}) == (1, 2.0)
    assert machine.step(0, set()) == (0, 0.0)


def test_overlapping_edges_with_one_outcome_are_deterministic():
    machine = RewardMachine.build([(0, 1, "a", 1), (0, 1, "b", 1)], terminals=[1])
    assert machine.step(0, {"a", "b"}) == (1, 1.0)


def test_machines_compare_and_hash_by_value():
    assert coffee_machine() == coffee_machine()
    assert hash(coffee_machine()) == hash(coffee_machine())
    assert coffee_machine() != RewardMachine.build([(0, 1, "a", 1)], terminals=[1])


def test_edges_and_machines_print():
    edge = Edge(0, 1, parse("c & !d"), 0.5)
    assert str(edge) == "(0, 1, 'c & !d', 0.5)"
    text = str(coffee_machine())
    assert text.splitlines()[0] == (
        "RewardMachine: 4 states, initial start, terminals ['delivered', 'broken']"
    )
    assert "  has_coffee -> delivered  [o & !d]  reward 1" in text


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(edges=[(0, 5, "a", 0)], terminals=[1], num_states=3), "unknown state 5"),
        (dict(edges=[(0, 1, "a", 0), (1, 0, "True", 0)], terminals=[1]), "leaves the terminal"),
        (
            dict(edges=[(0, 1, "a", 0), (0, 2, "a & b", 0)], terminals=[1, 2]),
            "non-deterministic: edges \\(0, 1, 'a', 0\\) and \\(0, 2, 'a & b', 0\\)",
        ),
        (
            dict(edges=[(0, 1, "a", 0), (0, 1, "a & b", 5)], terminals=[1]),
            "non-deterministic",
        ),
        (
            dict(edges=[(0, 1, "b", 0)], terminals=[1], propositions=["a"]),
            "propositions \\['b'\\] are not in the alphabet \\['a'\\]",
        ),
        (dict(edges=[(0, 1, "a", 0)], terminals=[0]), "initial state 0 is also terminal"),
        (dict(edges=[(0, 1, "a", 0)], terminals=[1], initial=4, num_states=2), "initial state 4"),
        (dict(edges=[(0, 1, "a", 0)], terminals=[7], num_states=2), "terminal state 7"),
        (dict(edges=[], num_states=0), "at least one state"),
        (
            dict(edges=[(0, 1, "a", 0)], terminals=[1], state_names=["x"]),
            "state_names: 1 names for 2 states",
        ),
        (
            dict(edges=[(0, 1, "a", 0)], terminals=[1], state_formulas=["a"]),
            "state_formulas: 1 formulas for 2 states",
        ),
        (
            dict(edges=[(0, 1, "a", 0)], terminals=[1], propositions=["a", "b", "a"]),
            "propositions \\['a'\\] appear more than once",
        ),
        (
            dict(
                edges=[(0, 1, "a", 0)],
                terminals=[1],
                propositions=["a"],
                state_formulas=["q", None],
            ),
            "state_formulas\\[0\\] 'q': propositions \\['q'\\] are not in the alphabet",
        ),
    ],
)
def test_validation_errors_name_the_problem(kwargs: dict, message: str):
    with pytest.raises(RewardMachineError, match=message):
        RewardMachine.build(**kwargs)


def test_label_outside_the_alphabet_is_an_error():
    with pytest.raises(RewardMachineError, match="label has propositions \\['x'\\] outside"):
        coffee_machine().step(0, {"x"})


def test_unreachable_states_warn():
    with pytest.warns(
        UserWarning, match="states \\[2\\] cannot be reached from the initial state 0"
    ):
        RewardMachine.build([(0, 1, "a", 1), (2, 1, "a", 1)], terminals=[1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        coffee_machine()  # every state reachable: no warning


def test_no_match_is_an_error_by_default():
    machine = RewardMachine.build([(0, 1, "a", 1)], terminals=[1])
    assert machine.no_match == NoMatch.ERROR
    with pytest.raises(
        RewardMachineError, match="no edge out of state u0 accepts the label \\[\\]"
    ):
        machine.step(0, set())


def test_no_match_self_loop_policy():
    machine = RewardMachine.build([(0, 1, "a", 1)], terminals=[1], no_match="self_loop")
    assert machine.no_match == NoMatch.SELF_LOOP
    assert machine.step(0, set()) == (0, 0.0)
    assert machine.run([set(), set(), {"a"}]) == [(0, 0, 0.0), (0, 0, 0.0), (0, 1, 1.0)]


def sector_machine() -> RewardMachine:
    """Reach the goal from sector A (state 0) or B (state 1); the episode starts in the
    sector the first label names (state formulas), else in the initial state 1."""
    return RewardMachine.build(
        [
            (0, 2, "goal", 1),
            (0, 1, "at_b & !goal", 0),
            (0, 0, "!at_b & !goal", 0),
            (1, 2, "goal", 1),
            (1, 0, "at_a & !goal", 0),
            (1, 1, "!at_a & !goal", 0),
        ],
        initial=1,
        terminals=[2],
        state_formulas=["at_a", "at_b", "True"],
    )


def test_start_state_follows_state_formulas():
    machine = sector_machine()
    assert machine.start_state({"at_a"}) == 0
    assert machine.start_state({"at_b"}) == 1
    assert machine.start_state({"at_a", "at_b"}) == 0  # the first state whose formula holds
    assert machine.start_state(set()) == 1  # none holds (terminal 2 is skipped): initial
    assert machine.start_state({"goal"}) == 1


def test_start_state_without_state_formulas_is_initial():
    assert coffee_machine().start_state({"c"}) == 0
