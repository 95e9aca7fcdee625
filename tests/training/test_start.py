"""Starting a run from trained agents (transfer): the loaded agents are the ones evaluated."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.training.runner import Runner
from rmgeco.training.setup import make_setup
from rmgeco.training.start import StartFrom
from rmgeco.training.train_config import TrainConfig


@pytest.mark.slow
def test_a_run_started_from_the_best_agents_evaluates_as_they_did() -> None:
    """Same evaluator and keys, so step 0 of the new run repeats each seed's best evaluation;
    with GECO the acting embeddings come from the loaded GNN."""
    contexts = get_context_space("obstacles").sample("gn", 2, 0, seed=0, resolution=None)
    config = TrainConfig(algo=dataclasses.replace(DEFAULT, buffer_size=512), num_seeds=3,
                         eval_interval=300, total_steps=900, eval_episodes=3, geco=True,
                         gnn_depth=1, gnn_hidden=16,
                         abstract_state=True, reward_shaping=True, progress=False)  # fmt: skip
    setup, source, sets = make_setup(config, contexts, ("source",))
    runner = Runner(setup, source, sets)
    first = runner.run()
    second = runner.run(start=StartFrom(first.best_params))
    for seed in range(3):
        best = int(first.early.best_step[seed])
        then = [(r["context"], r["return"], r["length"]) for r in first.eval_rows
                if r["seed"] == seed and r["step"] == best]  # fmt: skip
        now = [(r["context"], r["return"], r["length"]) for r in second.eval_rows
               if r["seed"] == seed and r["step"] == 0]  # fmt: skip
        assert now == then
    fresh = [r["return"] for r in first.eval_rows if r["step"] == 0]
    assert np.mean([r["return"] for r in second.eval_rows if r["step"] == 0]) >= np.mean(fresh)
