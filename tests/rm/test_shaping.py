"""Value-iteration potentials, shaped rewards, and policy invariance on tabular product MDPs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import (
    ShapingError,
    potentials,
    shaped_edges,
    shaped_machine,
    shaped_reward,
    transitions,
)


def chain() -> RewardMachine:
    """0 -a-> 1 -b-> 2 (terminal), reward 1 on the last edge, self-loops 0."""
    return RewardMachine.build(
        [(0, 0, "!a", 0), (0, 1, "a", 0), (1, 1, "!b", 0), (1, 2, "b", 1)], terminals=[2]
    )


def branching() -> RewardMachine:
    """u0 can finish at once (0.5) or go to u1; u1 can finish (1) or go on to u2, which pays 2."""
    return RewardMachine.build(
        [
            (0, 1, "a & !b", 0),
            (0, 3, "b", 0.5),
            (1, 3, "c", 1),
            (1, 2, "d & !c", 0),
            (2, 3, "c", 2),
        ],
        terminals=[3],
        no_match="self_loop",
    )


@pytest.mark.parametrize("gamma", [0.9, 0.5, 0.99, 1.0])
def test_chain_potentials_are_gamma_one_zero(gamma: float) -> None:
    np.testing.assert_allclose(potentials(chain(), gamma), [gamma, 1.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("gamma", [0.9, 0.5])
def test_chain_optimal_edges_pay_zero_and_self_loops_pay_for_waiting(gamma: float) -> None:
    phi = potentials(chain(), gamma)
    expected = [-(1 - gamma) * phi[0], 0.0, -(1 - gamma) * phi[1], 0.0]
    np.testing.assert_allclose(shaped_edges(chain(), gamma), expected, atol=1e-9)
    assert expected[0] < 0 and expected[2] < 0


def test_branching_potentials_and_shaped_rewards_by_hand() -> None:
    # V(u2) = 2; V(u1) = max(1, 0.9 * 2) = 1.8; V(u0) = max(0.5, 0.9 * 1.8) = 1.62.
    np.testing.assert_allclose(potentials(branching(), 0.9), [1.62, 1.8, 2.0, 0.0], atol=1e-9)
    # Per edge: 0 + .9*1.8 - 1.62, 0.5 - 1.62, 1 - 1.8, 0 + .9*2 - 1.8, 2 - 2.
    np.testing.assert_allclose(
        shaped_edges(branching(), 0.9), [0.0, -1.12, -0.8, 0.0, 0.0], atol=1e-9
    )


def test_every_terminal_has_potential_zero() -> None:
    rm = RewardMachine.build(
        [(0, 1, "a & !b", 3), (0, 2, "b", -1), (0, 0, "!a & !b", 0)], terminals=[1, 2]
    )
    phi = potentials(rm, 0.9)
    assert phi[1] == 0.0 and phi[2] == 0.0 and phi[0] == pytest.approx(3.0)
    assert shaped_reward(phi, 0, 1, 3.0, 0.9) == pytest.approx(0.0)
    assert shaped_reward(phi, 0, 2, -1.0, 0.9) == pytest.approx(-4.0)


@pytest.mark.parametrize("gamma", [0.0, -0.1, 1.5, math.nan, math.inf, True, "0.9"])
def test_gamma_outside_zero_one_is_refused(gamma: object) -> None:
    with pytest.raises(ShapingError, match="gamma must be in"):
        potentials(chain(), gamma)  # type: ignore[arg-type]


def test_positive_reward_cycle_with_gamma_one_does_not_converge() -> None:
    rm = RewardMachine.build([(0, 1, "a", 1), (1, 0, "a", 1), (0, 2, "b & !a", 0)], terminals=[2])
    with pytest.raises(ShapingError, match="did not converge"):
        potentials(rm, 1.0, max_iterations=200)
    # With discounting the same cycle has a finite value: 1 / (1 - gamma).
    np.testing.assert_allclose(potentials(rm, 0.5), [2.0, 2.0, 0.0], atol=1e-9)


def test_edges_that_can_never_hold_are_not_choices() -> None:
    rm = RewardMachine.build([(0, 1, "a & !a", 5), (0, 1, "b", 1)], terminals=[1])
    np.testing.assert_allclose(potentials(rm), [1.0, 0.0])


def test_implicit_self_loop_is_a_choice_only_for_self_loop_machines() -> None:
    edges = [(0, 1, "a | c", 0), (1, 2, "b", -1)]
    strict = RewardMachine.build(edges, terminals=[2])
    lenient = RewardMachine.build(edges, terminals=[2], no_match="self_loop")
    np.testing.assert_allclose(potentials(strict, 0.9), [-0.9, -1.0, 0.0])
    # Staying put forever (reward 0) beats paying -1 to finish.
    np.testing.assert_allclose(potentials(lenient, 0.9), [0.0, 0.0, 0.0])
    assert [(u, v, str(f), r) for u, v, f, r in transitions(lenient)[2:]] == [
        (0, 0, "!(a | c)", 0.0),
        (1, 1, "!b", 0.0),
    ]


def test_shaped_machine_pays_shaped_rewards_and_shapes_implicit_self_loops() -> None:
    rm = RewardMachine.build(
        [(0, 1, "a", 0), (1, 2, "b", 1)],
        terminals=[2],
        no_match="self_loop",
        state_names=["start", "half", "done"],
    )
    shaped = shaped_machine(rm, 0.9)
    assert (shaped.initial, shaped.terminals, shaped.state_names) == (
        0,
        rm.terminals,
        rm.state_names,
    )
    assert shaped.propositions == rm.propositions
    assert [(e.source, e.target, str(e.formula)) for e in shaped.edges] == [
        (0, 1, "a"),
        (1, 2, "b"),
        (0, 0, "!a"),
        (1, 1, "!b"),
    ]
    np.testing.assert_allclose([e.reward for e in shaped.edges], [0.0, 0.0, -0.09, -0.1])
    assert shaped.step(0, []) == (0, pytest.approx(-0.09))
    assert rm.step(0, []) == (0, 0.0)  # the original is unchanged


def test_shaping_terms_telescope_to_minus_the_initial_potential() -> None:
    gamma, rm = 0.9, chain()
    labels = [set(), {"a"}, set(), set(), {"b"}]
    plain = rm.run(labels)
    shaped = shaped_machine(rm, gamma).run(labels)
    assert [(u, v) for u, v, _ in plain] == [(u, v) for u, v, _ in shaped]
    discounted = [
        gamma**t * (s[2] - p[2]) for t, (p, s) in enumerate(zip(plain, shaped, strict=True))
    ]
    assert sum(discounted) == pytest.approx(-potentials(rm, gamma)[rm.initial])


# --- Policy invariance on tabular product MDPs (cell, RM state) ---------------------------


def product_mdp(
    next_cell: np.ndarray, labels: list[set[str]], rm: RewardMachine
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(next state, RM reward, done, source RM state)`` arrays of shape [cells, states,
    actions]; the label is that of the cell entered."""
    shape = (*next_cell.shape[:1], rm.num_states, next_cell.shape[1])
    next_u, reward = np.zeros(shape, dtype=int), np.zeros(shape)
    for c, u, a in np.ndindex(*shape):
        if not rm.is_terminal(u):
            next_u[c, u, a], reward[c, u, a] = rm.step(u, labels[next_cell[c, a]])
    done = np.isin(next_u, list(rm.terminals))
    source_u = np.broadcast_to(np.arange(rm.num_states)[None, :, None], shape)
    return next_u, reward, done, source_u


def solve(
    next_cell: np.ndarray, next_u: np.ndarray, reward: np.ndarray, done: np.ndarray, discount: float
) -> np.ndarray:
    """Optimal Q[cell, RM state, action] by value iteration."""
    q = np.zeros_like(reward)
    next_c = np.broadcast_to(next_cell[:, None, :], reward.shape)
    for _ in range(20_000):
        value = q.max(axis=-1)
        updated = reward + discount * np.where(done, 0.0, value[next_c, next_u])
        if np.max(np.abs(updated - q)) < 1e-12:
            return updated
        q = updated
    raise AssertionError("value iteration did not converge")


def greedy_sets(q: np.ndarray) -> np.ndarray:
    """Boolean [cell, state, action]: the actions within 1e-9 of the best (ties kept)."""
    return q >= q.max(axis=-1, keepdims=True) - 1e-9


def grid_moves(size: int) -> np.ndarray:
    """next_cell[cell, action] on a size x size grid; actions up, down, left, right; walls stop."""
    moves = np.zeros((size * size, 4), dtype=int)
    for cell in range(size * size):
        row, col = divmod(cell, size)
        for a, (dr, dc) in enumerate([(-1, 0), (1, 0), (0, -1), (0, 1)]):
            r, c = min(max(row + dr, 0), size - 1), min(max(col + dc, 0), size - 1)
            moves[cell, a] = r * size + c
    return moves


def shaped_q(
    next_cell: np.ndarray, labels: list[set[str]], rm: RewardMachine, discount: float, gamma: float
) -> tuple[np.ndarray, np.ndarray]:
    """Q with the RM reward and Q with the shaped reward (shaping gamma ``gamma``)."""
    next_u, reward, done, source_u = product_mdp(next_cell, labels, rm)
    phi = potentials(rm, gamma)
    shaped = shaped_reward(phi, source_u, next_u, reward, gamma)
    return (
        solve(next_cell, next_u, reward, done, discount),
        solve(next_cell, next_u, np.asarray(shaped), done, discount),
    )


@pytest.mark.parametrize("gamma", [0.9, 0.99])
def test_shaping_keeps_the_optimal_policy_when_gamma_is_the_agent_discount(gamma: float) -> None:
    # 3x3 grid: "a" in the top-right corner, then "b" in the bottom-left one.
    labels: list[set[str]] = [set() for _ in range(9)]
    labels[2], labels[6] = {"a"}, {"b"}
    rm = chain()
    plain, shaped = shaped_q(grid_moves(3), labels, rm, discount=gamma, gamma=gamma)
    live = [u for u in range(rm.num_states) if not rm.is_terminal(u)]
    np.testing.assert_array_equal(greedy_sets(plain)[:, live], greedy_sets(shaped)[:, live])
    # Shaping shifts each Q(s, .) by -phi(u): the same argmax, and a test with teeth.
    phi = potentials(rm, gamma)
    np.testing.assert_allclose(
        shaped[:, live], plain[:, live] - phi[live][None, :, None], atol=1e-8
    )
    centre_in_u0 = greedy_sets(plain)[4, 0]
    assert centre_in_u0.tolist() == [True, False, False, True]  # up or right, towards "a"


def corridor() -> tuple[np.ndarray, list[set[str]], RewardMachine]:
    """Ten cells; "a" (reward 1) at cell 0, "b" (reward 2) at cell 9; actions left, right."""
    next_cell = np.array([[max(c - 1, 0), min(c + 1, 9)] for c in range(10)])
    labels: list[set[str]] = [set() for _ in range(10)]
    labels[0], labels[9] = {"a"}, {"b"}
    rm = RewardMachine.build(
        [(0, 1, "a & !b", 1), (0, 2, "b", 2), (0, 0, "!a & !b", 0)], terminals=[1, 2]
    )
    return next_cell, labels, rm


def test_shaping_with_another_gamma_than_the_agent_discount_changes_the_policy() -> None:
    next_cell, labels, rm = corridor()
    left, right = 0, 1
    # Agent discount 0.99, shaped with the same 0.99: from cell 1, walk right to the larger
    # reward (0.99**7 * 2 = 1.86 > 1), with or without shaping.
    plain, matched = shaped_q(next_cell, labels, rm, discount=0.99, gamma=0.99)
    assert plain[1, 0].argmax() == right and matched[1, 0].argmax() == right
    # Shaped with 0.9 as in the paper: each waiting step costs (1 - 0.9) * phi(u0) = 0.2,
    # seven of them (-1.36) cost more than taking "a" at once (1 - phi(u0) = -1).
    _, mismatched = shaped_q(next_cell, labels, rm, discount=0.99, gamma=0.9)
    assert mismatched[1, 0].argmax() == left
    assert mismatched[1, 0, right] == pytest.approx(-0.2 * (1 - 0.99**7) / 0.01)
    # Not a constant shift of the unshaped values any more.
    shift = mismatched[:, 0] - plain[:, 0]
    assert np.ptp(shift) > 0.1
