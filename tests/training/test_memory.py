"""A training state that cannot fit is refused before anything is allocated (an oversized
replay buffer made XLA's CPU allocator wait for ever)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import pytest

from rmgeco.algorithms.dqn import DQNConfig
from rmgeco.core.context_sets import make_set
from rmgeco.training.memory import check_fits, memory_bytes, tree_bytes
from rmgeco.training.setup import make_setup
from rmgeco.training.train import Trainer
from rmgeco.training.train_config import TrainConfig

GIB = 2**30


def test_bytes_are_counted_from_shapes_alone() -> None:
    tree = {"buffer": jax.ShapeDtypeStruct((1000, 52), jnp.float32),
            "step": jax.ShapeDtypeStruct((), jnp.int32)}  # fmt: skip
    assert tree_bytes(tree) == 1000 * 52 * 4 + 4
    check_fits(tree, seeds=10, available=2 * 10 * 208_004)  # within the fraction: no error
    with pytest.raises(ValueError) as error:
        check_fits(tree, seeds=10, available=208_004)
    message = str(error.value)
    assert "for 10 seeds" in message and "['buffer'] (1000, 52) float32" in message
    assert "--algo.buffer-size" in message and "--num-seeds" in message
    assert memory_bytes() is not None and memory_bytes() > GIB  # this machine's is read


def test_a_buffer_larger_than_the_machine_is_refused_when_the_trainer_is_built() -> None:
    contexts = make_set("tasks", "water", 1, 0, {}, {}, [{"task": "t1"}, {"task": "t4"}], [])
    algo = DQNConfig(buffer_size=100_000_000, crm_scales_replay=True)  # x 10 rows a step
    config = TrainConfig(algo=algo, abstract_state=True, counterfactual=True,
                         abstract_state_kind="machine_state", num_seeds=2, progress=False)  # fmt: skip
    setup, source, _ = make_setup(config, contexts)
    with pytest.raises(ValueError, match=r"the training state needs \d+\.\d GiB for 2 seeds"):
        Trainer(setup, source)
