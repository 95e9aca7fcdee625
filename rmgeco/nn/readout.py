"""Readouts: a reward machine's embedding from its node embeddings.

``"current"`` is the row of the current RM state (the paper's default), ``"mean"`` the mean of
the real nodes' rows (its Fig. 8), ``"both"`` the two concatenated. :func:`readout` reads one
graph or a batch of them; :func:`gather_readout` reads per-sample rows out of a whole bank's
node embeddings, computed once per batch (``RMEncoder.encode_nodes`` on the stacked bank).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from rmgeco.nn.message_passing import check_choice

Array = jax.Array
ArrayLike = jax.typing.ArrayLike
READOUTS = ("current", "mean", "both")

__all__ = ["READOUTS", "gather_readout", "masked_mean", "readout"]


def masked_mean(node_embeddings: Array, node_mask: ArrayLike) -> Array:
    """Mean of the real nodes' rows: ``[..., N, D], [..., N] -> [..., D]``."""
    weights = jnp.asarray(node_mask, node_embeddings.dtype)
    total = jnp.einsum("...nd,...n->...d", node_embeddings, weights)
    return total / jnp.maximum(weights.sum(axis=-1), 1.0)[..., None]


def readout(
    node_embeddings: Array, node_mask: ArrayLike, state: ArrayLike, mode: str = "current"
) -> Array:
    """A graph's (or a batch's) embedding from its node embeddings ``[..., N, D]``.

    ``"current"``: the row of RM state ``state`` (int ``[...]``); ``"mean"``: the mean of the
    real nodes' rows; ``"both"``: the two concatenated (``[..., 2 D]``)."""
    check_choice("readout", mode, READOUTS)
    index = jnp.asarray(state, jnp.int32)[..., None, None]
    current = jnp.take_along_axis(node_embeddings, index, axis=-2)[..., 0, :]
    if mode == "current":
        return current
    mean = masked_mean(node_embeddings, node_mask)
    return mean if mode == "mean" else jnp.concatenate([current, mean], axis=-1)


def gather_readout(
    bank_embeddings: Array,
    bank_node_mask: ArrayLike,
    rm_id: ArrayLike,
    state: ArrayLike,
    mode: str = "current",
) -> Array:
    """Per-sample embeddings ``[..., D]`` from a bank's node embeddings ``[R, N, D]`` (one
    ``encode_nodes`` call on the stacked bank): rows ``(rm_id, state)`` (int ``[...]``
    each); for ``"mean"`` each graph's mean is computed once, not once per sample."""
    check_choice("readout", mode, READOUTS)
    rm_id, state = jnp.asarray(rm_id, jnp.int32), jnp.asarray(state, jnp.int32)
    current = bank_embeddings[rm_id, state]
    if mode == "current":
        return current
    mean = masked_mean(bank_embeddings, bank_node_mask)[rm_id]
    return mean if mode == "mean" else jnp.concatenate([current, mean], axis=-1)
