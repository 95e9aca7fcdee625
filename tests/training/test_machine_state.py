"""The 'machine_state' abstract state: a one-hot over every (machine, state) pair of the source
set's distinct machines (the reward-machine literature's RM one-hot), which tells the task
as well as the state."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.algorithms.dqn import DQNConfig
from rmgeco.core.context_sets import make_set
from rmgeco.envs.water import task_machine
from rmgeco.training.setup import agent_inputs, machine_state_index, make_setup
from rmgeco.training.train_config import TrainConfig


def test_each_non_terminal_state_of_each_distinct_machine_has_its_own_slot() -> None:
    t1, t4 = task_machine("t1"), task_machine("t4")  # 2 and 8 non-terminal states
    table, width = machine_state_index([t1, t4, t1, task_machine("t9")], [t1, t4, t1], 10)
    assert width == 10
    live4 = [u for u in range(t4.num_states) if not t4.is_terminal(u)]
    assert table[0, :2].tolist() == [0, 1] and (table[0, 2:] == -1).all()
    assert table[1, live4].tolist() == list(range(2, 10))
    assert (table[1, [u for u in range(10) if u not in live4]] == -1).all()
    np.testing.assert_array_equal(table[2], table[0])  # the same machine, the same slots
    assert (table[3] == -1).all()  # a machine the source set lacks reads all zeros


@pytest.mark.parametrize("counterfactual", [False, True])
def test_the_agent_reads_its_task_and_state_as_one_slot(counterfactual) -> None:
    contexts = make_set("tasks", "water", 1, 0, {}, {}, [{"task": "t1"}, {"task": "t4"}],
                        [{"task": "t9"}])  # fmt: skip
    config = TrainConfig(algo=DQNConfig(), abstract_state=True, counterfactual=counterfactual,
                         abstract_state_kind="machine_state", num_seeds=1, progress=False)  # fmt: skip
    setup, source, sets = make_setup(config, contexts)
    assert setup.num_machine_states == 10
    obs = jnp.zeros((3, 52))
    rm_id, u = jnp.array([0, 1, 1]), jnp.array([1, 1, 0])
    inputs = agent_inputs(setup, source, obs, rm_id, u, None, None)
    assert np.asarray(inputs.abstract_state).argmax(axis=1).tolist() == [1, 3, 2]
    assert np.asarray(inputs.abstract_state).sum(axis=1).tolist() == [1.0, 1.0, 1.0]
    target = agent_inputs(setup, sets["target"], obs[:1], jnp.array([0]), jnp.array([1]),
                          None, None)  # fmt: skip
    assert np.asarray(target.abstract_state).tolist() == [[0.0] * 10]  # t9: not trained on
