"""The training loop: state shapes, no retrace, rewards stored, GECO gradients, the runner."""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import itertools
import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.rm.compiled import bank_step, make_bank
from rmgeco.rm.shaping import shaped_machine
from rmgeco.training import checkpoint, episodes, train
from rmgeco.training.runner import EarlyStopping, Runner
from rmgeco.training.setup import make_setup
from rmgeco.training.train import ChunkStats, Trainer, seed_keys
from rmgeco.training.train_config import TrainConfig
from tests.compile_flags import two_device_xla_flags
from tests.scripts import ROOT

INTERVAL, CAPACITY, SEEDS = 96, 512, 2
SMALL = dataclasses.replace(DEFAULT, buffer_size=CAPACITY, batch_size=16)


@functools.cache
def contexts(num_source: int = 3):
    """GN on the 4x4 map, walls varying (obstacles), 1x1 sectors: 18-state machines."""
    return get_context_space("obstacles").sample("gn", num_source, 1, seed=0, resolution=1)


def config(**changes) -> TrainConfig:
    base = dict(algo=SMALL, num_seeds=SEEDS, eval_interval=INTERVAL, total_steps=3 * INTERVAL,
                eval_episodes=4, progress=False)  # fmt: skip
    return TrainConfig(**{**base, **changes})


@functools.cache
def trainer(**mods) -> Trainer:
    """A compiled trainer per set of modifications (cached: compiling is the slow part; the
    tests of one trainer share an xdist group, "train_plain" or "train_full_run", so that
    one process compiles it)."""
    setup, source, _ = make_setup(config(**mods), contexts())
    return Trainer(setup, source)


def chunks(trained: Trainer, count: int):
    state = trained.init(seed_keys(trained.setup.config))
    for _ in range(count):
        state, stats = trained.chunk(state)
    return state, stats


FULL = dict(abstract_state=True, reward_shaping=True, geco=True)  # AS + RS + GECO
TWO_LAYERS = dict(**FULL, gnn_depth=2)
"""AS + RS + GECO with two GNN layers, for the tests of what a chunk stores and updates: the
least that has the paper's dropout between layers, and quicker to compile than three."""
VARIANT = dict(abstract_state=True, abstract_state_kind="rm_state", geco=True, geco_frozen=True,
               gnn_layer="gine", gnn_readout="both", gnn_features="paper",
               gnn_depth=1)  # fmt: skip


@functools.cache
def full_run():
    """AS + RS + GECO (two GNN layers): the initial state and the state after two chunks."""
    trained = trainer(**TWO_LAYERS)
    initial = trained.init(seed_keys(trained.setup.config))  # kept: `chunks` makes its own
    return initial, *chunks(trained, 2)


@pytest.mark.slow
@pytest.mark.xdist_group("train_full_run")
def test_train_state_shapes_and_dtypes():
    _, state, stats = full_run()
    storage = state.agent.buffer.storage
    expected = {
        "obs": ((SEEDS, 6), jnp.int32), "context": ((SEEDS,), jnp.int32),
        "rm_state": ((SEEDS,), jnp.int32), "label": ((SEEDS, 18), jnp.bool_),
        "episode_return": ((SEEDS,), jnp.float32), "episode_length": ((SEEDS,), jnp.int32),
        "embeddings": ((SEEDS, 3, 18, 32), jnp.float32), "step": ((), jnp.int32),
    }  # fmt: skip
    for name, (shape, dtype) in expected.items():
        leaf = getattr(state, name)
        assert (leaf.shape, leaf.dtype) == (shape, dtype), name
    assert state.key.shape == (SEEDS,) and jax.dtypes.issubdtype(
        state.key.dtype, jax.dtypes.prng_key
    )
    stored = {
        "obs": ((6,), jnp.int32), "next_obs": ((6,), jnp.int32), "action": ((), jnp.int32),
        "reward": ((), jnp.float32), "terminated": ((), jnp.bool_), "truncated": ((), jnp.bool_),
    }  # fmt: skip
    for name, (shape, dtype) in stored.items():
        leaf = getattr(storage, name)
        assert (leaf.shape, leaf.dtype) == ((SEEDS, CAPACITY, *shape), dtype), name
    extras = {k: (v.shape, v.dtype) for k, v in storage.extras.items()}
    ints, labels = ((SEEDS, CAPACITY), jnp.int32), ((SEEDS, CAPACITY, 18), jnp.bool_)
    assert extras == {"rm": ints, "u": ints, "next_u": ints, "label": labels, "next_label": labels}
    for leaf in jax.tree.leaves((state.agent, state.env_state, stats)):
        assert leaf.shape[0] == SEEDS
    assert set(state.agent.learner.params.embed) == {"params"}  # the GNN's parameters
    assert int(state.step) == 2 * INTERVAL and np.all(
        np.asarray(state.agent.buffer.size) == 2 * INTERVAL
    )


@pytest.mark.xdist_group("train_full_run")
def test_no_retrace_between_chunks():
    trained = trainer(**TWO_LAYERS)
    full_run()
    chunks(trained, 1)
    assert trained.traces == {"init": 1, "chunk": 1}


@pytest.mark.xdist_group("train_plain")
def test_stored_reward_is_the_environment_reward_without_rs():
    state, _ = chunks(trainer(), 2)
    reward = np.asarray(state.agent.buffer.storage.reward)[:, : 2 * INTERVAL]
    terminated = np.asarray(state.agent.buffer.storage.terminated)[:, : 2 * INTERVAL]
    # GN: -1 a step, -1 + 100 on the pickup (the only termination); the original stored 0.
    # Stored times the learning scale (DEFAULT's reward_scale, 0.01).
    expected = np.where(terminated, 99.0, -1.0).astype(np.float32) * np.float32(0.01)
    np.testing.assert_array_equal(reward, expected)
    assert terminated.any()


@pytest.mark.xdist_group("train_full_run")
def test_stored_reward_is_the_shaped_rm_reward_with_rs():
    _, state, _ = full_run()
    machines = contexts().machines("source")
    shaped = make_bank([shaped_machine(m, 0.9) for m in machines])
    extras = jax.tree.map(lambda x: x[:, : 2 * INTERVAL], state.agent.buffer.storage.extras)
    step = jax.vmap(jax.vmap(lambda r, u, label: bank_step(shaped, r, u, label)))
    u_next, reward, _ = step(extras["rm"], extras["u"], extras["next_label"])
    np.testing.assert_array_equal(u_next, extras["next_u"])
    stored = state.agent.buffer.storage.reward[:, : 2 * INTERVAL]
    np.testing.assert_allclose(stored, reward, rtol=1e-6, atol=1e-6)
    assert np.any(np.asarray(stored) < 0) and np.all(np.asarray(stored) <= 1.0 + 1e-6)


def _changed(before, after) -> bool:
    return any(not np.array_equal(a, b) for a, b in zip(jax.tree.leaves(before),
                                                        jax.tree.leaves(after), strict=True))  # fmt: skip


@pytest.mark.xdist_group("train_full_run")
def test_geco_trains_the_gnn_and_geco_frozen_keeps_it():
    initial, state, _ = full_run()
    assert _changed(initial.agent.learner.params.embed, state.agent.learner.params.embed)
    assert _changed(initial.agent.learner.params.q, state.agent.learner.params.q)
    frozen = trainer(**VARIANT)
    start = jax.tree.map(jnp.copy, frozen.init(seed_keys(frozen.setup.config)))
    state, _ = frozen.chunk(jax.tree.map(jnp.copy, start))
    assert not _changed(start.agent.learner.params.embed, state.agent.learner.params.embed)
    assert _changed(start.agent.learner.params.q, state.agent.learner.params.q)
    # rm_state AS is the one-hot of u; the 'both' readout doubles the embedding width
    assert state.embeddings.shape[-1] == 32


@pytest.mark.xdist_group("train_full_run")
def test_target_gnn_runs_without_dropout_and_online_gnn_with_it():
    initial, _, _ = full_run()
    setup, source = trainer(**TWO_LAYERS).setup, trainer(**TWO_LAYERS).contexts
    batch = jax.tree.map(lambda x: x[0, :8], initial.agent.buffer.storage)
    target = jax.tree.map(lambda x: x[0], initial.agent.learner.target_params.embed)
    featurize = train.Featurizer(setup, source)
    deterministic = train.encode_bank(setup, source.graphs, target)
    expected = deterministic[batch.extras["rm"], batch.extras["u"]]
    np.testing.assert_allclose(featurize(target, batch)[0].embedding, expected, rtol=1e-6)
    dropped = featurize(target, batch, dropout_key=jax.random.key(1))[0].embedding
    assert not np.allclose(dropped, expected)
    # DQN's update: the target's embeddings come from the cache, deterministic.
    cached = train.Featurizer(setup, source, deterministic)
    inputs_fn_nodes = cached(target, batch, nodes=cached.target_nodes)[0].embedding
    np.testing.assert_allclose(inputs_fn_nodes, expected, rtol=1e-6)


@pytest.mark.xdist_group("train_plain")
def test_every_episode_draws_its_context_uniformly():
    trained = trainer()
    draw = jax.jit(jax.vmap(lambda k: episodes.new_episode(trained.setup, trained.contexts, k)[2]))
    counts = np.bincount(np.asarray(draw(jax.random.split(jax.random.key(0), 6000))))
    np.testing.assert_allclose(counts / 6000, [1 / 3] * 3, atol=0.03)


def test_a_run_does_not_depend_on_how_many_seeds_run_with_it():
    few, many = seed_keys(config(num_seeds=1)), seed_keys(config(num_seeds=5))
    np.testing.assert_array_equal(jax.random.key_data(few[0]), jax.random.key_data(many[0]))


def test_every_train_config_field_has_a_docstring_and_bad_values_are_refused():
    body = ast.parse(inspect.getsource(TrainConfig)).body[0].body  # type: ignore[attr-defined]
    documented = {
        node.target.id
        for node, after in itertools.pairwise(body)
        if isinstance(node, ast.AnnAssign) and isinstance(after, ast.Expr)
    }
    assert documented == {field.name for field in dataclasses.fields(TrainConfig)}
    with pytest.raises(ValueError, match="multiple of eval_interval"):
        TrainConfig(total_steps=1500, eval_interval=1000)
    with pytest.raises(ValueError, match="geco_frozen needs geco"):
        TrainConfig(geco_frozen=True)
    rs = TrainConfig(reward_shaping=True, geco=True, geco_frozen=True)
    assert rs.learning_reward_scale == 1.0  # RM rewards unscaled
    assert TrainConfig().learning_reward_scale == DEFAULT.reward_scale
    assert rs.modifications == ("RS", "GECOUPT")


def test_early_stopping_counts_from_min_steps_and_stops_each_seed():
    cfg = config(early_stopping_patience=2, early_stopping_min_steps=200)
    early = EarlyStopping.start(2)
    for step, returns in [(0, [-100, -100]), (100, [-100, -50]), (200, [-100, -60]),
                          (300, [-100, -50]), (400, [-90, -70])]:  # fmt: skip
        early.update(cfg, step, np.asarray(returns, float))
    # seed 0: no gain at 100 (< min_steps, not counted), 200 and 300: stop at 300;
    # seed 1: best at 100, no gain at 200, 300 (equal is not better): stop at 300
    np.testing.assert_array_equal(early.stop_step, [300, 300])
    np.testing.assert_array_equal(early.best_step, [400, 100])
    assert early.all_stopped()


@functools.cache
def runner() -> Runner:
    setup, source, sets = make_setup(config(), contexts(), ("source", "target"))
    return Runner(setup, source, sets, trainer=trainer())  # shares the compiled chunk


@pytest.mark.slow
@pytest.mark.xdist_group("train_plain")
def test_runner_resumes_from_its_checkpoint_like_an_uninterrupted_run(tmp_path):
    straight = runner().run(config())
    first = runner().run(config(total_steps=2 * INTERVAL, checkpoint_dir=str(tmp_path),
                                checkpoint_interval=INTERVAL))  # fmt: skip
    assert int(first.state.step) == 2 * INTERVAL
    resumed = runner().run(config(checkpoint_dir=str(tmp_path), resume=True))
    leaves = lambda r: jax.tree.leaves(jax.tree.map(  # noqa: E731
        lambda x: jax.random.key_data(x) if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)
        else x, (r.state, r.best_params)))  # fmt: skip
    for a, b in zip(leaves(straight), leaves(resumed), strict=True):
        np.testing.assert_array_equal(a, b)
    timeless = lambda rows: [{k: v for k, v in r.items() if k != "sps"} for r in rows]  # noqa: E731
    assert resumed.eval_rows == straight.eval_rows
    assert timeless(resumed.train_rows) == timeless(straight.train_rows)  # sps: wall time
    # The resumed run made one chunk, its first: a rate with the compile in it, never 0.
    assert straight.timings["rate_includes_compile"] == 0 < straight.timings["steps_per_second"]
    assert resumed.timings["rate_includes_compile"] == 1 and resumed.timings["steps_per_second"] > 0
    steps = sorted({row["step"] for row in straight.eval_rows})
    assert steps == [0, INTERVAL, 2 * INTERVAL, 3 * INTERVAL]
    rows = [r for r in straight.eval_rows if r["step"] == 0]
    assert len(rows) == SEEDS * 4  # 3 source contexts and 1 target context per seed
    assert {r["set"] for r in rows} == {"source", "target"}
    assert runner().trainer.traces == {"init": 1, "chunk": 1} and runner().evaluator.traces == 1


@pytest.mark.xdist_group("train_plain")
def test_runner_stops_early_when_no_seed_improves_and_saves_its_tables(tmp_path):
    results = runner().run(config(total_steps=30 * INTERVAL, early_stopping_patience=1,
                                  early_stopping_min_steps=0))  # fmt: skip
    final = int(results.state.step)
    assert final < 30 * INTERVAL and results.early.all_stopped()
    assert np.all(results.early.stop_step <= final)
    results.save(tmp_path)
    assert (tmp_path / "eval.csv").read_text().startswith("step,seed,set,context,return")
    assert {p.name for p in tmp_path.iterdir()} == {"eval.csv", "train.csv", "summary.json"}
    with pytest.raises(ValueError, match="LOOP_FIELDS"):
        runner().run(config(eval_episodes=5))


@pytest.mark.xdist_group("train_plain")
def test_chunk_stats_count_finished_episodes():
    _, stats = chunks(trainer(), 1)
    host = jax.tree.map(np.asarray, stats)
    assert isinstance(stats, ChunkStats) and np.all(host.updates == INTERVAL // 4)
    assert np.all(host.successes <= host.episodes) and np.all(host.length_sum <= INTERVAL + 100)


@pytest.mark.slow
@pytest.mark.full_compile  # two programs, the same bits
def test_episode_starts_under_a_cond_equal_starting_them_every_step():
    # The chunk starts new episodes only on steps where some seed finished one; the
    # reference starts them every step and keeps them where done (the loop before). With
    # learning off the two must agree bit for bit.
    quiet = dataclasses.replace(SMALL, learning_starts=10**6)
    steps = 4 * INTERVAL  # long enough for every seed to end an episode (<= 100 steps)
    seeds = 4 * jax.local_device_count()  # several per device: their episodes end apart
    setup, source, _ = make_setup(
        config(
            algo=quiet, eval_interval=steps, total_steps=steps, num_seeds=seeds, **FULL, gnn_depth=1
        ),  # one GNN layer: the episode starts' embeddings, less to compile
        contexts(),
    )
    trained = Trainer(setup, source)
    axes = train.state_axes(trained.init(seed_keys(setup.config)))
    acting = jax.vmap(lambda s, st: train.env_step(setup, source, s, st), (axes, 0),
                      (axes, 0, 0, 0))  # fmt: skip
    start = jax.vmap(lambda e, d, k: episodes.start_episodes(setup, source, e, d, k))

    def body(carry, _):
        state, stats, finished = carry
        state, stats, done, keys = acting(state, stats)
        going = (state.obs, state.env_state, state.context, state.rm_state, state.label)
        obs, env_state, context, u, label = start(going, done, keys)
        state = state.replace(obs=obs, env_state=env_state, context=context, rm_state=u,
                              label=label, step=state.step + 1)  # fmt: skip
        return (state, stats, finished + done), None

    @jax.jit
    def reference(state):
        zeros = jax.vmap(lambda _: ChunkStats.zeros())(jnp.arange(seeds))
        return jax.lax.scan(body, (state, zeros, jnp.zeros(seeds, int)), length=steps)[0]

    expected, expected_stats, finished = reference(trained.init(seed_keys(setup.config)))
    state, stats = trained.chunk(trained.init(seed_keys(setup.config)))
    assert np.all(np.asarray(finished) > 0)  # episodes did end (and restart) in the chunk
    fields = ("agent", "env_state", "obs", "context", "rm_state", "label", "episode_return",
              "episode_length", "step")  # fmt: skip
    for name in fields:
        jax.tree.map(np.testing.assert_array_equal, getattr(state, name), getattr(expected, name))
    jax.tree.map(np.testing.assert_array_equal, stats, expected_stats)
    np.testing.assert_array_equal(jax.random.key_data(state.key), jax.random.key_data(expected.key))


def device_runs(seeds: int) -> tuple[bool, list]:
    """Whether a run of ``seeds`` seeds is split over the devices, and the actions its buffer
    holds after one chunk (a chunk from its checkpoint must not retrace). Plain DQN: how
    seeds split does not depend on the inputs (GECO runs split in the studies of
    tests/test_experiments.py), and the test takes 0.75 of its GECO form's time."""
    cfg = TrainConfig(algo=dataclasses.replace(DEFAULT, buffer_size=256), num_seeds=seeds,
                      eval_interval=64, total_steps=64, progress=False)  # fmt: skip
    trained = Trainer(*make_setup(cfg, contexts())[:2])
    state, _ = trained.chunk(trained.init(seed_keys(cfg)))
    actions = np.asarray(state.agent.buffer.storage.action).tolist()
    data = checkpoint.to_bytes(state)
    state, _ = trained.chunk(checkpoint.from_bytes(trained.init(seed_keys(cfg)), data))
    assert trained.traces["chunk"] == 1, trained.traces  # a restored state does not retrace
    return trained.sharded, actions


def two_and_one_device_runs() -> list:
    """:func:`device_runs` of 3 seeds on this process's devices (2 or more), then of 2 on
    one."""
    runs = [device_runs(3)]
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(jax, "local_device_count", lambda: 1)
        runs.append(device_runs(2))
    return runs


@pytest.mark.slow
def test_seeds_split_over_two_host_devices_give_the_same_runs():
    # Quick compile suffices: what is compared are actions, drawn from the keys (epsilon ~1).
    if jax.local_device_count() >= 2:  # as under make test
        runs = two_and_one_device_runs()
    else:  # a process of its own, with two host devices
        env = {**os.environ, "XLA_FLAGS": two_device_xla_flags()}
        code = (
            "import json, tests.training.test_train as t; "
            "print(json.dumps(t.two_and_one_device_runs()))"
        )
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=True, cwd=ROOT)  # fmt: skip
        runs = json.loads(done.stdout.splitlines()[-1])
    (padded, three), (single, two) = runs
    assert padded and not single
    # 3 seeds on 2 devices run as 4: the 4th repeats the 3rd bit for bit.
    assert len(three) == 4 and three[3] == three[2] and len(two) == 2
    # epsilon is ~1 in the first chunk: the actions follow the keys, seed by seed, whatever
    # the devices and however many seeds run beside them.
    assert three[:2] == two


def _learn(mods: dict, steps: int):
    """DEFAULT preset, GN 4x4, one obstacles context, 2 seeds: greedy success per eval."""
    single = get_context_space("obstacles").sample("gn", 1, 0, seed=0, resolution=1)
    cfg = TrainConfig(algo=DEFAULT, num_seeds=2, eval_interval=5_000, total_steps=steps,
                      eval_episodes=10, progress=False, **mods)  # fmt: skip
    setup, source, sets = make_setup(cfg, single, ("source",))
    rows = Runner(setup, source, sets).run().eval_rows
    success = np.zeros((steps // 5_000 + 1, 2))
    for row in rows:
        success[row["step"] // 5_000, row["seed"]] = row["success"]
    return success  # [evaluations, seeds]


@pytest.mark.slow  # quick compile: 22 s against 28 s at the default level (2026-12-24, alone)
def test_default_as_rs_geco_learns_grid_navigation_on_every_seed():
    # Both seeds reach 1.0 by 10,000 steps (2026-12-24; 0.8 at 5,000): 20,000 leaves margin.
    success = _learn(FULL, 20_000)
    assert np.all(success[-2:] >= 0.9), success  # the last two evaluations, every seed


@pytest.mark.slow
@pytest.mark.full_compile  # run-bound: the default level is quicker overall
def test_default_plain_dqn_beats_a_random_policy():
    # A random policy succeeds in about 0.48 of 100-step episodes on this map (issue 4).
    # Plain DQN's greedy policy is not reliable on every seed (docs/agent.md, presets).
    success = _learn({}, 60_000)
    assert success[0].max() == 0.0 and success.max(axis=0).mean() > 0.48, success
