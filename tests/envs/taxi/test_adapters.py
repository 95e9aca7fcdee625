"""The Gymnasium, Gymnasium vector and PettingZoo adapters of the Multi-Taxi world.

Every test uses the 4x4 map, and options repeat across tests, so that the adapters' program
cache keeps compilation to a few programs.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import jax
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from pettingzoo.test import parallel_api_test, parallel_seed_test

import rmgeco
from rmgeco.envs.taxi.gym_env import ENV_ID, MultiTaxiGymEnv, register_envs
from rmgeco.envs.taxi.multi_taxi import MultiTaxi, make_env, stack_params
from rmgeco.envs.taxi.parallel_env import MultiTaxiParallelEnv, multi_taxi_parallel_env
from rmgeco.envs.taxi.types import EVENT_NAMES, Event
from rmgeco.envs.taxi.vector_env import MultiTaxiVectorEnv

SMALL = {"domain_map": "SMALL_4X4_RMGECO"}
PICKUP = {**SMALL, "pickup_only": True, "max_steps": 100}
# Taxi at (0, 0) right above the passenger at (1, 0): south then pickup ends the episode.
PINNED = {
    **SMALL,
    "pickup_only": True,
    "max_steps": 3,
    "taxi_start_cells": [(0, 0)],
    "passenger_start_cells": [(1, 0)],
}
# The same 4x4 grid without the walls of SMALL_4X4_RMGECO.
OPEN_4X4 = ["+-------+", "| : : : |", "| : : : |", "| : : : |", "| : : : |", "+-------+"]
SOUTH, NORTH, EAST, WEST, PICKUP_ACTION, DROPOFF = 0, 1, 2, 3, 4, 5
STEP_JIT = jax.jit(MultiTaxi.step, static_argnums=0)
RESET_JIT = jax.jit(MultiTaxi.reset, static_argnums=0)


# --- Gymnasium env ----------------------------------------------------------------------------


@pytest.mark.parametrize("observation_type", ["symbolic", "image", "mixed"])
def test_check_env_passes_without_warnings(observation_type):
    env = gym.make(ENV_ID, observation_type=observation_type, **PICKUP)
    space = env.observation_space
    # As the original declares it: one category count per entry (4 rows, 4 cols, 2 flags).
    symbolic = spaces.MultiDiscrete([4, 4, 2, 4, 4, 2], dtype=np.int32)
    image = spaces.Box(0, 255, (32, 32, 3), dtype=np.uint8)
    expected = {
        "symbolic": symbolic,
        "image": image,
        "mixed": spaces.Dict({"symbolic": symbolic, "image": image}),
    }[observation_type]
    assert space == expected
    assert env.action_space == spaces.Discrete(5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_make_passes_options_and_registration_is_idempotent():
    register_envs()
    register_envs()
    env = gym.make(ENV_ID, render_mode="ansi", **PINNED)
    assert isinstance(env.unwrapped, MultiTaxiGymEnv)
    assert env.unwrapped.env.config.pickup_only
    assert env.unwrapped.action_names() == ["south", "north", "east", "west", "pickup"]
    obs, info = env.reset(seed=0)
    assert env.unwrapped.observation_meanings() == [
        "taxi_row",
        "taxi_col",
        "taxi_is_dead",
        "passenger0_row",
        "passenger0_col",
        "passenger0_picked_up",
    ]
    assert obs.tolist() == [0, 0, 0, 1, 0, 0]
    assert info == {}
    text = env.render()
    assert isinstance(text, str) and "taxi 0: cell (0, 0)" in text


def test_pickup_only_south_then_pickup_pays_and_terminates():
    env = MultiTaxiGymEnv(**PINNED)
    env.reset(seed=3)
    obs, reward, terminated, truncated, info = env.step(SOUTH)
    assert obs.tolist() == [1, 0, 0, 1, 0, 0]
    assert (reward, terminated, truncated) == (-1.0, False, False)
    assert info == {"events": ["step", "move"], "performed_action": SOUTH}
    obs, reward, terminated, truncated, info = env.step(np.int64(PICKUP_ACTION))
    assert obs.tolist() == [1, 0, 0, 1, 0, 1]
    assert (reward, terminated, truncated) == (99.0, True, False)
    assert info["events"] == ["step", "pickup", "objective"]
    assert isinstance(reward, float) and isinstance(terminated, bool)


def test_rewards_and_observations_match_the_pure_env():
    # A full delivery with a wall hit: (0, 0) east, east into the wall east of (0, 1), back
    # west, south to the passenger, pickup, east x3 to the destination (1, 3), dropoff.
    options = {
        **SMALL,
        "taxi_start_cells": [(0, 0)],
        "passenger_start_cells": [(1, 0)],
        "passenger_destinations": [(1, 3)],
    }
    actions = [EAST, EAST, WEST, SOUTH, PICKUP_ACTION, EAST, EAST, EAST, DROPOFF]
    gym_env = MultiTaxiGymEnv(**options)
    env, params = make_env(**options)
    obs, _ = gym_env.reset(seed=0)
    pure_obs, state = RESET_JIT(env, jax.random.key(0), params)
    np.testing.assert_array_equal(obs, pure_obs[0])
    rewards, hits = [], []
    for action in actions:
        obs, reward, terminated, truncated, info = gym_env.step(action)
        pure_obs, state, pure_reward, pure_term, pure_trunc, pure_info = STEP_JIT(
            env, jax.random.key(1), state, action, params
        )
        np.testing.assert_array_equal(obs, pure_obs[0])
        assert reward == float(pure_reward[0])
        assert (terminated, truncated) == (bool(pure_term), bool(pure_trunc))
        flags = np.asarray(pure_info["events"][0])
        assert info["events"] == [EVENT_NAMES[k] for k in np.flatnonzero(flags)]
        rewards.append(reward)
        hits.append("hit_obstacle" in info["events"])
    assert rewards == [-1.0] * 8 + [99.0]
    assert hits == [False, True] + [False] * 7
    assert terminated and obs.tolist()[:2] == [1, 3]


def test_same_seed_same_trajectory_and_seeds_matter():
    actions = np.random.default_rng(0).integers(0, 5, size=40).tolist()

    def trajectory(env, seed):
        obs, _ = env.reset(seed=seed)
        steps = [obs.tolist()]
        for action in actions:
            obs, reward, terminated, truncated, _ = env.step(action)
            steps.append((obs.tolist(), reward, terminated, truncated))
            if terminated or truncated:
                steps.append(env.reset()[0].tolist())
        return steps

    first, second = MultiTaxiGymEnv(**PICKUP), MultiTaxiGymEnv(**PICKUP)
    assert trajectory(first, 7) == trajectory(second, 7) == trajectory(first, 7)
    starts = {tuple(first.reset(seed=seed)[0]) for seed in range(8)}
    assert len(starts) > 1


def test_stochastic_actions_draw_a_fresh_key_every_step():
    # South is performed as south or north with even odds: a key reused across steps would
    # give the same performed action every time.
    noisy = {"south": {"south": 0.5, "north": 0.5}}
    env = MultiTaxiGymEnv(stochastic_actions=noisy, **{**PINNED, "max_steps": 1000})

    def performed(seed):
        env.reset(seed=seed)
        return [env.step(SOUTH)[4]["performed_action"] for _ in range(30)]

    first = performed(5)
    assert set(first) == {SOUTH, NORTH}
    assert performed(5) == first


def test_rgb_render_and_bad_arguments():
    env = MultiTaxiGymEnv(render_mode="rgb_array", **PINNED)
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (32, 32, 3)
    assert frame.dtype == np.uint8
    with pytest.raises(ValueError, match="multi_taxi_parallel_env"):
        MultiTaxiGymEnv(num_taxis=2, **SMALL)
    with pytest.raises(TypeError, match="domain_mapp"):
        MultiTaxiGymEnv(domain_mapp="SMALL_4X4_RMGECO")
    with pytest.raises(ValueError, match="render_mode"):
        MultiTaxiGymEnv(render_mode="human", **SMALL)
    with pytest.raises(gym.error.ResetNeeded):
        MultiTaxiGymEnv(**PINNED).step(SOUTH)


# --- vector env -------------------------------------------------------------------------------


def test_vector_env_batches_spaces_and_results():
    envs = MultiTaxiVectorEnv(num_envs=8, **PICKUP)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert envs.single_observation_space == MultiTaxiGymEnv(**PICKUP).observation_space
    assert envs.single_action_space == spaces.Discrete(5)
    assert envs.action_space == spaces.MultiDiscrete([5] * 8)
    obs, info = envs.reset(seed=1)
    assert obs.shape == (8, 6) and obs.dtype == np.int32 and obs in envs.observation_space
    assert info == {}
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert obs.shape == (8, 6) and obs in envs.observation_space
    assert reward.shape == (8,) and reward.dtype == np.float32
    assert terminated.shape == truncated.shape == (8,) and terminated.dtype == np.bool_
    assert info["events"].shape == (8, len(EVENT_NAMES))
    assert info["events"][:, Event.STEP].all()
    # Eight random starts should not all coincide (the per-env keys differ).
    first, _ = envs.reset(seed=2)
    assert len({tuple(row) for row in first}) > 1


def test_vector_env_autoresets_like_sync_vector_env_same_step():
    # env 0 terminates on step 2 (south, pickup); envs 1, 2 truncate on step 3 (max_steps=3).
    actions = [[SOUTH, NORTH, WEST], [PICKUP_ACTION, NORTH, WEST], [SOUTH, EAST, SOUTH]]
    ours = MultiTaxiVectorEnv(num_envs=3, **PINNED)
    sync = SyncVectorEnv(
        [lambda: MultiTaxiGymEnv(**PINNED)] * 3, autoreset_mode=AutoresetMode.SAME_STEP
    )
    start = [0, 0, 0, 1, 0, 0]
    np.testing.assert_array_equal(ours.reset(seed=0)[0], sync.reset(seed=0)[0])
    results = []
    for step_actions in actions:
        mine, theirs = ours.step(np.asarray(step_actions)), sync.step(np.asarray(step_actions))
        for a, b in zip(mine[:4], theirs[:4], strict=True):
            np.testing.assert_array_equal(a, b)
        info, sync_info = mine[4], theirs[4]
        for key in ("_final_obs", "_final_info", "_events", "_performed_action"):
            assert (key in info) == (key in sync_info)
            if key in info:
                np.testing.assert_array_equal(info[key], sync_info[key])
        if "final_obs" in info:
            for a, b in zip(info["final_obs"], sync_info["final_obs"], strict=True):
                assert (a is None and b is None) or a.tolist() == b.tolist()
        results.append(mine)

    obs, reward, terminated, truncated, info = results[1]
    assert terminated.tolist() == [True, False, False] and not truncated.any()
    assert reward.tolist() == [99.0, -1.0, -1.0]
    assert obs[0].tolist() == start  # the new episode's first observation
    assert info["final_obs"][0].tolist() == [1, 0, 0, 1, 0, 1]
    assert info["final_obs"][1] is None and info["final_obs"][2] is None
    assert info["final_info"]["events"][0, Event.PICKUP]
    assert info["final_info"]["_events"].tolist() == [True, False, False]
    assert info["_events"].tolist() == [False, True, True]

    obs, reward, terminated, truncated, info = results[2]
    assert obs[0].tolist() == [1, 0, 0, 1, 0, 0]  # env 0 drives on in its new episode
    assert truncated.tolist() == [False, True, True] and not terminated.any()
    assert info["final_obs"][1].tolist()[:3] == [0, 1, 1]  # at (0, 1), dead: out of time
    assert info["final_info"]["events"][1:, Event.OUT_OF_TIME].all()
    assert obs[1:].tolist() == [start, start]


def test_vector_env_mixed_observations_and_final_obs():
    envs = MultiTaxiVectorEnv(
        num_envs=2, observation_type="mixed", render_mode="rgb_array", **PINNED
    )
    obs, _ = envs.reset(seed=0)
    assert obs["symbolic"].shape == (2, 6) and obs["image"].shape == (2, 32, 32, 3)
    assert obs in envs.observation_space
    envs.step(np.array([SOUTH, SOUTH]))
    obs, _, terminated, _, info = envs.step(np.array([PICKUP_ACTION, NORTH]))
    assert terminated.tolist() == [True, False]
    final = info["final_obs"][0]
    assert final["symbolic"].tolist() == [1, 0, 0, 1, 0, 1] and info["final_obs"][1] is None
    assert final["image"].shape == (32, 32, 3) and final in envs.single_observation_space
    # The image shows the taxi; it moved south then back north in env 1, onto its start.
    np.testing.assert_array_equal(obs["image"][1], obs["image"][0])
    assert not np.array_equal(final["image"], obs["image"][0])
    frames = envs.render()
    assert len(frames) == 2
    np.testing.assert_array_equal(frames[1], obs["image"][1])  # same picture as the obs


def test_vector_env_runs_different_maps_in_one_call():
    options = {**SMALL, "pickup_only": True, "taxi_start_cells": [(0, 1)]}
    _, walled = make_env(**options)
    _, open_map = make_env(**{**options, "domain_map": OPEN_4X4})
    assert bool(walled.wall_east[0, 1]) and not bool(open_map.wall_east[0, 1])
    envs = MultiTaxiVectorEnv(num_envs=2, params=stack_params([walled, open_map]), **options)
    assert envs.reset(seed=0)[0][:, :2].tolist() == [[0, 1], [0, 1]]
    obs, reward, *_, info = envs.step(np.array([EAST, EAST]))
    assert obs[:, :2].tolist() == [[0, 1], [0, 2]]  # the wall holds taxi 0 back
    assert info["events"][:, Event.HIT_OBSTACLE].tolist() == [True, False]
    assert reward.tolist() == [-1.0, -1.0]
    with pytest.raises(ValueError, match="num_envs=3"):
        MultiTaxiVectorEnv(num_envs=3, params=stack_params([walled, open_map]), **options)


def test_make_vec_uses_the_vector_entry_point():
    envs = gym.make_vec(ENV_ID, num_envs=3, **PINNED)
    assert isinstance(envs.unwrapped, MultiTaxiVectorEnv)
    obs, _ = envs.reset(seed=0)
    assert obs.tolist() == [[0, 0, 0, 1, 0, 0]] * 3


# --- PettingZoo parallel env ------------------------------------------------------------------

TWO_TAXIS = {**SMALL, "num_taxis": 2, "max_steps": 60}
CRASHY = {**SMALL, "num_taxis": 2, "can_collide": True, "max_fuel": 6, "has_standby_action": True}


@pytest.mark.parametrize("options", [TWO_TAXIS, CRASHY], ids=["plain", "collide-fuel-standby"])
def test_parallel_env_passes_pettingzoo_api_and_seed_tests(options):
    env = multi_taxi_parallel_env(**options)
    assert env.possible_agents == ["taxi_0", "taxi_1"]
    assert env.observation_space("taxi_0") == env.observation_space("taxi_1")
    assert env.observation_space("taxi_0") is not env.observation_space("taxi_1")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(env, num_cycles=200)
        parallel_seed_test(lambda: multi_taxi_parallel_env(**options), num_cycles=200)


def test_parallel_collision_kills_both_taxis():
    # Both taxis in open row 1; they swap cells, which counts as a collision.
    env = rmgeco.multi_taxi_parallel_env(
        render_mode="ansi", **{**CRASHY, "taxi_start_cells": [(1, 0), (1, 1)]}
    )
    assert isinstance(env, MultiTaxiParallelEnv)
    obs, infos = env.reset(seed=0)
    assert [obs[a].tolist()[:2] for a in env.agents] == [[1, 0], [1, 1]]
    assert infos == {"taxi_0": {}, "taxi_1": {}}
    obs, rewards, terminated, truncated, infos = env.step({"taxi_0": EAST, "taxi_1": WEST})
    # Each pays the step (-1) and the collision (-100).
    assert rewards == {"taxi_0": -101.0, "taxi_1": -101.0}
    assert terminated == {"taxi_0": True, "taxi_1": True}
    assert truncated == {"taxi_0": False, "taxi_1": False}
    assert all("collision" in info["events"] for info in infos.values())
    is_dead = env.observation_meanings().index("taxi_is_dead")
    assert [obs[a][is_dead] for a in ("taxi_0", "taxi_1")] == [1, 1]
    assert env.agents == []
    assert "dead: collided" in env.render()
