"""A study's runs share compiled programs: padding reward machines to the study's sizes
changes no result, and runs that trace the same programs reuse them."""

from __future__ import annotations

import dataclasses
import shutil

import jax
import pytest

from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.experiments.executors import LocalExecutor
from rmgeco.experiments.programs import Programs
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.transfer_protocol import run_experiment
from rmgeco.experiments.units import plan, run_unit, study_shapes, unit_contexts
from rmgeco.training.setup import Shapes, make_setup
from rmgeco.training.train import Trainer
from rmgeco.training.train_config import TrainConfig
from tests.geco_reference import contexts as geco_reference_contexts
from tests.geco_reference import run as run_geco_reference

CONFIG = TrainConfig(algo=dataclasses.replace(DEFAULT, buffer_size=64), num_seeds=2,
                     eval_episodes=2, eval_interval=50, total_steps=100, progress=False,
                     abstract_state=True, reward_shaping=True, geco=True,
                     gnn_depth=1)  # fmt: skip
STUDY = ExperimentConfig(name="shapes", resolutions=("1",), variants=("AS+RS+GECO",),
                         source_sizes=(1, 3), target_steps=100, train=CONFIG)  # fmt: skip


@pytest.mark.slow
@pytest.mark.full_compile  # padded programs give the bits of unpadded ones, as users compile
@pytest.mark.xdist_group("geco_reference")
def test_padding_the_machines_beyond_their_sizes_changes_no_result(geco_reference) -> None:
    setup, train, _ = make_setup(geco_reference.config, geco_reference_contexts())
    bigger = Shapes(states=21, edges=9, terms=3, graph_edges=120, slots=2)
    wide_setup, wide_train, _ = make_setup(setup.config, geco_reference_contexts(), shapes=bigger)
    # Edges, terms and graph edges padded; states and slots kept (see Shapes.within).
    assert wide_train.rm.edge_valid.shape[1:] == (18, 9) != train.rm.edge_valid.shape[1:]
    assert wide_train.rm.term_valid.shape[-1] == 3 and wide_setup.num_rm_states == 18
    assert wide_train.graphs.node_mask.shape == train.graphs.node_mask.shape
    wide = run_geco_reference(shapes=bigger)
    assert wide.eval_rows == geco_reference.eval_rows
    assert [r["loss"] for r in wide.train_rows] == [r["loss"] for r in geco_reference.train_rows]


def test_study_shapes_are_the_largest_of_each_sector_size() -> None:
    units = plan(STUDY)
    shapes = study_shapes(STUDY, units)["1"]
    for unit in units:
        config = STUDY.train_config(unit.variant, unit.phase)
        _, train, _ = make_setup(config, unit_contexts(STUDY, unit), ("source", "target"))
        padded = make_setup(config, unit_contexts(STUDY, unit), ("source", "target"), shapes)[1]
        assert padded.rm.edge_valid.shape[1:] == (train.rm.edge_valid.shape[1], shapes.edges)
        assert train.rm.edge_valid.shape[2] <= shapes.edges
    assert shapes.states == 16 + 2  # the 4x4 map's 1x1 sectors, on_passenger, picked_up


@pytest.mark.slow
def test_the_runs_of_a_study_share_programs_and_give_the_results_of_fresh_ones(
    tmp_path,
) -> None:
    programs = Programs()
    shared = ResultsStore.open(tmp_path / "shared", {"study": 1})
    run_experiment(STUDY, shared, lambda _: None, executor=LocalExecutor(programs))
    trainers = [t for ts in programs.trainers.values() for t in ts]
    evaluators = [e for es in programs.evaluators.values() for e in es]
    # 5 runs: scratch, both transfers and the 1-source run train on one context (one
    # trainer), the 3-source run on three; they evaluate on 2 or 4 contexts (two evaluators).
    assert len(plan(STUDY)) == 5 and len(trainers) == 2 and len(evaluators) == 2
    assert all(t.traces["chunk"] == 1 for t in trainers)  # each traced once, then reused
    assert sorted(e.traces for e in evaluators) == [1, 1]
    # A run on programs built by others (the 3-source transfer: scratch's trainer, its
    # source's evaluator), run again on programs of its own: the same rows. (Programs of
    # the same shapes, compiled apart: quick compile suffices, unlike the padding test.)
    alone = ResultsStore.open(tmp_path / "alone", {"study": 1})
    shutil.copytree(tmp_path / "shared/blobs", tmp_path / "alone/blobs")
    name = "transfer/AS+RS+GECO/1x1/n=3"
    unit = {u.name: u for u in plan(STUDY)}[name]
    run_unit(STUDY, alone, unit, shapes=study_shapes(STUDY, plan(STUDY))["1"])
    assert alone.read_unit(name) == shared.read_unit(name)


def test_a_trainer_is_not_moved_onto_contexts_of_other_shapes() -> None:
    contexts = get_context_space("obstacles").sample("gn", 2, 1, seed=3, resolution=1)
    setup, train, _ = make_setup(CONFIG, contexts)
    trainer = Trainer(setup, train)
    again = trainer.on(jax.tree.map(lambda x: x, train))
    assert again.contexts is not trainer.contexts and again._chunk is trainer._chunk
    one = make_setup(CONFIG, dataclasses.replace(contexts, source=contexts.source[:1]))[1]
    with pytest.raises(ValueError, match="differ in structure or shapes"):
        trainer.on(one)
