"""The paper's figures as experiment presets, plus ``fig7-ablation`` (why Fig. 7 shows no
GECO effect: one change of GECO per variant), ``settings-ap`` / ``-pd`` / ``-pdfc`` (beyond
the paper: its next step, the other task settings), ``office-tasks`` / ``office-objects``
(transfer on the Office domain: the paper's "more complex domains"), ``office-crm`` (a
:class:`LearningStudy`: the reward-machine literature's Office protocol, Q-learning with and
without RS and CRM, no transfer) and ``smoke``.

Each preset is an :class:`ExperimentConfig`; ``quick`` gives a version that runs in minutes
on a 2-core CPU: fewer seeds and steps, and for the grids of fig3-like presets two of the
three resolutions and the smallest and largest source sets (every preset's distinct shapes
compile once per run, about 5-15 s each, which dominates short runs). Any field can still be
overridden from the command line (``rmgeco reproduce fig3 --quick --num-seeds 8``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from rmgeco.algorithms.dqn import GRID, OFFICE, DQNConfig
from rmgeco.experiments.learning import (
    CRAFT_MAPS,
    CRAFT_PROTOCOL,
    OFFICE_PROTOCOL,
    TABULAR_VARIANTS,
    WATER_MAPS,
    WATER_NETWORK_VARIANTS,
    WATER_PROTOCOL,
    WATER_QUICK_ALGO,
    WATER_QUICK_HRM,
    WATER_VARIANTS,
    LearningStudy,
)
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.units import plan
from rmgeco.training.train_config import TrainConfig

Study = ExperimentConfig | LearningStudy

_FIG3 = ExperimentConfig(
    name="fig3", setting="gn", context_space="obstacles", resolutions=("whole", "2", "1"),
    variants=("AS+RS", "AS+RS+GECO"), source_sizes=(1, 5, 10), target_steps=30_000,
    # Evaluations every 250 steps for the first 5,000 of every run (a target is learnt from
    # scratch in about 10,000), then every 2,500: TT resolves to 250 steps where it falls.
    train=TrainConfig(num_seeds=15, total_steps=60_000, eval_episodes=10, eval_interval=250,
                      dense_eval_steps=5_000, late_eval_interval=2_500),
)  # fmt: skip


FIG7_ABLATION = (
    "AS+RS",  # blind to the context: the baseline
    "AS+RS+GECO",  # the paper's GECO: 3 GAT layers, the current state's embedding
    "AS+RS+GECO,depth=6",  # the receptive field: 6 hops reach across the 4x4 grid
    "AS+RS+GECO,layer=gatv2",
    "AS+RS+GECO,layer=gine",  # edge features (shaped rewards) in the messages, not only weights
    "AS+RS+GECO@both",  # the current state's embedding and the mean over states
    "AS+GECO",  # without shaping
)
"""Why Fig. 7 shows no GECO effect: its 1x1 cell from 10 sources, one change per variant,
sources trained twice as long (docs/experiments.md)."""


ZERO_SHOT_LEVERS = (
    "AS+RS",  # blind to the context: the baseline
    "AS+RS+GECO",  # today's GECO (the paper's): the current state's embedding
    "AS+RS+GECO,features=placed",  # what the embedding is made of: places, potentials, moves
    "AS+RS+GECO@successors",  # the readout: the current state's successors, by the way they lie
    "AS+RS+GECO@successors,features=placed",  # both
)
"""The zero-shot levers, each alone, then together (``docs/zero-shot.md``)."""
_ZERO_SHOT = dataclasses.replace(
    _FIG3, name="zero-shot", context_space="fixed-entities", resolutions=("1",),
    source_sizes=(10,), num_target=5, context_draws=3, target_steps=10_000,
    variants=ZERO_SHOT_LEVERS,
)  # fmt: skip
"""fig7's protocol (GN 4x4, the passenger's cell hidden, the 1x1 machine, 10 sources, 15
seeds, 60,000 source steps) on 3 context draws of 5 unseen targets each; the targets' first
10,000 steps (they are learnt from scratch in about that many)."""


def _train(config: ExperimentConfig, **fields: Any) -> TrainConfig:
    """``config.train`` with these fields changed."""
    return dataclasses.replace(config.train, **fields)


def _grid_transfer(
    setting: str, space: str, sizes: tuple[int, ...], options: tuple[str, ...] = (),
    algo: DQNConfig = OFFICE,
) -> ExperimentConfig:  # fmt: skip
    """A transfer study on one of the reward-machine literature's grid worlds (Office,
    Craft): DQN at gamma 0.9 (``algo``), AS (the RM state's one-hot) + RS with and without
    GECO."""
    return ExperimentConfig(
        name=f"{setting}-{space}",
        setting=setting,
        context_space=space,
        resolutions=("1",),
        task_options=options,
        variants=("AS+RS", "AS+RS+GECO"),
        source_sizes=sizes,
        target_steps=50_000,
        train=TrainConfig(
            algo=algo,
            num_seeds=15,
            total_steps=100_000,
            eval_interval=5_000,
            eval_episodes=1,  # deterministic env and start: every greedy episode is the same
            abstract_state_kind="rm_state",  # the labels do not tell the RM state here
        ),
    )


PRESETS: dict[str, Study] = {
    "fig3": _FIG3,
    "fig5": dataclasses.replace(_FIG3, name="fig5", source_sizes=(2, 3, 20)),
    "fig6": dataclasses.replace(
        _FIG3,
        name="fig6",
        context_space="changing-entities",
        resolutions=("whole", "2", "1"),  # the paper's panels a-c: 3-, 6-, 18-state RMs
        variants=("plain", "GECO"),
        source_sizes=(1, 2, 5, 10),
        train=_train(_FIG3, num_seeds=5),
    ),
    "fig7": dataclasses.replace(_FIG3, name="fig7", context_space="fixed-entities"),
    "fig8": dataclasses.replace(_FIG3, name="fig8", variants=("AS+RS+GECO", "AS+RS+GECO@mean")),
    "fig7-ablation": dataclasses.replace(
        _FIG3,
        name="fig7-ablation",
        context_space="fixed-entities",
        resolutions=("1",),
        source_sizes=(10,),
        variants=FIG7_ABLATION,
        train=_train(_FIG3, num_seeds=10, total_steps=120_000),
    ),
    "zero-shot": _ZERO_SHOT,
    "zero-shot-worlds": dataclasses.replace(
        _ZERO_SHOT,
        name="zero-shot-worlds",
        context_space="walls-entities",
        task_options=("domain_map=SMALL_MAP",),
        source_sizes=(200,),
        num_target=20,
        context_draws=2,
        eval_sources=20,  # 20 of the 200 sources: evaluating all of them took most of the time
        # Each lever alone was measured on its first draw (docs/zero-shot.md); the preset
        # sets the recommended one against the baseline and the paper's GECO, 5 seeds a draw.
        variants=("AS+RS", "AS+RS+GECO", "AS+RS+GECO@successors,features=placed"),
        train=_train(
            _ZERO_SHOT,
            num_seeds=5,
            total_steps=100_000,
            eval_interval=5_000,
            dense_eval_steps=0,
            late_eval_interval=None,
            eval_episodes=4,
            gnn_encode="rows",
        ),
    ),
    "zero-shot-observed": dataclasses.replace(
        _ZERO_SHOT,
        name="zero-shot-observed",
        context_space="changing-entities",
        variants=("AS+RS", "AS+RS+GECO@successors,features=placed"),
    ),
    **{
        f"settings-{setting}": dataclasses.replace(
            _FIG3,
            name=f"settings-{setting}",
            setting=setting,
            context_space="changing-entities",
            resolutions=("whole",),
            source_sizes=(5,),
            target_steps=50_000,
            train=_train(_FIG3, num_seeds=5, total_steps=100_000),
        )
        for setting in ("ap", "pd", "pdfc")
    },
    **{
        f"office-{space}": _grid_transfer("office", space, sizes)
        for space, sizes in (("tasks", (1, 3)), ("objects", (1, 5, 10)))
    },
    # tasks: t1-t10 on map 1, an unseen task as the target; maps: t1 (a short task) on the
    # published maps, an unseen map as the target
    "craft-tasks": _grid_transfer("craft", "tasks", (1, 5, 9), algo=GRID),
    "craft-maps": _grid_transfer("craft", "maps", (1, 5, 10), ('task="t1"',), algo=GRID),
    "smoke": ExperimentConfig(
        name="smoke",
        setting="gn",
        context_space="obstacles",
        resolutions=("whole",),
        variants=("AS+RS", "AS+RS+GECO"),
        source_sizes=(1, 2),
        target_steps=500,
        train=TrainConfig(num_seeds=2, total_steps=1_000, eval_interval=500, eval_episodes=2),
    ),
    "office-crm": LearningStudy(),
    "office": LearningStudy(
        name="office",
        variants=TABULAR_VARIANTS,
        train=dataclasses.replace(OFFICE_PROTOCOL, recent_episodes=1000),
    ),
    "office-single": LearningStudy(
        name="office-single",
        num_contexts=1,
        task_options=('tasks=["t3"]',),
        variants=TABULAR_VARIANTS,
        train=dataclasses.replace(OFFICE_PROTOCOL, recent_episodes=100),  # as published
    ),
    "craft": LearningStudy(
        name="craft",
        setting="craft",
        context_space="tasks",
        num_contexts=10,
        groups=CRAFT_MAPS,
        variants=TABULAR_VARIANTS,
        train=CRAFT_PROTOCOL,
    ),
    "craft-single": LearningStudy(
        name="craft-single",
        setting="craft",
        context_space="tasks",
        num_contexts=1,
        task_options=('tasks=["t10"]',),
        groups=CRAFT_MAPS,
        variants=TABULAR_VARIANTS,
        train=dataclasses.replace(CRAFT_PROTOCOL, recent_episodes=100),  # as published
    ),
    "water": LearningStudy(
        name="water",
        setting="water",
        context_space="tasks",
        num_contexts=10,
        groups=WATER_MAPS,
        variants=WATER_VARIANTS + WATER_NETWORK_VARIANTS,
        train=WATER_PROTOCOL,
    ),
    "water-single": LearningStudy(
        name="water-single",
        setting="water",
        context_space="tasks",
        num_contexts=1,
        task_options=('tasks=["t10"]',),
        groups=WATER_MAPS,
        variants=WATER_VARIANTS,
        train=dataclasses.replace(WATER_PROTOCOL, recent_episodes=100),  # as published
    ),
}
"""The presets by name (see ``docs/experiments.md`` for what each reproduces)."""


def _water_quick(train: TrainConfig) -> TrainConfig:
    return dataclasses.replace(train, algo=WATER_QUICK_ALGO, num_seeds=4, total_steps=500_000,
                               eval_interval=50_000)  # fmt: skip


QUICK: dict[str, Study] = {
    name: dataclasses.replace(
        study,
        groups=WATER_MAPS[:2],
        train=_water_quick(study.train),
        hrm_algo=WATER_QUICK_HRM,
        variants=WATER_VARIANTS,
    )
    for name, study in PRESETS.items()
    if isinstance(study, LearningStudy) and study.setting == "water"
}
"""Quick forms of their own, where :func:`quick`'s general rule would not fit (Water: the
published network is GPU-sized): two start states, 2 runs each, a smaller network
(:data:`rmgeco.experiments.learning.WATER_QUICK_ALGO`, and for HRM ``WATER_QUICK_HRM``),
500,000 steps, the six variants of :data:`~rmgeco.experiments.learning.WATER_VARIANTS` (not
the network variants: they are the published network's size or more), greedy evaluations
every 50,000 (an evaluation of Water's ten 600-step tasks costs seconds here: at every
20,000 they took most of the study's time)."""

ABOUT: dict[str, tuple[str, str]] = {
    "fig3": ("the paper's Fig. 3: GN 4x4 obstacles, AS+RS vs AS+RS+GECO, 3 resolutions x 1/5/10 "
             "sources", "25 min"),
    "fig5": ("Fig. 5: fig3 with 2, 3 and 20 sources", "18 min"),
    "fig6": ("Fig. 6: changing entities, plain vs GECO, 3 resolutions x 1/2/5/10 sources",
             "25 min"),
    "fig7": ("Fig. 7: fig3 on fixed entities (only the machine says where the passenger is)",
             "27 min"),
    "fig8": ("Fig. 8: the current-state vs the mean readout of GECO", "37 min, with other work"),
    "fig7-ablation": ("why fig7 shows no GECO effect: one change of GECO per variant, 10 "
                      "sources", "42 min, with other work"),
    "settings-ap": ("beyond the paper: Apple Picking, AS+RS vs AS+RS+GECO, 5 sources", "3 min"),
    "settings-pd": ("beyond the paper: Pickup and Drop-off, AS+RS vs AS+RS+GECO, 5 sources",
                    "3 min"),
    "settings-pdfc": ("beyond the paper: Pickup and Drop-off with fuel, 5 sources", "3 min"),
    "office-tasks": ("Office: a held-out task of t1-t4 as the target, DQN", "11 min"),
    "office-objects": ("Office: t3 with its objects' cells drawn per context, DQN",
                       "not timed in full; 21 min with 5 seeds"),
    "smoke": ("seconds per run, for the tests: 2 seeds, 1,000 steps", "2.4 min, compiling"),
    "zero-shot": ("GECO's zero-shot levers on fig7's protocol (passenger cell hidden, 1x1, 10 "
                  "sources), 3 context draws of 5 unseen targets", "26.8 min (2026-12-25)"),
    "zero-shot-worlds": ("zero-shot on many worlds: walls and hidden passenger cells drawn per "
                         "context on the original's 5 x 5 map, 1x1, 200 sources, 2 draws of "
                         "20 unseen targets", "27.8 min (2026-12-25)"),
    "zero-shot-observed": ("zero-shot with the passenger's cell in the observation: what an "
                           "observation gives", "8.9 min (2026-12-25)"),
    "craft-tasks": ("Craft: an unseen task of t1-t10 on map 1 as the target, DQN, GECO",
                    "4.9 min (2026-12-24)"),
    "craft-maps": ("Craft: t1 on an unseen published map as the target, DQN, GECO",
                   "4.0 min (2026-12-24)"),
    "office-crm": ("the reward-machine literature's Office protocol: Q-learning plain / RS / CRM "
                   "/ CRM+RS, 60 seeds, no transfer", "0.5 min"),
    "office": ("the reward-machine literature's whole Office protocol: t1-t4 in turn, 60 "
               "seeds, Q-learning plain / RS / CRM / RS+CRM, HRM / RS+HRM", "1.1 min (2026-12-24)"),
    "office-single": ("the Office protocol's single task: t3 alone, 60 seeds, the same six "
                      "variants", "0.8 min (2026-12-24)"),
    "craft": ("the reward-machine literature's Craft protocol: t1-t10 in turn, 6 runs on each "
              "of maps 1-10, Q-learning plain / RS / CRM / RS+CRM, HRM / RS+HRM",
              "23 min (2026-12-24; 35 min earlier that day)"),
    "craft-single": ("the Craft protocol's single task: t10 alone, 6 runs on each of maps "
                     "1-10", "7.7 min (2026-12-24)"),
    "water": ("the reward-machine literature's Water protocol: t1-t10 in turn, 2 runs on each "
              "of start states 1-10, the reference's DQN plain / RS / CRM / RS+CRM, deep HRM "
              "/ RS+HRM, CRM on 3 other networks, QRM (--quick: the first six)", "GPU-sized, not run in full; --quick 31.9 min (2026-12-24)"),
    "water-single": ("the Water protocol's single task: t10 alone, 2 runs on each of start "
                     "states 1-10", "GPU-sized, not run in full; --quick 19.6 min (2026-12-24)"),
}  # fmt: skip
"""Per preset, what it runs and its wall time in full on the project's 2-core CPU
(measured 2026-12-17 or before, a cold compile cache; ``docs/experiments.md``, where the
measurements are)."""


def preset_listing() -> str:
    """One line per preset: its name, runs and seeds, what it runs, and its wall time."""
    lines, width = [], max(map(len, PRESETS)) + 2
    for name, config in PRESETS.items():
        what, wall = ABOUT[name]
        runs = len(config.variants) if isinstance(config, LearningStudy) else len(plan(config))
        lines.append(f"  {name:<{width}}{runs} runs x {config.train.num_seeds} seeds; {what} "
                     f"({wall})")  # fmt: skip
    return "\n".join(lines)


def quick(config: Study) -> Study:
    """A minutes-long version of ``config`` (see the module docstring)."""
    if isinstance(config, LearningStudy):
        train = config.train
        if not config.groups:
            return dataclasses.replace(config, train=dataclasses.replace(
                train, num_seeds=min(train.num_seeds, 8),
                total_steps=min(train.total_steps, 20_000)))  # fmt: skip
        # Runs over several maps (Craft): two maps, 4 seeds each, a quarter of the steps
        # (their tasks take hundreds of thousands of steps to learn).
        return dataclasses.replace(config, groups=config.groups[:2], train=dataclasses.replace(
            train, num_seeds=8, total_steps=train.total_steps // 4))  # fmt: skip
    sizes = sorted(set(config.source_sizes))
    resolutions = config.resolution_names
    train = config.train
    return dataclasses.replace(
        config,
        target_steps=min(config.target_steps, 10_000),
        source_sizes=tuple(dict.fromkeys([sizes[0], sizes[-1]])),
        resolutions=tuple(dict.fromkeys([resolutions[0], resolutions[-1]])),
        train=_train(config, num_seeds=min(train.num_seeds, 4),
                total_steps=min(train.total_steps, 20_000),
                eval_interval=min(train.eval_interval, 2_500),
                eval_episodes=min(train.eval_episodes, 5)),
    )  # fmt: skip


def get_preset(name: str, quick_run: bool = False) -> Study:
    """The named preset (its quick version with ``quick_run``); ValueError naming the
    presets otherwise."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; allowed: {', '.join(PRESETS)}")
    if quick_run:
        return QUICK[name] if name in QUICK else quick(PRESETS[name])
    return PRESETS[name]
