"""Checkpoints: exact round trips, atomic writes, and resuming bit for bit."""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import struct

from rmgeco.training import checkpoint
from rmgeco.training.train import seed_keys
from tests.training.test_train import TWO_LAYERS, trainer


class Holder(struct.PyTreeNode):
    values: dict
    key: jax.Array
    nothing: None = None


def _leaves(tree) -> list[np.ndarray]:
    unkeyed = jax.tree.map(
        lambda x: (
            jax.random.key_data(x) if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key) else x
        ),
        tree,
    )
    return [np.asarray(leaf) for leaf in jax.tree.leaves(unkeyed)]


def _assert_identical(a, b) -> None:
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for x, y in zip(_leaves(a), _leaves(b), strict=True):
        assert x.dtype == y.dtype and x.shape == y.shape
        np.testing.assert_array_equal(x, y)


def test_round_trip_keeps_values_dtypes_and_typed_keys(tmp_path):
    tree = Holder(
        values={"f": jnp.linspace(0, 1, 7, dtype=jnp.float32), "b": jnp.array([True, False]),
                "i": jnp.arange(3, dtype=jnp.int32), "s": jnp.float32(np.pi)},
        key=jax.random.split(jax.random.key(3), 4),
    )  # fmt: skip
    checkpoint.save(tmp_path / "c.msgpack", tree)
    like = jax.tree.map(jnp.zeros_like, tree.values)
    restored = checkpoint.restore(
        tmp_path / "c.msgpack", Holder(like, jax.random.split(jax.random.key(0), 4))
    )
    _assert_identical(tree, restored)
    assert jax.dtypes.issubdtype(restored.key.dtype, jax.dtypes.prng_key)
    # the restored key draws what the original draws
    np.testing.assert_array_equal(
        jax.random.uniform(restored.key[1]), jax.random.uniform(tree.key[1])
    )


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "c.msgpack"
    checkpoint.write_bytes_atomic(path, b"old")

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        checkpoint.write_bytes_atomic(path, b"new")
    assert path.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["c.msgpack"]


@pytest.mark.xdist_group("train_full_run")  # the trainer of tests/training/test_train.py
def test_resumed_run_continues_bit_for_bit(tmp_path):
    """AS + RS + GECO: 2 chunks straight vs 1 chunk, save, load, 1 chunk; every leaf equal
    (parameters, optimizer, buffer, env states, RM states, keys, step)."""
    trained = trainer(**TWO_LAYERS)
    keys = seed_keys(trained.setup.config)
    straight, _ = trained.chunk(trained.chunk(trained.init(keys))[0])
    half, _ = trained.chunk(trained.init(keys))
    checkpoint.save(tmp_path / "run.msgpack", half)
    del half  # nothing of the first process survives but the file
    restored = checkpoint.restore(tmp_path / "run.msgpack", trained.init(keys))
    resumed, _ = trained.chunk(restored)
    _assert_identical(straight, resumed)
    assert int(resumed.step) == 2 * trained.setup.config.eval_interval
    assert trained.traces["chunk"] == 1  # restored leaves do not retrace the chunk
