"""The fall-off rule of the reward-machine literature, made explicit: a label that matches
no edge out of a state moves the machine to a failure terminal, with reward 0.

The reward_machines project does this implicitly (its loader sends unmatched labels to one
merged terminal ``-1``, the same as success: its issue #50). :func:`with_failure_terminal`
adds one distinct terminal and, from every non-terminal state, an edge to it on the
complement of the state's outgoing formulas, so the machine (its graph, its compiled form,
its picture) shows the rule, and success and failure stay apart.
"""

from __future__ import annotations

from rmgeco.rm.formula import FALSE, And, Formula, Not, Or, Prop, to_dnf
from rmgeco.rm.machine import RewardMachine

FAILURE_NAME = "fail"


def _formula_of(terms: list[tuple[frozenset[str], frozenset[str]]]) -> Formula:
    """A formula from DNF terms (the minimal form `to_dnf` gives)."""

    def term(pos: frozenset[str], neg: frozenset[str]) -> Formula:
        literals: list[Formula] = [Prop(p) for p in sorted(pos)]
        literals += [Not(Prop(p)) for p in sorted(neg)]
        return literals[0] if len(literals) == 1 else And(tuple(literals))

    parts = [term(*t) for t in terms]
    return parts[0] if len(parts) == 1 else Or(tuple(parts))


def with_failure_terminal(machine: RewardMachine, name: str = FAILURE_NAME) -> RewardMachine:
    """The machine plus a failure terminal reached, with reward 0, on every label that no
    edge out of a non-terminal state accepts. States that cover every label get no such
    edge; a machine where none falls off is returned unchanged."""
    fail = machine.num_states
    extra = []
    for state in range(machine.num_states):
        if machine.is_terminal(state):
            continue
        formulas = [edge.formula for edge in machine.outgoing(state)]
        covered = formulas[0] if len(formulas) == 1 else Or(tuple(formulas)) if formulas else FALSE
        complement = to_dnf(Not(covered))
        if complement:
            extra.append((state, fail, _formula_of(complement), 0.0))
    if not extra:
        return machine
    names = machine.state_names or tuple(machine.name(u) for u in range(machine.num_states))
    edges = [(e.source, e.target, e.formula, e.reward) for e in machine.edges] + extra
    return RewardMachine.build(
        edges, initial=machine.initial, terminals=(*machine.terminals, fail),
        propositions=machine.propositions, num_states=fail + 1, state_names=(*names, name),
        no_match=machine.no_match,
        state_formulas=(*machine.state_formulas, None) if machine.state_formulas else (),
    )  # fmt: skip
