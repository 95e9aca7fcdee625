"""The Gymnasium adapter of the Water world: checker, registration, steps, info, render."""

from __future__ import annotations

import warnings

import gymnasium as gym
import jax
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rmgeco  # noqa: F401  (registers the envs)
from rmgeco.envs.water import Water, WaterGymEnv, make_water, register_water_env

NONE, UP, RIGHT, DOWN, LEFT = range(5)


def test_gymnasium_checker_passes_without_warnings() -> None:
    env = gym.make("rmgeco/Water-v0", render_mode="rgb_array", max_steps=30).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


def test_make_builds_the_registered_env_and_its_steps_are_the_jax_envs() -> None:
    register_water_env()  # idempotent
    env = gym.make("rmgeco/Water-v0", map=2, max_steps=120, render_mode="ansi")
    assert isinstance(env.unwrapped, WaterGymEnv)
    assert env.observation_space == gym.spaces.Box(-1.0, 1.0, (52,), np.float32)
    assert env.action_space == gym.spaces.Discrete(5)
    obs, info = env.reset(seed=0)
    jax_env, params = make_water(2, 120)
    expected, state = jax_env.reset(jax.random.key(0), params)
    np.testing.assert_allclose(obs, np.asarray(expected), atol=1e-6)  # jitted or not
    assert info == {"labels": []}
    actions = [(RIGHT, UP, NONE, LEFT, DOWN)[t % 5] for t in range(120)]
    labelled = []
    for t, action in enumerate(actions):
        obs, reward, terminated, truncated, info = env.step(action)
        expected, state, *_ = Water().step(jax.random.key(0), state, action, params)
        np.testing.assert_allclose(obs, np.asarray(expected), atol=1e-6)
        letters = [c for c, on in zip("abcdef", np.asarray(state.label), strict=True) if on]
        assert info["labels"] == letters and reward == 0.0 and terminated is False
        assert truncated is (t == 119)
        labelled += letters
        assert env.observation_space.contains(obs)
    assert labelled  # this tour meets balls
    picture = env.render()
    assert picture.count("@") == 1 and picture.startswith("#" * 22)
    rgb = WaterGymEnv(render_mode="rgb_array")
    rgb.reset()
    image = rgb.render()
    assert image.shape == (200, 200, 3) and image.dtype == np.uint8
    with pytest.raises(ValueError, match="Water map 12; allowed: 0-10"):
        gym.make("rmgeco/Water-v0", map=12)


def test_a_picture_shows_each_ball_in_its_colour_and_the_agent_on_top() -> None:
    env, params = make_water(1)
    _, state = env.reset(jax.random.key(0), params)
    image = env.render(state, params, "rgb_array")
    positions = np.asarray(state.positions)

    def pixel(x: float, y: float) -> list[int]:
        return image[int((400 - y) * 0.5), int(x * 0.5)].tolist()

    assert pixel(*positions[0]) == [0, 0, 0]  # the agent
    assert pixel(*positions[1]) == [255, 0, 0]  # ball a, red
    assert pixel(*positions[12]) == [255, 0, 255]  # ball f, magenta
    assert image[0, 0].tolist() == [255, 255, 255] or pixel(0.5, 399.5) != [255, 255, 255]
    with pytest.raises(ValueError, match="render mode 'human'; allowed: 'ansi', 'rgb_array'"):
        env.render(state, params, "human")
