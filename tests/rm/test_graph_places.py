"""States' places: the 'placed' graph columns, successor weights and the 'successors'
readout, against hand-computed values; Multi-Taxi's places; the options that need them."""

from __future__ import annotations

import warnings

import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.envs.taxi.machines import build_machine
from rmgeco.envs.taxi.settings import get_setting
from rmgeco.experiments.variants import parse_variant
from rmgeco.nn.gnn import RMEncoder
from rmgeco.nn.readout import gather_readout, readout
from rmgeco.rm.graph import (
    edge_feature_names,
    node_feature_names,
    successor_weights,
    to_graph,
)
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials
from rmgeco.training.setup import check_places
from rmgeco.training.train_config import TrainConfig


def corridor(places: bool = True) -> RewardMachine:
    """Three cells in an L, then a goal state and the terminal:

    A (0, 0) - B (0, 1), B - C (1, 1); from C, ``g`` enters G (on the goal, placed at C's
    right, (1, 2)), and ``p`` from G ends the task with reward 1."""
    edges = [
        (0, 0, "!b", 0), (0, 1, "b", 0),
        (1, 1, "!a & !c", 0), (1, 0, "a & !c", 0), (1, 2, "c & !a", 0),
        (2, 2, "!b & !g", 0), (2, 1, "b & !g", 0), (2, 3, "g & !b", 0),
        (3, 3, "!p", 0), (3, 4, "p", 1),
    ]  # fmt: skip
    spots = [(0.0, 0.0), (0.0, 0.5), (0.5, 0.5), (0.5, 1.0), None]
    return RewardMachine.build(edges, terminals=[4], propositions=["a", "b", "c", "g", "p"],
                               state_places=spots if places else ())  # fmt: skip


def test_placed_columns_are_each_state_s_place_and_potential() -> None:
    machine = corridor()
    graph = to_graph(machine, gamma=0.9, placed=True)
    names = node_feature_names(machine.propositions, placed=True)
    assert names[-4:] == ["has_place", "place_row", "place_col", "potential"]
    assert graph.node_features.shape == (5, len(names))
    np.testing.assert_allclose(graph.node_features[:, -4:-1], [
        [1, 0, 0], [1, 0, 0.5], [1, 0.5, 0.5], [1, 0.5, 1], [0, 0, 0]])  # fmt: skip
    # The goal state pays 1 next; each state before it is one more step, discounted.
    np.testing.assert_allclose(graph.node_features[:, -1], [0.9**3, 0.9**2, 0.9, 1.0, 0.0],
                               rtol=1e-6)  # fmt: skip
    np.testing.assert_allclose(graph.node_features[:, -1], potentials(machine, 0.9), rtol=1e-6)
    # Without `placed`, the columns are the usual ones.
    assert to_graph(machine).node_features.shape == (5, len(node_feature_names("abcgp")))


def test_placed_edge_columns_are_the_moves() -> None:
    machine = corridor()
    graph = to_graph(machine, placed=True)
    assert edge_feature_names(machine.propositions, placed=True)[-3:] == [
        "is_self_loop", "move_row", "move_col"]  # fmt: skip
    moves = {(int(u), int(v)): tuple(f[-2:]) for u, v, f in
             zip(graph.senders, graph.receivers, graph.edge_features, strict=True)}  # fmt: skip
    assert moves[(0, 1)] == (0.0, 0.5) and moves[(1, 0)] == (0.0, -0.5)
    assert moves[(1, 2)] == (0.5, 0.0) and moves[(2, 3)] == (0.0, 0.5)
    assert moves[(3, 4)] == (0.0, 0.0)  # the terminal has no place
    assert moves[(2, 2)] == (0.0, 0.0)


def test_successor_weights_sort_successors_by_the_way_they_lie() -> None:
    weights = successor_weights(corridor(), num_nodes=6)  # one padded node
    assert weights.shape == (6, 4, 6)
    expected = np.zeros((6, 4, 6))
    expected[0, 3, 1] = 1  # A: B lies right
    expected[1, 2, 0] = 1  # B: A left
    expected[1, 1, 2] = 1  # B: C down
    expected[2, 0, 1] = 1  # C: B up
    expected[2, 3, 3] = 1  # C: G right
    np.testing.assert_array_equal(weights, expected)  # G -> terminal: no place, no way
    assert not successor_weights(corridor(places=False)).any()


def test_two_successors_the_same_way_are_averaged() -> None:
    machine = RewardMachine.build(
        [(0, 0, "!a & !b", 0), (0, 1, "a & !b", 0), (0, 2, "b & !a", 0), (1, 3, "True", 1),
         (2, 3, "True", 1)],
        terminals=[3], state_places=[(0.5, 0.5), (0.0, 0.5), (0.1, 0.4), None],
    )  # fmt: skip
    weights = successor_weights(machine)
    np.testing.assert_array_equal(weights[0, 0], [0, 0.5, 0.5, 0])  # both lie up


def test_successors_readout_is_current_then_each_way_s_mean() -> None:
    nodes = jnp.arange(5 * 2, dtype=jnp.float32).reshape(5, 2)  # node i: (2i, 2i + 1)
    weights = jnp.asarray(successor_weights(corridor()))
    mask = jnp.ones(5, bool)
    at_c = readout(nodes, mask, 2, "successors", weights)
    # C: itself (4, 5); up: B (2, 3); down, left: none; right: G (6, 7).
    np.testing.assert_array_equal(at_c, [4, 5, 2, 3, 0, 0, 0, 0, 6, 7])
    bank = jnp.stack([nodes, nodes + 100])
    rows = gather_readout(bank, jnp.ones((2, 5), bool), jnp.array([0, 1]), jnp.array([2, 0]),
                          "successors", jnp.stack([weights, weights]))  # fmt: skip
    np.testing.assert_array_equal(rows[0], at_c)
    np.testing.assert_array_equal(rows[1], [100, 101, 0, 0, 0, 0, 0, 0, 102, 103])  # A: B right
    with pytest.raises(ValueError, match="successor weights"):
        readout(nodes, mask, 2, "successors")
    assert RMEncoder(hidden=8, readout="successors").output_dim == 40


def test_taxi_states_sit_at_their_sectors_and_the_passenger() -> None:
    _, params = get_setting("gn").make_env(passenger_start_cells=[(3, 1)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cells = build_machine("gn", params, 1)
        halves = build_machine("gn", params, 2)
    names = [cells.name(u) for u in range(cells.num_states)]
    places = dict(zip(names, cells.state_places, strict=True))
    assert places["S0"] == (0.0, 0.0) and places["S6"] == (1 / 3, 2 / 3)
    assert places["on_passenger"] == (1.0, 1 / 3)  # the passenger's cell, (3, 1)
    assert places["picked_up"] is None
    # 2x2 sectors: each at the centre of its four cells.
    assert halves.state_places[:4] == ((1 / 6, 1 / 6), (1 / 6, 5 / 6), (5 / 6, 1 / 6),
                                       (5 / 6, 5 / 6))  # fmt: skip


def test_options_that_read_places_refuse_machines_without_them() -> None:
    config = TrainConfig(geco=True, gnn_readout="successors")
    check_places(config, [corridor()])
    with pytest.raises(ValueError, match="--gnn-readout successors read where machine states"):
        check_places(config, [corridor(), corridor(places=False)])
    placed = TrainConfig(geco=True, gnn_features="placed")
    with pytest.raises(ValueError, match="--gnn-features placed"):
        check_places(placed, [corridor(places=False)])
    check_places(TrainConfig(geco=True), [corridor(places=False)])


def test_variants_name_the_features_option() -> None:
    variant = parse_variant("AS+RS+GECO@successors,features=placed")
    assert variant.train_fields()["gnn_features"] == "placed"
    assert variant.train_fields()["gnn_readout"] == "successors"
    assert variant.name == "AS+RS+GECO@successors,features=placed"
    with pytest.raises(ValueError, match="features 'where'; allowed: all, paper, placed"):
        parse_variant("AS+RS+GECO,features=where")
