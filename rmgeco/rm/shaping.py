"""Potential-based reward shaping over reward-machine states.

The potential of a state is its value when the machine is read as a deterministic decision
process in which the agent may take any outgoing edge it likes (the labels are its actions):

    V(u) = max over edges e out of u of  r(e) + gamma * V(target(e)),   V(terminal) = 0.

The shaped reward of a transition ``u -> v`` paying ``r`` is

    r' = r + gamma * phi(v) - phi(u),   with phi = +V and phi(terminal) = 0.

Sign convention: phi = +V. Then every transition on an optimal path through the machine is
paid exactly 0 and every other one is paid less; a self-loop pays ``-(1 - gamma) * phi(u)``
each step, a cost for standing still. The reward_machines paper writes phi = -V; with that
sign a self-loop pays ``+(1 - gamma) * V(u)`` a step, rewarding the agent for staying put,
which is why the RM-GECO code (and this module) uses +V.

Policy invariance: shaping with a potential of states only keeps the optimal policy of the
product MDP when the shaping ``gamma`` equals the agent's discount (Ng et al., 1999). The
paper shaped with 0.9 while DQN discounted by 0.99, so its shaped task was a different task;
``gamma`` defaults to 0.9 to reproduce it. ``tests/rm/test_shaping.py`` shows both cases.

Machines with ``no_match="self_loop"`` stay put with reward 0 on a label no edge accepts;
that implicit self-loop is one of the agent's choices here, and :func:`shaped_machine`
writes it out as an explicit edge so that it is shaped like any other.
"""

from __future__ import annotations

import numbers
import warnings

import numpy as np

from rmgeco.rm.formula import TRUE, Formula, Not, Or, to_dnf
from rmgeco.rm.machine import Edge, NoMatch, RewardMachine

# (source, target, formula, reward): an explicit edge or an implicit no-match self-loop.
Transition = tuple[int, int, Formula, float]


class ShapingError(ValueError):
    """A discount outside (0, 1], or value iteration that does not converge."""


def transitions(rm: RewardMachine) -> list[Transition]:
    """Every transition the machine can make: its edges in order, then, for machines with
    ``no_match="self_loop"``, one self-loop (reward 0) per non-terminal state on the labels
    that no edge out of it accepts, where such labels exist."""
    explicit = [(e.source, e.target, e.formula, e.reward) for e in rm.edges]
    if rm.no_match != NoMatch.SELF_LOOP:
        return explicit
    implicit = []
    for state in range(rm.num_states):
        if rm.is_terminal(state):
            continue
        unmatched = _unmatched(rm.outgoing(state))
        if unmatched is not None:
            implicit.append((state, state, unmatched, 0.0))
    return explicit + implicit


def _unmatched(edges: tuple[Edge, ...]) -> Formula | None:
    """The formula of the labels none of the edges accepts; None when every label matches."""
    if not edges:
        return TRUE
    formulas = tuple(e.formula for e in edges)
    unmatched = Not(formulas[0] if len(formulas) == 1 else Or(formulas))
    return unmatched if to_dnf(unmatched) else None


def _check_gamma(gamma: float) -> None:
    # ``not (0 < gamma <= 1)`` also rejects NaN.
    if isinstance(gamma, bool) or not isinstance(gamma, numbers.Real) or not 0.0 < gamma <= 1.0:
        raise ShapingError(f"gamma must be in (0, 1], got {gamma!r}")


def potentials(
    rm: RewardMachine,
    gamma: float = 0.9,
    tolerance: float = 1e-10,
    max_iterations: int = 10_000,
) -> np.ndarray:
    """Value-iteration potentials, one float64 per state (see the module docstring).

    Edges whose formula can never hold (DNF ``False``) are not choices. Terminal states and
    states with nothing to choose get 0. Iteration stops when no value moves by more than
    ``tolerance``; raises :class:`ShapingError` if that takes more than ``max_iterations``
    (with ``gamma = 1`` a cycle of positive reward has no finite value).
    """
    _check_gamma(gamma)
    if not tolerance > 0:
        raise ShapingError(f"tolerance must be positive, got {tolerance!r}")
    choices = [t for t in transitions(rm) if to_dnf(t[2])]
    sources = np.array([t[0] for t in choices], dtype=np.int64)
    targets = np.array([t[1] for t in choices], dtype=np.int64)
    rewards = np.array([t[3] for t in choices], dtype=np.float64)
    # States with no choice (and terminals, which have no edges) keep the 0 they start with.
    has_choice = np.zeros(rm.num_states, dtype=bool)
    has_choice[sources] = True
    values = np.zeros(rm.num_states, dtype=np.float64)
    for _ in range(max_iterations):
        best = np.full(rm.num_states, -np.inf)
        np.maximum.at(best, sources, rewards + gamma * values[targets])
        updated = np.where(has_choice, best, 0.0)
        if np.max(np.abs(updated - values), initial=0.0) < tolerance:
            return updated
        values = updated
    raise ShapingError(
        f"value iteration did not converge in {max_iterations} iterations with gamma={gamma}"
        " (with gamma = 1 a cycle of positive reward makes the values grow without bound)"
    )


def shaped_reward(
    phi: np.ndarray,
    u: int | np.ndarray,
    v: int | np.ndarray,
    reward: float | np.ndarray,
    gamma: float,
) -> float | np.ndarray:
    """``reward + gamma * phi[v] - phi[u]``; works elementwise on arrays of transitions.

    ``phi`` must be 0 at terminal states, as :func:`potentials` makes it, so that the shaping
    terms telescope to ``-phi(initial)`` over an episode."""
    return reward + gamma * phi[v] - phi[u]


def shaped_edges(rm: RewardMachine, gamma: float = 0.9) -> np.ndarray:
    """The shaped reward of each of ``rm.edges``, in order (float64)."""
    phi = potentials(rm, gamma)
    sources = np.array([e.source for e in rm.edges], dtype=np.int64)
    targets = np.array([e.target for e in rm.edges], dtype=np.int64)
    rewards = np.array([e.reward for e in rm.edges], dtype=np.float64)
    return np.asarray(shaped_reward(phi, sources, targets, rewards, gamma), dtype=np.float64)


def shaped_machine(rm: RewardMachine, gamma: float = 0.9) -> RewardMachine:
    """A new machine, like ``rm`` but paying shaped rewards, to compile like any other.

    Implicit no-match self-loops (``no_match="self_loop"``) become explicit edges so that
    they pay their shaped reward ``-(1 - gamma) * phi(u)`` instead of 0."""
    phi = potentials(rm, gamma)
    edges = [
        (u, v, formula, float(shaped_reward(phi, u, v, reward, gamma)))
        for u, v, formula, reward in transitions(rm)
    ]
    with warnings.catch_warnings():
        # ``rm`` already warned about unreachable states when it was built.
        warnings.simplefilter("ignore")
        return RewardMachine.build(
            edges,
            initial=rm.initial,
            terminals=rm.terminals,
            propositions=rm.propositions,
            num_states=rm.num_states,
            state_names=rm.state_names,
            no_match=rm.no_match,
            state_formulas=rm.state_formulas,
        )
