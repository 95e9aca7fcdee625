"""Reward machines compiled to padded arrays, stepped by jittable pure functions.

Each state's outgoing edges (in the machine's order) form a row of ``E`` slots; each edge's
formula is in disjunctive normal form, ``K`` term slots of literal masks over the ``P``
propositions (``rm.propositions`` order): a term holds when every ``term_pos`` proposition
is true and every ``term_neg`` one is false. Unused slots are invalid and never hold, padded
states have no edges and are never reached.

The compiled form cannot raise, so a label no edge accepts self-loops with reward 0 whatever
``rm.no_match`` says; :meth:`RewardMachine.step` is the strict checker, and
:func:`step_with_match` also says whether an edge was taken. A terminal state stays put with
reward 0 and ``done`` True.

An :class:`RMBank` stacks many machines over one alphabet, padded to one size, and steps
them by machine id (vmappable over a batch of ids, states and labels).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from rmgeco.rm.formula import Formula, Term, to_dnf
from rmgeco.rm.machine import RewardMachine


class CompiledRM(struct.PyTreeNode):
    """One machine as arrays (shapes for a single machine; a bank adds a leading axis).

    ``U`` states, ``E`` edge slots per state, ``K`` DNF terms per formula, ``P`` propositions.
    """

    target: jax.Array  # int32[U, E]: the edge's target state
    reward: jax.Array  # float32[U, E]: the edge's reward
    edge_valid: jax.Array  # bool[U, E]: the slot holds an edge
    term_pos: jax.Array  # bool[U, E, K, P]: propositions the term needs true
    term_neg: jax.Array  # bool[U, E, K, P]: propositions the term needs false
    term_valid: jax.Array  # bool[U, E, K]: the slot holds a term
    terminal: jax.Array  # bool[U]
    start_pos: jax.Array  # bool[U, K, P]: state formulas' terms (see RewardMachine.start_state)
    start_neg: jax.Array  # bool[U, K, P]
    start_valid: jax.Array  # bool[U, K]; no valid term: the state is never a start state
    initial: jax.Array  # int32[]
    num_states: jax.Array  # int32[]: the machine's own states (U counts padding too)
    propositions: tuple[str, ...] = struct.field(pytree_node=False, default=())


def machine_sizes(machine: RewardMachine) -> tuple[int, int, int]:
    """``(num_states, max_edges, max_terms)``: the smallest padding that fits the machine."""
    edges = max((len(machine.outgoing(u)) for u in range(machine.num_states)), default=0)
    formulas = [e.formula for e in machine.edges]
    formulas += [f for f in machine.state_formulas if f is not None]
    terms = max((len(to_dnf(f)) for f in formulas), default=0)
    # At least one slot each, so that reductions over slots are never over empty axes.
    return machine.num_states, max(edges, 1), max(terms, 1)


def compile_machine(
    machine: RewardMachine,
    num_states: int | None = None,
    max_edges: int | None = None,
    max_terms: int | None = None,
) -> CompiledRM:
    """The machine as a :class:`CompiledRM` padded to the given sizes (default: its own)."""
    requested = {"num_states": num_states, "max_edges": max_edges, "max_terms": max_terms}
    sizes = []
    for (name, size), needed in zip(requested.items(), machine_sizes(machine), strict=True):
        if size is not None and size < needed:
            raise ValueError(f"{name}={size} is too small for this machine, which needs {needed}")
        sizes.append(needed if size is None else size)
    return _compile(machine, *sizes)


def _compile(machine: RewardMachine, states: int, edges: int, terms: int) -> CompiledRM:
    index = {p: i for i, p in enumerate(machine.propositions)}
    props = len(index)
    # Empty slots point home, a harmless value if ever read.
    target = np.repeat(np.arange(states, dtype=np.int32)[:, None], edges, axis=1)
    reward = np.zeros((states, edges), np.float32)
    edge_valid = np.zeros((states, edges), bool)
    term_masks = _empty_terms((states, edges), terms, props)
    start_masks = _empty_terms((states,), terms, props)
    for u in range(machine.num_states):
        for slot, edge in enumerate(machine.outgoing(u)):
            target[u, slot], reward[u, slot], edge_valid[u, slot] = edge.target, edge.reward, True
            _fill_terms(term_masks, (u, slot), edge.formula, index)
    for u, formula in enumerate(machine.state_formulas):
        if formula is not None and not machine.is_terminal(u):
            _fill_terms(start_masks, (u,), formula, index)
    terminal = np.zeros(states, bool)
    terminal[list(machine.terminals)] = True
    return CompiledRM(
        target=jnp.asarray(target),
        reward=jnp.asarray(reward),
        edge_valid=jnp.asarray(edge_valid),
        term_pos=jnp.asarray(term_masks[0]),
        term_neg=jnp.asarray(term_masks[1]),
        term_valid=jnp.asarray(term_masks[2]),
        terminal=jnp.asarray(terminal),
        start_pos=jnp.asarray(start_masks[0]),
        start_neg=jnp.asarray(start_masks[1]),
        start_valid=jnp.asarray(start_masks[2]),
        initial=jnp.asarray(machine.initial, jnp.int32),
        num_states=jnp.asarray(machine.num_states, jnp.int32),
        propositions=machine.propositions,
    )


def _empty_terms(lead: tuple[int, ...], terms: int, props: int) -> list[np.ndarray]:
    """``[pos, neg, valid]`` masks, all False."""
    return [
        np.zeros((*lead, terms, props), bool),
        np.zeros((*lead, terms, props), bool),
        np.zeros((*lead, terms), bool),
    ]


def _fill_terms(
    masks: list[np.ndarray], at: tuple[int, ...], formula: Formula, index: dict[str, int]
) -> None:
    pos, neg, valid = (mask[at] for mask in masks)  # views: writes land in the masks
    term: Term
    for k, term in enumerate(to_dnf(formula)):
        pos[k, [index[p] for p in term[0]]] = True
        neg[k, [index[p] for p in term[1]]] = True
        valid[k] = True


def _holds(pos: jax.Array, neg: jax.Array, valid: jax.Array, props: jax.Array) -> jax.Array:
    """Whether each DNF (terms on the second-to-last axis of the masks) holds for ``props``."""
    literals_hold = jnp.all(~pos | props, axis=-1) & jnp.all(~neg | ~props, axis=-1)
    return jnp.any(literals_hold & valid, axis=-1)


def _step(
    compiled: CompiledRM, machine: tuple[Any, ...], u: jax.Array, props: jax.Array
) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """The step at ``compiled.<field>[machine + (u,)]``: ``machine`` is ``()`` or ``(rm_id,)``."""
    u = jnp.asarray(u, jnp.int32)
    props = jnp.asarray(props).astype(bool)
    row = (*machine, u)
    holds = compiled.edge_valid[row] & _holds(
        compiled.term_pos[row], compiled.term_neg[row], compiled.term_valid[row], props
    )
    first = jnp.argmax(holds)  # the first edge that holds; determinism makes it the only one
    terminal = compiled.terminal[row]
    matched = jnp.any(holds) & ~terminal
    u_next = jnp.where(matched, compiled.target[row][first], u)
    reward = jnp.where(matched, compiled.reward[row][first], jnp.float32(0))
    done = compiled.terminal[(*machine, u_next)]
    return u_next, reward, done, matched


def step_with_match(
    compiled: CompiledRM, u: jax.Array | int, props: jax.Array
) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """``(u_next, reward, done, matched)``: :func:`step` plus whether an edge was taken.

    ``matched`` is False when no edge accepted the label (where a machine with
    ``NoMatch.ERROR`` would raise) and in a terminal state (no edge to take)."""
    return _step(compiled, (), jnp.asarray(u), props)


def step(
    compiled: CompiledRM, u: jax.Array | int, props: jax.Array
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``(u_next, reward, done)`` for the bool[P] label vector ``props`` in state ``u``.

    The first edge whose formula holds is taken. A label no edge accepts self-loops with
    reward 0: this form cannot raise, :meth:`RewardMachine.step` is the strict checker and
    :func:`step_with_match` reports it. A terminal ``u`` stays put, reward 0, ``done`` True.
    """
    return step_with_match(compiled, u, props)[:3]


def _start(compiled: CompiledRM, machine: tuple[Any, ...], props: jax.Array) -> jax.Array:
    props = jnp.asarray(props).astype(bool)
    holds = _holds(
        compiled.start_pos[machine],
        compiled.start_neg[machine],
        compiled.start_valid[machine],
        props,
    )  # terminal states have no start terms (see _compile)
    return jnp.where(jnp.any(holds), jnp.argmax(holds), compiled.initial[machine]).astype(jnp.int32)


def start_state(compiled: CompiledRM, props: jax.Array) -> jax.Array:
    """The state an episode starts in given its first label, as :meth:`RewardMachine.start_state`."""
    return _start(compiled, (), props)


class RMBank(struct.PyTreeNode):
    """Many machines over one alphabet, padded to one size: ``compiled`` has a leading
    machine axis (``compiled.target`` is int32[M, U, E], ``compiled.initial`` int32[M], ...).
    ``machines`` keeps the Python machines (for graphs and printing); it is static pytree
    data, so jit hashes it on each call: pass one bank object, do not rebuild it per call."""

    compiled: CompiledRM
    machines: tuple[RewardMachine, ...] = struct.field(pytree_node=False)

    @property
    def num_machines(self) -> int:
        return len(self.machines)

    @property
    def propositions(self) -> tuple[str, ...]:
        return self.compiled.propositions


def make_bank(
    machines: Sequence[RewardMachine],
    num_states: int | None = None,
    max_edges: int | None = None,
    max_terms: int | None = None,
) -> RMBank:
    """A bank of the machines, padded to the largest sizes among them (or the given ones).

    Raises ValueError when the machines' alphabets (``propositions``, in order) differ."""
    if not machines:
        raise ValueError("a bank needs at least one machine")
    _check_alphabets(machines)
    largest = [max(sizes) for sizes in zip(*map(machine_sizes, machines), strict=True)]
    requested = (num_states, max_edges, max_terms)
    padded = [b if s is None else s for s, b in zip(requested, largest, strict=True)]
    compiled = [compile_machine(m, *padded) for m in machines]
    stacked = jax.tree.map(lambda *leaves: jnp.stack(leaves), *compiled)
    return RMBank(compiled=stacked, machines=tuple(machines))


def _check_alphabets(machines: Sequence[RewardMachine]) -> None:
    first = machines[0].propositions
    for i, machine in enumerate(machines[1:], start=1):
        other = machine.propositions
        if other == first:
            continue
        at = next(
            j for j in range(max(len(first), len(other))) if first[j : j + 1] != other[j : j + 1]
        )
        mine = repr(first[at]) if at < len(first) else "nothing"
        theirs = repr(other[at]) if at < len(other) else "nothing"
        raise ValueError(
            f"machine {i} has a different alphabet from machine 0: at position {at} it has {theirs} where machine 0 has {mine} (machine 0: {list(first)}, machine {i}: {list(other)})"
        )


def bank_step_with_match(
    bank: RMBank, rm_id: jax.Array | int, u: jax.Array | int, props: jax.Array
) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """:func:`step_with_match` for machine ``rm_id`` of the bank."""
    return _step(bank.compiled, (jnp.asarray(rm_id, jnp.int32),), jnp.asarray(u), props)


def bank_step(
    bank: RMBank, rm_id: jax.Array | int, u: jax.Array | int, props: jax.Array
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """:func:`step` for machine ``rm_id`` of the bank: ``(u_next, reward, done)``."""
    return bank_step_with_match(bank, rm_id, u, props)[:3]


def bank_start_state(bank: RMBank, rm_id: jax.Array | int, props: jax.Array) -> jax.Array:
    """:func:`start_state` for machine ``rm_id`` of the bank."""
    return _start(bank.compiled, (jnp.asarray(rm_id, jnp.int32),), props)
