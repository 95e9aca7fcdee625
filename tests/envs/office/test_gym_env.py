"""The Gymnasium adapter of the Office world: checker, registration, steps, info, render."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rmgeco  # noqa: F401  (registers the envs)
from rmgeco.envs.office import OfficeGymEnv, register_office_env

from .test_env import TO_COFFEE

UP, RIGHT, DOWN, LEFT = range(4)


@pytest.mark.parametrize("render_mode", [None, "ansi", "rgb_array"])
def test_gymnasium_checker_passes_without_warnings(render_mode):
    # Made through the registry so that the checker can also try the other render modes.
    env = gym.make("rmgeco/Office-v0", render_mode=render_mode, max_steps=30).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


def test_make_builds_the_registered_env():
    register_office_env()  # idempotent: registering again changes nothing
    env = gym.make("rmgeco/Office-v0", max_steps=7, objects={"g": [(2, 2)]})
    assert isinstance(env.unwrapped, OfficeGymEnv)
    assert env.observation_space == gym.spaces.MultiDiscrete([12, 9])
    assert env.action_space == gym.spaces.Discrete(4)
    obs, info = env.reset(seed=3)
    assert obs.tolist() == [2, 1] and info == {"labels": []}
    obs, reward, terminated, truncated, info = env.step(UP)
    assert obs.tolist() == [2, 2] and info == {"labels": ["g"]}
    assert reward == 0.0 and terminated is False and truncated is False


def test_episode_to_coffee_and_truncation():
    env = OfficeGymEnv(max_steps=len(TO_COFFEE))
    env.reset(seed=0)
    outcomes = [env.step(action) for action in TO_COFFEE]
    assert [o[0].tolist() for o in outcomes[-2:]] == [[3, 7], [3, 6]]
    assert outcomes[-1][4] == {"labels": ["f"]}
    assert [o[3] for o in outcomes] == [False] * (len(TO_COFFEE) - 1) + [True]
    assert all(o[1] == 0.0 and o[2] is False for o in outcomes)
    assert outcomes[-1][0].dtype == np.int64
    obs, _ = env.reset()
    assert obs.tolist() == [2, 1]


def test_render_modes_and_errors():
    env = OfficeGymEnv(render_mode="ansi")
    with pytest.raises(gym.error.ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    text = env.render()
    assert isinstance(text, str) and text.splitlines()[15] == "|. a A . n . . n . . d .|"
    with pytest.raises(ValueError, match=r"action 4; allowed: 0\.\.3"):
        env.step(4)
    rgb = OfficeGymEnv(render_mode="rgb_array")
    rgb.reset(seed=0)
    image = rgb.render()
    assert isinstance(image, np.ndarray) and image.shape == (144, 192, 3)
    assert OfficeGymEnv().render() is None
    with pytest.raises(ValueError, match="render_mode 'human'"):
        OfficeGymEnv(render_mode="human")
