"""RewardMachineWrapper against hand-built episodes: RM state, rewards, shaping, CRM arrays,
machine choice, flattening, errors, Gymnasium's checker and the vector form."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials
from rmgeco.wrappers import RewardMachineWrapper, info_labels, rm_vector_env

LEFT, RIGHT = 0, 1


class Corridor(gym.Env[np.int64, np.int64]):
    """Cells 0..4, start 2; "a" holds on cell 0, "b" on cell 4; reward -0.1 a step; never
    terminates, truncated after 20 steps."""

    def __init__(self) -> None:
        self.observation_space = spaces.Discrete(5)
        self.action_space = spaces.Discrete(2)
        self.cell, self.t = 2, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.cell, self.t = 2, 0
        return np.int64(self.cell), {"labels": self._labels()}

    def step(self, action: Any):
        self.cell = int(np.clip(self.cell + (1 if int(action) == RIGHT else -1), 0, 4))
        self.t += 1
        return np.int64(self.cell), -0.1, False, self.t >= 20, {"labels": self._labels()}

    def _labels(self) -> list[str]:
        return ["a"] if self.cell == 0 else ["b"] if self.cell == 4 else []


def a_then_b() -> RewardMachine:
    """u0 -a-> u1 -b-> u2 (terminal, pays 1); other labels stay put."""
    return RewardMachine.build([(0, 1, "a", 0.0), (1, 2, "b", 1.0)], terminals=[2],
                               no_match="self_loop")  # fmt: skip


def b_only() -> RewardMachine:
    return RewardMachine.build([(0, 1, "b", 1.0)], terminals=[1], no_match="self_loop")


def run(env: RewardMachineWrapper, actions: list[int], **reset: Any) -> list[tuple]:
    env.reset(seed=0, **reset)
    out = []
    for action in actions:
        _, reward, terminated, truncated, info = env.step(action)
        out.append((info["rm_state"], reward, terminated, truncated))
    return out


def test_the_rm_state_and_reward_follow_the_labels() -> None:
    env = RewardMachineWrapper(Corridor(), info_labels(), a_then_b())
    obs, info = env.reset(seed=0)
    assert info["rm_state"] == 0 and info["labels"] == []
    assert obs["obs"] == 2 and obs["rm_state"].tolist() == [1, 0, 0] and obs["rm_id"] == 0
    # left twice reaches "a" (u1); right four times reaches "b" (u2, terminal, pays 1)
    steps = run(env, [LEFT, LEFT, RIGHT, RIGHT, RIGHT, RIGHT])
    assert steps == [(0, 0.0, False, False), (1, 0.0, False, False), (1, 0.0, False, False),
                     (1, 0.0, False, False), (1, 0.0, False, False), (2, 1.0, True, False)]  # fmt: skip
    with pytest.raises(gym.error.ResetNeeded, match="terminal"):
        env.step(LEFT)


def test_env_plus_rm_reward_and_truncation() -> None:
    env = RewardMachineWrapper(Corridor(), info_labels(), a_then_b(), reward="env+rm")
    steps = run(env, [RIGHT, RIGHT] + [LEFT] * 18)
    assert [round(r, 6) for _, r, _, _ in steps[:2]] == [-0.1, -0.1]  # "b" before "a": no pay
    assert steps[-1][3] and not steps[-1][2]  # truncated by the env at 20 steps
    assert steps[-1][0] == 1  # "a" reached on the way back


def test_shaping_pays_gamma_phi_next_minus_phi() -> None:
    gamma = 0.9
    phi = potentials(a_then_b(), gamma)
    assert np.allclose(phi, [0.9, 1.0, 0.0])  # V(u1) = 1, V(u0) = 0.9 * 1, V(terminal) = 0
    env = RewardMachineWrapper(Corridor(), info_labels(), a_then_b(), shaping_gamma=gamma)
    rewards = [r for _, r, _, _ in run(env, [LEFT, LEFT, RIGHT, RIGHT, RIGHT, RIGHT])]
    expected = [gamma * 0.9 - 0.9, gamma * 1.0 - 0.9, *[gamma * 1.0 - 1.0] * 3, 1.0 + 0 - 1.0]
    assert np.allclose(rewards, expected)


def test_counterfactual_arrays_cover_every_non_terminal_state() -> None:
    env = RewardMachineWrapper(Corridor(), info_labels(), a_then_b(), counterfactual=True)
    env.reset(seed=0)
    env.step(RIGHT)  # cell 3: no label
    _, _, _, _, info = env.step(RIGHT)  # cell 4: "b"
    crm = info["crm"]
    assert crm["valid"].tolist() == [True, True, False]  # u2 is terminal
    assert crm["real"].tolist() == [True, False, False]
    assert crm["rm_state"].tolist() == [0, 1, 2] and crm["next_rm_state"].tolist() == [0, 2, 2]
    assert crm["reward"].tolist() == [0.0, 1.0, 0.0] and crm["reward"].dtype == np.float32
    assert crm["terminated"][:2].tolist() == [False, True]
    assert crm["obs"]["obs"].tolist() == [3] * 3 and crm["next_obs"]["obs"].tolist() == [4] * 3
    assert crm["obs"]["rm_state"][:2].tolist() == [[1, 0, 0], [0, 1, 0]]
    assert crm["next_obs"]["rm_state"][:2].tolist() == [[1, 0, 0], [0, 0, 1]]
    assert info["rm_state"] == 0  # the real episode was in u0: "b" first pays nothing
    flat = RewardMachineWrapper(Corridor(), info_labels(), a_then_b(), counterfactual=True,
                                flatten=True, shaping_gamma=0.9)  # fmt: skip
    flat.reset(seed=0)
    crm = flat.step(LEFT)[4]["crm"]
    assert crm["obs"].shape == (3, flat.observation_space.shape[0])
    assert crm["obs"][1] in flat.observation_space
    assert np.allclose(crm["reward"], [0.9 * 0.9 - 0.9, 0.9 * 1.0 - 1.0, 0.0])


def test_flatten_is_gymnasiums_flatten_of_the_dict() -> None:
    env = RewardMachineWrapper(Corridor(), info_labels(), [a_then_b(), b_only()], flatten=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (5 + 3 + 2,)
    assert obs.dtype == np.float32 and obs in env.observation_space
    assert np.array_equal(
        obs,
        spaces.flatten(
            env.dict_space,
            {"obs": np.int64(2), "rm_state": np.array([1, 0, 0], np.float32), "rm_id": np.int64(0)},
        ),
    )


def test_machines_are_chosen_in_turn_uniformly_or_by_option() -> None:
    machines = [a_then_b(), b_only()]
    env = RewardMachineWrapper(Corridor(), info_labels(), machines)
    assert [env.reset()[1]["rm_id"] for _ in range(4)] == [0, 1, 0, 1]
    assert [env.reset(seed=s)[1]["rm_id"] for s in (3, 3)] == [0, 0]  # seeded: same episode
    assert env.reset(options={"rm_id": 1})[1]["rm_id"] == 1
    # the second machine pays for "b" at once: right twice ends the episode
    assert run(env, [RIGHT, RIGHT], options={"rm_id": 1})[-1] == (1, 1.0, True, False)
    uniform = RewardMachineWrapper(Corridor(), info_labels(), machines, choice="uniform")
    first = [uniform.reset(seed=s)[1]["rm_id"] for s in range(8)]
    assert first == [uniform.reset(seed=s)[1]["rm_id"] for s in range(8)]  # seeded
    assert set(first) == {0, 1}
    assert env.graph().node_features.shape[0] == 2  # the episode's machine: b_only


def test_a_uniform_choice_leaves_the_wrapped_envs_random_stream_alone() -> None:
    # FrozenLake draws its slips from its np_random: the wrapper's draws must not shift them.
    def slips(env: gym.Env[Any, Any]) -> list[int]:
        env.reset(seed=7)
        return [int(env.unwrapped.np_random.integers(1000)) for _ in range(5)]

    machines = [RewardMachine.build([(0, 1, "g", 1.0)], terminals=[1], no_match="self_loop")] * 3
    bare = gym.make("FrozenLake-v1", is_slippery=True)
    wrapped = RewardMachineWrapper(gym.make("FrozenLake-v1", is_slippery=True),
                                   lambda obs, info: {"g"} if obs == 15 else set(), machines,
                                   choice="uniform")  # fmt: skip
    assert slips(wrapped) == slips(bare)
    chosen = [wrapped.reset(seed=s)[1]["rm_id"] for s in range(12)]
    assert chosen == [wrapped.reset(seed=s)[1]["rm_id"] for s in range(12)] and set(chosen) == {
        0,
        1,
        2,
    }


def test_labeller_forms() -> None:
    by_env = RewardMachineWrapper(Corridor(), lambda env: {"a"} if env.unwrapped.cell == 0
                                  else set(), a_then_b())  # fmt: skip
    by_obs = RewardMachineWrapper(Corridor(), lambda obs, info: {"a"} if obs == 0 else set(),
                                  a_then_b())  # fmt: skip
    for env in (by_env, by_obs):
        assert [s for s, *_ in run(env, [LEFT, LEFT, RIGHT])] == [0, 1, 1]


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"machines": []}, ValueError, "at least one RewardMachine"),
        ({"machines": ["u0"]}, TypeError, "machines\\[0\\] is a str"),
        ({"choice": "random"}, ValueError, "choice='random'; allowed: round-robin, uniform"),
        ({"reward": "env"}, ValueError, "reward='env'; allowed: rm, env\\+rm"),
        ({"first_machine": 3}, ValueError, r"first_machine=3; allowed: 0\.\.0"),
        ({"labeller": lambda a, b, c: ()}, TypeError, "3 required arguments"),
        ({"labeller": "labels"}, TypeError, "labeller must be callable"),
    ],
)
def test_bad_arguments_are_named(kwargs: dict, error: type, message: str) -> None:
    args = {"labeller": info_labels(), "machines": a_then_b(), **kwargs}
    with pytest.raises(error, match=message):
        RewardMachineWrapper(Corridor(), args.pop("labeller"), args.pop("machines"), **args)


def test_bad_labels_and_options_are_named() -> None:
    env = RewardMachineWrapper(Corridor(), lambda obs, info: "a", a_then_b())
    with pytest.raises(TypeError, match=r"returned 'a' \(str\)"):
        env.reset()
    env = RewardMachineWrapper(Corridor(), info_labels("props"), a_then_b())
    with pytest.raises(KeyError, match="no 'props'"):
        env.reset()
    env = RewardMachineWrapper(Corridor(), info_labels(), a_then_b())
    with pytest.raises(ValueError, match=r"rm_id=5; allowed: 0\.\.0"):
        env.reset(options={"rm_id": 5})
    with pytest.raises(gym.error.ResetNeeded):
        env.step(LEFT)


@pytest.mark.parametrize("flatten", [False, True])
def test_gymnasium_checker_passes(flatten: bool) -> None:
    env = RewardMachineWrapper(Corridor(), info_labels(), [a_then_b(), b_only()],
                               flatten=flatten, counterfactual=True, shaping_gamma=0.9)  # fmt: skip
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    # the checker always notes that it was given a wrapper; nothing else
    assert [str(w.message) for w in caught if "unwrapped" not in str(w.message)] == []


def test_the_vector_form_covers_the_machines() -> None:
    envs = rm_vector_env(Corridor, info_labels(), [a_then_b(), b_only()], 3, counterfactual=True)
    obs, info = envs.reset(seed=0)
    assert obs["rm_id"].tolist() == [0, 1, 0] and obs["rm_state"].shape == (3, 3)
    obs, reward, terminated, _, info = envs.step(np.array([RIGHT, RIGHT, RIGHT]))
    obs, reward, terminated, _, info = envs.step(np.array([RIGHT, RIGHT, RIGHT]))
    assert reward.tolist() == [0.0, 1.0, 0.0] and terminated.tolist() == [False, True, False]
    assert info["crm"]["valid"].tolist() == [[True, True, False], [True, False, False],
                                             [True, True, False]]  # fmt: skip
    assert info["crm"]["next_rm_state"][1].tolist() == [1, 1, 2]  # b_only: u0 -b-> u1
    with pytest.raises(ValueError, match="num_envs=0"):
        rm_vector_env(Corridor, info_labels(), a_then_b(), 0)
