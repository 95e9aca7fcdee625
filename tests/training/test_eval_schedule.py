"""The evaluation schedule: dense early, every ``late_eval_interval`` later, independent of
the chunk length (the same evaluations, bit for bit, as chunks of the late interval: against
the shared ``geco_reference`` run, see tests/geco_reference.py)."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

from rmgeco.experiments.metrics import time_to_threshold
from rmgeco.training.train_config import TrainConfig
from tests.geco_reference import run as run_geco_reference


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
@pytest.mark.xdist_group("geco_reference")
def test_evaluations_do_not_depend_on_the_chunk_length(geco_reference) -> None:
    coarse = geco_reference  # chunks of 192 steps, evaluated after each
    assert coarse.config.eval_interval == 192 and coarse.config.total_steps == 384
    fine = dataclasses.replace(coarse.config, eval_interval=96, dense_eval_steps=96,
                               late_eval_interval=192)  # fmt: skip
    dense = run_geco_reference(fine)
    assert sorted({r["step"] for r in dense.eval_rows}) == [0, 96, 288, 384]
    # chunks of 96 steps and chunks of 192 reach the same agents at the steps both evaluate
    same = [r for r in dense.eval_rows if r["step"] in (0, 384)]
    assert same == [r for r in coarse.eval_rows if r["step"] in (0, 384)]
    # the agents themselves, bit for bit (their greedy episodes all time out this early, so
    # the evaluations alone could not tell two agents apart)
    jax.tree.map(np.testing.assert_array_equal, dense.state.agent, coarse.state.agent)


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
