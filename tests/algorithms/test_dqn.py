"""DQN: presets, epsilon, acting, TD targets, updates, embeddings, and a learnability check."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import itertools

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rmgeco.algorithms as config
from rmgeco.algorithms import dqn, q_functions
from rmgeco.algorithms import replay_buffer as buffer
from rmgeco.algorithms.dqn import DEFAULT, PAPER, DQNConfig
from rmgeco.algorithms.inputs import Inputs, Params
from rmgeco.algorithms.replay_buffer import Transition

KEY = jax.random.key(0)


class TableQ(nn.Module):
    """Q(s) = table[s] (+ the embedding's sum): a network whose values a test sets by hand."""

    num_states: int
    num_actions: int

    @nn.compact
    def __call__(self, obs, abstract_state=None, embedding=None):
        table = self.param("table", nn.initializers.zeros, (self.num_states, self.num_actions))
        q = table[obs]
        return q if embedding is None else q + embedding.sum(-1, keepdims=True)


def _table(values) -> dict:
    return {"params": {"table": jnp.asarray(values, jnp.float32)}}


def _batch(obs, action, reward, next_obs, terminated, truncated, extras=None) -> Transition:
    return Transition(
        obs=jnp.asarray(obs),
        action=jnp.asarray(action, jnp.int32),
        reward=jnp.asarray(reward, jnp.float32),
        next_obs=jnp.asarray(next_obs),
        terminated=jnp.asarray(terminated, bool),
        truncated=jnp.asarray(truncated, bool),
        extras=extras,
    )


# --- presets -------------------------------------------------------------------------------


def test_paper_preset_is_the_original_exactly():
    expected = DQNConfig(
        learning_rate=1e-4, batch_size=32, gamma=0.99, epsilon_start=1.0, epsilon_end=0.05,
        epsilon_decay_steps=50_000, target_update_interval=500, train_interval=4,
        learning_starts=0, buffer_size=1_000_000, loss="huber", max_grad_norm=10.0,
        double_dqn=False, dueling=False, reward_scale=1.0, bootstrap_on_truncation=False,
        obs_hidden=(32, 32, 32), q_hidden=(64, 64), encoder="mlp",
    )  # fmt: skip
    assert expected == PAPER


def test_default_preset_differs_from_paper_only_where_documented():
    differing = {
        field.name
        for field in dataclasses.fields(DQNConfig)
        if getattr(DEFAULT, field.name) != getattr(PAPER, field.name)
    }
    assert differing == {"learning_rate", "buffer_size", "reward_scale", "bootstrap_on_truncation"}
    assert (DEFAULT.reward_scale, DEFAULT.learning_rate) == (0.01, 5e-4)
    assert DEFAULT.bootstrap_on_truncation and DEFAULT.buffer_size == 50_000


def test_water_preset_is_the_reference_water_dqn_and_its_network_computes_it() -> None:
    water = config.algo_preset("dqn-water")
    assert water is dqn.WATER
    assert (water.learning_rate, water.batch_size, water.buffer_size, water.gamma) == (
        1e-5, 32, 50_000, 0.9)  # fmt: skip
    assert (water.learning_starts, water.train_interval, water.target_update_interval) == (
        1000, 1, 100)  # fmt: skip
    assert (water.epsilon_start, water.epsilon_end, water.epsilon_decay_steps) == (
        1.0, 0.01, 200_000)  # fmt: skip
    assert water.double_dqn and water.dueling and water.loss == "huber"
    network = dqn.make_network(water, 5)
    obs, abstract = jax.random.normal(KEY, (4, 52)), jnp.eye(5)[jnp.array([0, 1, 2, 3])]
    params = network.init(KEY, obs, abstract, None)
    layers = params["params"]
    assert [layers[f"Dense_{i}"]["kernel"].shape for i in range(3)] == [
        (57, 1024), (1024, 1024), (1024, 1024)]  # fmt: skip
    assert layers["value_hidden_0"]["kernel"].shape == (1024, 256)
    assert layers["advantage"]["kernel"].shape == (256, 5)

    def dense(x, name):
        return x @ np.asarray(layers[name]["kernel"]) + np.asarray(layers[name]["bias"])

    x = np.concatenate([np.asarray(obs), np.asarray(abstract)], axis=1)
    for i in range(3):
        x = np.maximum(dense(x, f"Dense_{i}"), 0)
    value = dense(np.maximum(dense(x, "value_hidden_0"), 0), "value")
    advantage = dense(np.maximum(dense(x, "advantage_hidden_0"), 0), "advantage")
    expected = value + advantage - advantage.mean(axis=1, keepdims=True)
    q = network.apply(params, obs, abstract, None)
    np.testing.assert_allclose(np.asarray(q), expected, rtol=2e-4, atol=2e-5)


@pytest.mark.parametrize("scaled", [False, True])
def test_crm_scales_replay_multiplies_buffer_and_batch_by_the_rows_per_step(scaled, monkeypatch):
    cfg = DQNConfig(batch_size=4, buffer_size=10, crm_scales_replay=scaled, learning_starts=0)
    agent_def, network = dqn.DQN(cfg), TableQ(num_states=5, num_actions=2)
    rows = _batch([0, 1, 2], [0, 1, 0], [0.0, 1.0, 0.0], [1, 2, 3], [False] * 3, [False] * 3,
                  extras={"valid": jnp.array([True, True, False])})  # fmt: skip
    agent = agent_def.init(KEY, network, Inputs(jnp.int32(0)), rows, None)
    assert agent.buffer.capacity == (30 if scaled else 10)  # K = 3 rows per step
    agent = agent_def.observe(agent, rows)
    assert int(agent.buffer.size) == 2  # the valid rows
    drawn = []
    real_sample = buffer.sample
    monkeypatch.setattr(buffer, "sample",
                        lambda b, k, n: drawn.append(n) or real_sample(b, k, n))  # fmt: skip

    def featurize(embed, batch, **_):
        return Inputs(batch.obs), Inputs(batch.next_obs)

    agent_def.update((KEY, KEY), agent, network, featurize)
    assert drawn == [12 if scaled else 4]


def test_stream_layers_need_a_dueling_head_and_a_bare_observation_an_mlp() -> None:
    with pytest.raises(ValueError, match=r"dueling_hidden=\(256,\) without dueling"):
        DQNConfig(dueling_hidden=(256,))
    with pytest.raises(ValueError, match="obs_hidden=\\(\\) with encoder 'cnn'"):
        DQNConfig(obs_hidden=(), encoder="cnn")
    with pytest.raises(ValueError, match="dueling_hidden"):
        DQNConfig(dueling=True, dueling_hidden=(0,))


def test_preset_lookup_and_error_names_allowed():
    assert config.algo_preset("dqn-paper") is PAPER and config.algo_preset("dqn") is DEFAULT
    assert config.algo_preset_name(dataclasses.replace(PAPER, gamma=0.99)) == "dqn-paper"
    assert config.algo_preset_name(dataclasses.replace(PAPER, gamma=0.5)) is None
    with pytest.raises(
        ValueError, match="allowed: dqn, dqn-paper, dqn-office, dqn-grid, dqn-water, qlearning, pqn"
    ):
        config.algo_preset("fast")


def test_every_config_field_has_a_docstring():
    body = ast.parse(inspect.getsource(DQNConfig)).body[0].body  # type: ignore[attr-defined]
    documented = {
        node.target.id
        for node, after in itertools.pairwise(body)
        if isinstance(node, ast.AnnAssign) and isinstance(after, ast.Expr)
    }
    assert documented == {field.name for field in dataclasses.fields(DQNConfig)}


# --- schedules and acting ------------------------------------------------------------------


def test_epsilon_schedule_start_middle_end():
    at = jax.jit(lambda step: q_functions.epsilon(PAPER, step))
    np.testing.assert_allclose([at(0), at(25_000), at(50_000), at(10**6)],
                               [1.0, 0.525, 0.05, 0.05], rtol=1e-6)  # fmt: skip


def test_update_schedule_counts_env_steps():
    steps = jnp.arange(1, 13)
    np.testing.assert_array_equal(dqn.is_update_step(PAPER, steps), steps % 4 == 0)
    late = dataclasses.replace(PAPER, learning_starts=4)
    np.testing.assert_array_equal(np.nonzero(dqn.is_update_step(late, steps))[0] + 1, [8, 12])
    assert dqn.target_period(PAPER) == 125


def test_greedy_act_picks_argmax_and_epsilon_one_is_uniform():
    network = TableQ(3, 4)
    params = Params(q=_table([[0, 5, 1, 2], [9, 0, 0, 0], [0, 0, 0, 3]]))
    obs = jnp.array([0, 1, 2])
    greedy = q_functions.act(KEY, params, network, Inputs(obs), 0, PAPER, greedy=True)
    np.testing.assert_array_equal(greedy, [1, 0, 3])
    # after the decay with epsilon_end 0 the schedule itself is greedy
    no_noise = dataclasses.replace(PAPER, epsilon_end=0.0)
    np.testing.assert_array_equal(q_functions.act(KEY, params, network, Inputs(obs), 10**6, no_noise),
                                  [1, 0, 3])  # fmt: skip
    keys = jax.random.split(KEY, 4000)
    actions = jax.vmap(
        lambda k: q_functions.act(k, params, network, Inputs(jnp.int32(0)), 0, PAPER)
    )(keys)
    np.testing.assert_allclose(np.bincount(actions, minlength=4) / 4000, [0.25] * 4, atol=0.03)


# --- TD targets ----------------------------------------------------------------------------

ONLINE = [[1.0, 2.0], [0.5, -1.0], [3.0, 0.0], [0.0, 0.0]]
TARGET = [[4.0, -2.0], [1.0, 6.0], [-3.0, -5.0], [2.0, 2.5]]
# four transitions: plain, terminated, truncated, both
HAND_BATCH = _batch(
    obs=[0, 1, 2, 3], action=[1, 0, 0, 1], reward=[-1.0, 100.0, -1.0, -1.0],
    next_obs=[1, 2, 3, 0], terminated=[False, True, False, True], truncated=[False, False, True, True],
)  # fmt: skip


def _numpy_targets(cfg: DQNConfig, selector_table=None) -> np.ndarray:
    target, online = np.asarray(TARGET), np.asarray(ONLINE)
    next_obs = np.asarray(HAND_BATCH.next_obs)
    stop = np.asarray(HAND_BATCH.terminated).copy()
    if not cfg.bootstrap_on_truncation:
        stop |= np.asarray(HAND_BATCH.truncated)
    if selector_table is None:
        bootstrap = target[next_obs].max(axis=1)
    else:
        bootstrap = target[next_obs, online[next_obs].argmax(axis=1)]
    # Rewards arrive scaled (the loop stores them times TrainConfig.learning_reward_scale).
    return np.asarray(HAND_BATCH.reward) + cfg.gamma * (1 - stop) * bootstrap


@pytest.mark.parametrize("bootstrap", [True, False])
@pytest.mark.parametrize("double", [False, True])
def test_td_target_matches_numpy(bootstrap, double):
    cfg = dataclasses.replace(PAPER, bootstrap_on_truncation=bootstrap, double_dqn=double)
    online, target = Params(q=_table(ONLINE)), Params(q=_table(TARGET))
    td, q_tm1 = dqn.td_errors(online, target, HAND_BATCH, TableQ(4, 2), cfg)
    chosen = np.asarray(ONLINE)[np.asarray(HAND_BATCH.obs), np.asarray(HAND_BATCH.action)]
    expected = _numpy_targets(cfg, ONLINE if double else None)
    np.testing.assert_allclose(np.asarray(td) + chosen, expected, rtol=1e-6)
    np.testing.assert_allclose(q_tm1, np.asarray(ONLINE), rtol=1e-6)


def test_double_dqn_values_the_online_argmax_with_the_target():
    # next state 1: the online net prefers action 0 (0.5 > -1), the target values it 1, not 6.
    online, target = Params(q=_table(ONLINE)), Params(q=_table(TARGET))
    single = jax.tree.map(lambda x: x[:1], HAND_BATCH)
    plain = dqn.td_errors(online, target, single, TableQ(4, 2), PAPER)[0]
    double = dqn.td_errors(
        online, target, single, TableQ(4, 2), dataclasses.replace(PAPER, double_dqn=True)
    )[0]
    np.testing.assert_allclose(
        [plain[0] + 2.0, double[0] + 2.0], [-1 + 0.99 * 6, -1 + 0.99 * 1], atol=1e-6
    )


@pytest.mark.parametrize("kind", ["huber", "l2"])
def test_loss_is_mean_huber_or_half_square(kind):
    cfg = dataclasses.replace(PAPER, loss=kind)
    online, target = Params(q=_table(ONLINE)), Params(q=_table(TARGET))
    td = np.asarray(dqn.td_errors(online, target, HAND_BATCH, TableQ(4, 2), cfg)[0])
    quadratic = np.abs(td) <= 1.0
    huber = np.where(quadratic, 0.5 * td**2, np.abs(td) - 0.5)
    expected = huber.mean() if kind == "huber" else (0.5 * td**2).mean()
    value, _ = dqn.loss(online, target, HAND_BATCH, TableQ(4, 2), cfg)
    np.testing.assert_allclose(value, expected, rtol=1e-6)


# --- updates -------------------------------------------------------------------------------


def _random_batch(key, size=32, obs_dim=6):
    keys = jax.random.split(key, 4)
    return _batch(
        obs=jax.random.normal(keys[0], (size, obs_dim)),
        action=jax.random.randint(keys[1], (size,), 0, 3),
        reward=jax.random.normal(keys[2], (size,)),
        next_obs=jax.random.normal(keys[3], (size, obs_dim)),
        terminated=jnp.arange(size) % 5 == 0,
        truncated=jnp.arange(size) % 7 == 0,
    )


def test_gradient_step_reduces_loss_on_fixed_batch():
    cfg = dataclasses.replace(DEFAULT, target_update_interval=10**6, reward_scale=1.0)
    network = dqn.make_network(cfg, 3)
    batch = _random_batch(KEY)

    def run():
        state = dqn.init(KEY, network, cfg, Inputs(batch.obs[0]))
        state, metrics = jax.lax.scan(
            lambda s, _: dqn.update(s, batch, network, cfg), state, length=5
        )
        final, _ = dqn.loss(state.params, state.target_params, batch, network, cfg)
        return state, metrics, jnp.append(metrics["loss"], final)

    state, metrics, losses = jax.jit(run)()
    sequence = np.asarray(losses).tolist()
    assert all(after < before for before, after in itertools.pairwise(sequence))
    assert int(state.updates) == 5 and np.all(np.asarray(metrics["grad_norm"]) > 0)


def test_target_copied_every_interval_over_train_interval_updates():
    cfg = dataclasses.replace(DEFAULT, target_update_interval=8, train_interval=4)  # every 2
    network = dqn.make_network(cfg, 3)
    batch = _random_batch(KEY)
    state = jax.jit(lambda: dqn.init(KEY, network, cfg, Inputs(batch.obs[0])))()
    update = jax.jit(lambda s: dqn.update(s, batch, network, cfg)[0])
    history = [state]
    for _ in range(3):
        history.append(update(history[-1]))

    def same(a, b):
        return all(jax.tree.leaves(jax.tree.map(lambda x, y: bool(jnp.array_equal(x, y)), a, b)))

    assert same(history[1].target_params, history[0].params)  # not yet copied
    assert not same(history[1].params, history[0].params)
    assert same(history[2].target_params, history[2].params)  # copied after update 2
    assert same(history[3].target_params, history[2].params)  # kept until update 4


def _embedding_setup(freeze: bool):
    """Q-net + a per-RM-state embedding table trained through an inputs_fn, as GECO does."""
    cfg = dataclasses.replace(DEFAULT, reward_scale=1.0)
    network = dqn.make_network(cfg, 3)

    def inputs_fn(embed, batch):
        table = embed["table"]
        return (
            Inputs(batch.obs, embedding=table[batch.extras["u"]]),
            Inputs(batch.next_obs, embedding=table[batch.extras["next_u"]]),
        )

    table = jax.random.normal(KEY, (5, 4))
    batch = _random_batch(KEY).replace(
        extras={"u": jnp.arange(32) % 2, "next_u": jnp.arange(32) % 2 + 1}
    )
    example = Inputs(batch.obs[0], embedding=table[0])

    def run():
        state = dqn.init(KEY, network, cfg, example, {"table": table}, freeze)
        return state, dqn.update(state, batch, network, cfg, inputs_fn, freeze)[0]

    return jax.jit(run)()


def test_embedding_parameters_train_jointly_with_q_network():
    state, new = _embedding_setup(freeze=False)
    changed = np.any(np.asarray(new.params.embed["table"] != state.params.embed["table"]), axis=1)
    # rows 0, 1 feed the online Q(s, a); rows 3, 4 are never read; row 2 only via the target
    np.testing.assert_array_equal(changed, [True, True, False, False, False])
    assert not np.array_equal(new.params.q["params"]["Dense_0"]["kernel"],
                              state.params.q["params"]["Dense_0"]["kernel"])  # fmt: skip


def test_frozen_embedding_keeps_its_parameters():
    state, new = _embedding_setup(freeze=True)
    np.testing.assert_array_equal(new.params.embed["table"], state.params.embed["table"])
    assert not np.array_equal(new.params.q["params"]["Dense_0"]["kernel"],
                              state.params.q["params"]["Dense_0"]["kernel"])  # fmt: skip


# --- learnability --------------------------------------------------------------------------

CHAIN, MAX_STEPS = 5, 20  # cells 0..4, the goal at 4; start anywhere left of it


def _chain_step(position, time, action):
    """Move left (0) or right (1); -1 a step, +100 on reaching the goal (terminal)."""
    position = jnp.clip(position + 2 * action - 1, 0, CHAIN - 1)
    goal = position == CHAIN - 1
    time = time + 1
    return position, time, jnp.where(goal, 100.0, -1.0), goal, ~goal & (time >= MAX_STEPS)


def _train_chain(key, cfg: DQNConfig, steps: int):
    network = dqn.make_network(cfg, 2)
    obs = jnp.zeros(1, jnp.int32)
    example = Transition(obs, jnp.int32(0), jnp.float32(0), obs, jnp.bool_(False), jnp.bool_(False))
    init_key, key = jax.random.split(key)
    carry = (dqn.init(init_key, network, cfg, Inputs(obs)), buffer.init(example, cfg.buffer_size))

    def body(carry, step):
        (agent, replay, position, time), keys = (
            carry,
            jax.random.split(jax.random.fold_in(key, step), 3),
        )
        action = q_functions.act(keys[0], agent.params, network, Inputs(position[None]), step, cfg)
        new_position, time, reward, terminated, truncated = _chain_step(position, time, action)
        # Stored scaled, as the train loop stores them (TrainConfig.learning_reward_scale).
        replay = buffer.add(replay, Transition(position[None], action, reward * cfg.reward_scale,
                                               new_position[None], terminated, truncated))  # fmt: skip

        def learn(agent):
            batch = buffer.sample(replay, keys[1], cfg.batch_size)
            return dqn.update(agent, batch, network, cfg)[0]

        agent = jax.lax.cond(dqn.is_update_step(cfg, step + 1), learn, lambda a: a, agent)
        done = terminated | truncated
        position = jnp.where(done, jax.random.randint(keys[2], (), 0, CHAIN - 1), new_position)
        return (agent, replay, position, jnp.where(done, 0, time)), None

    start = (*carry, jnp.int32(0), jnp.int32(0))
    (agent, *_), _ = jax.lax.scan(body, start, jnp.arange(steps))
    cells = jnp.arange(CHAIN - 1)[:, None]
    return dqn.q_values(network, agent.params.q, Inputs(cells))


def test_default_preset_learns_the_optimal_policy_on_a_chain():
    cfg = dataclasses.replace(DEFAULT, epsilon_decay_steps=1_000, buffer_size=5_000)
    keys = jax.random.split(jax.random.key(42), 3)
    q = np.asarray(jax.jit(jax.vmap(lambda k: _train_chain(k, cfg, 5_000)))(keys))
    np.testing.assert_array_equal(q.argmax(axis=-1), np.ones((3, CHAIN - 1)))  # always right
    # Q*(cell, right) with scaled rewards: 1 on reaching the goal, -0.01 a step, gamma 0.99
    optimum = [1.0]
    for _ in range(CHAIN - 2):
        optimum.insert(0, -0.01 + cfg.gamma * optimum[0])
    np.testing.assert_allclose(q[:, :, 1], np.broadcast_to(optimum, (3, CHAIN - 1)), atol=0.03)


def test_stored_inputs_feed_the_abstract_state_without_an_inputs_fn():
    # AS without GECO: the train loop may store Inputs(obs, abstract_state) as the observation.
    network = dqn.make_network(DEFAULT, 3)
    obs = Inputs(jnp.ones((4, 6)), abstract_state=jax.nn.one_hot(jnp.arange(4) % 3, 3))
    batch = _batch(obs.obs, [0, 1, 2, 0], [0.0] * 4, obs.obs, [False] * 4, [False] * 4)
    batch = batch.replace(obs=obs, next_obs=obs)

    def run():
        state = dqn.init(KEY, network, DEFAULT, jax.tree.map(lambda x: x[0], obs))
        _, q_tm1 = dqn.td_errors(state.params, state.target_params, batch, network, DEFAULT)
        return q_tm1, dqn.q_values(network, state.params.q, obs)

    q_tm1, direct = jax.jit(run)()
    assert q_tm1.shape == (4, 3)
    np.testing.assert_allclose(q_tm1, direct, rtol=1e-6)
    assert not np.allclose(direct[0], direct[1])  # same observation, different abstract state
