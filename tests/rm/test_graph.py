"""Graph arrays for the GNN, the networkx export and the pictures."""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib.image
import numpy as np
import pytest
from matplotlib.figure import Figure

from rmgeco.rm.draw import draw, layout
from rmgeco.rm.graph import (
    RMGraph,
    edge_feature_names,
    node_feature_names,
    stack_graphs,
    to_graph,
    to_networkx,
)
from rmgeco.rm.machine import RewardMachine


def chain(**options: object) -> RewardMachine:
    """0 -a-> 1 -b-> 2 (terminal), reward 1 on the last edge, self-loops 0."""
    return RewardMachine.build(
        [(0, 0, "!a", 0), (0, 1, "a", 0), (1, 1, "!b", 0), (1, 2, "b", 1)],
        terminals=[2],
        **options,  # type: ignore[arg-type]
    )


def test_feature_names_match_the_columns() -> None:
    graph = to_graph(chain())
    assert node_feature_names(["a", "b"]) == ["is_initial", "is_terminal", "state:a", "state:b"]
    assert edge_feature_names(["a", "b"]) == [
        "reward",
        "shaped_reward",
        "literal:a",
        "literal:b",
        "is_self_loop",
    ]
    assert graph.node_features.shape == (3, 4) and graph.edge_features.shape == (4, 5)


def test_chain_edge_features_are_exact() -> None:
    graph = to_graph(chain(), gamma=0.9)
    # phi = [0.9, 1, 0]: self-loops pay -(1 - 0.9) * phi(u), the path pays 0.
    np.testing.assert_allclose(
        graph.edge_features,
        [
            [0.0, -0.09, -1.0, 0.0, 1.0],
            [0.0, 0.0, 1.0, 0.0, 0.0],
            [0.0, -0.1, 0.0, -1.0, 1.0],
            [1.0, 0.0, 0.0, 1.0, 0.0],
        ],
        atol=1e-6,
    )
    assert graph.senders.tolist() == [0, 0, 1, 1] and graph.receivers.tolist() == [0, 1, 1, 2]
    assert graph.rm_edge.tolist() == [0, 1, 2, 3]
    assert graph.edge_features.dtype == np.float32 and graph.senders.dtype == np.int32


def test_node_features_mark_initial_terminal_and_state_formulas() -> None:
    rm = chain(state_formulas=["a & !b", None, "b | a"], propositions=["a", "b"])
    np.testing.assert_array_equal(
        to_graph(rm).node_features,
        # "b | a" -> DNF terms [a], [b]: the first term is used.
        [[1, 0, 1, -1], [0, 0, 0, 0], [0, 1, 1, 0]],
    )
    np.testing.assert_array_equal(
        to_graph(chain()).node_features, [[1, 0, 0, 0], [0, 0, 0, 0], [0, 1, 0, 0]]
    )


def test_padding_keeps_real_rows_and_masks_the_rest() -> None:
    plain = to_graph(chain())
    padded = to_graph(chain(), num_nodes=5, num_edges=7)
    assert padded.num_nodes == 5 and padded.num_edges == 7
    assert padded.node_mask.tolist() == [True] * 3 + [False] * 2
    assert padded.edge_mask.tolist() == [True] * 4 + [False] * 3
    np.testing.assert_array_equal(padded.node_features[:3], plain.node_features)
    np.testing.assert_array_equal(padded.edge_features[:4], plain.edge_features)
    np.testing.assert_array_equal(padded.senders[:4], plain.senders)
    assert not padded.node_features[3:].any() and not padded.edge_features[4:].any()
    assert padded.senders[4:].tolist() == [0] * 3 and padded.rm_edge[4:].tolist() == [-1] * 3
    with pytest.raises(ValueError, match="cannot pad"):
        to_graph(chain(), num_edges=3)


def test_a_disjunction_becomes_parallel_edges() -> None:
    rm = RewardMachine.build([(0, 1, "a | !b & c", 2)], terminals=[1])
    graph = to_graph(rm, gamma=0.9)
    assert graph.senders.tolist() == [0, 0] and graph.receivers.tolist() == [1, 1]
    assert graph.rm_edge.tolist() == [0, 0]
    # Columns: reward, shaped, a, b, c, self-loop.
    np.testing.assert_allclose(
        graph.edge_features, [[2, 0, 1, 0, 0, 0], [2, 0, 0, -1, 1, 0]], atol=1e-6
    )


def test_edges_that_can_never_hold_have_no_graph_edge() -> None:
    rm = RewardMachine.build([(0, 1, "a & !a", 1), (0, 1, "b", 1)], terminals=[1])
    assert to_graph(rm).rm_edge.tolist() == [1]


def test_implicit_self_loops_are_graph_edges() -> None:
    graph = to_graph(chain(no_match="self_loop"))
    assert graph.num_edges == 4  # the explicit self-loops cover every label: nothing added
    rm = RewardMachine.build([(0, 1, "a", 0), (1, 2, "b", 1)], terminals=[2], no_match="self_loop")
    graph = to_graph(rm, gamma=0.9)
    assert graph.rm_edge.tolist() == [0, 1, -1, -1] and graph.edge_mask.all()
    np.testing.assert_allclose(graph.edge_features[2:, 1], [-0.09, -0.1], atol=1e-6)
    np.testing.assert_array_equal(graph.edge_features[2:, -1], [1, 1])


def triggered_by(proposition: str, alphabet: tuple[str, ...] | None) -> RewardMachine:
    return RewardMachine.build(
        [(0, 1, proposition, 1), (0, 0, f"!{proposition}", 0)], terminals=[1], propositions=alphabet
    )


def test_machines_differing_only_in_the_trigger_differ_as_graphs() -> None:
    first, second = (to_graph(triggered_by(p, ("a", "b"))) for p in "ab")
    np.testing.assert_array_equal(first.node_features, second.node_features)
    np.testing.assert_array_equal(first.senders, second.senders)
    np.testing.assert_array_equal(first.edge_features[:, :2], second.edge_features[:, :2])
    assert not np.array_equal(first.edge_features, second.edge_features)
    # Each machine's own alphabet would hide the difference; a shared one keeps it.
    own = [to_graph(triggered_by(p, None)) for p in "ab"]
    np.testing.assert_array_equal(own[0].edge_features, own[1].edge_features)
    shared = [to_graph(triggered_by(p, None), propositions=["a", "b"]) for p in "ab"]
    np.testing.assert_array_equal(shared[0].edge_features, first.edge_features)
    np.testing.assert_array_equal(shared[1].edge_features, second.edge_features)


def test_shared_alphabet_orders_columns_and_must_cover_the_machine() -> None:
    graph = to_graph(chain(), propositions=["c", "b", "a"])
    np.testing.assert_allclose(graph.edge_features[1], [0, 0, 0, 0, 1, 0], atol=1e-6)
    with pytest.raises(ValueError, match=r"\['b'\]"):
        to_graph(chain(), propositions=["a"])


def test_stack_graphs_pads_to_the_largest_and_is_a_pytree() -> None:
    small = to_graph(triggered_by("a", ("a", "b")))
    large = to_graph(chain())
    batch = stack_graphs([small, large])
    assert batch.node_features.shape == (2, 3, 4) and batch.edge_features.shape == (2, 4, 5)
    assert batch.node_mask.sum(axis=1).tolist() == [2, 3]
    assert batch.edge_mask.sum(axis=1).tolist() == [2, 4]
    np.testing.assert_array_equal(batch.edge_features[0, :2], small.edge_features)
    np.testing.assert_array_equal(batch.edge_features[1], large.edge_features)
    assert len(jax.tree_util.tree_leaves(batch)) == 7

    @jax.jit
    def total_reward(graph: RMGraph) -> jax.Array:
        return jnp.sum(graph.edge_features[..., 0] * graph.edge_mask, axis=-1)

    np.testing.assert_allclose(total_reward(batch), [1.0, 1.0])
    with pytest.raises(ValueError, match="feature widths"):
        stack_graphs([small, to_graph(triggered_by("a", None))])


def test_networkx_export_has_every_state_and_transition() -> None:
    rm = chain(state_names=["start", "middle", "end"])
    graph = to_networkx(rm, gamma=0.9)
    assert graph.number_of_nodes() == 3 and graph.number_of_edges() == 4
    assert dict(graph.nodes(data=True))[0] == {"name": "start", "initial": True, "terminal": False}
    assert graph.nodes[2]["terminal"] is True
    assert graph.edges[1, 2, 3] == {
        "formula": "b",
        "reward": 1.0,
        "shaped_reward": pytest.approx(0.0),
        "implicit": False,
    }
    assert graph.edges[0, 0, 0]["shaped_reward"] == pytest.approx(-0.09)
    parallel = to_networkx(RewardMachine.build([(0, 1, "a", 1), (0, 1, "b", 1)], terminals=[1]))
    assert parallel.number_of_edges(0, 1) == 2


def test_layout_is_deterministic_and_goes_by_depth() -> None:
    positions = layout(chain())
    assert positions == layout(chain())
    assert positions[0][0] < positions[1][0] < positions[2][0]


def assert_not_blank(path: Path) -> None:
    pixels = matplotlib.image.imread(path)
    assert pixels.ndim == 3 and len(np.unique(pixels.reshape(-1, pixels.shape[-1]), axis=0)) > 10


def test_draw_writes_png_and_pdf(tmp_path: Path) -> None:
    rm = RewardMachine.build(
        [(0, 1, "a | b", 0), (1, 0, "c", 0), (1, 2, "d & !c", 1)],
        terminals=[2],
        no_match="self_loop",
    )
    figure = draw(rm, tmp_path / "rm.png")
    assert isinstance(figure, Figure)
    png = (tmp_path / "rm.png").read_bytes()
    assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 5_000
    assert_not_blank(tmp_path / "rm.png")
    draw(rm, tmp_path / "rm.pdf")
    pdf = (tmp_path / "rm.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and len(pdf) > 2_000
    texts = {t.get_text() for t in figure.axes[0].texts}
    assert {"u0", "u1", "u2", "start "} <= texts
    assert "a | b\nr=0  r'=0" in texts and "(no match)\nr=0  r'=-0.09" in texts


def test_draw_into_given_axes_and_refuse_unknown_suffix(tmp_path: Path) -> None:
    figure = Figure()
    ax = figure.add_subplot()
    assert draw(chain(), ax=ax) is figure
    with pytest.raises(ValueError, match="use one of"):
        draw(chain(), tmp_path / "rm.jpg")
