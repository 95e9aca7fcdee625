"""Greedy evaluation: known returns of a fixed-action policy and of an exact oracle."""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.algorithms.inputs import Params
from rmgeco.envs.taxi.optimum import optimal_return
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.training.evaluate import Evaluator, visit_set
from rmgeco.training.runner import eval_table
from rmgeco.training.setup import context_arrays, make_setup
from rmgeco.training.train_config import TrainConfig

SEEDS, EPISODES, PICKUP = 2, 3, 4
STARTS = {"source": [(3, 3), (2, 1)], "target": [(1, 3)]}  # the passenger waits at (0, 0)
CONFIG = TrainConfig(algo=dataclasses.replace(DEFAULT, buffer_size=8, batch_size=8),
                     num_seeds=SEEDS, eval_episodes=EPISODES, progress=False)  # fmt: skip


@functools.cache
def pinned():
    """Two source and one target obstacle contexts, the taxi's start pinned in each."""
    contexts = get_context_space("obstacles").sample("gn", 2, 1, seed=3, resolution=1)
    sets = {}
    for name, starts in STARTS.items():
        params = contexts.params(name)  # type: ignore[arg-type]
        start = jnp.asarray(starts, jnp.int32)[:, None, :]  # [C, T = 1, 2]
        sets[name] = (contexts.machines(name), params.replace(taxi_start=start))  # type: ignore[arg-type]
    setup = make_setup(CONFIG, contexts)[0]
    return contexts, setup, context_arrays(CONFIG, sets)


@functools.cache
def _params():
    """Seed-batched agent parameters (freshly initialised, one per seed)."""
    network = pinned()[1].network  # plain DQN: the network reads the observation only
    init = jax.vmap(lambda key: Params(q=network.init(key, jnp.zeros(6, jnp.int32))))
    return jax.jit(init)(jax.random.split(jax.random.key(0), SEEDS))


def test_a_policy_that_always_picks_up_away_from_the_passenger_times_out():
    _, setup, arrays = pinned()
    params = _params()
    head = params.q["params"]["Dense_2"]  # the Q head's output layer
    # Q(s, .) = bias for every s: the greedy action is always pickup, which never succeeds.
    head = {"kernel": jnp.zeros_like(head["kernel"]),
            "bias": jnp.broadcast_to(jax.nn.one_hot(PICKUP, 5), head["bias"].shape)}  # fmt: skip
    params = params.replace(q={"params": {**params.q["params"], "Dense_2": head}})
    results = Evaluator(setup, arrays, EPISODES)(params, jax.random.split(jax.random.key(1), SEEDS))
    for name, result in results.items():
        shape = (SEEDS, len(STARTS[name]), EPISODES)
        assert result.episode_return.shape == shape and result.success.dtype == jnp.bool_
        np.testing.assert_array_equal(result.episode_return, np.full(shape, -100.0))  # 100 x -1
        np.testing.assert_array_equal(result.length, np.full(shape, 100))
        assert not np.any(result.success)


def _oracle_table(contexts, arrays) -> tuple[jax.Array, dict[str, list[float]]]:
    """The first action of an optimal plan from every cell of every context, and the exact
    optimum of each context's pinned start."""
    table, optimum = np.zeros((3, 4, 4), np.int32), {}
    for offset, name in ((0, "source"), (2, "target")):
        optimum[name] = []
        for i, context in enumerate(contexts.contexts(name)):
            result = optimal_return(contexts.env_options | context.description, context.params)
            for cell, plan in result.plans.items():
                table[offset + i][cell] = plan[0]
            optimum[name].append(result.per_start[STARTS[name][i]])
    return jnp.asarray(table), optimum


def test_an_oracle_policy_gets_the_exact_optimal_return_of_every_context():
    contexts, setup, arrays = pinned()
    table, optimum = _oracle_table(contexts, arrays)

    def oracle(inputs, env_state, context):
        del inputs  # Evaluator concatenates the sets in name order: source, then target
        row, col = env_state.taxi_cell[0]
        return table[context, row, col]

    evaluator = Evaluator(setup, arrays, EPISODES, policy=oracle)
    results = evaluator(_params(), jax.random.split(jax.random.key(1), SEEDS))
    for name, result in results.items():
        expected = np.broadcast_to(np.asarray(optimum[name])[None, :, None], result.length.shape)
        np.testing.assert_array_equal(result.episode_return, expected)
        assert np.all(result.success)
        # the return is 100 - (steps - 1) ... - 1: pickup pays 100, every step -1
        np.testing.assert_array_equal(result.length, 100 - expected)
    rows = eval_table(1000, results)
    assert len(rows) == SEEDS * 3 and rows[0].keys() == {
        "step",
        "seed",
        "set",
        "context",
        "return",
        "success",
        "length",
    }
    assert {(r["set"], r["context"]) for r in rows} == {("source", 0), ("source", 1), ("target", 0)}
    assert evaluator.traces == 1


def test_an_env_that_draws_in_its_step_draws_anew_per_episode_and_step():
    # Greedy 'east' on a map where east goes south half the time, from one start: each
    # episode sees its own draws (with one key for every step, as before, every episode of
    # a context drove the same path), and the same ones at every evaluation.
    noise = {"east": {"east": 0.5, "south": 0.5}}
    contexts = get_context_space("obstacles").sample("gn", 1, 0, seed=3, resolution=1,
                                                     stochastic_actions=noise)  # fmt: skip
    setup = make_setup(CONFIG, contexts)[0]
    params = contexts.params("source").replace(
        taxi_start=jnp.asarray([[[0, 0]]], jnp.int32))  # fmt: skip
    arrays = context_arrays(CONFIG, {"source": (contexts.machines("source"), params)})["source"]
    east = setup.env.action_names().index("east")
    q = jax.tree.map(lambda leaf: leaf[0], _params()).q  # one seed's parameters
    head = q["params"]["Dense_2"]
    head = {"kernel": jnp.zeros_like(head["kernel"]),
            "bias": jax.nn.one_hot(east, head["bias"].shape[-1])}  # fmt: skip
    one = Params(q={"params": {**q["params"], "Dense_2": head}})
    visit = jax.jit(lambda key: visit_set(setup, arrays, one, key, 8, 12))
    cells = np.asarray(visit(jax.random.key(5)).inputs.obs)[:, 0, :, :2]  # [T, E, (row, col)]
    paths = {tuple(map(tuple, cells[:, e])) for e in range(8)}
    assert len(paths) > 4, paths  # 8 episodes, all but surely distinct
    assert np.any(cells[1:, :, 0] > cells[:-1, :, 0])  # some steps went south,
    assert np.any(cells[1:, :, 1] > cells[:-1, :, 1])  # some east
    np.testing.assert_array_equal(np.asarray(visit(jax.random.key(5)).inputs.obs)[:, 0, :, :2],
                                  cells)  # fmt: skip
