"""RewardMachineWrapper's checks: the labeller's form and answers, names no machine knows,
machines without an edge for some label (at construction, not mid-episode), and Gymnasium's
checker on registered Gymnasium envs (FrozenLake, CliffWalking) rebuilt from their spec."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from rmgeco.rm.machine import RewardMachine, RewardMachineError
from rmgeco.wrappers import RewardMachineWrapper, info_labels
from tests.test_rm_wrapper import LEFT, RIGHT, Corridor, a_then_b, b_only, run


@pytest.mark.parametrize(
    ("labeller", "message"),
    [
        (lambda obs, info: None, r"returned None \(NoneType\); expected a set"),
        (lambda obs, info: True, r"returned True \(bool\)"),
        (lambda obs, info: b"a", r"returned b'a' \(bytes\)"),
        (lambda obs, info: {"a", 1}, "returned 1 among its names"),
    ],
)
def test_a_labeller_answer_that_is_not_a_set_of_names_is_refused(labeller, message) -> None:
    env = RewardMachineWrapper(Corridor(), labeller, a_then_b())
    with pytest.raises(TypeError, match=message):
        env.reset(seed=0)


def test_a_one_parameter_labeller_of_the_observation_is_refused_at_construction() -> None:
    with pytest.raises(TypeError, match=r"labeller\(obs\): a labeller of one parameter is "
                                        r"called with the env; to label the observation"):  # fmt: skip
        RewardMachineWrapper(Corridor(), lambda obs: {"a"} if obs == 0 else set(), a_then_b())


def test_a_name_no_machine_knows_is_an_error_unless_ignored() -> None:
    def misspelt(obs: Any, info: dict[str, Any]) -> set[str]:
        return {"goal"} if obs == 4 else set(info["labels"]) - {"b"}

    env = RewardMachineWrapper(Corridor(), misspelt, [a_then_b(), b_only()])
    env.reset(seed=0)
    env.step(RIGHT)
    with pytest.raises(ValueError, match=r"returned \['goal'\], which no machine knows "
                                         r"\(alphabets: machine 0: a, b; machine 1: b\); fix "
                                         "the names, or pass unknown_labels='ignore'"):  # fmt: skip
        env.step(RIGHT)
    quiet = RewardMachineWrapper(Corridor(), misspelt, a_then_b(), unknown_labels="ignore")
    assert [s for s, *_ in run(quiet, [LEFT, LEFT, RIGHT, RIGHT, RIGHT, RIGHT])] == [0, 1, 1, 1,
                                                                                     1, 1]  # fmt: skip
    # A name that another machine knows is no mistake: the episode's machine drops it.
    by_turn = RewardMachineWrapper(Corridor(), info_labels(), [b_only(), a_then_b()])
    assert run(by_turn, [LEFT, LEFT])[-1][0] == 0  # b_only ignores "a"
    with pytest.raises(ValueError, match="unknown_labels='warn'; allowed: error, ignore"):
        RewardMachineWrapper(Corridor(), info_labels(), a_then_b(), unknown_labels="warn")  # type: ignore[arg-type]


def test_a_machine_without_an_edge_for_some_label_is_refused_at_construction() -> None:
    strict = RewardMachine.build([(0, 1, "a", 0.0), (1, 2, "b", 1.0)], terminals=[2])
    with pytest.raises(ValueError, match=r"machines\[1\]: no edge out of state u0 accepts the "
                                         r"empty label \(the rest of its alphabet false\)"):  # fmt: skip
        RewardMachineWrapper(Corridor(), info_labels(), [a_then_b(), strict])
    half = RewardMachine.build([(0, 0, "!a", 0.0), (0, 1, "a & !b", 1.0)], terminals=[1])
    with pytest.raises(ValueError, match=r"state u0 accepts \{'a', 'b'\}.*no_match='self_loop'"
                                         ".*require_complete=False"):  # fmt: skip
        RewardMachineWrapper(Corridor(), info_labels(), half)
    # Opted out, the gap is met where it used to be: at the step that takes it.
    env = RewardMachineWrapper(Corridor(), info_labels(), strict, require_complete=False)
    with pytest.raises(RewardMachineError, match="no edge out of state u0 accepts the label"):
        env.reset(seed=0)
        env.step(RIGHT)
    with pytest.raises(TypeError, match="require_complete=1; allowed: True, False"):
        RewardMachineWrapper(Corridor(), info_labels(), a_then_b(), require_complete=1)  # type: ignore[arg-type]


def goal_machine() -> RewardMachine:
    """u0 -g-> u1 (terminal, pays 1); every other label stays in u0."""
    return RewardMachine.build([(0, 0, "!g", 0.0), (0, 1, "g", 1.0)], terminals=[1])


REGISTERED = {
    "FrozenLake-v1": ({"is_slippery": False}, 15),  # the goal cell
    "CliffWalking-v1": ({}, 47),
}


@pytest.mark.parametrize("name", sorted(REGISTERED))
@pytest.mark.parametrize("flatten", [False, True])
def test_gymnasium_checker_passes_on_a_registered_env(name: str, flatten: bool) -> None:
    kwargs, goal = REGISTERED[name]

    def at_goal(obs: Any, info: dict[str, Any]) -> set[str]:
        return {"g"} if int(obs) == goal else set()

    env = RewardMachineWrapper(gym.make(name, **kwargs), at_goal, goal_machine(),
                               flatten=flatten, counterfactual=True, shaping_gamma=0.9)  # fmt: skip
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # Rendering needs pygame, which gymnasium's toy-text envs import for "human" and
        # "rgb_array"; rebuilding from the spec is checked below with "ansi".
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught if "unwrapped" not in str(w.message)] == []
    remade = env.spec.make(render_mode="ansi")
    assert isinstance(remade, RewardMachineWrapper) and remade.flatten == flatten
    first, _ = env.reset(seed=3)
    again, _ = remade.reset(seed=3)
    assert np.array_equal(gym.spaces.flatten(env.observation_space, first),
                          gym.spaces.flatten(remade.observation_space, again))  # fmt: skip
    assert isinstance(remade.render(), str)
