"""The Gymnasium adapter of the Craft world: checker, registration, steps, info, render."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rmgeco  # noqa: F401  (registers the envs)
from rmgeco.envs.craft import CraftGymEnv, register_craft_env

UP, RIGHT, DOWN, LEFT = range(4)


def test_gymnasium_checker_passes_without_warnings():
    # Made through the registry so that the checker can also try the render modes.
    env = gym.make("rmgeco/Craft-v0", render_mode="rgb_array", max_steps=30).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


def test_make_builds_the_registered_env_and_steps_onto_a_letter():
    register_craft_env()  # idempotent: registering again changes nothing
    env = gym.make("rmgeco/Craft-v0", map=1, max_steps=8, render_mode="ansi")
    assert isinstance(env.unwrapped, CraftGymEnv)
    assert env.observation_space == gym.spaces.MultiDiscrete([41, 41])
    assert env.action_space == gym.spaces.Discrete(4)
    obs, info = env.reset(seed=3)
    assert obs.tolist() == [20, 20] and info == {"labels": []}
    # Map 1's nearest letter: wood (a) at row 18, column 15, two steps up and five left.
    steps = [env.step(action) for action in (UP, UP, *[LEFT] * 5)]
    assert steps[-1][0].tolist() == [18, 15] and steps[1][0].tolist() == [18, 20]
    assert [s[4]["labels"] for s in steps] == [[]] * 6 + [["a"]]
    assert all(s[1] == 0.0 and s[2] is False and s[3] is False for s in steps)
    assert env.step(np.int64(RIGHT))[3] is True  # the 8th step: truncated
    assert "@" in env.render()
    with pytest.raises(ValueError, match="Craft map 12; allowed: 0-10"):
        gym.make("rmgeco/Craft-v0", map=12)


def test_the_reward_machine_wrapper_reads_its_labels():
    from rmgeco.envs.craft import task_machine
    from rmgeco.wrappers import RewardMachineWrapper, info_labels

    env = RewardMachineWrapper(gym.make("rmgeco/Craft-v0", map=1), info_labels(),
                               [task_machine("t1")])  # fmt: skip
    env.reset(seed=0)
    states = [env.step(action)[4]["rm_state"] for action in (UP, UP, *[LEFT] * 5)]
    assert states == [0] * 6 + [1]  # wood (a) reached: t1 awaits the toolshed (b)
