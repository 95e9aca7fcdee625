"""unmatched_label and first_gap: hand-made machines, and every drawn machine against
trying every label of its alphabet."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given

from rmgeco.rm.completeness import first_gap, unmatched_label
from rmgeco.rm.formula import evaluate
from rmgeco.rm.machine import RewardMachine
from tests.rm.test_input_properties import BOUNDED, machines

pytestmark = pytest.mark.filterwarnings("ignore:reward machine states:UserWarning")


def accepted(rm: RewardMachine, state: int, label: frozenset[str]) -> bool:
    return any(evaluate(e.formula, label) for e in rm.outgoing(state))


def test_the_gap_is_a_label_no_edge_accepts() -> None:
    complete = RewardMachine.build([(0, 0, "!g", 0), (0, 1, "g", 1)], terminals=[1])
    assert first_gap(complete) is None
    assert unmatched_label(complete, 1) is None  # a terminal needs no edges
    no_h = RewardMachine.build([(0, 0, "!g & !h", 0), (0, 1, "g", 1)], terminals=[1])
    assert first_gap(no_h) == (0, frozenset({"h"}))
    both = RewardMachine.build([(0, 0, "!a", 0), (0, 1, "a & !b", 1)], terminals=[1])
    assert unmatched_label(both, 0) == frozenset({"a", "b"})
    nothing = RewardMachine.build([(0, 1, "a", 0), (1, 2, "b", 1)], terminals=[2])
    assert first_gap(nothing) == (0, frozenset())
    looping = RewardMachine.build([(0, 1, "a", 0)], terminals=[1], no_match="self_loop")
    assert first_gap(looping) is None and unmatched_label(looping, 0) == frozenset()


@BOUNDED
@given(machines())
def test_a_gap_is_found_exactly_where_some_label_has_no_edge(rm: RewardMachine) -> None:
    labels = [frozenset(c) for n in range(len(rm.propositions) + 1)
              for c in itertools.combinations(rm.propositions, n)]  # fmt: skip
    for state in range(rm.num_states):
        gap = unmatched_label(rm, state)
        if rm.is_terminal(state):
            assert gap is None
        elif gap is None:
            assert all(accepted(rm, state, label) for label in labels)
        else:
            assert gap <= set(rm.propositions) and not accepted(rm, state, gap)
