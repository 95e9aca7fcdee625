"""A study's runs share compiled programs: padding reward machines to the study's sizes
changes no result, and runs that trace the same programs reuse them."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import jax
import pytest

from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.envs.taxi.spaces import get_context_space
from rmgeco.experiments.programs import Programs
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.units import plan, run_unit, study_shapes, unit_contexts
from rmgeco.training.setup import Shapes, make_setup
from rmgeco.training.train import Trainer
from rmgeco.training.train_config import TrainConfig
from tests.geco_reference import contexts as geco_reference_contexts
from tests.geco_reference import run as run_geco_reference
from tests.tiny_study import TINY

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
@pytest.mark.xdist_group("tiny_study")  # on the worker that has computed tiny_run
def test_the_runs_of_a_study_share_programs_and_give_the_results_of_fresh_ones(
    tiny_run: tuple[Path, Programs], tmp_path: Path
) -> None:
    folder, programs = tiny_run
    trainers = [t for ts in programs.trainers.values() for t in ts]
    evaluators = [e for es in programs.evaluators.values() for e in es]
    # 3 runs: scratch and the transfer train on the target context, the source run on the
    # source context (one trainer: one context each); all evaluate on both (one evaluator).
    assert len(plan(TINY)) == 3 and len(trainers) == 1 and len(evaluators) == 1
    assert trainers[0].traces["chunk"] == 1 and evaluators[0].traces == 1  # traced once
    # The transfer ran on programs that scratch and its source built; run again on programs
    # of its own, it writes the same rows. (Programs of the same shapes, compiled apart:
    # quick compile suffices, unlike the padding test.)
    alone = ResultsStore.open(tmp_path / "alone", {"study": 1})
    shutil.copytree(folder / "blobs", tmp_path / "alone/blobs")
    unit = next(u for u in plan(TINY) if u.phase == "transfer")
    run_unit(TINY, alone, unit, shapes=study_shapes(TINY, plan(TINY))[unit.resolution])
    assert alone.read_unit(unit.name) == ResultsStore.load(folder).read_unit(unit.name)


def test_a_trainer_is_not_moved_onto_contexts_of_other_shapes() -> None:
    contexts = get_context_space("obstacles").sample("gn", 2, 1, seed=3, resolution=1)
    setup, train, _ = make_setup(CONFIG, contexts)
    trainer = Trainer(setup, train)
    again = trainer.on(jax.tree.map(lambda x: x, train))
    assert again.contexts is not trainer.contexts and again._chunk is trainer._chunk
    one = make_setup(CONFIG, dataclasses.replace(contexts, source=contexts.source[:1]))[1]
    with pytest.raises(ValueError, match="differ in structure or shapes"):
        trainer.on(one)
