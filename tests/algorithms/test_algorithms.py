"""The algorithms beside DQN: CRM batches, tabular Q-learning, PQN's returns; each learns."""

from __future__ import annotations

import dataclasses
import functools
import runpy
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.algorithms import make_algorithm
from rmgeco.algorithms.dhrm import DHRMConfig
from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.algorithms.hrm import HRMConfig
from rmgeco.algorithms.pqn import PQNConfig, lambda_returns, learning_rate_schedule
from rmgeco.algorithms.qlearning import QLearningConfig, observation_index
from rmgeco.algorithms.replay_buffer import Transition
from rmgeco.core import Domain, registry
from rmgeco.core.context_sets import make_set
from rmgeco.envs.office.grid import PROPOSITIONS
from rmgeco.training.counterfactual import counterfactuals
from rmgeco.training.runner import train
from rmgeco.training.setup import counterfactual_rows, make_setup, siblings
from rmgeco.training.train import Featurizer
from rmgeco.training.train_config import TrainConfig


def office(*tasks: str):
    return make_set("tasks", "office", 1, 0, {}, {}, [{"task": t} for t in tasks], [])


def _config(**changes) -> TrainConfig:
    base = dict(algo=QLearningConfig(), total_steps=1000, eval_interval=500, eval_episodes=1,
                num_seeds=2, progress=False)  # fmt: skip
    return TrainConfig(**{**base, **changes})


def test_siblings_group_the_contexts_of_one_world():
    params = {"grid": np.array([[0, 1], [0, 1], [2, 2], [0, 1]])}
    np.testing.assert_array_equal(siblings(params, 4), [[0, 1, 3], [1, 0, 3], [2, -1, -1],
                                                        [3, 0, 1]])  # fmt: skip


def test_counterfactual_rows_are_each_world_s_non_terminal_states():
    t1, t4 = office("t1").machines("source")[0], office("t4").machines("source")[0]
    rows = counterfactual_rows(np.array([[0, 1], [1, 0], [2, -1]]), [t1, t1, t4])
    t1_states = [u for u in range(t1.num_states) if not t1.is_terminal(u)]
    t4_states = [u for u in range(t4.num_states) if not t4.is_terminal(u)]
    assert (len(t1_states), len(t4_states)) == (2, 4)  # coffee then office; a, b, c, d
    np.testing.assert_array_equal(rows[0], [(0, 0), (0, 1), (1, 0), (1, 1)])
    np.testing.assert_array_equal(rows[1], [(1, 0), (1, 1), (0, 0), (0, 1)])
    np.testing.assert_array_equal(rows[2], [(2, u) for u in t4_states])


@pytest.mark.parametrize("shaping", [False, True])
def test_counterfactual_batch_of_a_hand_built_step(shaping):
    contexts = office("t1", "t2")
    setup, source, _ = make_setup(_config(counterfactual=True, reward_shaping=shaping), contexts)
    label = jnp.asarray([p == "g" for p in PROPOSITIONS])  # the step lands on the office
    obs, next_obs = jnp.asarray([4, 3], jnp.int32), jnp.asarray([4, 4], jnp.int32)
    real = Transition(obs, jnp.int32(0), jnp.float32(0), next_obs, jnp.bool_(False),
                      jnp.bool_(False), {"rm": jnp.int32(1), "u": jnp.int32(1),
                                          "next_u": jnp.int32(0)})  # fmt: skip
    batch = counterfactuals(setup, source, real, jnp.int32(1), label, jnp.float32(0),
                            jnp.bool_(False))  # fmt: skip
    machines = contexts.machines("source")
    phi = np.asarray(source.potentials)
    rows = []
    for c in (1, 0):  # the context itself first, then its sibling
        machine = machines[c]
        for u in range(setup.num_rm_states):
            if u >= machine.num_states or machine.is_terminal(u):
                rows.append(None)
                continue
            u_next, reward = machine.step(u, {"g"})
            if shaping:
                reward = reward + 0.9 * phi[c, u_next] - phi[c, u]
            rows.append((c, u, u_next, reward, machine.is_terminal(u_next)))
    valid = np.asarray(batch.extras["valid"])
    count = sum(row is not None for row in rows)
    assert valid.tolist() == [True] * count + [False] * (len(valid) - count)  # then padding
    got = zip(*(np.asarray(x)[valid] for x in (batch.extras["rm"], batch.extras["u"],
              batch.extras["next_u"], batch.reward, batch.terminated)), strict=True)  # fmt: skip
    expected = [row for row in rows if row is not None]
    for (c, u, u_next, reward, done), want in zip(got, expected, strict=True):
        assert (int(c), int(u), int(u_next), bool(done)) == (want[0], want[1], want[2], want[4])
        np.testing.assert_allclose(reward, want[3], rtol=1e-6)
    # t2 (mail, then office): in its state after the mail, g pays 1 and ends the episode
    assert any(r[3] == 1.0 and r[4] for r in expected if r[0] == 1) or shaping
    np.testing.assert_array_equal(
        np.asarray(batch.obs)[valid], np.broadcast_to(obs, (sum(valid), 2))
    )


def test_q_learning_update_is_the_tabular_rule():
    contexts = office("t1")
    config = _config(algo=QLearningConfig(learning_rate=0.5, gamma=0.9, q_init=2.0))
    setup, source, _ = make_setup(config, contexts)
    algorithm, network = setup.algorithm, setup.network
    obs, next_obs = jnp.asarray([2, 1], jnp.int32), jnp.asarray([3, 1], jnp.int32)
    step = Transition(obs, jnp.int32(1), jnp.float32(0.25), next_obs, jnp.bool_(False),
                      jnp.bool_(False), {"rm": jnp.int32(0), "u": jnp.int32(0),
                                          "next_u": jnp.int32(1)})  # fmt: skip
    featurize = Featurizer(setup, source)
    now, _ = featurize(None, jax.tree.map(lambda x: x[None], step))
    agent = algorithm.init(jax.random.key(0), network, jax.tree.map(lambda x: x[0], now), step,
                           None)  # fmt: skip
    agent = algorithm.observe(agent, step)
    agent, metrics = algorithm.update((jax.random.key(1), jax.random.key(2)), agent, network,
                                      featurize)  # fmt: skip
    table = np.asarray(agent.params.q["params"]["table"])
    row = int(observation_index((12, 9), obs))
    # 2 + 0.5 (0.25 + 0.9 * 2 - 2): one entry moves, every other keeps its initial value
    assert table[row, 0, 0, 1] == pytest.approx(2 + 0.5 * (0.25 + 0.9 * 2 - 2))
    assert (table != 2.0).sum() == 1 and float(metrics["td_abs_mean"]) == pytest.approx(0.05)


def test_lambda_returns_match_a_hand_computation():
    reward = jnp.asarray([[1.0], [0.0], [2.0], [0.5]])
    done = jnp.asarray([[False], [True], [False], [False]])
    stop = jnp.asarray([[False], [True], [False], [False]])
    next_max_q = jnp.asarray([[3.0], [4.0], [5.0], [6.0]])
    gamma, lam = 0.9, 0.5
    g3 = 0.5 + gamma * 6.0  # the rollout's last step bootstraps
    g2 = 2.0 + gamma * (lam * g3 + (1 - lam) * 5.0)
    g1 = 0.0  # terminal: no bootstrap
    g0 = 1.0 + gamma * (lam * g1 + (1 - lam) * 3.0)
    got = lambda_returns(reward, stop, done, next_max_q, gamma, lam)
    np.testing.assert_allclose(np.asarray(got)[:, 0], [g0, g1, g2, g3], rtol=1e-6)
    # a truncation that bootstraps: the episode ends (no lambda mix) but the value is kept
    trunc = lambda_returns(reward, jnp.zeros_like(stop), done, next_max_q, gamma, lam)
    assert float(trunc[1, 0]) == pytest.approx(0.0 + gamma * 4.0)
    # lambda 0 is one-step Q-learning everywhere
    one_step = lambda_returns(reward, stop, done, next_max_q, gamma, 0.0)
    expected = reward + gamma * (1 - stop.astype(float)) * next_max_q
    np.testing.assert_allclose(one_step, expected, rtol=1e-6)


def test_pqn_learning_rate_falls_linearly_to_zero_over_the_decay_steps():
    assert learning_rate_schedule(PQNConfig(learning_rate=1e-3)) == 1e-3  # constant
    # 100 env steps per rollout, 2 x 4 = 8 Adam steps each: 1,000 env steps are 80 Adam steps
    config = PQNConfig(learning_rate=1e-3, learning_rate_decay_steps=1_000, num_envs=25,
                       rollout_length=4, num_epochs=2, num_minibatches=4)  # fmt: skip
    schedule = learning_rate_schedule(config)
    assert callable(schedule)
    assert [float(schedule(n)) for n in (0, 40, 80, 200)] == pytest.approx([1e-3, 5e-4, 0, 0])
    with pytest.raises(ValueError, match="learning_rate_decay_steps=-1"):
        PQNConfig(learning_rate_decay_steps=-1)


def test_algorithms_are_made_from_their_configs_and_bad_ones_are_refused():
    assert type(make_algorithm(DEFAULT)).__name__ == "DQN"
    assert make_algorithm(PQNConfig(num_envs=4)).num_envs == 4
    with pytest.raises(ValueError, match="no algorithm for config"):
        make_algorithm(object())
    with pytest.raises(ValueError, match="GECO needs a network"):
        TrainConfig(algo=QLearningConfig(), geco=True)
    with pytest.raises(
        ValueError, match="CRM needs an off-policy learner of counterfactual experience: pqn"
    ):
        TrainConfig(algo=PQNConfig(), counterfactual=True)
    with pytest.raises(ValueError, match="multiple of pqn's"):
        TrainConfig(algo=PQNConfig(), eval_interval=1050, total_steps=1050)
    with pytest.raises(ValueError, match="must divide the rollout"):
        PQNConfig(num_envs=3, rollout_length=3, num_minibatches=2)
    for rate in (0.0, -0.1, 1.5, float("nan"), True):
        with pytest.raises(
            ValueError, match=r"^qlearning learning_rate=.*: a number in \(0, 1\]; 0 learns"
        ):
            QLearningConfig(learning_rate=rate)


def _final_success(results) -> list[float]:
    final = max(row["step"] for row in results.eval_rows)
    return [r["success"] for r in results.eval_rows if r["step"] == final and r["set"] == "source"]


EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "new_environment.py"


@functools.cache
def corridor():
    """The worked example's corridor (docs/new-environment.md), its cells declared discrete
    so that tables can index them: source 'a then b' (6 steps at best), target 'b then a'."""
    example = runpy.run_path(str(EXAMPLE))
    env = example["Corridor"]()
    object.__setattr__(env, "observation_sizes", (5,))  # a frozen dataclass: set once here
    task = dataclasses.replace(example["Landmarks"](), env=env)
    return Domain("corridor-tables", "the corridor, tabular", {"landmarks-t": lambda o, r: task},
                  {})  # fmt: skip


@pytest.fixture
def corridor_set(monkeypatch):
    monkeypatch.setattr(registry, "_REGISTERED", {})
    registry.register(corridor())
    return make_set("given", "landmarks-t", 1, 0, {}, {}, [{"order": "a_then_b"}],
                    [{"order": "b_then_a"}])  # fmt: skip


LEARNERS = {
    "qlearning": dict(algo=QLearningConfig(q_init=1.0)),
    "qlearning+crm": dict(algo=QLearningConfig(q_init=1.0), counterfactual=True),
    "hrm": dict(algo=HRMConfig(q_init=1.0)),
    "dhrm": dict(algo=DHRMConfig(q_hidden=(64, 64), dueling_hidden=(), learning_rate=1e-3,
                                 epsilon_decay_steps=4_000, learning_starts=100,
                                 buffer_size=5_000, controller_hidden=(64,),
                                 controller_dueling_hidden=(), controller_learning_starts=10,
                                 controller_target_update_interval=50)),
    "dqn+crm": dict(algo=dataclasses.replace(DEFAULT, train_interval=1,
                                             epsilon_decay_steps=4_000), counterfactual=True,
                    abstract_state=True, abstract_state_kind="rm_state", reward_shaping=True),
    "dqn+qrm": dict(algo=dataclasses.replace(DEFAULT, train_interval=1,
                                             epsilon_decay_steps=4_000), counterfactual=True,
                    state_networks=True, abstract_state=True,
                    abstract_state_kind="machine_state", reward_shaping=True),
    "pqn+geco": dict(algo=PQNConfig(num_envs=8, rollout_length=4, gamma=0.9, reward_scale=1.0,
                                    epsilon_decay_steps=4_000), abstract_state=True,
                     abstract_state_kind="rm_state", reward_shaping=True, geco=True),
}  # fmt: skip


RUN_BOUND = {"qlearning", "dqn+crm", "dqn+qrm"}
"""Runs long enough that XLA's default level wins back its longer compile
(tests/compile_flags.py)."""


@pytest.mark.slow
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.full_compile)
                                  if n in RUN_BOUND else n for n in LEARNERS])  # fmt: skip
def test_each_algorithm_learns_the_corridor(name, corridor_set):
    config = _config(**LEARNERS[name], total_steps=8_192, eval_interval=4_096, num_seeds=4)
    results = train(config, corridor_set)
    final = max(row["step"] for row in results.eval_rows)
    end = [r for r in results.eval_rows if r["step"] == final and r["set"] == "source"]
    solved = [r for r in end if r["success"] == 1.0 and r["length"] == 6.0]
    assert len(solved) >= 3, end  # the optimal 2 steps left, then 4 right
