"""Readouts: a reward machine's embedding from its node embeddings.

``"current"`` is the row of the current RM state (the paper's default), ``"mean"`` the mean of
the real nodes' rows (its Fig. 8), ``"both"`` the two concatenated. ``"successors"`` is the
current row followed by one row per way out of the state (up, down, left, right: the mean
of the successors that lie that way, 0 where none does), read with the machine's
:func:`rmgeco.rm.graph.successor_weights`: a policy can then read which way each
successor lies, and learn "move towards the successor nearer the goal" once for every
machine, where the current row alone leaves it to tell machines apart. :func:`readout` reads one
graph or a batch of them; :func:`gather_readout` reads per-sample rows out of a whole bank's
node embeddings, computed once per batch (``RMEncoder.encode_nodes`` on the stacked bank).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from rmgeco.nn.message_passing import check_choice

Array = jax.Array
ArrayLike = jax.typing.ArrayLike
READOUTS = ("current", "mean", "both", "successors")
SUCCESSOR_WAYS = 4
"""Rows the ``successors`` readout adds (:data:`rmgeco.rm.graph.SUCCESSOR_SLOTS`)."""

__all__ = [
    "READOUTS",
    "SUCCESSOR_WAYS",
    "gather_readout",
    "masked_mean",
    "readout",
    "readout_width",
]


def masked_mean(node_embeddings: Array, node_mask: ArrayLike) -> Array:
    """Mean of the real nodes' rows: ``[..., N, D], [..., N] -> [..., D]``."""
    weights = jnp.asarray(node_mask, node_embeddings.dtype)
    total = jnp.einsum("...nd,...n->...d", node_embeddings, weights)
    return total / jnp.maximum(weights.sum(axis=-1), 1.0)[..., None]


def readout_width(mode: str, node_width: int) -> int:
    """The width of a readout of nodes ``node_width`` wide."""
    check_choice("readout", mode, READOUTS)
    return node_width * {"current": 1, "mean": 1, "both": 2, "successors": 1 + SUCCESSOR_WAYS}[mode]


def _with_successors(current: Array, weights: Array, nodes: Array) -> Array:
    """``current`` then the ways' rows: ``weights [..., 4, N]`` over ``nodes [..., N, D]``."""
    ways = jnp.einsum("...kn,...nd->...kd", weights, nodes)
    return jnp.concatenate([current, ways.reshape(*ways.shape[:-2], -1)], axis=-1)


def _need_weights(mode: str, successors: ArrayLike | None) -> None:
    if mode == "successors" and successors is None:
        raise ValueError("readout 'successors' needs the machines' successor weights "
                         "(rmgeco.rm.graph.successor_weights)")  # fmt: skip


def readout(
    node_embeddings: Array,
    node_mask: ArrayLike,
    state: ArrayLike,
    mode: str = "current",
    successors: ArrayLike | None = None,
) -> Array:
    """A graph's (or a batch's) embedding from its node embeddings ``[..., N, D]``.

    ``"current"``: the row of RM state ``state`` (int ``[...]``); ``"mean"``: the mean of the
    real nodes' rows; ``"both"``: the two concatenated (``[..., 2 D]``); ``"successors"``:
    the current row and its four ways' (``[..., 5 D]``; ``successors``: the graph's
    ``successor_weights`` ``[..., N, 4, N]``)."""
    check_choice("readout", mode, READOUTS)
    _need_weights(mode, successors)
    index = jnp.asarray(state, jnp.int32)[..., None, None]
    current = jnp.take_along_axis(node_embeddings, index, axis=-2)[..., 0, :]
    if mode == "current":
        return current
    if mode == "successors":
        weights = jnp.take_along_axis(jnp.asarray(successors), index[..., None], axis=-3)
        return _with_successors(current, weights[..., 0, :, :], node_embeddings)
    mean = masked_mean(node_embeddings, node_mask)
    return mean if mode == "mean" else jnp.concatenate([current, mean], axis=-1)


def gather_readout(
    bank_embeddings: Array,
    bank_node_mask: ArrayLike,
    rm_id: ArrayLike,
    state: ArrayLike,
    mode: str = "current",
    successors: ArrayLike | None = None,
) -> Array:
    """Per-sample embeddings ``[..., D]`` from a bank's node embeddings ``[R, N, D]`` (one
    ``encode_nodes`` call on the stacked bank): rows ``(rm_id, state)`` (int ``[...]``
    each); for ``"mean"`` each graph's mean is computed once, not once per sample;
    ``"successors"`` needs the bank's ``successor_weights`` ``[R, N, 4, N]``."""
    check_choice("readout", mode, READOUTS)
    _need_weights(mode, successors)
    rm_id, state = jnp.asarray(rm_id, jnp.int32), jnp.asarray(state, jnp.int32)
    current = bank_embeddings[rm_id, state]
    if mode == "current":
        return current
    if mode == "successors":
        weights = jnp.asarray(successors)[rm_id, state]
        return _with_successors(current, weights, bank_embeddings[rm_id])
    mean = masked_mean(bank_embeddings, bank_node_mask)[rm_id]
    return mean if mode == "mean" else jnp.concatenate([current, mean], axis=-1)
