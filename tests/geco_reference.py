"""One small AS+RS+GECO run, shared by the tests that compare the floats of another program
with its own (machines padded beyond their sizes; chunks of another length). Such tests
compile at XLA's default level (:mod:`tests.compile_flags`), so the run is made at that
level too, once per test process (the ``geco_reference`` fixture)."""

from __future__ import annotations

import dataclasses

from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.core.contexts import ContextSet
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.training.results import Results
from rmgeco.training.runner import Runner
from rmgeco.training.setup import Shapes, make_setup
from rmgeco.training.train_config import TrainConfig

CONFIG = TrainConfig(algo=dataclasses.replace(DEFAULT, buffer_size=512, batch_size=16),
                     num_seeds=2, total_steps=384, eval_interval=192, eval_episodes=2,
                     abstract_state=True, reward_shaping=True, geco=True, gnn_depth=1,
                     progress=False)  # fmt: skip
"""Two chunks of 192 steps, evaluated after each (and at step 0)."""


def contexts() -> ContextSet:
    """GN 4x4, two source contexts and one target, at the 1x1 resolution (18-state machines)."""
    return get_context_space("obstacles").sample("gn", 2, 1, seed=0, resolution=1)


def run(config: TrainConfig = CONFIG, shapes: Shapes | None = None) -> Results:
    """``config`` trained on :func:`contexts`, machines padded to ``shapes`` if given."""
    setup, source, sets = make_setup(config, contexts(), shapes=shapes)
    return Runner(setup, source, sets).run()
