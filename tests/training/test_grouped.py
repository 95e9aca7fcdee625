"""Seeds with their own contexts in one program (``make_grouped_setup``): each seed's run is
the run it would have alone on its group's contexts, bit for bit."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from rmgeco.algorithms.qlearning import QLearningConfig
from rmgeco.core.context_sets import make_set
from rmgeco.training.runner import Runner
from rmgeco.training.setup import make_grouped_setup, make_setup
from rmgeco.training.train_config import TrainConfig


def _office(*tasks: str):
    return make_set("tasks", "office", 1, 0, {}, {}, [{"task": t} for t in tasks], [])


def _config(num_seeds: int = 4) -> TrainConfig:
    return TrainConfig(algo=QLearningConfig(), counterfactual=True, num_seeds=num_seeds,
                       total_steps=2_000, eval_interval=1_000, eval_episodes=1,
                       context_order="round_robin", progress=False)  # fmt: skip


def _table(results) -> np.ndarray:
    return np.asarray(jax.tree.leaves(results.state.agent.params)[0])


def test_each_seed_runs_its_own_group_as_it_would_alone() -> None:
    groups = [_office("t1", "t2"), _office("t2", "t1")]  # the same tasks in another turn
    setup, arrays, sets = make_grouped_setup(_config(), groups)
    assert arrays.per_seed and arrays.num_contexts == 2
    together = Runner(setup, arrays, sets).run()
    rows = {(r["seed"], r["step"], r["context"]): r for r in together.eval_rows}
    for g, group in enumerate(groups):
        alone = Runner(*make_setup(_config(), group, ("source",))).run()
        own = slice(2 * g, 2 * g + 2)  # seeds 2g and 2g + 1 run group g
        np.testing.assert_array_equal(_table(together)[own], _table(alone)[own])
        other = slice(2 - 2 * g, 4 - 2 * g)
        assert not np.array_equal(_table(together)[other], _table(alone)[other])
        for row in alone.eval_rows:
            if row["seed"] // 2 == g:
                got = rows[(row["seed"], row["step"], row["context"])]
                assert (got["return"], got["length"]) == (row["return"], row["length"])


def test_groups_must_split_the_seeds_evenly_and_pad_alike() -> None:
    with pytest.raises(ValueError, match="num_seeds=3: a multiple of the 2 context groups"):
        make_grouped_setup(_config(3), [_office("t1"), _office("t2")])
    with pytest.raises(ValueError, match="as many contexts"):
        make_grouped_setup(_config(), [_office("t1"), _office("t1", "t2")])
