"""The last training episodes (the reward-machine literature's published metric): the ring
by hand, its table, and a run whose rows agree with its training episodes."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.algorithms.qlearning import QLearningConfig
from rmgeco.core.context_sets import make_set
from rmgeco.experiments.learning_scores import optimal_rates
from rmgeco.training.recent import RecentEpisodes, recent_table
from rmgeco.training.runner import train
from rmgeco.training.train_config import TrainConfig


def test_the_ring_keeps_the_last_episodes_in_order_and_each_contexts_best() -> None:
    recent = RecentEpisodes.empty(3, num_contexts=2)
    recent = recent.record(jnp.bool_(False), jnp.int32(1), jnp.float32(9.0))  # not ended
    assert int(recent.next) == 0 and np.all(np.asarray(recent.context) == -1)
    recent = recent.record(jnp.bool_(True), jnp.int32(1), jnp.float32(0.5))
    # Three envs at once, the middle one still running: written in env order
    recent = recent.record(jnp.asarray([True, False, True]), jnp.asarray([0, 1, 0]),
                           jnp.asarray([0.25, 7.0, 0.1]))  # fmt: skip
    np.testing.assert_allclose(recent.rate, [0.5, 0.25, 0.1])
    np.testing.assert_array_equal(recent.context, [1, 0, 0])
    recent = recent.record(jnp.bool_(True), jnp.int32(0), jnp.float32(0.0))  # overwrites 0.5
    np.testing.assert_array_equal(recent.context, [0, 0, 0])
    assert int(recent.next) == 1
    np.testing.assert_allclose(recent.best, [0.25, 0.5])  # the best stays when it leaves


def test_the_table_counts_and_averages_each_contexts_last_episodes() -> None:
    recent = RecentEpisodes.empty(4, num_contexts=3)
    for context, rate in ((0, 0.2), (0, 0.4), (1, 0.1)):
        recent = recent.record(jnp.bool_(True), jnp.int32(context), jnp.float32(rate))
    batched = RecentEpisodes(*(jnp.asarray(x)[None] for x in (recent.rate, recent.context,
                                                             recent.next, recent.best)))  # fmt: skip
    rows = recent_table(500, batched)
    assert [(r["context"], r["episodes"]) for r in rows] == [(0, 2), (1, 1), (2, 0)]
    assert rows[0]["rate"] == pytest.approx(0.3) and rows[0]["best_rate"] == pytest.approx(0.4)
    assert rows[2]["rate"] is None and rows[2]["best_rate"] is None
    assert all(r["step"] == 500 and r["seed"] == 0 for r in rows)


def test_a_runs_rows_hold_its_training_episodes() -> None:
    office = make_set("tasks", "office", 1, 0, {}, {}, [{"task": "t1"}, {"task": "t2"}], [])
    config = TrainConfig(algo=QLearningConfig(), counterfactual=True, total_steps=4_000,
                         eval_interval=2_000, eval_episodes=1, num_seeds=2, progress=False,
                         context_order="round_robin", recent_episodes=100_000)  # fmt: skip
    results = train(config, office, eval_sets=("source",))
    optimal = optimal_rates(office)
    assert {r["step"] for r in results.episode_rows} == {2_000, 4_000}
    for seed in (0, 1):
        ended = sum(r["episodes"] for r in results.train_rows if r["seed"] == seed)
        mine = [r for r in results.episode_rows if r["seed"] == seed and r["step"] == 4_000]
        assert sum(r["episodes"] for r in mine) == ended  # the ring holds them all
        for row in mine:  # never better than the optimum (t1: 1 / 15 steps, t2: 1 / 29)
            best = row["best_rate"]
            assert best is None or best <= optimal[row["context"]] + 1e-9
    rewarded = [r for r in results.episode_rows if r["best_rate"]]
    assert rewarded, "CRM learns t1 and t2 within 4,000 steps"


def test_a_resumed_run_keeps_its_last_episodes(tmp_path) -> None:
    office = make_set("tasks", "office", 1, 0, {}, {}, [{"task": "t1"}], [])
    config = TrainConfig(algo=QLearningConfig(), total_steps=2_000, eval_interval=1_000,
                         eval_episodes=1, num_seeds=2, progress=False, recent_episodes=5)  # fmt: skip
    straight = train(config, office, eval_sets=("source",))
    folder = str(tmp_path / "checkpoint")
    half = dataclasses.replace(config, total_steps=1_000, checkpoint_dir=folder)
    train(half, office, eval_sets=("source",))
    resumed = train(dataclasses.replace(config, checkpoint_dir=folder, resume=True), office,
                    eval_sets=("source",))  # fmt: skip
    assert resumed.episode_rows == straight.episode_rows
    assert {r["step"] for r in resumed.episode_rows} == {1_000, 2_000}
