"""Edges of dense padded graphs and the per-edge and per-receiver operations that message
passing layers share (gathers, sums, maxes, softmax, attention), in two backends.

``"segment"``: indexing and ``jax.ops.segment_sum`` / ``segment_max`` over receivers
(``num_segments`` = batch x N); ``"incidence"``: one-hot ``[M, N]`` incidence matrices.
Padded edges (``edge_mask`` False) get weight 0 in every sum, are left out of every max and
get no attention. See `rmgeco.nn.gnn` for the layers and the timings behind the default.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import jax
import jax.numpy as jnp

from rmgeco.nn.dense_edges import DenseEdges, DenseGraph
from rmgeco.rm.graph import RMGraph

Array = jax.Array
ArrayLike = jax.typing.ArrayLike
Dropout = Callable[[Array], Array]
BACKENDS = ("segment", "incidence", "dense")
_SOFTMAX_EPS = 1e-16  # as torch_geometric.utils.softmax: a node with no in-edges gets 0
_LETTERS = "abcdefgh"  # einsum names for trailing axes


def check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    """A clear error for an option outside its allowed values."""
    if value not in allowed:
        raise ValueError(f"{name} {value!r}; allowed: {', '.join(map(repr, allowed))}")


def make_edges(graph: RMGraph | DenseGraph, backend: str = "segment") -> Edges | DenseEdges:
    """The edges of ``graph`` for ``backend``. A :class:`DenseGraph` always gives the dense
    backend; an :class:`RMGraph` with ``backend="dense"`` is converted on the host (so not
    inside ``jit``: convert the bank once with ``to_dense`` and pass that)."""
    check_choice("backend", backend, BACKENDS)
    if isinstance(graph, DenseGraph) or backend == "dense":
        return DenseEdges.from_graph(graph)
    return Edges.from_graph(graph, backend)


@dataclass(frozen=True)
class Edges:
    """A graph's (or a batch's) edges with the gathers and scatters message passing needs.

    Shapes: ``senders``, ``receivers``, ``mask`` (float 0/1) are ``[..., M]``; ``features``
    ``[..., M, Fe]`` or None (layers then use no edge features); ``node_mask`` ``[..., N]``.
    Node arrays passed in are ``[..., N, *rest]``, edge arrays ``[..., M, *rest]``.
    """

    senders: Array
    receivers: Array
    mask: Array
    features: Array | None
    node_mask: Array
    backend: str = "segment"
    has_self_loops: bool = False

    @classmethod
    def from_graph(cls, graph: RMGraph, backend: str = "segment") -> Edges:
        """The graph's edges (batched when the graph is); backend "segment" or "incidence"
        (:func:`make_edges` also gives the dense one)."""
        check_choice("backend", backend, BACKENDS[:2])
        return cls(
            senders=jnp.asarray(graph.senders, jnp.int32),
            receivers=jnp.asarray(graph.receivers, jnp.int32),
            mask=jnp.asarray(graph.edge_mask, jnp.float32),
            features=jnp.asarray(graph.edge_features, jnp.float32),
            node_mask=jnp.asarray(graph.node_mask, jnp.bool_),
            backend=backend,
        )

    @property
    def num_nodes(self) -> int:
        return int(self.node_mask.shape[-1])

    @property
    def _lead(self) -> tuple[int, ...]:
        return tuple(self.mask.shape[:-1])

    def without_features(self) -> Edges:
        """The same edges for a layer that uses no edge features."""
        return replace(self, features=None)

    def with_self_loops(self) -> Edges:
        """PyG's ``add_self_loops=True``: drop the graph's own self-loops, add one per real
        node whose feature is the mean of the node's other incoming edges' features (0 for
        none: PyG's ``fill_value="mean"``). Returns ``self`` if that was done already."""
        if self.has_self_loops:
            return self
        keep = self.mask * (self.senders != self.receivers)
        loops = jnp.broadcast_to(jnp.arange(self.num_nodes, dtype=jnp.int32), self.node_mask.shape)
        features = None
        if self.features is not None:
            kept = replace(self, mask=keep)
            count = kept.aggregate(keep)
            fill = kept.aggregate(self.features) / jnp.maximum(count, 1.0)[..., None]
            features = jnp.concatenate([self.features, fill], axis=-2)
        return replace(
            self,
            senders=jnp.concatenate([self.senders, loops], axis=-1),
            receivers=jnp.concatenate([self.receivers, loops], axis=-1),
            mask=jnp.concatenate([keep, self.node_mask.astype(jnp.float32)], axis=-1),
            features=features,
            has_self_loops=True,
        )

    def source(self, x: Array) -> Array:
        """``x[senders]``: ``[..., N, *rest] -> [..., M, *rest]``."""
        return self._gather(x, self.senders)

    def target(self, x: Array) -> Array:
        """``x[receivers]``: ``[..., N, *rest] -> [..., M, *rest]``."""
        return self._gather(x, self.receivers)

    def aggregate(self, messages: Array) -> Array:
        """Sum of the real edges' messages per receiver: ``[..., M, *rest] -> [..., N, *rest]``."""
        rest = messages.shape[len(self._lead) + 1 :]
        messages = messages * self._expand(self.mask, rest)
        if self.backend == "incidence":
            axes = _LETTERS[: len(rest)]
            return jnp.einsum(
                f"...mn,...m{axes}->...n{axes}", self._one_hot(self.receivers), messages
            )
        rows = jax.ops.segment_sum(
            messages.reshape(-1, *rest), self._flat(self.receivers), self._size
        )
        return rows.reshape(*self._lead, self.num_nodes, *rest)

    def segment_max(self, values: Array) -> Array:
        """Max over each receiver's real incoming edges, 0 where there is none."""
        rest = values.shape[len(self._lead) + 1 :]
        real = self._expand(self.mask, rest) > 0
        if self.backend == "incidence":
            incoming = self._expand(self._incoming(), rest)
            grid = jnp.where(incoming, jnp.expand_dims(values, len(self._lead) + 1), -jnp.inf)
            out = grid.max(axis=len(self._lead))
        else:
            masked = jnp.where(real, values, -jnp.inf).reshape(-1, *rest)
            out = jax.ops.segment_max(masked, self._flat(self.receivers), self._size)
            out = out.reshape(*self._lead, self.num_nodes, *rest)
        return jnp.where(jnp.isfinite(out), out, 0.0)

    def softmax(self, logits: Array) -> Array:
        """Softmax of per-edge ``logits`` over each receiver's real incoming edges (PyG's
        ``softmax(alpha, index)``); masked edges get 0."""
        weights = self._shifted_exp(logits)
        return weights / (self.target(self.aggregate(weights)) + _SOFTMAX_EPS)

    def attend(self, logits: Array, values: Array, dropout: Dropout | None = None) -> Array:
        """``out_i = sum_j dropout(alpha_ij) values_j``, ``alpha = softmax(logits)`` over the
        real edges ``j -> i``: logits ``[..., M]``, node values ``[..., N, C]`` -> ``[..., N, C]``.

        Computed as ``sum_j dropout(w_ij) v_j / (sum_j w_ij + eps)`` with ``w = exp(logit -
        max)``: PyG's result (dropout is a per-edge scale) with no per-edge normalisation to
        gather. Incidence backend: the weights fill a receiver x edge grid that, times the
        sender incidence, is an ``[N, N]`` attention matrix on the node values."""
        dropout = dropout or (lambda w: w)
        if self.backend == "segment":
            weights = self._shifted_exp(logits)
            out = self.aggregate(dropout(weights)[..., None] * self.source(values))
            return out / (self.aggregate(weights) + _SOFTMAX_EPS)[..., None]
        incoming = self._incoming()
        grid = jnp.where(incoming, logits[..., None], -jnp.inf)  # [..., M, N]
        top = jax.lax.stop_gradient(grid.max(axis=-2, keepdims=True))
        top = jnp.where(jnp.isfinite(top), top, 0.0)
        weights = jnp.where(incoming, jnp.exp(jnp.where(incoming, grid - top, 0.0)), 0.0)
        attention = jnp.einsum("...mn,...mj->...nj", dropout(weights), self._one_hot(self.senders))
        return (attention @ values) / (weights.sum(axis=-2) + _SOFTMAX_EPS)[..., None]

    def _shifted_exp(self, logits: Array) -> Array:
        """``exp(logit - the receiver's max logit)`` on real edges (at most 1), 0 on masked."""
        # The max only keeps exp() in range; it cancels out, so it needs no gradient.
        top = jax.lax.stop_gradient(self.segment_max(logits))
        real = self._expand(self.mask, logits.shape[len(self._lead) + 1 :]) > 0
        # Masked edges' logits are arbitrary: zero them before exp() so they cannot overflow.
        return jnp.where(real, jnp.exp(jnp.where(real, logits - self.target(top), 0.0)), 0.0)

    def _gather(self, x: Array, index: Array) -> Array:
        rest = x.shape[len(self._lead) + 1 :]
        if self.backend == "incidence":
            axes = _LETTERS[: len(rest)]
            return jnp.einsum(f"...mn,...n{axes}->...m{axes}", self._one_hot(index), x)
        return x.reshape(-1, *rest)[self._flat(index)].reshape(*index.shape, *rest)

    def _expand(self, edge_array: Array, rest: tuple[int, ...]) -> Array:
        return edge_array.reshape(*edge_array.shape, *(1,) * len(rest))

    def _one_hot(self, index: Array) -> Array:
        return jax.nn.one_hot(index, self.num_nodes, dtype=jnp.float32)

    def _incoming(self) -> Array:
        """``[..., M, N]``: True where the edge is real and enters the node."""
        return (self._one_hot(self.receivers) * self.mask[..., None]) > 0

    @property
    def _size(self) -> int:
        return math.prod(self._lead) * self.num_nodes

    def _flat(self, index: Array) -> Array:
        """Node indices into the batch's nodes laid end to end (graph b's start at b * N)."""
        offsets = jnp.arange(math.prod(self._lead), dtype=jnp.int32) * self.num_nodes
        return (index + offsets.reshape(*self._lead, 1)).reshape(-1)
