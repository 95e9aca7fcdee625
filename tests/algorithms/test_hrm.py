"""Tabular HRM: one hand-built step's option and controller updates, the greedy choice, and
the refusals."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.algorithms.hrm import HRMConfig
from rmgeco.algorithms.inputs import Params
from rmgeco.algorithms.qlearning import observation_index
from rmgeco.algorithms.replay_buffer import Transition
from rmgeco.core.context_sets import make_set
from rmgeco.envs.office.grid import PROPOSITIONS
from rmgeco.training.counterfactual import counterfactuals
from rmgeco.training.setup import agent_inputs, make_setup
from rmgeco.training.train import Featurizer
from rmgeco.training.train_config import TrainConfig

OBS, NEXT_OBS = jnp.asarray([2, 1], jnp.int32), jnp.asarray([3, 1], jnp.int32)


def _setup(**algo: float):
    contexts = make_set("tasks", "office", 1, 0, {}, {}, [{"task": "t1"}], [])
    config = TrainConfig(algo=HRMConfig(**algo), total_steps=1000, eval_interval=500,
                         eval_episodes=1, num_seeds=1, progress=False)  # fmt: skip
    setup, source, _ = make_setup(config, contexts)
    return setup, source, contexts.machines("source")[0]


def _slot(source, u: int, target: int) -> int:
    """The edge slot of t1's state ``u`` that leads to ``target``."""
    targets = np.asarray(source.rm.target[0, u])
    valid = np.asarray(source.rm.edge_valid[0, u])
    return int(np.flatnonzero(valid & (targets == target))[0])


def test_one_step_updates_every_option_and_the_controller_by_hand() -> None:
    setup, source, _ = _setup(learning_rate=0.5, gamma=0.9, q_init=2.0, epsilon=0.0)
    algorithm, network = setup.algorithm, setup.network
    inputs = agent_inputs(setup, source, OBS, jnp.int32(0), jnp.int32(0), None, None)
    coffee = jnp.asarray([p == "f" for p in PROPOSITIONS])  # t1: coffee (u0 -> u1), then office
    real = Transition(OBS, jnp.int32(1), jnp.float32(0), NEXT_OBS, jnp.bool_(False),
                      jnp.bool_(False), {"rm": jnp.int32(0), "u": jnp.int32(0),
                                          "next_u": jnp.int32(1)})  # fmt: skip
    batch = counterfactuals(setup, source, real, jnp.int32(0), coffee, jnp.float32(0),
                            jnp.bool_(False))  # fmt: skip
    agent = algorithm.init(jax.random.key(0), network, inputs, batch, None)
    action, agent = algorithm.act(jax.random.key(1), agent, network, inputs, jnp.int32(0))
    chosen = int(agent.running.slot)
    assert np.asarray(inputs.rm_edges)[chosen] >= 0  # a valid option: an edge out of u0
    agent = algorithm.observe(agent, batch.replace(action=jnp.full_like(batch.action, action)))
    assert int(agent.running.slot) == -1 and bool(agent.ended.valid)  # the RM left u0
    agent, _ = algorithm.update((jax.random.key(2), jax.random.key(3)), agent, network,
                                Featurizer(setup, source))  # fmt: skip
    options = np.asarray(agent.params.q["params"]["options"])
    controller = np.asarray(agent.params.q["params"]["controller"])
    row, a = int(observation_index((12, 9), OBS)), int(action)
    to_coffee, to_goal = _slot(source, 0, 1), _slot(source, 1, 2)
    expected = np.full_like(options, 2.0)
    # u0 -> u1 taken: RM reward 0 + r_max 1, the option ends: 2 + 0.5 (1 - 2)
    expected[row, 0, 0, to_coffee, a] = 1.5
    # u0's other options (to the failure terminal): left u0 another way, r_min 0: 2 + 0.5 (0 - 2)
    for slot in np.flatnonzero(np.asarray(inputs.rm_edges) >= 0):
        if slot != to_coffee:
            expected[row, 0, 0, slot, a] = 1.0
    # u1's options: coffee keeps u1, no reward, bootstrap 0.9 * 2: 2 + 0.5 (1.8 - 2)
    edges_u1 = np.asarray(agent_inputs(setup, source, OBS, jnp.int32(0), jnp.int32(1), None,
                                       None).rm_edges)  # fmt: skip
    assert to_goal in np.flatnonzero(edges_u1 >= 0)
    for slot in np.flatnonzero(edges_u1 >= 0):
        expected[row, 0, 1, slot, a] = 1.9
    np.testing.assert_allclose(options, expected, rtol=1e-6)
    # SMDP: return 0 over one step, then 0.9 x the best valid option at (s', u1), 2
    want = np.full_like(controller, 2.0)
    want[row, 0, 0, chosen] = 2 + 0.5 * (0.9 * 2.0 - 2)
    np.testing.assert_allclose(controller, want, rtol=1e-6)


def test_greedy_takes_the_best_valid_option_then_its_best_action() -> None:
    setup, source, _ = _setup()
    algorithm, network = setup.algorithm, setup.network
    inputs = agent_inputs(setup, source, OBS, jnp.int32(0), jnp.int32(0), None, None)
    params = network.init(jax.random.key(0), jnp.int32(0), jnp.int32(0), jnp.int32(0))
    options, controller = params["params"]["options"], params["params"]["controller"]
    row, edges = int(observation_index((12, 9), OBS)), np.asarray(inputs.rm_edges)
    invalid = int(np.flatnonzero(edges < 0)[0])
    best = int(np.flatnonzero(edges >= 0)[-1])
    controller = controller.at[row, 0, 0, invalid].set(9.0)  # never chosen: no such option
    controller = controller.at[row, 0, 0, best].set(5.0)
    options = options.at[row, 0, 0, best, 3].set(7.0)
    tables = Params(q={"params": {"options": options, "controller": controller}})
    assert int(algorithm.greedy(network, tables, inputs)) == 3


def test_hrm_refuses_crm_geco_and_as() -> None:
    with pytest.raises(ValueError, match="CRM with hrm: it learns every option"):
        TrainConfig(algo=HRMConfig(), counterfactual=True)
    with pytest.raises(ValueError, match="GECO needs a network"):
        TrainConfig(algo=HRMConfig(), geco=True)
    with pytest.raises(ValueError, match="AS needs an input"):
        TrainConfig(algo=HRMConfig(), abstract_state=True)
    with pytest.raises(ValueError, match="hrm r_max"):
        HRMConfig(r_max=float("nan"))
