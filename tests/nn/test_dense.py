"""The dense backend's grid (exact cells), its use under jit and vmap, and HashDropout."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.nn.dense_edges import DenseEdges, to_dense
from rmgeco.nn.dropout import HashDropout, hash_bits
from rmgeco.nn.gnn import RMEncoder
from rmgeco.rm.graph import stack_graphs, to_graph
from tests.nn.test_gnn import branching, randomized, small_graph


def test_grid_cells_of_a_small_graph() -> None:
    """small_graph: edges 0->1 twice (slots 0 and 1), 2->1, 1->0, and 1->1 twice."""
    graph = small_graph()
    dense = to_dense(graph)
    assert dense.slots == 2 and dense.edge_mask.shape == (3, 6)
    mask = np.asarray(dense.edge_mask)
    expected = np.zeros((3, 6), np.float32)
    # receiver row, column = slot * 3 + sender
    for row, column in [(1, 0), (1, 3), (1, 2), (0, 1), (1, 1), (1, 4)]:
        expected[row, column] = 1.0
    np.testing.assert_array_equal(mask, expected)
    np.testing.assert_array_equal(np.asarray(dense.edge_features)[1, 3], graph.edge_features[1])
    assert to_dense(graph, slots=3).slots == 3


def test_self_loops_replace_own_loops_with_mean_features() -> None:
    graph = small_graph()
    edges = DenseEdges.from_graph(to_dense(graph)).with_self_loops()
    mask = np.asarray(edges.mask)
    # Own loops 1->1 (slot 0 and 1 diagonals) dropped, one loop per node in slot 0 added.
    assert mask[1, 4] == 0.0 and all(mask[i, i] == 1.0 for i in range(3))
    incoming = graph.edge_features[[0, 1, 2]]  # the three non-loop edges into node 1
    np.testing.assert_allclose(np.asarray(edges.features)[1, 1], incoming.mean(axis=0), 1e-6)
    np.testing.assert_array_equal(np.asarray(edges.features)[2, 2], 0.0)  # no in-edges


def test_an_rm_graph_inside_jit_is_refused_clearly() -> None:
    graph = to_graph(branching())
    encoder = RMEncoder(backend="dense")
    params = encoder.init(jax.random.key(0), graph, method="encode_nodes")
    encode = jax.jit(lambda g: encoder.apply(params, g, method="encode_nodes"))
    with pytest.raises(ValueError, match="DenseGraph"):
        encode(graph)
    assert encode(to_dense(graph)).shape == (graph.num_nodes, 32)


def test_seeds_under_vmap_match_one_by_one_and_the_segment_backend() -> None:
    bank = stack_graphs([randomized(to_graph(branching()), seed) for seed in range(3)])
    dense, segment = RMEncoder(backend="dense"), RMEncoder(backend="segment")
    keys = jax.random.split(jax.random.key(1), 4)
    params = jax.vmap(lambda k: segment.init(k, bank, method="encode_nodes"))(keys)

    def loss(encoder, graph, p):
        return (encoder.apply(p, graph, method="encode_nodes") ** 2).sum()

    dense_bank = to_dense(bank)
    grads = jax.jit(jax.vmap(jax.grad(lambda p: loss(dense, dense_bank, p))))(params)
    for seed in range(4):
        one = jax.tree.map(lambda leaf, i=seed: leaf[i], params)
        expected = jax.grad(lambda p: loss(segment, bank, p))(one)
        got = jax.tree.map(lambda leaf, i=seed: leaf[i], grads)
        for a, b in zip(jax.tree.leaves(got), jax.tree.leaves(expected), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-5)


def test_hash_dropout_keeps_the_right_fraction_and_scales() -> None:
    x = jnp.ones((64, 100))
    drop = HashDropout(0.3)
    out = np.asarray(drop.apply({}, x, deterministic=False, rngs={"dropout": jax.random.key(0)}))
    kept = out != 0
    assert abs(kept.mean() - 0.7) < 0.02
    np.testing.assert_allclose(out[kept], 1 / 0.7, rtol=1e-6)
    np.testing.assert_array_equal(drop.apply({}, x, deterministic=True), x)
    assert (HashDropout(0.0).apply({}, x, deterministic=False) == x).all()


def test_hash_bits_differ_between_keys_and_repeat_for_one_key() -> None:
    a, b = (hash_bits(jax.random.key(s), (4096,)) for s in (0, 1))
    np.testing.assert_array_equal(a, hash_bits(jax.random.key(0), (4096,)))
    keep_a, keep_b = np.asarray(a) < 2**31, np.asarray(b) < 2**31
    # Independent masks agree on about half the elements; correlated ones would not.
    assert abs((keep_a == keep_b).mean() - 0.5) < 0.05
    # Uniform bits: each of 16 buckets holds about 1/16 of the values.
    counts = np.bincount(np.asarray(a) >> 28, minlength=16) / 4096
    assert np.abs(counts - 1 / 16).max() < 0.02


def test_hash_dropout_masks_of_split_keys_are_uncorrelated() -> None:
    keys = jax.random.split(jax.random.key(3), 8)
    masks = np.stack([np.asarray(hash_bits(k, (2048,))) < 2**31 for k in keys])
    agree = (masks[:, None] == masks[None]).mean(axis=-1)[~np.eye(8, dtype=bool)]
    assert np.abs(agree - 0.5).max() < 0.05
