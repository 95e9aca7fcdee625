"""CounterfactualDQN on vector envs: the replay buffer's rows for 2 sub-envs, step by step,
against hand-computed ones. Skipped unless the ``sb3`` extra is installed."""

from __future__ import annotations

import numpy as np
import pytest

from rmgeco.wrappers import RewardMachineWrapper, info_labels
from tests.test_rm_wrapper import LEFT, RIGHT, Corridor, a_then_b, b_only

pytest.importorskip("stable_baselines3")
from stable_baselines3.common.vec_env import DummyVecEnv

from rmgeco.wrappers.sb3 import CounterfactualDQN, CounterfactualReplayBuffer


def make(first: int):
    """Sub-env ``first``: the corridor with a_then_b (3 states) and b_only (2), in turn."""
    return lambda: RewardMachineWrapper(Corridor(), info_labels(), [a_then_b(), b_only()],
                                        first_machine=first, counterfactual=True,
                                        flatten=True)  # fmt: skip


def flat(cell: int, machine: int, u: int) -> list[float]:
    """The flattened observation: cell one-hot (5), rm_id one-hot (2), rm_state one-hot (3)."""
    return [*np.eye(5)[cell], *np.eye(2)[machine], *np.eye(3)[u]]


def test_every_sub_env_stores_its_real_row_then_its_counterfactual_ones() -> None:
    envs = DummyVecEnv([make(0), make(1)])
    buffer = CounterfactualReplayBuffer(100, envs.observation_space, envs.action_space,
                                        device="cpu", n_envs=2)  # fmt: skip
    obs = envs.reset()
    for actions in ([LEFT, RIGHT], [LEFT, RIGHT]):
        new_obs, reward, done, infos = envs.step(np.array(actions))
        next_obs = new_obs.copy()
        for i in np.flatnonzero(done):  # as SB3's DQN does, before adding
            next_obs[i] = infos[i]["terminal_observation"]
        buffer.add(obs, next_obs, np.array(actions), reward, done, infos)
        obs = new_obs
    # (obs, next obs, action, reward, done, timeout) per row, in the order they were added:
    # step 1, cells 2 -> 1 and 2 -> 3, nothing true: sub-env 0 (a_then_b in u0) and its
    # counterfactual from u1; sub-env 1 (b_only in u0) has no other non-terminal state.
    # Step 2, cells 1 -> 0 ("a": u0 -> u1, and u1 stays) and 3 -> 4 ("b": b_only pays 1, ends).
    expected = [
        (flat(2, 0, 0), flat(1, 0, 0), LEFT, 0.0, False),
        (flat(2, 0, 1), flat(1, 0, 1), LEFT, 0.0, False),
        (flat(2, 1, 0), flat(3, 1, 0), RIGHT, 0.0, False),
        (flat(1, 0, 0), flat(0, 0, 1), LEFT, 0.0, False),
        (flat(1, 0, 1), flat(0, 0, 1), LEFT, 0.0, False),
        (flat(3, 1, 0), flat(4, 1, 1), RIGHT, 1.0, True),
    ]
    size = buffer.size()
    assert size == len(expected) and buffer.n_envs == 1
    got = list(zip(buffer.observations[:size, 0].tolist(), buffer.next_observations[:size, 0]
                   .tolist(), buffer.actions[:size, 0, 0].tolist(), buffer.rewards[:size, 0]
                   .tolist(), buffer.dones[:size, 0].astype(bool).tolist(), strict=True))  # fmt: skip
    assert got == expected
    assert not buffer.timeouts[:size].any()


def test_counterfactual_dqn_learns_on_two_envs_and_refuses_what_breaks_its_rows() -> None:
    model = CounterfactualDQN("MlpPolicy", DummyVecEnv([make(0), make(1)]), learning_starts=50,
                              train_freq=1, buffer_size=1_000, seed=0, device="cpu")  # fmt: skip
    model.learn(120)
    assert isinstance(model.replay_buffer, CounterfactualReplayBuffer)
    assert model.num_timesteps == 120 and model.replay_buffer.size() > 120  # real + CRM rows
    with pytest.raises(ValueError, match="optimize_memory_usage=True: not with counterfactual"):
        CounterfactualDQN("MlpPolicy", DummyVecEnv([make(0)]), optimize_memory_usage=True,
                          replay_buffer_kwargs={"handle_timeout_termination": False})  # fmt: skip
    from stable_baselines3.common.buffers import ReplayBuffer

    with pytest.raises(ValueError, match="replay_buffer_class=ReplayBuffer"):
        CounterfactualDQN("MlpPolicy", DummyVecEnv([make(0)]), replay_buffer_class=ReplayBuffer)
    plain = DummyVecEnv([lambda: RewardMachineWrapper(Corridor(), info_labels(), a_then_b(),
                                                      flatten=True)])  # fmt: skip
    with pytest.raises(KeyError, match="counterfactual=True, flatten=True"):
        CounterfactualDQN("MlpPolicy", plain, learning_starts=10).learn(5)
