"""The ``"dense"`` message-passing backend: edges as a receiver x (slot, sender) grid.

A graph's edges become a grid ``[..., N, K * N]``: row ``i`` is a receiver, column
``k * N + j`` the ``k``-th edge ``j -> i`` (``K`` slots hold parallel edges, which ``a | b``
formulas create; ``K`` is 1 when there are none). Gathers are then broadcasts, sums over a
receiver's edges are sums over the last axis and attention is one ``[N, K N] @ [K N, C]``
matmul. The backward pass has no scatter at all: on XLA's CPU backend a scatter-add (the
gradient of ``x[senders]``) runs element by element, and under ``vmap`` over seeds its cost
grows with the seeds, while these reductions and matmuls batch (``docs/gnn.md`` has the
timings).

The grid is built on the host, once per graph bank, by :func:`to_dense` (numpy), and passed to
the GNN as a :class:`DenseGraph`. :class:`DenseEdges` has the interface of
:class:`rmgeco.nn.message_passing.Edges` (``source``, ``target``, ``aggregate``,
``segment_max``, ``softmax``, ``attend``, ``with_self_loops``, ``without_features``), with edge
arrays shaped ``[..., N, K * N, *rest]`` (possibly broadcast: ``source`` gives
``[..., 1, K N, *rest]``, ``target`` ``[..., N, 1, *rest]``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.rm.graph import RMGraph

Array = jax.Array
Dropout = Callable[[Array], Array]
_SOFTMAX_EPS = 1e-16  # as torch_geometric.utils.softmax: a node with no in-edges gets 0


@jax.tree_util.register_dataclass
@dataclass(frozen=True, eq=False)
class DenseGraph:
    """A graph (or a stack of them: any leading axes) with its edges as a dense grid."""

    node_features: Array
    """``[..., N, F]`` float32."""
    node_mask: Array
    """``[..., N]`` bool."""
    edge_mask: Array
    """``[..., N, K * N]`` float32 0/1: entry ``(i, k N + j)`` is the ``k``-th edge ``j -> i``."""
    edge_features: Array
    """``[..., N, K * N, Fe]`` float32 (0 where there is no edge)."""

    @property
    def num_nodes(self) -> int:
        return int(self.node_mask.shape[-1])

    @property
    def slots(self) -> int:
        """``K``: the most parallel edges between one ordered pair of nodes."""
        return int(self.edge_mask.shape[-1]) // self.num_nodes


def to_dense(graph: RMGraph, slots: int = 1) -> DenseGraph:
    """The dense grid of an :class:`RMGraph` (one graph or a stack), on the host.

    Parallel edges ``j -> i`` fill slots 0, 1, ... in edge order; ``K`` is the largest count
    over the whole stack (at least ``slots``: pass the same to banks that must share shapes),
    so every graph of a bank gets the same shape."""
    try:
        senders, receivers = np.asarray(graph.senders), np.asarray(graph.receivers)
        mask, feats = np.asarray(graph.edge_mask, bool), np.asarray(graph.edge_features)
    except jax.errors.TracerArrayConversionError:
        raise ValueError(
            "the dense backend needs its grid built on the host: pass a DenseGraph "
            "(rmgeco.nn.dense_edges.to_dense(graph)) into jitted code, not an RMGraph"
        ) from None
    n, lead = graph.node_mask.shape[-1], mask.shape[:-1]
    flat = [a.reshape(-1, *a.shape[len(lead) :]) for a in (senders, receivers, mask, feats)]
    slot_of = []
    for s, r, m in zip(*flat[:3], strict=True):
        counts: dict[tuple[int, int], int] = {}
        slot = np.zeros(len(m), np.int64)
        for e in np.flatnonzero(m):
            pair = (int(r[e]), int(s[e]))
            slot[e], counts[pair] = counts.get(pair, 0), counts.get(pair, 0) + 1
        slot_of.append(slot)
    k = max([int(slot.max(initial=0)) + 1 for slot in slot_of] + [slots])
    grid_mask = np.zeros((len(slot_of), n, k * n), np.float32)
    grid_feats = np.zeros((len(slot_of), n, k * n, feats.shape[-1]), np.float32)
    for b, (s, r, m, f) in enumerate(zip(*flat, strict=True)):
        real = np.flatnonzero(m)
        columns = slot_of[b][real] * n + s[real]
        grid_mask[b, r[real], columns] = 1.0
        grid_feats[b, r[real], columns] = f[real]
    return DenseGraph(
        node_features=jnp.asarray(graph.node_features, jnp.float32),
        node_mask=jnp.asarray(graph.node_mask, jnp.bool_),
        edge_mask=jnp.asarray(grid_mask.reshape(*lead, n, k * n)),
        edge_features=jnp.asarray(grid_feats.reshape(*lead, n, k * n, feats.shape[-1])),
    )


@dataclass(frozen=True)
class DenseEdges:
    """A :class:`DenseGraph`'s edges with the operations message passing needs."""

    mask: Array
    features: Array | None
    node_mask: Array
    has_self_loops: bool = False
    backend: str = "dense"

    @classmethod
    def from_graph(cls, graph: DenseGraph | RMGraph) -> DenseEdges:
        """The edges of a dense graph (an :class:`RMGraph` is converted on the host)."""
        dense = graph if isinstance(graph, DenseGraph) else to_dense(graph)
        return cls(
            mask=jnp.asarray(dense.edge_mask, jnp.float32),
            features=jnp.asarray(dense.edge_features, jnp.float32),
            node_mask=jnp.asarray(dense.node_mask, jnp.bool_),
        )

    @property
    def num_nodes(self) -> int:
        return int(self.node_mask.shape[-1])

    @property
    def slots(self) -> int:
        return int(self.mask.shape[-1]) // self.num_nodes

    def without_features(self) -> DenseEdges:
        """The same edges for a layer that uses no edge features."""
        return replace(self, features=None)

    def with_self_loops(self) -> DenseEdges:
        """PyG's ``add_self_loops=True`` (as ``Edges.with_self_loops``): the graph's own
        self-loops dropped, one per real node added in slot 0's diagonal with the mean of the
        node's other incoming edges' features. Own self-loops are exactly the diagonals of
        every slot, so slot 0's diagonal is free for the new loops and ``K`` is unchanged."""
        if self.has_self_loops:
            return self
        n, k = self.num_nodes, self.slots
        eye = jnp.eye(n, dtype=jnp.float32)
        keep = self.mask * (1.0 - jnp.tile(eye, (1, k)))
        loops = eye * self.node_mask[..., :, None].astype(jnp.float32)
        loops = jnp.concatenate([loops, jnp.zeros((*loops.shape[:-1], (k - 1) * n))], axis=-1)
        features = None
        if self.features is not None:
            count = keep.sum(axis=-1)
            fill = (
                jnp.einsum("...nm,...nmf->...nf", keep, self.features)
                / jnp.maximum(count, 1.0)[..., None]
            )
            features = jnp.where(loops[..., None] > 0, fill[..., :, None, :], self.features)
        return replace(self, mask=keep + loops, features=features, has_self_loops=True)

    def _tile(self, x: Array, axis: int) -> Array:
        # Sender j's value in every slot's column block (nothing to do with one slot).
        return x if self.slots == 1 else jnp.concatenate([x] * self.slots, axis=axis)

    def source(self, x: Array) -> Array:
        """``x[sender]``: ``[..., N, *rest] -> [..., 1, K N, *rest]`` (broadcasts over
        receivers)."""
        axis = self.mask.ndim - 2  # the node axis of x
        return jnp.expand_dims(self._tile(x, axis), axis)

    def target(self, x: Array) -> Array:
        """``x[receiver]``: ``[..., N, *rest] -> [..., N, 1, *rest]``."""
        return jnp.expand_dims(x, self.mask.ndim - 1)

    def _edge_mask(self, rest: int) -> Array:
        return self.mask.reshape(*self.mask.shape, *(1,) * rest)

    def aggregate(self, messages: Array) -> Array:
        """Sum of the real edges' messages per receiver: ``[..., N, K N, *rest] -> [..., N,
        *rest]``."""
        rest = messages.ndim - self.mask.ndim
        return (messages * self._edge_mask(rest)).sum(axis=self.mask.ndim - 1)

    def segment_max(self, values: Array) -> Array:
        """Max over each receiver's real incoming edges, 0 where there is none."""
        rest = values.ndim - self.mask.ndim
        grid = jnp.where(self._edge_mask(rest) > 0, values, -jnp.inf)
        out = grid.max(axis=self.mask.ndim - 1)
        return jnp.where(jnp.isfinite(out), out, 0.0)

    def _shifted_exp(self, logits: Array) -> Array:
        # The max only keeps exp() in range; it cancels out, so it needs no gradient.
        top = jax.lax.stop_gradient(self.segment_max(logits))
        real = self.mask > 0
        return jnp.where(real, jnp.exp(jnp.where(real, logits - top[..., None], 0.0)), 0.0)

    def softmax(self, logits: Array) -> Array:
        """Softmax of per-edge ``logits`` over each receiver's real incoming edges."""
        weights = self._shifted_exp(logits)
        return weights / (weights.sum(axis=-1, keepdims=True) + _SOFTMAX_EPS)

    def attend(self, logits: Array, values: Array, dropout: Dropout | None = None) -> Array:
        """``out_i = sum_j dropout(alpha_ij) values_j`` with ``alpha = softmax(logits)``:
        logits ``[..., N, K N]``, node values ``[..., N, C]`` -> ``[..., N, C]``; one matmul
        of the weights with the values tiled over the slots."""
        dropout = dropout or (lambda w: w)
        weights = self._shifted_exp(logits)
        out = dropout(weights) @ self._tile(values, values.ndim - 2)
        return out / (weights.sum(axis=-1) + _SOFTMAX_EPS)[..., None]
