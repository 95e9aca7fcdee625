"""Uniform replay buffer as JAX arrays: pure functions, ``jit``- and ``vmap``-safe.

A :class:`ReplayBuffer` is a pytree: ``storage`` holds every field of the transition pytree
with a leading ``[capacity]`` axis, ``index`` is the next write slot and ``size`` the number of
filled slots. A batch of seeds is a buffer with one more leading axis (``jax.vmap(init)``...).

Built on flashbax (``flashbax.buffers.trajectory_buffer``, the functional core of its item
buffer): it was checked to work under ``jax.vmap`` over seeds with nested pytree transitions
(``tests/agents/test_buffer.py``), so its sampling and batched-write index arithmetic is
reused; the per-step :func:`add` is a plain in-place update (see there). It is
wrapped rather than exposed because flashbax stores ``[add_batch=1, time, ...]`` arrays and
fixes the sample batch size when the buffer object is built; here the storage is plain
``[capacity, ...]`` (what checkpoints and the train loop see) and ``batch_size`` is an argument.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flashbax.buffers import trajectory_buffer as fbx
from flax import struct


class Transition(struct.PyTreeNode):
    """One step of experience; every field may carry leading batch axes.

    ``obs`` and ``next_obs`` are any pytree (an array, a mixed-observation dict, or the
    agent's ``Inputs``); ``extras`` is any pytree of per-transition data the train loop needs
    again at update time (RM state, RM id, abstract state...), ``None`` when there is none.
    """

    obs: Any
    action: jax.Array
    reward: jax.Array
    next_obs: Any
    terminated: jax.Array
    truncated: jax.Array
    extras: Any = None


class ReplayBuffer(struct.PyTreeNode):
    """Ring buffer of transitions: ``storage`` leaves are ``[capacity, ...]``."""

    storage: Any
    index: jax.Array
    size: jax.Array

    @property
    def capacity(self) -> int:
        """Number of slots (static: read from the storage's shape)."""
        return int(jax.tree.leaves(self.storage)[0].shape[0])


def _to_flashbax(buffer: ReplayBuffer) -> fbx.TrajectoryBufferState:
    # flashbax keeps a leading add-batch axis of 1 (a free reshape under jit).
    return fbx.TrajectoryBufferState(
        experience=jax.tree.map(lambda leaf: leaf[None], buffer.storage),
        current_index=buffer.index,
        is_full=buffer.size >= buffer.capacity,
    )


def init(example: Any, capacity: int) -> ReplayBuffer:
    """An empty buffer for transitions shaped like ``example`` (one unbatched transition)."""
    storage = jax.tree.map(
        lambda leaf: jnp.zeros((capacity, *jnp.shape(leaf)), jnp.asarray(leaf).dtype), example
    )
    return ReplayBuffer(storage=storage, index=jnp.int32(0), size=jnp.int32(0))


def add_batch(buffer: ReplayBuffer, transitions: Any) -> ReplayBuffer:
    """Write ``transitions`` (leading axis n <= capacity) after the last write, wrapping around."""
    count = jax.tree.leaves(transitions)[0].shape[0]
    state = fbx.add(_to_flashbax(buffer), jax.tree.map(lambda leaf: leaf[None], transitions))
    return ReplayBuffer(
        storage=jax.tree.map(lambda leaf: leaf[0], state.experience),
        index=state.current_index.astype(jnp.int32),
        size=jnp.minimum(buffer.size + count, buffer.capacity).astype(jnp.int32),
    )


def add(buffer: ReplayBuffer, transition: Any) -> ReplayBuffer:
    """Write one (unbatched) transition, overwriting the oldest once the buffer is full.

    One ``dynamic_update_slice`` per leaf, which XLA does in place. (Going through
    ``add_batch`` (flashbax's add) made XLA copy the whole storage on every step when a
    device held one seed: 27 steps/s instead of ~17,000 with the paper's 1e6 slots.)"""
    storage = jax.tree.map(
        lambda store, leaf: jax.lax.dynamic_update_index_in_dim(
            store, jnp.asarray(leaf, store.dtype), buffer.index, 0
        ),
        buffer.storage,
        transition,
    )
    return ReplayBuffer(
        storage=storage,
        index=(buffer.index + 1) % buffer.capacity,
        size=jnp.minimum(buffer.size + 1, buffer.capacity).astype(jnp.int32),
    )


def add_if(buffer: ReplayBuffer, transition: Any, valid: jax.Array) -> ReplayBuffer:
    """:func:`add` where ``valid`` (a bool scalar); otherwise the buffer unchanged (the slot
    is rewritten with what it held, in place)."""
    stored = jax.tree.map(lambda store: store[buffer.index], buffer.storage)
    written = add(buffer, jax.tree.map(lambda new, old: jnp.where(valid, new, old), transition,
                                       stored))  # fmt: skip
    return written.replace(
        index=jnp.where(valid, written.index, buffer.index),
        size=jnp.where(valid, written.size, buffer.size),
    )


def sample(buffer: ReplayBuffer, key: jax.Array, batch_size: int) -> Any:
    """``batch_size`` transitions drawn uniformly, with replacement, from the filled slots.

    Sampling an empty buffer returns slot 0's zeros: callers start learning after at least
    one ``add`` (the train loop adds before it updates).
    """
    batch = fbx.sample(_to_flashbax(buffer), key, batch_size, sequence_length=1, period=1)
    return jax.tree.map(lambda leaf: leaf[:, 0], batch.experience)


def add_valid(buffer: ReplayBuffer, transitions: Any, valid: jax.Array) -> ReplayBuffer:
    """Write the rows of ``transitions`` (leading axis K <= capacity) where ``valid``, in
    order, after the last write; the buffer advances by their count.

    The K slots after the write index are all written (a fixed-shape scatter): the valid
    rows first, then copies of the first valid row, which the next writes overwrite (until
    then they may be sampled once the buffer is full: duplicates of real experience, never
    invalid rows). ``valid`` must hold somewhere."""
    count = valid.shape[0]
    order = jnp.argsort(~valid, stable=True)  # valid rows first, in their order
    taken = jnp.sum(valid).astype(jnp.int32)
    rows = jnp.where(jnp.arange(count) < taken, order, order[0])
    slots = (buffer.index + jnp.arange(count)) % buffer.capacity
    storage = jax.tree.map(
        lambda store, leaf: store.at[slots].set(jnp.asarray(leaf, store.dtype)[rows]),
        buffer.storage,
        transitions,
    )
    return ReplayBuffer(
        storage=storage,
        index=(buffer.index + taken) % buffer.capacity,
        size=jnp.minimum(buffer.size + taken, buffer.capacity).astype(jnp.int32),
    )
