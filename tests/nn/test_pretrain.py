"""Pretrained encoders: the way targets and alphabet-free columns against hand-computed
values, residual layers, pretrain -> save -> load -> the same embeddings, a run seeded from
the file (frozen: no updates), and the refusals."""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.cli import main
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.nn.encoder_file import load, matched_params, resolve, save
from rmgeco.nn.gnn import GINELayer, RMEncoder
from rmgeco.nn.message_passing import make_edges
from rmgeco.nn.pretrain import Bank, PretrainOptions, WayHeads, losses, pretrain
from rmgeco.rm.graph import alphabet_free, stack_graphs, to_graph
from rmgeco.rm.ways import way_targets
from rmgeco.training.pretrained import encoder_architecture
from rmgeco.training.setup import machine_graph, make_setup
from rmgeco.training.train import Trainer, seed_keys
from tests.rm.test_graph_places import corridor
from tests.training.test_train import config

GAMMA = 0.9
ENCODER = RMEncoder(layer="gine", depth=2, hidden=16, dropout=0.5, dropout_impl="hash",
                    skip="residual")  # fmt: skip


def test_way_targets_of_the_corridor() -> None:
    # A (0, 0) -> B (0, 0.5) right; B -> A left, B -> C (0.5, 0.5) down; C -> B up,
    # C -> G (0.5, 1) right; G's one successor (the terminal) has no place.
    targets = way_targets(corridor(), GAMMA, num_nodes=6)
    np.testing.assert_allclose(targets.potential, [0.9**3, 0.9**2, 0.9, 1.0, 0.0, 0.0],
                               rtol=1e-6)  # fmt: skip
    up, down, left, right = np.eye(4)
    np.testing.assert_array_equal(targets.ways, [right, down, right, 0 * up, 0 * up, 0 * up])
    np.testing.assert_array_equal(targets.has_way, [True, True, True, False, False, False])
    del left


def test_alphabet_free_columns_name_no_proposition() -> None:
    graph = alphabet_free(to_graph(corridor(), GAMMA, placed=True))
    np.testing.assert_array_equal(graph.node_features, [
        [1, 0, 1, 0, 0], [0, 0, 1, 0, 0.5], [0, 0, 1, 0.5, 0.5], [0, 0, 1, 0.5, 1],
        [0, 1, 0, 0, 0]])  # fmt: skip
    edges = {(int(u), int(v)): list(row) for u, v, row in
             zip(graph.senders, graph.receivers, graph.edge_features, strict=True)}  # fmt: skip
    assert edges[(1, 2)] == [0, 0, 0.5, 0]  # reward, self-loop, move down
    assert edges[(3, 4)] == [1, 0, 0, 0]  # the goal edge pays 1; the terminal has no place
    assert edges[(2, 2)] == [0, 1, 0, 0]
    # Another alphabet, the same columns: machine_graph's "places" is this.
    other = machine_graph(corridor(), "places", GAMMA, alphabet=("a", "b", "c", "g", "p", "z"))
    np.testing.assert_array_equal(other.node_features, graph.node_features)
    with pytest.raises(ValueError, match="needs a placed graph"):
        alphabet_free(to_graph(corridor(), GAMMA))


def test_residual_layers_add_their_output_to_their_input() -> None:
    graph = machine_graph(corridor(), "places", GAMMA)
    encoder = RMEncoder(layer="gine", depth=2, hidden=8, dropout=0.0, skip="residual")
    variables = encoder.init(jax.random.key(0), graph, method="encode_nodes")
    edges = make_edges(graph, "segment")
    layer = GINELayer(8)
    first = jax.nn.relu(layer.apply({"params": variables["params"]["layers_0"]},
                                    jnp.asarray(graph.node_features), edges))  # fmt: skip
    # The second layer reads its input layer-normalised (a fresh norm: scale 1, bias 0).
    mean, var = first.mean(-1, keepdims=True), first.var(-1, keepdims=True)
    normed = (first - mean) / jnp.sqrt(var + 1e-6)
    second = layer.apply({"params": variables["params"]["layers_1"]}, normed,
                         edges.without_features())  # fmt: skip
    got = encoder.apply(variables, graph, method="encode_nodes")
    total = first + second  # 5 -> 8 wide: no skip at the first layer; then normalised
    mean, var = total.mean(-1, keepdims=True), total.var(-1, keepdims=True)
    np.testing.assert_allclose(got, (total - mean) / jnp.sqrt(var + 1e-6), rtol=1e-4, atol=1e-5)
    assert set(variables["params"]) == {"layers_0", "layers_1", "norm_1", "norm_out"}
    plain = dataclasses.replace(encoder, skip="none")
    assert set(plain.init(jax.random.key(0), graph, method="encode_nodes")["params"]) == {
        "layers_0", "layers_1"}  # fmt: skip


def _mirror(machine):
    places = [None if p is None else (p[1], p[0]) for p in machine.state_places]
    return dataclasses.replace(machine, state_places=tuple(places))


@functools.cache
def pretrained(steps: int = 300):
    machines = [corridor(), _mirror(corridor())]
    graphs = [machine_graph(m, "places", GAMMA) for m in machines]
    targets = [way_targets(m, GAMMA) for m in machines]
    options = PretrainOptions(steps=steps, batch_size=4, learning_rate=3e-3, held_out=0.0)
    return graphs, targets, pretrain(ENCODER, graphs, targets, options)


def test_pretraining_learns_the_potentials_and_the_ways() -> None:
    graphs, targets, (_, scores) = pretrained()
    model = WayHeads(dataclasses.replace(ENCODER, backend="segment"))

    fresh = model.init(jax.random.key(5), graphs[0])
    before = losses(model, fresh, Bank.of(graphs, targets), None)
    assert scores["potential_loss"] < 0.1 * float(before["potential_loss"])
    assert scores["way_accuracy"] == 1.0  # 6 states with a way out, all picked right


def test_pretrain_save_load_gives_the_same_embeddings(tmp_path) -> None:
    graphs, _, (params, _) = pretrained()
    architecture = encoder_architecture(config(geco=True, gnn_layer="gine", gnn_depth=2, gnn_hidden=16,
                                               gnn_skip="residual", gnn_features="places"),
                                        graphs[0])  # fmt: skip
    save(tmp_path / "enc.msgpack", architecture, params, {"note": "test"})
    file = load(str(tmp_path / "enc.msgpack"))
    assert file.architecture == architecture and file.report == {"note": "test"}
    bank = stack_graphs(graphs)
    template = ENCODER.init(jax.random.key(9), bank, method="encode_nodes")
    loaded = matched_params(file, architecture, template)
    np.testing.assert_array_equal(ENCODER.apply(loaded, bank, method="encode_nodes"),
                                  ENCODER.apply(params, bank, method="encode_nodes"))  # fmt: skip
    deeper = architecture | {"depth": 3}
    with pytest.raises(ValueError, match=r"depth=2 \(this run: 3\)"):
        matched_params(file, deeper, template)


def test_files_that_are_not_encoders_are_refused(tmp_path) -> None:
    junk = tmp_path / "junk.msgpack"
    junk.write_bytes(b"\x93not an encoder")
    with pytest.raises(ValueError, match="not an rmgeco encoder file"):
        load(str(junk))
    with pytest.raises(FileNotFoundError, match="no shipped encoder of that name"):
        resolve("no-such-encoder")


def _run_trainer(path, **changes) -> Trainer:
    contexts = get_context_space("obstacles").sample("gn", 2, 1, seed=0, resolution=1)
    fields = dict(abstract_state=True, geco=True, gnn_layer="gine", gnn_depth=2, gnn_hidden=16,
                  gnn_skip="residual", gnn_features="places", gnn_encoder=str(path))  # fmt: skip
    run = config(**(fields | changes))
    setup, source, _ = make_setup(run, contexts)
    return Trainer(setup, source)


@pytest.mark.slow
def test_a_run_starts_from_the_file_and_a_frozen_one_keeps_it(tmp_path) -> None:
    graphs, _, (params, _) = pretrained()
    # Pretrained on two corridors, read on Multi-Taxi's machines: the columns are the same.
    path = tmp_path / "enc.msgpack"
    run_config = config(geco=True, gnn_layer="gine", gnn_depth=2, gnn_hidden=16, gnn_skip="residual",
                        gnn_features="places")  # fmt: skip
    save(path, encoder_architecture(run_config, graphs[0]), params, {})
    frozen = _run_trainer(path, geco_frozen=True)
    start = frozen.init(seed_keys(frozen.setup.config))
    for got, want in zip(jax.tree.leaves(start.agent.learner.params.embed),
                         jax.tree.leaves(params), strict=True):  # fmt: skip
        np.testing.assert_array_equal(got, np.broadcast_to(want, got.shape))
    start = jax.tree.map(jnp.copy, start)
    state, _ = frozen.chunk(jax.tree.map(jnp.copy, start))
    for got, want in zip(jax.tree.leaves(state.agent.learner.params.embed),
                         jax.tree.leaves(start.agent.learner.params.embed), strict=True):  # fmt: skip
        np.testing.assert_array_equal(got, want)
    assert any(not np.array_equal(a, b) for a, b in zip(
        jax.tree.leaves(state.agent.learner.params.q),
        jax.tree.leaves(start.agent.learner.params.q), strict=True))  # fmt: skip
    with pytest.raises(ValueError, match=r"skip='residual' \(this run: 'none'\)"):
        _run_trainer(path, geco_frozen=True, gnn_skip="none").init(seed_keys(run_config))


def test_the_pretrain_command_draws_trains_and_saves(tmp_path, capsys) -> None:
    out = tmp_path / "enc.msgpack"
    status = main(["encoder", "pretrain", "--out", str(out), "--space", "walls-entities",
                   "--draws", '{"domain_map": "SMALL_MAP"}', "--resolutions", "1", "2",
                   "--contexts", "4", "--steps", "3", "--gnn-depth", "2", "--gnn-hidden", "8",
                   "--held-out", "0.25"])  # fmt: skip
    assert status == 0
    printed = capsys.readouterr()
    assert "8 machines" in printed.out and "2 held-out machines" in printed.out
    assert "step 3/3" in printed.err
    file = load(str(out))
    assert file.architecture["depth"] == 2 and file.architecture["features"] == "places"
    assert (file.architecture["node_columns"], file.architecture["edge_columns"]) == (5, 4)
    assert file.report["machines"] == 8 and file.report["options"]["contexts"] == 4
    status = main(["encoder", "pretrain", "--out", str(out), "--draws", "[1]"])
    assert status == 2 and "a JSON object of options" in capsys.readouterr().err


def test_the_shipped_encoder_is_the_documented_one() -> None:
    file = load("taxi-ways")
    assert file.architecture == {"layer": "gine", "depth": 8, "hidden": 32, "heads": 1,
                                 "skip": "residual", "features": "places", "node_columns": 5,
                                 "edge_columns": 4}  # fmt: skip
    options = file.report["options"]
    assert (options["space"], options["resolutions"], options["contexts"], options["steps"]) == (
        "walls-entities", ["1", "2"], 250, 3000)  # fmt: skip
    assert file.report["machines"] == 1000
    # A 4x4 map's machine (not among its maps) reads with it: the columns are alphabet-free.
    contexts = get_context_space("fixed-entities").sample("gn", 1, 0, seed=0, resolution=1)
    graph = machine_graph(contexts.contexts("source")[0].machine, "places", GAMMA)
    encoder = RMEncoder(layer="gine", depth=8, hidden=32, skip="residual")
    template = encoder.init(jax.random.key(0), graph, method="encode_nodes")
    loaded = matched_params(file, file.architecture, template)
    assert np.isfinite(encoder.apply(loaded, graph, method="encode_nodes")).all()
