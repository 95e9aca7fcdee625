"""The wrapper's counterfactual rows against stepping the machine (hypothesis): drawn complete
machines, drawn label sequences, with and without shaping, rm or env+rm rewards. Row ``u``
of every step is what the machine would do from ``u`` on that step's label, and the row of
the real state is the step the wrapper took."""

from __future__ import annotations

import itertools
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st

from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials
from rmgeco.wrappers import RewardMachineWrapper, info_labels

pytestmark = pytest.mark.filterwarnings("ignore:reward machine states:UserWarning")
# (gamma 1 is left out: a cycle of positive reward has no potentials, which shaping refuses.)

LABELS = [frozenset(c) for n in range(3) for c in itertools.combinations("ab", n)]
"""Every label over the alphabet {a, b}: {}, {a}, {b}, {a, b}."""


def exactly(label: frozenset[str]) -> str:
    """The formula true on ``label`` alone (over a and b)."""
    return " & ".join(p if p in label else f"!{p}" for p in "ab")


@st.composite
def complete_machines(draw: st.DrawFn) -> RewardMachine:
    """2-4 states, a terminal or two (never the initial one), and for every other state one
    edge per label to a drawn state with a drawn reward: complete by construction."""
    n = draw(st.integers(2, 4))
    terminals = draw(st.sets(st.integers(1, n - 1), min_size=1, max_size=2))
    rewards = st.sampled_from([0.0, 1.0, -1.0, 0.5])
    edges = [(u, draw(st.integers(0, n - 1)), exactly(label), draw(rewards))
             for u in range(n) if u not in terminals for label in LABELS]  # fmt: skip
    return RewardMachine.build(edges, terminals=sorted(terminals))


class Scripted(gym.Env[np.int64, np.int64]):
    """One cell; step ``t`` reports label ``labels[t]`` and pays ``env_reward``."""

    observation_space = spaces.Discrete(3)
    action_space = spaces.Discrete(1)

    def __init__(self, labels: list[frozenset[str]], env_reward: float) -> None:
        self.labels, self.env_reward, self.t = labels, env_reward, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.t = 0
        return np.int64(0), {"labels": []}

    def step(self, action: Any):
        label = self.labels[self.t]
        self.t += 1
        done = self.t >= len(self.labels)
        return np.int64(self.t % 3), self.env_reward, False, done, {"labels": sorted(label)}


@settings(max_examples=200, deadline=None, database=None)
@given(complete_machines(), st.lists(st.sampled_from(LABELS), min_size=1, max_size=8),
       st.sampled_from([None, 0.9, 0.5]), st.sampled_from(["rm", "env+rm"]),
       st.sampled_from([0.0, -0.1]))  # fmt: skip
def test_every_counterfactual_row_is_the_machine_stepped_from_its_state(
    rm: RewardMachine, labels: list[frozenset[str]], gamma: float | None, reward: str,
    env_reward: float,
) -> None:  # fmt: skip
    env = RewardMachineWrapper(Scripted(labels, env_reward), info_labels(), rm,
                               counterfactual=True, shaping_gamma=gamma, reward=reward)  # fmt: skip
    phi = None if gamma is None else potentials(rm, gamma)
    env.reset(seed=0)
    u_real, done = rm.initial, False
    for label in labels:
        if done:
            break
        _, paid, done, _, info = env.step(0)
        crm = info["crm"]
        for u in range(rm.num_states):
            assert crm["valid"][u] == (not rm.is_terminal(u)) and crm["rm_state"][u] == u
            assert crm["real"][u] == (u == u_real)
            if rm.is_terminal(u):
                continue
            v, r = rm.step(u, label)
            expected = r if phi is None else gamma * phi[v] - phi[u] + r
            expected += env_reward if reward == "env+rm" else 0.0
            assert crm["next_rm_state"][u] == v and crm["terminated"][u] == rm.is_terminal(v)
            assert np.isclose(crm["reward"][u], expected, atol=1e-6)
            assert crm["obs"]["rm_state"][u].argmax() == u
            assert crm["next_obs"]["rm_state"][u].argmax() == v
            if u == u_real:  # the real row is the step taken
                assert (v, done) == (info["rm_state"], rm.is_terminal(v))
                assert np.isclose(paid, crm["reward"][u], atol=1e-6)
        u_real = info["rm_state"]
