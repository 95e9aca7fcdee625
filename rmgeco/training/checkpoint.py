"""Checkpoints: any pytree (a whole TrainState: parameters, optimizer, replay buffer, env
states, PRNG keys, step) saved and restored exactly, with flax's msgpack serialization.

Typed PRNG keys have no msgpack form, so they are saved as their raw ``key_data`` (uint32)
and wrapped again on restore, with the implementation of the key in ``like``. Leaves come
back with the saved dtypes and values, bit for bit, placed as ``like``'s are (e.g. seeds
split over devices; numpy where ``like`` has numpy), so a run resumed from a checkpoint
continues exactly like one that was never stopped, without retracing its chunk. Writes are atomic (a
temporary file beside the target, then ``os.replace``): a crash never leaves half a file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

from rmgeco import atomic

CHECKPOINT, HISTORY = "checkpoint.msgpack", "history.json"
"""File names of a run's checkpoint (the state) and its tables so far, in its folder."""


def _is_key(leaf: Any) -> bool:
    return hasattr(leaf, "dtype") and jax.dtypes.issubdtype(leaf.dtype, jax.dtypes.prng_key)


def _without_keys(tree: Any) -> Any:
    return jax.tree.map(lambda leaf: jax.random.key_data(leaf) if _is_key(leaf) else leaf, tree)


def to_bytes(tree: Any) -> bytes:
    """The pytree as msgpack bytes (keys as their raw data; arrays fetched to the host)."""
    host = jax.tree.map(np.asarray, _without_keys(tree))
    return serialization.to_bytes(host)


def from_bytes(like: Any, data: bytes) -> Any:
    """The pytree saved in ``data``, with the structure of ``like`` (same shapes and dtypes;
    its key leaves give the key implementation to wrap the raw key data with)."""
    restored = serialization.from_bytes(_without_keys(like), data)

    def rekey(template: Any, leaf: Any) -> Any:
        if _is_key(template):
            leaf = jax.random.wrap_key_data(jnp.asarray(leaf), impl=jax.random.key_impl(template))
        # Place each leaf as the template's is (e.g. seeds split over devices): jit keys its
        # cache on input shardings, so host arrays would retrace the chunk.
        if isinstance(template, jax.Array):
            return jax.device_put(leaf, template.sharding)
        return leaf

    return jax.tree.map(rekey, like, restored)


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """:func:`rmgeco.atomic.write_bytes_atomic`, creating the folder first."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    atomic.write_bytes_atomic(path, data)


def save(path: str | os.PathLike[str], tree: Any) -> None:
    """Save a pytree to ``path`` atomically."""
    write_bytes_atomic(path, to_bytes(tree))


def restore(path: str | os.PathLike[str], like: Any) -> Any:
    """The pytree saved at ``path``, structured like ``like`` (see :func:`from_bytes`)."""
    return from_bytes(like, Path(path).read_bytes())


def save_run(folder: str | os.PathLike[str], tree: Any, history: dict[str, list[dict]]) -> None:
    """A run's checkpoint: ``history`` (tables of rows, each with a ``step``) as JSON, then
    ``tree`` (whose ``tree["train"].step`` is the step reached). The tables are written
    first: rows past the checkpoint's step are dropped on restore, so an interruption
    between the two writes loses nothing."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(folder / HISTORY, (json.dumps(history) + "\n").encode())
    save(folder / CHECKPOINT, tree)


def restore_run(folder: str | os.PathLike[str], like: Any) -> tuple[Any, dict[str, list[dict]]]:
    """The ``(tree, history)`` saved by :func:`save_run`, rows cut at the tree's step."""
    folder = Path(folder)
    tree = restore(folder / CHECKPOINT, like)
    step = int(tree["train"].step)
    history = json.loads((folder / HISTORY).read_text())
    return tree, {name: [r for r in rows if r["step"] <= step] for name, rows in history.items()}
