"""Deep HRM: the options' rewards and discounts of a hand-built step, the controller's SMDP
record and its learning start, the HRM modification's counterpart of each algorithm, and the
refusals. (That it learns the corridor optimally: tests/algorithms/test_algorithms.py.)"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.algorithms import algo_preset
from rmgeco.algorithms.dhrm import DHRMConfig, option_targets, options_like
from rmgeco.algorithms.hrm import HRMConfig
from rmgeco.algorithms.pqn import PQNConfig
from rmgeco.algorithms.qlearning import QLearningConfig
from rmgeco.algorithms.replay_buffer import Transition
from rmgeco.core.context_sets import make_set
from rmgeco.envs.office.grid import PROPOSITIONS
from rmgeco.training.counterfactual import counterfactuals
from rmgeco.training.mods import hierarchical
from rmgeco.training.setup import agent_inputs, make_setup
from rmgeco.training.train import Featurizer
from rmgeco.training.train_config import TrainConfig

OBS, NEXT_OBS = jnp.asarray([2, 1], jnp.int32), jnp.asarray([3, 1], jnp.int32)
SMALL = DHRMConfig(q_hidden=(8,), dueling_hidden=(), learning_starts=0, buffer_size=4,
                   batch_size=2, controller_hidden=(8,), controller_dueling_hidden=(),
                   controller_buffer_size=4, controller_batch_size=2,
                   controller_learning_starts=0)  # fmt: skip


def _setup(algo: DHRMConfig):
    contexts = make_set("tasks", "office", 1, 0, {}, {}, [{"task": "t1"}], [])
    config = TrainConfig(algo=algo, total_steps=1000, eval_interval=500, eval_episodes=1,
                         num_seeds=1, progress=False)  # fmt: skip
    setup, source, _ = make_setup(config, contexts)
    return setup, source


def _coffee_step(setup, source):
    """t1's first edge (coffee: u0 -> u1) as the loop's counterfactual batch."""
    coffee = jnp.asarray([p == "f" for p in PROPOSITIONS])
    real = Transition(OBS, jnp.int32(1), jnp.float32(0), NEXT_OBS, jnp.bool_(False),
                      jnp.bool_(False), {"rm": jnp.int32(0), "u": jnp.int32(0),
                                          "next_u": jnp.int32(1)})  # fmt: skip
    return counterfactuals(setup, source, real, jnp.int32(0), coffee, jnp.float32(0),
                           jnp.bool_(False))  # fmt: skip


def test_each_option_of_each_row_gets_its_reward_and_discount() -> None:
    setup, source = _setup(SMALL)
    batch = _coffee_step(setup, source)
    extras = dict(batch.extras)
    valid = np.asarray(extras.pop("valid"))
    rows = batch.replace(extras=extras)
    now, after = Featurizer(setup, source)(None, rows)
    reward, discount = (np.asarray(x) for x in option_targets(SMALL, rows, now, after))
    edges, u = np.asarray(now.rm_edges), np.asarray(now.rm_state)
    checked = set()
    for k in np.flatnonzero(valid):
        for slot in np.flatnonzero(edges[k] >= 0):
            if u[k] == 0 and edges[k, slot] == 1:  # the step takes u0 to u1: r_max, ends
                assert (reward[k, slot], discount[k, slot]) == (1.0, 0.0)
            elif u[k] == 0:  # u0's option to the failure terminal: left another way, r_min
                assert (reward[k, slot], discount[k, slot]) == (0.0, 0.0)
            else:  # u1's options: coffee keeps u1, no reward, bootstrap
                assert reward[k, slot] == 0.0 and discount[k, slot] == pytest.approx(0.9)
            checked.add(int(u[k]))
    assert checked == {0, 1}


def _step_and_update(algo: DHRMConfig):
    setup, source = _setup(algo)
    algorithm, network = setup.algorithm, setup.network
    inputs = agent_inputs(setup, source, OBS, jnp.int32(0), jnp.int32(0), None, None)
    batch = _coffee_step(setup, source)
    agent = algorithm.init(jax.random.key(0), network, inputs, batch, None)
    action, agent = algorithm.act(jax.random.key(1), agent, network, inputs, jnp.int32(0))
    chosen = int(agent.running.slot)
    assert np.asarray(inputs.rm_edges)[chosen] >= 0  # a valid option: an edge out of u0
    agent = algorithm.observe(agent, batch.replace(action=jnp.full_like(batch.action, action)))
    updated, metrics = algorithm.update((jax.random.key(2), jax.random.key(3)), agent, network,
                                        Featurizer(setup, source))  # fmt: skip
    return agent, updated, chosen, metrics, batch


def test_an_ended_option_is_the_controllers_experience_once_enough_have_ended() -> None:
    agent, updated, chosen, metrics, batch = _step_and_update(SMALL)
    assert int(agent.running.slot) == -1 and bool(agent.ended.valid)  # the RM left u0
    record = jax.tree.map(lambda leaf: leaf[0], agent.ended_options.storage)
    assert int(agent.ended_options.size) == 1 and int(agent.ended_count) == 1
    assert (int(record.action), float(record.reward)) == (chosen, 0.0)
    assert (int(record.extras["u"]), int(record.extras["next_u"])) == (0, 1)
    assert float(record.extras["discount"]) == pytest.approx(0.9)
    assert int(agent.rows.size) == int(np.asarray(batch.extras["valid"]).sum())

    def changed(a, b) -> bool:
        pairs = zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)
        return any(not np.array_equal(x, y) for x, y in pairs)

    assert changed(updated.options.params, agent.options.params)
    assert changed(updated.controller.params, agent.controller.params)  # 1 ended > 0 needed
    assert not bool(updated.ended.valid) and all(np.isfinite(float(v)) for v in metrics.values())
    _, waiting, *_ = _step_and_update(dataclasses.replace(SMALL, controller_learning_starts=1))
    assert not changed(waiting.controller.params, agent.controller.params)
    assert int(waiting.controller.updates) == 0


def test_hrm_is_each_algorithms_hierarchical_counterpart() -> None:
    assert hierarchical(QLearningConfig()) == HRMConfig() == hierarchical(None)
    water = hierarchical(algo_preset("dqn-water"))
    assert water == DHRMConfig()  # the published DHRM shares the published DQN's settings
    small = dataclasses.replace(SMALL, r_max=2.0)
    assert hierarchical(small) is small
    with pytest.raises(ValueError, match="HRM on pqn"):
        hierarchical(PQNConfig())
    with pytest.raises(ValueError, match="dueling MLP on the raw observation"):
        options_like(algo_preset("dqn"))


def test_dhrm_refuses_crm_geco_as_and_bad_sizes() -> None:
    with pytest.raises(ValueError, match="CRM with dhrm: it learns every option"):
        TrainConfig(algo=DHRMConfig(), counterfactual=True)
    with pytest.raises(ValueError, match="GECO needs a network"):
        TrainConfig(algo=DHRMConfig(), geco=True)
    with pytest.raises(ValueError, match="AS needs an input"):
        TrainConfig(algo=DHRMConfig(), abstract_state=True)
    with pytest.raises(ValueError, match="controller_batch_size=64 above controller_buffer"):
        DHRMConfig(controller_batch_size=64, controller_buffer_size=10)
    with pytest.raises(ValueError, match="dhrm controller_epsilon"):
        DHRMConfig(controller_epsilon=1.5)
