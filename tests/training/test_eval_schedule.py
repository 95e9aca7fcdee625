"""The evaluation schedule: dense early, every ``late_eval_interval`` later, independent of
the chunk length (the same evaluations, bit for bit, as chunks of the late interval)."""

from __future__ import annotations

import dataclasses

import pytest

from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.experiments.metrics import time_to_threshold
from rmgeco.training.runner import Runner
from rmgeco.training.setup import make_setup
from rmgeco.training.train_config import TrainConfig


def test_the_schedule_is_dense_early_then_sparse_and_ends_on_the_last_step() -> None:
    config = TrainConfig(total_steps=12_000, eval_interval=250, dense_eval_steps=1_000,
                         late_eval_interval=2_500)  # fmt: skip
    steps = [s for s in range(0, 12_001, 250) if config.is_eval_step(s)]
    assert steps == [0, 250, 500, 750, 1_000, 3_500, 6_000, 8_500, 11_000, 12_000]
    every = TrainConfig(total_steps=1_000, eval_interval=250)  # no late interval: every chunk
    assert [s for s in range(0, 1_001, 250) if every.is_eval_step(s)] == [0, 250, 500, 750, 1_000]
    with pytest.raises(ValueError, match="late_eval_interval=300: None or a multiple of"):
        TrainConfig(total_steps=1_000, eval_interval=250, late_eval_interval=300)
    with pytest.raises(ValueError, match="dense_eval_steps=-1"):
        TrainConfig(dense_eval_steps=-1)


@pytest.mark.slow
@pytest.mark.full_compile
def test_evaluations_do_not_depend_on_the_chunk_length() -> None:
    contexts = get_context_space("obstacles").sample("gn", 2, 1, seed=0, resolution=1)
    small = dataclasses.replace(DEFAULT, buffer_size=512, batch_size=16)
    base = dict(algo=small, num_seeds=2, total_steps=384, eval_episodes=2, progress=False,
                abstract_state=True, reward_shaping=True, geco=True, gnn_depth=1)  # fmt: skip
    coarse = TrainConfig(**base, eval_interval=192)
    fine = TrainConfig(**base, eval_interval=96, dense_eval_steps=96, late_eval_interval=192)

    def evals(config: TrainConfig) -> list[dict]:
        setup, source, sets = make_setup(config, contexts)
        return Runner(setup, source, sets).run(config).eval_rows

    dense = evals(fine)
    assert sorted({r["step"] for r in dense}) == [0, 96, 288, 384]
    # chunks of 96 steps and chunks of 192 reach the same agents at the steps both evaluate
    same = [r for r in dense if r["step"] in (0, 384)]
    assert same == [r for r in evals(coarse) if r["step"] in (0, 384)]


def test_time_to_threshold_resolves_to_the_dense_schedule() -> None:
    config = TrainConfig(total_steps=10_000, eval_interval=250, dense_eval_steps=5_000,
                         late_eval_interval=2_500)  # fmt: skip
    steps = [s for s in range(0, 10_001, 250) if config.is_eval_step(s)]
    assert len(steps) == 21 + 2  # every 250 to 5,000, then 7,500 and 10,000
    # a seed that crosses 0.9 between 1,500 and 1,750 steps, one that crosses after 5,000
    fast = [1.0 if s >= 1_750 else 0.0 for s in steps]
    slow = [1.0 if s >= 6_000 else 0.0 for s in steps]
    tt = time_to_threshold(steps, [fast, slow], 0.9)
    assert tt.steps.tolist() == [1_750.0, 7_500.0]  # at the coarse 2,500 grid: 2,500 and 7,500
