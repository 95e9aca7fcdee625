"""Seeds and host devices: per-seed keys, padding to the devices, and ``shard_map`` over them.

A run's seeds are a leading axis of every batched array. With more than one local device the
seed axis is split over them (no communication: each device runs its own seeds); when the
devices do not divide the seed count the run is padded with copies of the last seed's key,
which repeat that seed bit for bit and are dropped from results.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
from jax.sharding import PartitionSpec

from rmgeco.training.train_config import TrainConfig


def seed_keys(config: TrainConfig) -> jax.Array:
    """One key per seed: run i's key is ``fold_in(key(config.seed), i)``, whatever the count."""
    root = jax.random.key(config.seed)
    return jax.vmap(jax.random.fold_in, (None, 0))(root, jnp.arange(config.num_seeds))


def run_seeds(num_seeds: int) -> int:
    """Seeds a run actually trains: ``num_seeds`` rounded up to a multiple of the local
    devices, so that every device gets the same number."""
    devices = jax.local_device_count()
    return -(-num_seeds // devices) * devices


def pad_seeds(keys: jax.Array, count: int) -> jax.Array:
    """``keys`` with copies of the last one appended up to ``count``."""
    extra = count - keys.shape[0]
    return keys if extra <= 0 else jnp.concatenate([keys, jnp.repeat(keys[-1:], extra)])


def seed_parallel(fn: Callable, in_axes: Any, out_axes: Any, num_seeds: int) -> Callable:
    """``fn`` (already batched over seeds) split over the local devices with ``shard_map``
    when there are several and they divide ``num_seeds`` (:func:`run_seeds` makes them);
    ``fn`` itself otherwise.
    ``in_axes`` / ``out_axes``: 0 for seed-batched parts, None for shared ones."""
    devices = jax.local_device_count()
    if devices == 1 or num_seeds % devices:
        return fn
    # Auto axes: jit moves inputs (made on one device, or read from a checkpoint) to the mesh.
    mesh = jax.make_mesh((devices,), ("seed",), axis_types=(jax.sharding.AxisType.Auto,))

    def specs(axes: Any) -> Any:
        return jax.tree.map(
            lambda axis: PartitionSpec() if axis is None else PartitionSpec("seed"),
            axes,
            is_leaf=lambda axis: axis is None,
        )

    # No collectives: each device runs its own seeds. Without the varying-axes check, values
    # made inside (zeros, the shared step) need no casts to match seed-varying ones.
    return jax.shard_map(
        fn, mesh=mesh, in_specs=specs(in_axes), out_specs=specs(out_axes), check_vma=False
    )
