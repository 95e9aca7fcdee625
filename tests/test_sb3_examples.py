"""The shipped Stable-Baselines3 example: DQN learns Office t1 through RewardMachineWrapper,
and with counterfactual experiences (CounterfactualDQN) it learns sooner on the same seeds.

Skipped unless the ``sb3`` extra is installed. The learning test takes minutes (about 250 s
here): ``make test-minutes`` runs it, ``make test`` leaves it out."""

from __future__ import annotations

import numpy as np
import pytest

from tests.scripts import load_script

pytest.importorskip("stable_baselines3")


@pytest.fixture(scope="module")
def example():
    return load_script("examples/sb3_office.py")


def test_crm_rows_go_into_the_replay_buffer(example) -> None:
    from rmgeco.wrappers.sb3 import CounterfactualDQN

    env = example.make_env("t1", 20, counterfactual=True)
    model = CounterfactualDQN("MlpPolicy", env, learning_starts=10_000, seed=0, device="cpu")
    model.learn(50)
    # t1's machine has two non-terminal states: every step adds itself and one counterfactual
    assert model.replay_buffer.size() == 2 * model.num_timesteps  # (rollouts of 4 steps)
    rows = model.replay_buffer.observations[: model.replay_buffer.size(), 0]
    rm_part = rows[:, 12 + 9 + 1 :]  # flattened in the Dict's order: obs, rm_id, rm_state
    assert set(np.argmax(rm_part, axis=1).tolist()) == {0, 1}


@pytest.mark.minutes  # 4 min of SB3 on one core: `make test-minutes`, not `make test`
def test_dqn_learns_t1_and_crm_learns_it_sooner(example) -> None:
    args = example.Args()  # 60,000 steps at most, seeds 0 and 1
    results = example.main(args)
    assert all(step is not None for step in results["dqn+crm"])
    plain = [step or args.total_steps for step in results["dqn"]]
    assert sum(results["dqn+crm"]) < sum(plain)
