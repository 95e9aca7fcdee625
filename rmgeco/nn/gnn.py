"""Message passing on dense padded graphs with edge features: GAT, GATv2, GINE, and the encoder.

Every function here works on one :class:`rmgeco.rm.graph.RMGraph` (``node_features[N, F]``,
``edge_features[M, Fe]``, ...) or on a stack of them (any leading batch axes, as made by
:func:`rmgeco.rm.graph.stack_graphs`): no ``vmap`` is needed. Edges are directed: messages
flow from ``senders`` to ``receivers``.

Masking. Padded edges (``edge_mask`` False; they join node 0 to node 0) get weight 0 in every
sum, are left out of every max and get no attention. Padded nodes (``node_mask`` False) are
the endpoints of no real edge, so they cannot reach a real node; the encoder also zeroes their
rows after every layer, so they never count in a mean either.

Backends. Three interchangeable ways do the per-edge gathers (``x[senders]``) and
per-receiver sums and maxes: ``"segment"``, indexing and ``jax.ops.segment_sum`` /
``segment_max`` over receivers (``num_segments`` = batch x N); ``"incidence"``, one-hot
``[M, N]`` incidence matrices; and ``"dense"`` (:mod:`rmgeco.nn.dense_edges`), a receiver x
(slot, sender) grid built once on the host, with no scatter in the backward pass.
``"segment"`` is the fastest for one graph bank; ``"dense"`` is what training uses, many
seeds at once under ``vmap`` (``docs/gnn.md`` has the timings).

Why heads are a Python loop: XLA's CPU reductions are about ten times slower on an array with
a size-1 axis (measured with jax 0.10: summing ``[10, 80, 1, 32]`` over its last axis takes
~100 us, ``[10, 80, 32]`` ~10 us), and every broadcast over a ``heads`` axis of size 1 becomes
such a reduction in the backward pass. So per-head arrays have no heads axis at all.

Once per batch. The GNN runs once per batch over a bank's graphs (``encode_nodes`` on the
stacked bank gives ``[R, N, D]``), and each sample then gathers its rows by
``(rm id, state)`` with :func:`rmgeco.nn.readout.gather_readout`, rather than running the GNN
once per sample.
"""

from __future__ import annotations

from collections.abc import Callable

import flax.linen as nn
import jax
import jax.numpy as jnp

from rmgeco.nn.dense_edges import DenseEdges, DenseGraph
from rmgeco.nn.dropout import HashDropout
from rmgeco.nn.message_passing import BACKENDS, Edges, check_choice, make_edges
from rmgeco.nn.readout import READOUTS, readout, readout_width
from rmgeco.rm.graph import RMGraph

Array = jax.Array
ArrayLike = jax.typing.ArrayLike
Dropout = Callable[[Array], Array]
AnyEdges = Edges | DenseEdges
AnyGraph = RMGraph | DenseGraph
LAYERS = ("gat", "gatv2", "gine")
EDGE_FEATURES_IN = ("first", "all", "none")
DROPOUT_IMPLS = ("threefry", "hash")
SKIPS = ("none", "residual")
_glorot = nn.initializers.glorot_uniform()


def _merge_heads(per_head: list[Array], concat: bool) -> Array:
    """Heads' outputs ``[..., N, C]`` concatenated (``[..., N, H * C]``) or averaged."""
    if len(per_head) == 1:
        return per_head[0]
    return jnp.concatenate(per_head, axis=-1) if concat else jnp.stack(per_head).mean(axis=0)


def _add_bias(layer: nn.Module, out: Array) -> Array:
    if not layer.use_bias:  # type: ignore[attr-defined]
        return out
    return out + layer.param("bias", nn.initializers.zeros, (out.shape[-1],))


def _dropout(rate: float, deterministic: bool) -> Dropout:
    drop = nn.Dropout(rate)
    return lambda w: drop(w, deterministic=deterministic)


class GATLayer(nn.Module):
    """PyTorch Geometric's ``GATConv`` with ``edge_dim`` (Velickovic et al. 2018).

    Per head, with ``h = W x`` (no bias) and edge features ``e``:

        alpha_ij = softmax_j( LeakyReLU( a_src . h_j + a_dst . h_i + a_edge . W_e e_ij ) )
        out_i    = sum_j alpha_ij h_j + b

    the softmax over the edges ``j -> i`` into ``i``; heads concatenated (``concat``) or
    averaged; LeakyReLU slope ``negative_slope`` (0.2). With ``add_self_loops`` (PyG's
    default) the graph's own self-loops are dropped and one per node is added, whose edge
    feature is the mean of the node's incoming ones (:meth:`Edges.with_self_loops`).
    ``dropout`` is on the attention weights, as PyG's. The edge term is used when
    ``edges.features`` is not None. Parameters are PyG's, its weights transposed: ``lin``
    ``[F, H * C]``, ``att_src`` / ``att_dst`` / ``att_edge`` ``[H, C]``, ``lin_edge``
    ``[Fe, H * C]``, ``bias``.
    """

    features: int
    heads: int = 1
    concat: bool = True
    negative_slope: float = 0.2
    dropout: float = 0.0
    add_self_loops: bool = True
    use_bias: bool = True

    @nn.compact
    def __call__(self, x: Array, edges: AnyEdges, deterministic: bool = True) -> Array:
        edges = edges.with_self_loops() if self.add_self_loops else edges
        size, width, c = (self.heads, self.features), self.heads * self.features, self.features
        h = x @ self.param("lin", _glorot, (x.shape[-1], width))
        att_src, att_dst = (
            self.param("att_src", _glorot, size),
            self.param("att_dst", _glorot, size),
        )
        edge_scores = None
        if edges.features is not None:
            lin_edge = self.param("lin_edge", _glorot, (edges.features.shape[-1], width))
            att_edge = self.param("att_edge", _glorot, size)
            # a_edge . W_e e = (W_e^T a_edge) . e: fold the attention into the kernel, so no
            # [M, H * C] array is made.
            folded = jnp.einsum("fhc,hc->fh", lin_edge.reshape(-1, self.heads, c), att_edge)
            edge_scores = edges.features @ folded
        drop, per_head = _dropout(self.dropout, deterministic), []
        for k in range(self.heads):
            h_k = h[..., k * c : (k + 1) * c]
            logits = edges.source(h_k @ att_src[k]) + edges.target(h_k @ att_dst[k])
            if edge_scores is not None:
                logits = logits + edge_scores[..., k]
            logits = nn.leaky_relu(logits, self.negative_slope)
            per_head.append(edges.attend(logits, h_k, drop))
        return _add_bias(self, _merge_heads(per_head, self.concat))


class GATv2Layer(nn.Module):
    """PyTorch Geometric's ``GATv2Conv`` with ``edge_dim`` (Brody et al. 2022).

    Per head, with ``W_l`` (sources) and ``W_r`` (targets), both with bias, and ``W_e``
    (no bias):

        alpha_ij = softmax_j( a . LeakyReLU( W_l x_j + W_r x_i + W_e e_ij ) )
        out_i    = sum_j alpha_ij W_l x_j + b

    that is ``a . LeakyReLU(W [x_i || x_j || e_ij])``: the attention vector comes after the
    nonlinearity ("dynamic" attention). Self-loops, heads and dropout as :class:`GATLayer`;
    ``share_weights`` uses one matrix for ``W_l`` and ``W_r``. Parameters: ``lin_l``,
    ``lin_r`` (Dense), ``lin_edge`` ``[Fe, H * C]``, ``att`` ``[H, C]``, ``bias``.
    """

    features: int
    heads: int = 1
    concat: bool = True
    negative_slope: float = 0.2
    dropout: float = 0.0
    add_self_loops: bool = True
    use_bias: bool = True
    share_weights: bool = False

    @nn.compact
    def __call__(self, x: Array, edges: AnyEdges, deterministic: bool = True) -> Array:
        edges = edges.with_self_loops() if self.add_self_loops else edges
        width, c = self.heads * self.features, self.features
        lin_l = nn.Dense(width, self.use_bias, kernel_init=_glorot, name="lin_l")
        lin_r = (
            lin_l
            if self.share_weights
            else nn.Dense(width, self.use_bias, kernel_init=_glorot, name="lin_r")
        )
        h_l, h_r = lin_l(x), lin_r(x)
        pair = edges.source(h_l) + edges.target(h_r)  # [..., M, H * C]
        if edges.features is not None:
            pair = pair + edges.features @ self.param(
                "lin_edge", _glorot, (edges.features.shape[-1], width)
            )
        hidden = nn.leaky_relu(pair, self.negative_slope)
        att = self.param("att", _glorot, (self.heads, self.features))
        drop, per_head = _dropout(self.dropout, deterministic), []
        for k in range(self.heads):
            logits = hidden[..., k * c : (k + 1) * c] @ att[k]
            per_head.append(edges.attend(logits, h_l[..., k * c : (k + 1) * c], drop))
        return _add_bias(self, _merge_heads(per_head, self.concat))


class GINELayer(nn.Module):
    """PyTorch Geometric's ``GINEConv`` with ``edge_dim`` (Hu et al. 2020):

        out_i = MLP( (1 + eps) x_i + sum_j ReLU( x_j + Lin(e_ij) ) )

    over the edges ``j -> i`` as they are (no self-loops added: the machine's own stay).
    ``Lin`` (Dense with bias, ``lin``) maps edge features to the input width; without edge
    features the message is ``ReLU(x_j)`` (GIN). The MLP is ``Dense(features) -> ReLU ->
    Dense(features)`` (``mlp_0``, ``mlp_1``). ``eps`` is a constant, or a parameter starting
    there with ``train_eps``.
    """

    features: int
    eps: float = 0.0
    train_eps: bool = False

    @nn.compact
    def __call__(self, x: Array, edges: AnyEdges, deterministic: bool = True) -> Array:
        del deterministic  # no dropout inside; the signature matches the attention layers
        messages = edges.source(x)
        if edges.features is not None:
            messages = messages + nn.Dense(x.shape[-1], name="lin")(edges.features)
        eps = (
            self.param("eps", nn.initializers.constant(self.eps), ())
            if self.train_eps
            else self.eps
        )
        hidden = (1.0 + eps) * x + edges.aggregate(nn.relu(messages))
        hidden = nn.relu(nn.Dense(self.features, name="mlp_0")(hidden))
        return nn.Dense(self.features, name="mlp_1")(hidden)


class RMEncoder(nn.Module):
    """Reward-machine graph encoder: ``depth`` message-passing layers, then a readout.

    The defaults are the paper's network: ``GATConv(F, 32, edge_dim) -> dropout 0.5 -> ReLU
    -> GATConv(32, 32) -> dropout -> ReLU -> GATConv(32, 32)``, one head, the current state's
    node as readout. Between layers (not after the last): dropout of rate ``dropout``
    (active only when ``deterministic=False``; it needs a ``"dropout"`` rng), then
    ``activation``. With ``heads > 1`` attention layers concatenate their heads except the
    last, which averages them, so the node width is ``hidden[-1]`` (the readout's is twice
    that for ``"both"``). ``hidden``: one width for every layer, or one per layer.
    ``edge_features_in``: ``"first"`` (the paper: only the first layer has ``edge_dim``),
    ``"all"`` or ``"none"``. To use only some feature columns, slice the graph's arrays
    first (e.g. ``replace(graph, edge_features=graph.edge_features[..., 1:2])`` for the
    paper's one shaped-reward feature). ``backend``: ``"segment"``, ``"incidence"`` or
    ``"dense"`` (pass a :class:`rmgeco.nn.dense_edges.DenseGraph` inside ``jit``).
    ``dropout_impl``: ``"threefry"`` (``nn.Dropout``) or ``"hash"``
    (:class:`rmgeco.nn.dropout.HashDropout`: the same distribution, far cheaper on CPU).
    ``skip``: ``"none"`` (the paper's), or ``"residual"``: a layer whose output is as wide
    as its input reads its input layer-normalised and adds its output (after the dropout
    and activation) to it, ``x + f(LayerNorm(x))`` (pre-norm, as in Transformers: without
    the norm, GINE's sums grow several-fold a layer), so a stack as deep as the machine's
    diameter carries the first layers' features through; the output is layer-normalised
    too (``norm_out``: the residual sum's scale grows with depth, 8 GINE layers gave node
    embeddings of norm 40-80 against 1.3-1.5 for the paper's 3 GAT layers, and DQN then
    learnt nothing).
    """

    layer: str = "gat"
    depth: int = 3
    hidden: int | tuple[int, ...] = 32
    heads: int = 1
    dropout: float = 0.5
    attention_dropout: float = 0.0
    activation: Callable[[Array], Array] = nn.relu
    readout: str = "current"
    edge_features_in: str = "first"
    backend: str = "segment"
    dropout_impl: str = "threefry"
    skip: str = "none"

    @property
    def widths(self) -> tuple[int, ...]:
        """Each layer's output width (per head for the attention layers)."""
        widths = (self.hidden,) * self.depth if isinstance(self.hidden, int) else tuple(self.hidden)
        if len(widths) != self.depth or self.depth < 1:
            raise ValueError(
                f"hidden {self.hidden} does not give one width per layer of depth {self.depth}"
            )
        return widths

    @property
    def output_dim(self) -> int:
        """Width of the readout."""
        return readout_width(self.readout, self.widths[-1])

    def setup(self) -> None:
        check_choice("layer", self.layer, LAYERS)
        check_choice("readout", self.readout, READOUTS)
        check_choice("edge_features_in", self.edge_features_in, EDGE_FEATURES_IN)
        check_choice("backend", self.backend, BACKENDS)
        check_choice("dropout_impl", self.dropout_impl, DROPOUT_IMPLS)
        check_choice("skip", self.skip, SKIPS)
        last = self.depth - 1
        self.layers = [self._make_layer(width, i == last) for i, width in enumerate(self.widths)]
        if self.skip == "residual":  # one norm per layer that can add to its input
            self.norms = [nn.LayerNorm(name=f"norm_{i}") for i in range(1, self.depth)
                          if self.widths[i - 1] == self.widths[i]]  # fmt: skip
            self.norm_out = nn.LayerNorm(name="norm_out")
        drop = HashDropout if self.dropout_impl == "hash" else nn.Dropout
        self.between = drop(self.dropout)

    def _make_layer(self, width: int, last: bool) -> nn.Module:
        if self.layer == "gine":
            return GINELayer(width)
        kind = GATLayer if self.layer == "gat" else GATv2Layer
        return kind(width, heads=self.heads, concat=not last, dropout=self.attention_dropout)

    def encode_nodes(self, graph: AnyGraph, deterministic: bool = True) -> Array:
        """Every node's embedding, ``[..., N, D]``; padded nodes' rows are 0. Call it once on
        a stacked bank and gather rows with :func:`rmgeco.nn.readout.gather_readout`."""
        edges = make_edges(graph, self.backend)
        if self.layer != "gine":  # built once here, shared by the attention layers
            edges = edges.with_self_loops()
        real = edges.node_mask[..., None]
        x = jnp.asarray(graph.node_features, jnp.float32)
        norms = iter(self.norms if self.skip == "residual" else [])
        for i, layer in enumerate(self.layers):
            with_features = self.edge_features_in == "all" or (
                self.edge_features_in == "first" and i == 0
            )
            residual = self.skip == "residual" and i > 0 and self.widths[i - 1] == self.widths[i]
            layer_in = next(norms)(x) if residual else x
            out = layer(layer_in, edges if with_features else edges.without_features(),
                        deterministic)  # fmt: skip
            if i < self.depth - 1:
                out = self.activation(self.between(out, deterministic=deterministic))
            x = jnp.where(real, x + out if residual else out, 0.0)
        if self.skip == "residual":
            x = jnp.where(real, self.norm_out(x), 0.0)
        return x

    def __call__(
        self, graph: AnyGraph, state: ArrayLike, deterministic: bool = True,
        successors: ArrayLike | None = None,
    ) -> Array:  # fmt: skip
        """The embedding ``[..., D]`` of ``graph`` in RM state ``state`` (int ``[...]``);
        the ``successors`` readout needs the graph's ``successor_weights``."""
        return readout(self.encode_nodes(graph, deterministic), graph.node_mask, state,
                       self.readout, successors)  # fmt: skip
