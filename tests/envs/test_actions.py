"""Every adapter takes a discrete action as an int (or numpy integer), never a bool or a
fraction that int() would quietly truncate."""

from __future__ import annotations

import numpy as np
import pytest

from rmgeco.envs.adapter_support import discrete_action, discrete_actions
from rmgeco.envs.office.gym_env import OfficeGymEnv
from rmgeco.envs.taxi.gym_env import MultiTaxiGymEnv
from rmgeco.envs.taxi.parallel_env import MultiTaxiParallelEnv
from rmgeco.envs.taxi.vector_env import MultiTaxiVectorEnv

SMALL = {"domain_map": "SMALL_4X4_RMGECO"}


def test_ints_and_numpy_integers_pass_bools_and_floats_do_not() -> None:
    for good in (2, np.int64(2), np.uint8(2), np.array(2), np.array([2], np.int32)):
        assert discrete_action(good, 4) == 2 and type(discrete_action(good, 4)) is int
    for bad, kind in ((0.5, "float"), (True, "bool"), (1.0, "float"), (np.float32(1), "float32"),
                      (np.bool_(True), "bool"), (np.array(1.0), "ndarray"), ("1", "str")):  # fmt: skip
        with pytest.raises(TypeError, match=rf"^action .* \({kind}\); allowed: an int in 0\.\.3$"):
            discrete_action(bad, 4)
    with pytest.raises(ValueError, match=r"^action 4; allowed: 0\.\.3"):
        discrete_action(4, 4)
    with pytest.raises(ValueError, match=r"action of shape \(2,\); one action expected"):
        discrete_action(np.array([1, 2]), 4)
    assert discrete_actions([0, 3], 4, 2).dtype == np.int32
    with pytest.raises(TypeError, match=r"actions of dtype float64; allowed: integers in 0\.\.3"):
        discrete_actions([0.0, 1.5], 4, 2)
    with pytest.raises(TypeError, match="dtype bool"):
        discrete_actions([True, False], 4, 2)
    with pytest.raises(ValueError, match=r"actions \[0, 9\]; allowed: 0\.\.3"):
        discrete_actions([0, 9], 4, 2)


def test_every_adapter_refuses_a_fraction_as_an_action() -> None:
    office = OfficeGymEnv()
    office.reset(seed=0)
    taxi = MultiTaxiGymEnv(**SMALL)
    taxi.reset(seed=0)
    for env in (office, taxi):
        with pytest.raises(TypeError, match=r"^action 0\.5 \(float\)"):
            env.step(0.5)
        with pytest.raises(ValueError, match=r"^action 99; allowed: 0\.\."):
            env.step(99)
    taxis = MultiTaxiParallelEnv(num_taxis=2, **SMALL)
    taxis.reset(seed=0)
    with pytest.raises(TypeError, match=r"^action True \(bool\)"):
        taxis.step({agent: True for agent in taxis.agents})
    vector = MultiTaxiVectorEnv(num_envs=2, **SMALL)
    vector.reset(seed=0)
    with pytest.raises(TypeError, match="actions of dtype float64"):
        vector.step(np.array([0.5, 1.0]))
