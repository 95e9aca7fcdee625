"""The graph layers and encoder: PyG semantics, masking, invariances, batching, gradients."""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.nn.dense_edges import to_dense
from rmgeco.nn.gnn import GATLayer, GATv2Layer, GINELayer, RMEncoder
from rmgeco.nn.message_passing import make_edges
from rmgeco.nn.readout import gather_readout, masked_mean, readout
from rmgeco.rm.graph import RMGraph, stack_graphs, to_graph
from rmgeco.rm.machine import RewardMachine

LAYERS = ("gat", "gatv2", "gine")
BACKENDS = ("segment", "incidence", "dense")
TOL = {"rtol": 1e-4, "atol": 1e-5}  # float32 sums in different orders


def scaled_tol(expected: np.ndarray) -> dict[str, float]:
    """TOL, with the absolute part grown to the array's scale: GINE sums terms of order 1e3,
    so an entry near 0 carries that sum's float32 rounding (1e-4 here, on some CPUs), while
    a padding leak would move it by the order of its inputs."""
    return {**TOL, "atol": max(TOL["atol"], 1e-6 * float(np.abs(expected).max()))}


def chain() -> RewardMachine:
    """0 -a-> 1 -b-> 2 (terminal), reward 1 on the last edge, self-loops 0."""
    return RewardMachine.build(
        [(0, 0, "!a", 0), (0, 1, "a", 0), (1, 1, "!b", 0), (1, 2, "b", 1)], terminals=[2]
    )


def branching() -> RewardMachine:
    """Five states, two terminals; ``a | c`` gives two parallel edges 0 -> 1, and implicit
    no-match self-loops add more."""
    return RewardMachine.build(
        [
            (0, 1, "a | c", 0),
            (0, 2, "b & !a & !c", 0),
            (1, 3, "b", 1),
            (2, 3, "a", 0.5),
            (2, 4, "c & !a", -1),
            (1, 0, "c & !b", 0),
        ],
        terminals=[3, 4],
        no_match="self_loop",
    )


def randomized(graph: RMGraph, seed: int) -> RMGraph:
    """The graph with random real-row features, so that no two nodes or edges look alike."""
    rng = np.random.default_rng(seed)
    nodes = rng.normal(size=graph.node_features.shape).astype(np.float32)
    edges = rng.normal(size=graph.edge_features.shape).astype(np.float32)
    return replace(
        graph,
        node_features=np.where(graph.node_mask[..., None], nodes, 0).astype(np.float32),
        edge_features=np.where(graph.edge_mask[..., None], edges, 0).astype(np.float32),
    )


def init(module: Any, *args: Any, seed: int = 0) -> Any:
    """Random normal parameters in the shapes of ``module.init(key, *args)`` (biases too,
    unlike a real init, so that they are checked). The shapes come from ``eval_shape``, so
    nothing runs or compiles: it keeps these tests fast."""
    return random_params(module.init, *map(partial(host_graph, module), args), seed=seed)


def host_graph(module: Any, graph: Any) -> Any:
    """The dense backend's grid is built on the host: convert graphs before tracing."""
    dense = getattr(module, "backend", None) == "dense" and isinstance(graph, RMGraph)
    return to_dense(graph) if dense else graph


def random_params(init_fn: Any, *args: Any, seed: int = 0) -> Any:
    rng = np.random.default_rng(seed)
    shapes = jax.eval_shape(init_fn, jax.random.key(0), *args)
    return jax.tree.map(lambda s: jnp.asarray(rng.normal(scale=0.5, size=s.shape), s.dtype), shapes)


def encode(encoder: RMEncoder, params: Any, graph: RMGraph) -> np.ndarray:
    graph = host_graph(encoder, graph)
    return np.asarray(encoder.apply(params, graph, method=RMEncoder.encode_nodes))


def embed(encoder: RMEncoder, params: Any, graph: RMGraph, state: Any) -> np.ndarray:
    return np.asarray(encoder.apply(params, host_graph(encoder, graph), state))


def init_apply(encoder: RMEncoder, graph: RMGraph) -> tuple[Any, np.ndarray]:
    params = init(encoder, graph, 0)
    return params, encode(encoder, params, graph)


# ---------------------------------------------------------------- numpy references (PyG)


def np_self_loops(n: int, senders: np.ndarray, receivers: np.ndarray, attr: np.ndarray) -> tuple:
    """PyG: remove_self_loops, then add_self_loops(fill_value="mean" over incoming edges)."""
    keep = senders != receivers
    senders, receivers, attr = senders[keep], receivers[keep], attr[keep]
    fill = np.zeros((n, attr.shape[1]))
    for i in range(n):
        incoming = attr[receivers == i]
        fill[i] = incoming.mean(axis=0) if len(incoming) else 0.0
    loops = np.arange(n)
    return (
        np.concatenate([senders, loops]),
        np.concatenate([receivers, loops]),
        np.concatenate([attr, fill]),
    )


def np_attention(
    logits: np.ndarray, receivers: np.ndarray, values: np.ndarray, n: int
) -> np.ndarray:
    """Softmax of ``logits [E, H]`` per receiver, then sum of ``values [E, H, C]``."""
    out = np.zeros((n, *values.shape[1:]))
    for i in range(n):
        into = receivers == i
        if into.any():
            weights = np.exp(logits[into] - logits[into].max(axis=0))
            alpha = weights / weights.sum(axis=0)
            out[i] = (alpha[..., None] * values[into]).sum(axis=0)
    return out


def leaky(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, 0.2 * x)


def np_gat(x, senders, receivers, attr, p, heads, concat):  # type: ignore[no-untyped-def]
    n, c = len(x), p["att_src"].shape[1]
    senders, receivers, attr = np_self_loops(n, senders, receivers, attr)
    h = (x @ p["lin"]).reshape(n, heads, c)
    h_edge = (attr @ p["lin_edge"]).reshape(-1, heads, c)
    logits = (
        (h[senders] * p["att_src"]).sum(-1)
        + (h[receivers] * p["att_dst"]).sum(-1)
        + (h_edge * p["att_edge"]).sum(-1)
    )
    out = np_attention(leaky(logits), receivers, h[senders], n)
    return (out.reshape(n, -1) if concat else out.mean(axis=1)) + p["bias"]


def np_gatv2(x, senders, receivers, attr, p, heads, concat):  # type: ignore[no-untyped-def]
    n, c = len(x), p["att"].shape[1]
    senders, receivers, attr = np_self_loops(n, senders, receivers, attr)
    h_l = (x @ p["lin_l"]["kernel"] + p["lin_l"]["bias"]).reshape(n, heads, c)
    h_r = (x @ p["lin_r"]["kernel"] + p["lin_r"]["bias"]).reshape(n, heads, c)
    z = h_l[senders] + h_r[receivers] + (attr @ p["lin_edge"]).reshape(-1, heads, c)
    logits = (leaky(z) * p["att"]).sum(-1)
    out = np_attention(logits, receivers, h_l[senders], n)
    return (out.reshape(n, -1) if concat else out.mean(axis=1)) + p["bias"]


def np_gine(x, senders, receivers, attr, p):  # type: ignore[no-untyped-def]
    messages = np.maximum(x[senders] + attr @ p["lin"]["kernel"] + p["lin"]["bias"], 0)
    total = np.zeros_like(x)
    np.add.at(total, receivers, messages)
    hidden = np.maximum((x + total) @ p["mlp_0"]["kernel"] + p["mlp_0"]["bias"], 0)
    return hidden @ p["mlp_1"]["kernel"] + p["mlp_1"]["bias"]


def small_graph(seed: int = 0) -> RMGraph:
    """3 nodes, a parallel pair 0 -> 1, two self-loops on node 1, node 2 with no in-edge."""
    rng = np.random.default_rng(seed)
    senders = np.array([0, 0, 2, 1, 1, 1], np.int32)
    receivers = np.array([1, 1, 1, 0, 1, 1], np.int32)
    return RMGraph(
        node_features=rng.normal(size=(3, 4)).astype(np.float32),
        node_mask=np.ones(3, bool),
        senders=senders,
        receivers=receivers,
        edge_features=rng.normal(size=(6, 2)).astype(np.float32),
        edge_mask=np.ones(6, bool),
        rm_edge=np.full(6, -1, np.int32),
    )


def numpy_params(params: Any) -> Any:
    return jax.tree.map(lambda a: np.asarray(a, np.float64), params["params"])


def apply_layer(layer: Any, graph: RMGraph, backend: str, seed: int = 1) -> tuple[Any, Any]:
    edges = make_edges(graph, backend)
    x = jnp.asarray(graph.node_features)
    params = random_params(lambda key, x: layer.init(key, x, edges), x, seed=seed)
    return params, layer.apply(params, x, edges)


# --------------------------------------------------------------------------------- tests


def test_gat_hand_computed_two_nodes() -> None:
    """x = (1, 2), W = 1, a_src = a_dst = a_edge = 1, W_e = 1; edges 0 -> 1 (e = 0.5) and a
    self-loop 1 -> 1 (e = 10) that PyG drops. Added self-loops get the mean incoming edge
    feature: 0.5 for node 1, 0 for node 0 (no incoming edge)."""
    graph = RMGraph(
        node_features=np.array([[1.0], [2.0]], np.float32),
        node_mask=np.ones(2, bool),
        senders=np.array([0, 1], np.int32),
        receivers=np.array([1, 1], np.int32),
        edge_features=np.array([[0.5], [10.0]], np.float32),
        edge_mask=np.ones(2, bool),
        rm_edge=np.full(2, -1, np.int32),
    )
    one = jnp.ones((1, 1))
    params = {
        "params": {
            "lin": one,
            "att_src": one,
            "att_dst": one,
            "lin_edge": one,
            "att_edge": one,
            "bias": jnp.array([0.25]),
        }
    }
    # Node 1: logits 1 + 2 + 0.5 (from 0) and 2 + 2 + 0.5 (self-loop) -> weights e^0, e^1.
    expected_1 = (1.0 + np.e * 2.0) / (1.0 + np.e) + 0.25
    for backend in BACKENDS:
        out = GATLayer(1).apply(
            params, jnp.asarray(graph.node_features), make_edges(graph, backend)
        )
        np.testing.assert_allclose(np.asarray(out)[:, 0], [1.0 + 0.25, expected_1], rtol=1e-6)


@pytest.mark.parametrize("heads, concat", [(1, True), (2, True), (3, False)])
def test_gat_matches_the_pyg_formula(heads: int, concat: bool) -> None:
    graph = small_graph()
    for backend in BACKENDS:
        params, out = apply_layer(GATLayer(5, heads=heads, concat=concat), graph, backend)
        expected = np_gat(
            graph.node_features.astype(np.float64),
            graph.senders,
            graph.receivers,
            graph.edge_features.astype(np.float64),
            numpy_params(params),
            heads,
            concat,
        )
        np.testing.assert_allclose(np.asarray(out), expected, **TOL)


@pytest.mark.parametrize("heads, concat", [(1, True), (2, False)])
def test_gatv2_matches_the_pyg_formula(heads: int, concat: bool) -> None:
    graph = small_graph(1)
    for backend in BACKENDS:
        params, out = apply_layer(GATv2Layer(5, heads=heads, concat=concat), graph, backend)
        expected = np_gatv2(
            graph.node_features.astype(np.float64),
            graph.senders,
            graph.receivers,
            graph.edge_features.astype(np.float64),
            numpy_params(params),
            heads,
            concat,
        )
        np.testing.assert_allclose(np.asarray(out), expected, **TOL)


def test_gine_matches_the_pyg_formula() -> None:
    graph = small_graph(2)
    for backend in BACKENDS:
        params, out = apply_layer(GINELayer(6), graph, backend)
        expected = np_gine(
            graph.node_features.astype(np.float64),
            graph.senders,
            graph.receivers,
            graph.edge_features.astype(np.float64),
            numpy_params(params),
        )
        np.testing.assert_allclose(np.asarray(out), expected, **TOL)


def _torch_layer(kind: str, heads: int, concat: bool) -> tuple[Any, Any]:
    """A PyG layer with random weights (bias included) and the same weights as our params."""
    torch = pytest.importorskip("torch")
    geometric = pytest.importorskip("torch_geometric.nn")
    torch.manual_seed(0)
    t = lambda a: jnp.asarray(a.detach().numpy())  # noqa: E731
    if kind == "gat":
        conv = geometric.GATConv(4, 5, heads=heads, concat=concat, edge_dim=2)
        torch.nn.init.normal_(conv.bias)
        ours = {
            "lin": t(conv.lin.weight.T),
            "att_src": t(conv.att_src[0]),
            "att_dst": t(conv.att_dst[0]),
            "lin_edge": t(conv.lin_edge.weight.T),
            "att_edge": t(conv.att_edge[0]),
            "bias": t(conv.bias),
        }
    elif kind == "gatv2":
        conv = geometric.GATv2Conv(4, 5, heads=heads, concat=concat, edge_dim=2)
        torch.nn.init.normal_(conv.bias)
        dense = lambda lin: {"kernel": t(lin.weight.T), "bias": t(lin.bias)}  # noqa: E731
        ours = {
            "lin_l": dense(conv.lin_l),
            "lin_r": dense(conv.lin_r),
            "lin_edge": t(conv.lin_edge.weight.T),
            "att": t(conv.att[0]),
            "bias": t(conv.bias),
        }
    else:
        mlp = torch.nn.Sequential(torch.nn.Linear(4, 6), torch.nn.ReLU(), torch.nn.Linear(6, 6))
        conv = geometric.GINEConv(mlp, edge_dim=2)
        dense = lambda lin: {"kernel": t(lin.weight.T), "bias": t(lin.bias)}  # noqa: E731
        ours = {"lin": dense(conv.lin), "mlp_0": dense(mlp[0]), "mlp_1": dense(mlp[2])}
    return conv.eval(), {"params": ours}


@pytest.mark.parametrize(
    "kind, heads, concat",
    [("gat", 1, True), ("gat", 2, True), ("gatv2", 2, False), ("gine", 1, True)],
)
def test_layers_match_torch_geometric(kind: str, heads: int, concat: bool) -> None:
    """Skipped unless torch and torch_geometric are importable (an optional comparison)."""
    conv, params = _torch_layer(kind, heads, concat)
    import torch

    graph = small_graph(3)
    edge_index = torch.tensor(np.stack([graph.senders, graph.receivers]), dtype=torch.long)
    with torch.no_grad():
        expected = conv(
            torch.tensor(graph.node_features), edge_index, torch.tensor(graph.edge_features)
        ).numpy()
    layer = {"gat": GATLayer, "gatv2": GATv2Layer}.get(kind)
    module = layer(5, heads=heads, concat=concat) if layer else GINELayer(6)
    for backend in BACKENDS:
        edges = make_edges(graph, backend)
        out = module.apply(params, jnp.asarray(graph.node_features), edges)
        np.testing.assert_allclose(np.asarray(out), expected, **TOL)


def permuted(graph: RMGraph, seed: int) -> tuple[RMGraph, np.ndarray]:
    """The graph with nodes relabelled by a random permutation (node ``i`` becomes
    ``new_index[i]``) and its edges listed in a random order."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(graph.num_nodes)  # new node k is old node order[k]
    new_index = np.argsort(order)
    edge_order = rng.permutation(graph.num_edges)
    moved = replace(
        graph,
        node_features=graph.node_features[order],
        node_mask=graph.node_mask[order],
        senders=new_index[graph.senders[edge_order]].astype(np.int32),
        receivers=new_index[graph.receivers[edge_order]].astype(np.int32),
        edge_features=graph.edge_features[edge_order],
        edge_mask=graph.edge_mask[edge_order],
        rm_edge=graph.rm_edge[edge_order],
    )
    return moved, new_index


@pytest.mark.parametrize("layer", LAYERS)
def test_permuting_nodes_permutes_embeddings(layer: str) -> None:
    """Node order carries no meaning: relabelling the nodes (and reordering the edges)
    permutes the node embeddings and leaves every readout unchanged. (Default backend;
    test_backends_agree covers the other.)"""
    graph = randomized(to_graph(branching()), 0)
    moved, new_index = permuted(graph, 1)
    encoder = RMEncoder(layer=layer, heads=2, edge_features_in="all")
    params, nodes = init_apply(encoder, graph)
    moved_nodes = encode(encoder, params, moved)
    np.testing.assert_allclose(moved_nodes[new_index], nodes, **TOL)
    for mode in ("current", "mean", "both"):
        for state in range(graph.num_nodes):
            np.testing.assert_allclose(
                readout(moved_nodes, moved.node_mask, new_index[state], mode),
                readout(nodes, graph.node_mask, state, mode),
                **TOL,
            )
        mine = encoder.clone(readout=mode)  # the module's own readout path
        np.testing.assert_allclose(
            embed(mine, params, moved, new_index[3]), embed(mine, params, graph, 3), **TOL
        )


def with_garbage_padding(graph: RMGraph, num_nodes: int, num_edges: int) -> RMGraph:
    """Padded, with large random features in the padded rows (they must not matter)."""
    padded = graph.padded(num_nodes, num_edges)
    rng = np.random.default_rng(7)
    nodes, edges = padded.node_features.copy(), padded.edge_features.copy()
    nodes[~padded.node_mask] = rng.normal(scale=100.0, size=nodes[~padded.node_mask].shape)
    edges[~padded.edge_mask] = rng.normal(scale=100.0, size=edges[~padded.edge_mask].shape)
    return replace(padded, node_features=nodes, edge_features=edges)


@pytest.mark.parametrize("layer", LAYERS)
def test_padding_does_not_change_real_outputs(layer: str) -> None:
    graph = randomized(to_graph(branching()), 2)
    padded = with_garbage_padding(graph, graph.num_nodes + 4, graph.num_edges + 9)
    real = graph.num_nodes
    for backend in BACKENDS:
        encoder = RMEncoder(layer=layer, edge_features_in="all", backend=backend, readout="both")
        params, nodes = init_apply(encoder, graph)
        padded_nodes = encode(encoder, params, padded)
        np.testing.assert_allclose(padded_nodes[:real], nodes, **scaled_tol(np.asarray(nodes)))
        np.testing.assert_array_equal(padded_nodes[real:], 0.0)
        expected = np.asarray(embed(encoder, params, graph, 3))
        np.testing.assert_allclose(embed(encoder, params, padded, 3), expected,
                                   **scaled_tol(expected))  # fmt: skip


def test_backends_agree() -> None:
    graph = randomized(to_graph(branching()), 3)
    for layer in LAYERS:
        outs = []
        for backend in BACKENDS:
            encoder = RMEncoder(layer=layer, heads=2, backend=backend, edge_features_in="all")
            outs.append(init_apply(encoder, graph)[1])
        for out in outs[1:]:
            np.testing.assert_allclose(out, outs[0], **TOL)


def test_dropout_only_when_not_deterministic() -> None:
    graph = to_graph(branching())
    encoder = RMEncoder(attention_dropout=0.3)
    params = init(encoder, graph, 0)

    def run(key: jax.Array, deterministic: bool) -> np.ndarray:
        nodes = encoder.apply(
            params, graph, deterministic=deterministic, rngs={"dropout": key},
            method=RMEncoder.encode_nodes,
        )  # fmt: skip
        return np.asarray(nodes)

    plain = encode(encoder, params, graph)  # deterministic by default: needs no rng
    np.testing.assert_array_equal(run(jax.random.key(1), True), plain)
    noisy = run(jax.random.key(1), False)
    assert np.abs(noisy - plain).max() > 1e-2
    np.testing.assert_array_equal(run(jax.random.key(1), False), noisy)  # same key, same
    assert np.abs(run(jax.random.key(2), False) - noisy).max() > 1e-2
    with pytest.raises(Exception, match="dropout"):
        encoder.apply(params, graph, 0, deterministic=False)  # no rng given
    silent = RMEncoder(dropout=0.0)
    np.testing.assert_array_equal(
        silent.apply(params, graph, 0, deterministic=False, rngs={"dropout": jax.random.key(1)}),
        embed(silent, params, graph, 0),
    )


def bank() -> tuple[list[RMGraph], RMGraph]:
    """Three machines on one alphabet, stacked; the last has a node with no incoming edge,
    and its padding is filled with garbage."""
    machines = [chain(), branching(), RewardMachine.build([(0, 1, "c", 1)], terminals=[1])]
    graphs = [to_graph(rm, propositions=["a", "b", "c"]) for rm in machines]
    num_nodes, num_edges = max(g.num_nodes for g in graphs), max(g.num_edges for g in graphs)
    graphs[-1] = with_garbage_padding(graphs[-1], num_nodes, num_edges)
    return graphs, stack_graphs(graphs)


@pytest.mark.parametrize("layer", LAYERS)
def test_batched_bank_matches_per_graph_calls(layer: str) -> None:
    graphs, stacked = bank()
    encoder = RMEncoder(layer=layer, heads=2)
    params = init(encoder, graphs[0], 0)
    nodes_of = partial(encoder.apply, method=RMEncoder.encode_nodes)
    batched = np.asarray(jax.jit(nodes_of)(params, stacked))  # leading axis, no vmap
    # vmap runs the one-graph code on each graph: it is the per-graph call, jitted.
    per_graph = np.asarray(jax.jit(jax.vmap(nodes_of, in_axes=(None, 0)))(params, stacked))
    np.testing.assert_allclose(batched, per_graph, **TOL)
    for b, graph in enumerate(graphs):
        np.testing.assert_array_equal(per_graph[b, int(graph.node_mask.sum()) :], 0.0)
    alone = encode(encoder, params, graphs[1])  # eager, unpadded
    np.testing.assert_allclose(batched[1, : len(alone)], alone, **TOL)
    rm_id, state = jnp.array([0, 1, 1, 2, 0]), jnp.array([2, 0, 4, 1, 0])
    for mode in ("current", "mean", "both"):
        gathered = gather_readout(batched, stacked.node_mask, rm_id, state, mode)
        per_sample = readout(batched[rm_id], stacked.node_mask[rm_id], state, mode)
        np.testing.assert_allclose(gathered, per_sample, **TOL)
        width = 64 if mode == "both" else 32
        assert gathered.shape == (5, width)
    np.testing.assert_allclose(  # the module's own path, on one graph
        gathered[2], embed(encoder.clone(readout="both"), params, graphs[1], 4), **TOL
    )


@pytest.mark.parametrize("layer", LAYERS)
def test_gradients_are_finite_and_reach_every_layer(layer: str) -> None:
    graphs, stacked = bank()
    encoder = RMEncoder(layer=layer, readout="both", edge_features_in="all")
    params = init(encoder, graphs[0], 0)

    def loss(params: Any) -> jax.Array:
        out = encoder.apply(
            params, stacked, jnp.array([1, 2, 0]), deterministic=False,
            rngs={"dropout": jax.random.key(3)},
        )  # fmt: skip
        return jnp.sum(out**2)

    leaves = jax.tree_util.tree_leaves_with_path(jax.jit(jax.grad(loss))(params))
    assert all(bool(jnp.isfinite(g).all()) for _, g in leaves)
    for i in range(encoder.depth):
        layer_grads = [g for path, g in leaves if f"layers_{i}" in str(path)]
        assert max(float(jnp.abs(g).max()) for g in layer_grads) > 0


def test_readouts() -> None:
    nodes = jnp.arange(12.0).reshape(1, 4, 3)
    mask = jnp.array([[True, True, True, False]])
    np.testing.assert_array_equal(masked_mean(nodes, mask), [[3.0, 4.0, 5.0]])
    np.testing.assert_array_equal(
        readout(nodes, mask, jnp.array([2]), "current"), [[6.0, 7.0, 8.0]]
    )
    np.testing.assert_array_equal(
        readout(nodes, mask, jnp.array([1]), "both"), [[3.0, 4.0, 5.0, 3.0, 4.0, 5.0]]
    )
    with pytest.raises(ValueError, match="readout"):
        readout(nodes, mask, 0, "max")


def test_encoder_options() -> None:
    graph = to_graph(chain())
    encoder = RMEncoder(hidden=(16, 8), depth=2, heads=3, readout="both")
    params = jax.eval_shape(encoder.init, jax.random.key(0), graph, 0)
    assert encoder.output_dim == 16
    assert jax.eval_shape(encoder.apply, params, graph, 1).shape == (16,)
    shapes = jax.tree.map(jnp.shape, params["params"])
    assert shapes["layers_0"]["lin"] == (graph.node_features.shape[1], 3 * 16)
    assert shapes["layers_1"]["lin"] == (3 * 16, 3 * 8)  # first layer's heads concatenated
    assert shapes["layers_1"]["bias"] == (8,)  # last layer averages its heads
    assert "lin_edge" in shapes["layers_0"] and "lin_edge" not in shapes["layers_1"]
    no_edges = jax.eval_shape(RMEncoder(edge_features_in="none").init, jax.random.key(0), graph, 0)
    assert "lin_edge" not in no_edges["params"]["layers_0"]
    with pytest.raises(ValueError, match="layer"):
        jax.eval_shape(RMEncoder(layer="gcn").init, jax.random.key(0), graph, 0)
    with pytest.raises(ValueError, match="width"):
        jax.eval_shape(RMEncoder(hidden=(8, 8), depth=3).init, jax.random.key(0), graph, 0)
