"""Whether a machine has an edge for every label: :func:`unmatched_label` finds a label that
no edge out of a state accepts, by a search over the edges' DNF terms.

A label that no edge accepts makes :meth:`RewardMachine.step` raise (machines with
``no_match="error"``, the default) the first time an episode meets it. Checking every state
up front turns that mid-training failure into one at construction
(:class:`rmgeco.wrappers.RewardMachineWrapper` does).
"""

from __future__ import annotations

from rmgeco.rm.formula import Term
from rmgeco.rm.machine import NoMatch, RewardMachine, RewardMachineError, bounded_dnf

MAX_SEARCH_STEPS = 100_000
"""The search gives up (:class:`RewardMachineError`) past this many partial labels."""


def unmatched_label(rm: RewardMachine, state: int) -> frozenset[str] | None:
    """A label (its true propositions; all others false) that no edge out of ``state``
    accepts, or None when every label over the alphabet has an edge. Terminal states
    accept nothing and need nothing: None."""
    if rm.is_terminal(state):
        return None
    terms = [term for edge in rm.outgoing(state) for term in bounded_dnf(edge)]
    return _Search(terms).falsify(frozenset(), frozenset())


def first_gap(rm: RewardMachine) -> tuple[int, frozenset[str]] | None:
    """The first ``(state, label)`` that makes :meth:`RewardMachine.step` raise, or None:
    machines with ``no_match="self_loop"`` have none."""
    if rm.no_match == NoMatch.SELF_LOOP:
        return None
    for state in range(rm.num_states):
        label = unmatched_label(rm, state)
        if label is not None:
            return state, label
    return None


class _Search:
    """Depth first: take a term that may still hold and falsify one of its literals."""

    def __init__(self, terms: list[Term]) -> None:
        self.terms, self.steps = terms, 0

    def falsify(self, true: frozenset[str], false: frozenset[str]) -> frozenset[str] | None:
        self.steps += 1
        if self.steps > MAX_SEARCH_STEPS:
            raise RewardMachineError(
                f"checking that every label has an edge took more than {MAX_SEARCH_STEPS} "
                "steps; simplify the edges' formulas"
            )
        for must_hold, must_not in self.terms:
            if must_hold & false or must_not & true:
                continue  # already false
            for name in sorted(must_hold - true):
                found = self.falsify(true, false | {name})
                if found is not None:
                    return found
            for name in sorted(must_not - false):
                found = self.falsify(true | {name}, false)
                if found is not None:
                    return found
            return None  # this term holds whatever the rest of the label is
        return true
