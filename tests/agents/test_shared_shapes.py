"""Runs padded to a study's shapes: the padding is never drawn, evaluations of the real
contexts are unchanged, and runs of one variant trace the same programs."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

from rmgeco.agents.config import DEFAULT
from rmgeco.agents.dqn import Params
from rmgeco.agents.episodes import new_episode
from rmgeco.agents.evaluate import Evaluator
from rmgeco.agents.runner import Runner
from rmgeco.agents.setup import make_setup, pad_contexts
from rmgeco.agents.train import Trainer
from rmgeco.agents.train_config import TrainConfig
from rmgeco.experiments.config import ExperimentConfig
from rmgeco.experiments.protocol import plan, study_shapes, unit_contexts
from rmgeco.tasks.contexts import get_context_space

CONFIG = TrainConfig(algo=dataclasses.replace(DEFAULT, buffer_size=64), num_seeds=2,
                     eval_episodes=3, eval_interval=100, total_steps=200, progress=False,
                     abstract_state=True, reward_shaping=True, geco=True)  # fmt: skip


def test_padding_contexts_are_never_drawn_and_the_draws_are_unchanged() -> None:
    contexts = get_context_space("obstacles").sample("gn", 3, 1, seed=0, sector_size=2)
    setup, train, _ = make_setup(CONFIG, contexts)
    padded = pad_contexts(train, 7)
    assert padded.num_contexts == 7 and int(padded.num_real()) == 3
    assert np.asarray(padded.real).tolist() == [True] * 3 + [False] * 4
    keys = jax.random.split(jax.random.key(0), 500)
    draw = jax.jit(jax.vmap(lambda c, k: new_episode(setup, c, k)[2], (None, 0)))
    own, more = np.asarray(draw(train, keys)), np.asarray(draw(padded, keys))
    assert own.tolist() == more.tolist() and set(own.tolist()) == {0, 1, 2}


def test_evaluating_padded_sets_gives_the_same_results_for_the_real_contexts() -> None:
    contexts = get_context_space("obstacles").sample("gn", 2, 1, seed=3, sector_size=1)
    setup, _, sets = make_setup(CONFIG, contexts)
    wide = dataclasses.replace(setup, eval_contexts=9)
    keys = jax.random.split(jax.random.key(1), 2)
    trainer = Trainer(setup, make_setup(CONFIG, contexts)[1])
    params = jax.jit(lambda k: setup.algorithm.params(trainer.init(k).agent))(
        jax.random.split(jax.random.key(0), 2))  # fmt: skip
    assert isinstance(params, Params)
    plain, padded = Evaluator(setup, sets, 3)(params, keys), Evaluator(wide, sets, 3)(params, keys)
    assert Evaluator(wide, sets, 3).contexts.num_contexts == 9
    for name in ("source", "target"):
        for field in ("episode_return", "success", "length"):
            a, b = getattr(plain[name], field), getattr(padded[name], field)
            assert a.shape == b.shape and np.array_equal(a, b), (name, field)


@pytest.mark.slow
def test_the_units_of_one_variant_and_sector_size_trace_one_training_program() -> None:
    study = ExperimentConfig(name="shapes", sector_sizes=("2",), variants=("AS+RS+GECO",),
                             source_sizes=(1, 4), target_steps=200,
                             train=dataclasses.replace(CONFIG, total_steps=200))  # fmt: skip
    units = plan(study)
    shapes = study_shapes(study, units)["2"]
    assert shapes.contexts == 4 and shapes.eval_contexts == 4 + 1
    texts, own = set(), set()
    for unit in units:
        contexts = unit_contexts(study, unit)
        train_config = study.train_config(unit.variant, unit.phase)
        for padding, seen in ((shapes, texts), (None, own)):
            setup, train, _ = make_setup(train_config, contexts, ("source", "target"), padding)
            trainer = Trainer(setup, train)
            keys = jax.random.split(jax.random.key(0), 2)
            state = jax.eval_shape(trainer.init, keys)
            seen.add(jax.jit(trainer._chunk_batch).lower(train, state).as_text())
    assert len(texts) == 1  # scratch, both sources and both transfers: one program
    assert len(own) > 1  # unpadded they differ (1 or 4 training contexts)
    assert shapes.states == 4 + 2  # the 4x4 map's four 2x2 sectors, on_passenger, picked_up


@pytest.mark.slow
def test_a_runner_moved_onto_another_run_gives_that_runs_results() -> None:
    study = ExperimentConfig(name="shapes", sector_sizes=("2",), variants=("AS+RS+GECO",),
                             source_sizes=(1, 3), target_steps=200,
                             train=dataclasses.replace(CONFIG, total_steps=200))  # fmt: skip
    units = [u for u in plan(study) if u.phase == "source"]
    shapes = study_shapes(study, units)["2"]
    runners = []
    for unit in units:
        config = study.train_config(unit.variant, unit.phase)
        setup, train, sets = make_setup(config, unit_contexts(study, unit), ("source", "target"),
                                        shapes)  # fmt: skip
        runners.append((Runner(setup, train, sets), train, sets, config))
    first, (fresh, train, sets, config) = runners[0][0], runners[1]
    moved = first.on(train, sets)
    assert moved.trainer.contexts is train and first.trainer.contexts is not train
    assert moved.run(config).eval_rows == fresh.run(config).eval_rows
    assert moved.trainer.traces == first.trainer.traces  # the programs were not traced again
    other = make_setup(config, unit_contexts(study, units[0]), ("source", "target"))[1]
    with pytest.raises(ValueError, match="differ in structure or shapes"):
        first.trainer.on(other)  # unpadded: 1 training context, not the study's 3
