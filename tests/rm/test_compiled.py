"""Compiled reward machines agree with the Python machines: exhaustively, along random label
sequences, padded, and in a bank under vmap."""

import itertools
import random
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.rm.compiled import (
    CompiledRM,
    bank_start_state,
    bank_step_with_match,
    compile_machine,
    machine_sizes,
    make_bank,
    start_state,
    step,
    step_with_match,
)
from rmgeco.rm.formula import evaluate
from rmgeco.rm.machine import NoMatch, RewardMachine, RewardMachineError

PROPS = ("a", "b", "c", "d")
LABELS = np.array(list(itertools.product([False, True], repeat=len(PROPS))))  # bool[16, 4]
REWARDS = (0.0, 1.0, -0.5, 2.25)  # exact in float32
SIZES = (6, 8, 8)  # states, edges, terms: fits every random machine below

# Jitted once per shape; shared by the tests.
_table = jax.jit(jax.vmap(jax.vmap(step_with_match, (None, None, 0)), (None, 0, None)))
_starts = jax.jit(jax.vmap(start_state, (None, 0)))
_bank_step = jax.jit(jax.vmap(bank_step_with_match, (None, 0, 0, 0)))
_bank_start = jax.jit(jax.vmap(bank_start_state, (None, 0, 0)))


def label_set(row: np.ndarray) -> set[str]:
    return {p for p, bit in zip(PROPS, row, strict=True) if bit}


def _partition(rng: random.Random, available: list[str], depth: int) -> list[list[str]]:
    """Conjunctions of literals that cover the label space without overlap (a decision tree)."""
    if depth == 0 or not available or rng.random() < 0.2:
        return [[]]
    prop = rng.choice(available)
    rest = [p for p in available if p != prop]
    return [[lit, *leaf] for lit in (prop, f"!{prop}") for leaf in _partition(rng, rest, depth - 1)]


def _edge_formulas(rng: random.Random, complete: bool) -> list[str]:
    """Formulas on a partition of the label space; some join several cells with ``|``."""
    cells = [" & ".join(leaf) or "True" for leaf in _partition(rng, list(PROPS), 3)]
    rng.shuffle(cells)
    if not complete and len(cells) > 1:
        cells.pop()  # a hole: labels in it match no edge
    formulas = []
    while cells:
        size = rng.randint(1, 3)
        group, cells = cells[:size], cells[size:]
        formulas.append(" | ".join(f"({cell})" for cell in group) if len(group) > 1 else group[0])
    return formulas


def random_machine(seed: int, complete: bool = True) -> RewardMachine:
    """A deterministic machine with 2..6 states, one or two terminals, random state formulas;
    incomplete machines self-loop on labels that match no edge."""
    rng = random.Random(seed)
    num_states = rng.randint(2, 6)
    terminals = set(rng.sample(range(1, num_states), rng.randint(1, min(2, num_states - 1))))
    edges = [
        (u, rng.randrange(num_states), formula, rng.choice(REWARDS))
        for u in range(num_states)
        if u not in terminals
        for formula in _edge_formulas(rng, complete)
    ]
    state_formulas = [rng.choice([None, "a", "!b", "c & d", "a | !c"]) for _ in range(num_states)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # random machines may have unreachable states
        return RewardMachine.build(
            edges,
            initial=0,
            terminals=terminals,
            propositions=PROPS,
            num_states=num_states,
            no_match=NoMatch.ERROR if complete else NoMatch.SELF_LOOP,
            state_formulas=state_formulas,
        )


def python_step(machine: RewardMachine, u: int, label: set[str]) -> tuple[int, float, bool, bool]:
    """The Python machine's step in the compiled form's terms: ``(u_next, reward, done, matched)``."""
    if machine.is_terminal(u):
        return u, 0.0, True, False
    matched = any(evaluate(e.formula, label) for e in machine.outgoing(u))
    try:
        u_next, reward = machine.step(u, label)
    except RewardMachineError:  # NoMatch.ERROR; the compiled form self-loops instead
        return u, 0.0, False, False
    return u_next, reward, machine.is_terminal(u_next), matched


def assert_table_matches(machine: RewardMachine, compiled: CompiledRM) -> None:
    """Every (state, label) pair: compiled step == Python step."""
    u_next, reward, done, matched = _table(compiled, jnp.arange(machine.num_states), LABELS)
    for u in range(machine.num_states):
        for i, row in enumerate(LABELS):
            got = (int(u_next[u, i]), float(reward[u, i]), bool(done[u, i]), bool(matched[u, i]))
            assert got == python_step(machine, u, label_set(row)), (u, label_set(row))


SEEDS = range(12)


@pytest.mark.parametrize("complete", [True, False])
def test_compiled_step_equals_python_step_on_every_label(complete: bool):
    for seed in SEEDS:
        machine = random_machine(seed, complete)
        assert_table_matches(machine, compile_machine(machine, *SIZES))


@jax.jit
def _run(compiled: CompiledRM, labels: jax.Array) -> tuple[jax.Array, ...]:
    def body(u: jax.Array, props: jax.Array) -> tuple[jax.Array, tuple[jax.Array, ...]]:
        u_next, reward, done = step(compiled, u, props)
        return u_next, (u, u_next, reward, done)

    return jax.lax.scan(body, compiled.initial, labels)[1]


def test_compiled_runs_equal_python_runs_on_random_label_sequences():
    rng = np.random.default_rng(7)
    for seed in SEEDS:
        machine = random_machine(seed, complete=seed % 2 == 0)
        compiled = compile_machine(machine, *SIZES)
        labels = rng.random((40, len(PROPS))) < 0.3
        us, u_nexts, rewards, dones = (np.asarray(x) for x in _run(compiled, labels))
        trace = machine.run([label_set(row) for row in labels])
        for t, (u, u_next, reward) in enumerate(trace):
            assert (us[t], u_nexts[t], rewards[t], dones[t]) == (
                u,
                u_next,
                reward,
                machine.is_terminal(u_next),
            )
        if len(trace) < len(labels):  # ended in a terminal state: it stays put, pays nothing
            final = trace[-1][1]
            assert set(us[len(trace) :]) == set(u_nexts[len(trace) :]) == {final}
            assert not rewards[len(trace) :].any() and dones[len(trace) :].all()


def test_start_state_equals_python_start_state():
    for seed in SEEDS:
        machine = random_machine(seed)
        starts = _starts(compile_machine(machine, *SIZES), LABELS)
        assert [int(s) for s in starts] == [machine.start_state(label_set(r)) for r in LABELS]


def test_padding_does_not_change_results():
    for seed in range(3):
        machine = random_machine(seed, complete=False)
        own = compile_machine(machine)
        padded = compile_machine(machine, *(size + 3 for size in machine_sizes(machine)))
        assert own.target.shape == machine_sizes(machine)[:2]
        assert padded.term_pos.shape == (*(size + 3 for size in machine_sizes(machine)), 4)
        states = jnp.arange(machine.num_states)
        for got, expected in zip(
            _table(padded, states, LABELS), _table(own, states, LABELS), strict=True
        ):
            np.testing.assert_array_equal(got, expected)
        np.testing.assert_array_equal(_starts(padded, LABELS), _starts(own, LABELS))


def test_padding_too_small_is_refused():
    machine = random_machine(3)
    states, edges, _ = machine_sizes(machine)
    with pytest.raises(ValueError, match=f"num_states={states - 1} is too small"):
        compile_machine(machine, num_states=states - 1)
    with pytest.raises(ValueError, match=f"max_edges={edges - 1} is too small"):
        compile_machine(machine, max_edges=edges - 1)


def coffee_machine() -> RewardMachine:
    return RewardMachine.build(
        [
            (0, 0, "!c & !d", 0),
            (0, 1, "c & !d", 0),
            (0, 3, "d", -1),
            (1, 1, "!o & !d", 0),
            (1, 2, "o & !d", 1),
            (1, 3, "d", -1),
        ],
        terminals=[2, 3],
        state_formulas=[None, "c", None, None],
    )


def test_hand_built_machine_steps_exactly():
    compiled = compile_machine(coffee_machine())  # propositions: c, d, o
    assert compiled.propositions == ("c", "d", "o")
    jitted = jax.jit(step_with_match)
    c, d, o, none = (
        jnp.array([1, 0, 0], bool),
        jnp.array([0, 1, 0], bool),
        jnp.array([0, 0, 1], bool),
        jnp.zeros(3, bool),
    )
    outcomes = {
        "stay": jitted(compiled, 0, none),
        "coffee": jitted(compiled, 0, c),
        "deliver": jitted(compiled, 1, o),
        "break": jitted(compiled, 1, d | o),
        "after the end": jitted(compiled, 2, c),
    }
    as_tuples = {k: tuple(x.item() for x in v) for k, v in outcomes.items()}
    assert as_tuples == {
        "stay": (0, 0.0, False, True),
        "coffee": (1, 0.0, False, True),
        "deliver": (2, 1.0, True, True),
        "break": (3, -1.0, True, True),
        "after the end": (2, 0.0, True, False),
    }
    u_next, reward, done = step(compiled, jnp.int32(0), jnp.array([1, 0, 0]))  # int labels too
    assert (u_next.dtype, reward.dtype, done.dtype) == (jnp.int32, jnp.float32, jnp.bool_)
    assert int(u_next) == 1
    assert int(start_state(compiled, c)) == 1 and int(start_state(compiled, o)) == 0


def test_label_matching_no_edge_self_loops_unmatched():
    machine = RewardMachine.build([(0, 1, "a", 1)], terminals=[1])  # NoMatch.ERROR
    with pytest.raises(RewardMachineError):
        machine.step(0, set())
    u_next, reward, done, matched = step_with_match(compile_machine(machine), 0, jnp.zeros(1, bool))
    assert (int(u_next), float(reward), bool(done), bool(matched)) == (0, 0.0, False, False)


def test_bank_gives_each_machine_its_own_results():
    machines = [random_machine(seed, complete=seed % 3 != 0) for seed in range(8)]
    bank = make_bank(machines)
    sizes = [machine_sizes(m) for m in machines]
    assert len({s[0] for s in sizes}) > 1  # the machines do differ in size
    largest = tuple(max(column) for column in zip(*sizes, strict=True))
    assert bank.compiled.term_pos.shape == (8, *largest, 4)
    assert bank.compiled.initial.shape == (8,)
    assert bank.num_machines == 8 and bank.propositions == PROPS and bank.machines[3] is machines[3]

    rng = np.random.default_rng(0)
    batch = 500
    rm_ids = rng.integers(0, len(machines), batch)
    us = np.array([rng.integers(0, machines[i].num_states) for i in rm_ids])
    labels = LABELS[rng.integers(0, len(LABELS), batch)]
    got = [np.asarray(x) for x in _bank_step(bank, rm_ids, us, labels)]
    for b in range(batch):
        expected = python_step(machines[rm_ids[b]], int(us[b]), label_set(labels[b]))
        assert tuple(x[b].item() for x in got) == expected
    starts = _bank_start(bank, rm_ids, labels)
    assert [int(s) for s in starts] == [
        machines[i].start_state(label_set(row)) for i, row in zip(rm_ids, labels, strict=True)
    ]


def test_bank_padding_can_be_fixed():
    bank = make_bank([random_machine(0), random_machine(1)], 9, 10, 11)
    assert bank.compiled.term_pos.shape == (2, 9, 10, 11, 4)


@pytest.mark.parametrize(
    ("second", "message"),
    [
        (
            ("a", "c"),
            "machine 1 has a different alphabet from machine 0: at position 1 it has 'c' where machine 0 has 'b'",
        ),
        (("b", "a"), "at position 0 it has 'b' where machine 0 has 'a'"),
        (("a", "b", "c"), "at position 2 it has 'c' where machine 0 has nothing"),
        (("a",), "at position 1 it has nothing where machine 0 has 'b'"),
    ],
)
def test_bank_refuses_different_alphabets(second: tuple[str, ...], message: str):
    first = RewardMachine.build([(0, 1, "a", 1)], terminals=[1], propositions=("a", "b"))
    other = RewardMachine.build([(0, 1, "a", 1)], terminals=[1], propositions=second)
    with pytest.raises(ValueError, match=message.replace("(", "\\(")):
        make_bank([first, other])


def test_empty_bank_is_refused():
    with pytest.raises(ValueError, match="at least one machine"):
        make_bank([])
