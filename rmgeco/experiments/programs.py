"""A study's compiled programs, shared by its runs.

Every run of a study builds a :class:`rmgeco.training.runner.Runner`: a training program
(:class:`~rmgeco.training.train.Trainer`) and an evaluation program
(:class:`~rmgeco.training.evaluate.Evaluator`). Runs whose configuration is the same up to the
loop's fields, with the same network and arrays of the same shapes, trace the same programs:
:class:`Programs` keeps each one built and moves it onto the next such run's arrays
(``Trainer.on``, ``Evaluator.on``), so it is traced and compiled once. In a transfer study
the scratch run and the transfers of one variant share a training program (they train on
the target set), and runs with as many evaluation contexts share an evaluator. Results are
those of programs built anew: the same program on the same inputs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import TypeVar

from rmgeco.training.evaluate import Evaluator
from rmgeco.training.runner import LOOP_FIELDS, Runner
from rmgeco.training.setup import ContextArrays, Setup
from rmgeco.training.train import Trainer
from rmgeco.training.train_config import TrainConfig

P = TypeVar("P", Trainer, Evaluator)


def program_key(setup: Setup, where: Hashable) -> tuple[Hashable, ...]:
    """What two runs' programs must share beside their arrays' shapes: the config up to the
    loop's fields, the networks, the RM width, and ``where`` (e.g. the resolution: a study's
    runs of one resolution have one task)."""
    defaults = TrainConfig()
    config = dataclasses.replace(setup.config, **{f: getattr(defaults, f) for f in LOOP_FIELDS})
    return (config, setup.network, setup.encoder, setup.num_rm_states, where)


@dataclass
class Programs:
    """The trainers and evaluators built so far, by :func:`program_key`."""

    trainers: dict[tuple[Hashable, ...], list[Trainer]] = field(default_factory=dict)
    evaluators: dict[tuple[Hashable, ...], list[Evaluator]] = field(default_factory=dict)

    def runner(
        self, setup: Setup, contexts: ContextArrays, eval_sets: dict[str, ContextArrays],
        where: Hashable,
    ) -> Runner:  # fmt: skip
        """A runner of ``setup`` on these arrays, with programs built before where they fit."""
        key = program_key(setup, where)
        trainer = _reuse(self.trainers.setdefault(key, []), lambda t: t.on(contexts),
                         lambda: Trainer(setup, contexts))  # fmt: skip
        evaluator = _reuse(self.evaluators.setdefault(key, []), lambda e: e.on(eval_sets),
                           lambda: Evaluator(setup, eval_sets, setup.config.eval_episodes))  # fmt: skip
        return Runner(setup, contexts, eval_sets, trainer=trainer, evaluator=evaluator)


def _reuse(built: list[P], move: Callable[[P], P], build: Callable[[], P]) -> P:
    for program in built:
        try:
            return move(program)
        except ValueError:  # other shapes
            continue
    program = build()
    built.append(program)
    return program
