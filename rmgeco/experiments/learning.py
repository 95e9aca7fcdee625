"""Learning studies: several variants trained on one context set, compared by their learning
curves (no transfer), the way the reward-machine literature reports Office results.

:class:`LearningStudy` (the ``office-crm`` preset: tabular Q-learning plain, +RS, +CRM,
+CRM+RS on Office t1-t4 in turn, 60 seeds, 100,000 steps, gamma 0.9). Each variant is one unit
of a results store (``source/<variant>/<resolution>/n=<contexts>``: all seeds at once), so an
interrupted study resumes. The score of one greedy evaluation of one context is its average
reward per step divided by the optimal policy's (return / length over optimal return /
optimal length; 0 when the episode is not rewarded); a seed's score at a step is the mean
over the contexts. ``metrics.csv`` holds, per variant, the 25 / 50 / 75 % percentiles over
seeds at every evaluation (``metric`` ``score``, statistic ``p25`` / ``p50`` / ``p75``, column
``step``) and the first step at which the median reaches ``threshold`` (``steps_to_median``,
empty when it never does); ``summary.md`` the table; ``rmgeco plot FOLDER`` draws the
median curves with their 25-75 % bands (:mod:`rmgeco.experiments.learning_plot`).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import tyro

from rmgeco.algorithms.dqn import WATER
from rmgeco.algorithms.qlearning import QLearningConfig
from rmgeco.core.contexts import ContextSet
from rmgeco.core.registry import get_context_space
from rmgeco.core.task import parse_resolution, parse_task_options
from rmgeco.experiments.algo_options import canonical, split_options, with_options
from rmgeco.experiments.executors import StudyProgress
from rmgeco.experiments.learning_scores import (
    PERCENTILES,
    best_rates,
    best_training_rates,
    optimal_rates,
    percentile_rows,
    score_curves,
    training_curves,
)
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.study_config import resolution_label
from rmgeco.experiments.units import Unit, store_rows
from rmgeco.training.mods import hierarchical, mod_fields
from rmgeco.training.runner import Runner
from rmgeco.training.setup import make_grouped_setup, make_setup
from rmgeco.training.train_config import TrainConfig

OFFICE_PROTOCOL = TrainConfig(
    algo=QLearningConfig(), num_seeds=60, total_steps=100_000, eval_interval=1_000,
    eval_episodes=1, context_order="round_robin",
)  # fmt: skip
"""The published Office protocol (``reference/office-world-facts.md``): Q-learning's
hyperparameters, tasks in turn, 1e5 steps, 60 seeds; one greedy episode per evaluation (the
env and its start are deterministic)."""

CRAFT_PROTOCOL = dataclasses.replace(OFFICE_PROTOCOL, total_steps=2_000_000, eval_interval=20_000,
                                     recent_episodes=1000)  # fmt: skip
"""The published Craft protocol (``reference/craft-water-hrm-facts.md``): Office's learner,
2e6 steps; 60 runs, 6 on each of maps 1-10 (:data:`CRAFT_MAPS`). Greedy evaluations every
20,000 steps (100 points; the published curves read the training episodes every 10,000):
HRM's greedy episodes that do not finish run their 1,000 steps, and at 10,000 the
evaluations took a fifth of the study's time. The published metric over the last 1,000
training episodes is kept too (``recent_episodes``; ``craft-single``: 100)."""
CRAFT_MAPS = tuple(f"map={i}" for i in range(1, 11))
"""The published Craft runs' maps, as :attr:`LearningStudy.groups`."""
TABULAR_VARIANTS = ("plain", "RS", "CRM", "RS+CRM", "HRM", "RS+HRM")
"""What the reference runs on Office and Craft (``scripts/run_office.sh``,
``run_craft.sh``): Q-learning plain, with RS, with CRM and with both; HRM plain and with
RS."""

WATER_PROTOCOL = TrainConfig(
    algo=WATER, num_seeds=20, total_steps=2_000_000, eval_interval=20_000, eval_episodes=1,
    context_order="round_robin", abstract_state_kind="machine_state", recent_episodes=1000,
)  # fmt: skip
"""The published Water protocol (``reference/craft-water-hrm-facts.md``): the reference's
DQN (``dqn-water``), 2e6 steps, 20 runs, 2 on each of start states 1-10 (:data:`WATER_MAPS`);
the RM state as the reference gives it, a one-hot over every (task, state) pair (AS,
``machine_state``). One greedy episode per evaluation (the world and its start are
deterministic), every 20,000 steps; the published metric over the last 1,000 training
episodes (``water-single``: 100)."""
WATER_MAPS = tuple(f"map={i}" for i in range(1, 11))
"""The published Water runs' start states, as :attr:`LearningStudy.groups`."""
WATER_VARIANTS = ("AS", "AS+RS", "AS+CRM", "AS+RS+CRM", "HRM", "RS+HRM")
"""What the reference runs on Water (``scripts/run_water.sh``): DQN plain, with RS, with CRM
and with both, AS being the RM one-hot every one of them reads; deep HRM plain and with RS
(HRM on the study's DQN: :func:`rmgeco.training.mods.hierarchical`; its networks read the
option's and the state's one-hots, not AS)."""
SIX_BY_64 = "x".join(["64"] * 6)
WATER_NETWORK_VARIANTS = (
    "AS+CRM,q_hidden=512x512x512", "AS+CRM,q_hidden=256x256x256", f"AS+CRM,q_hidden={SIX_BY_64}",
    f"QRM,dueling=false,dueling_hidden=(),q_hidden={SIX_BY_64}",
)  # fmt: skip
"""What the reference runs on Water beside :data:`WATER_VARIANTS` (``scripts/run_water.sh``,
``results/README.md``; multi-task only, one run per world where rmgeco's study gives them its
20): CRM on 3 x 512, 3 x 256 and 6 x 64 networks, and QRM with one 6 x 64 network per (task,
state) pair (plain heads: QRM's per-state networks have no dueling streams)."""
WATER_QUICK_ALGO = dataclasses.replace(
    WATER, q_hidden=(128, 128), dueling_hidden=(32,), learning_rate=1e-4,
    epsilon_decay_steps=50_000, buffer_size=1_000_000, crm_scales_replay=False,
)  # fmt: skip
"""``--quick``'s DQN: the published one at an eighth of the width (2 x 128, streams of 32),
learning ten times faster, exploring over the first tenth of its budget, and CRM's batch
left at 32 rows (the published scaling, a batch of 2,464, trains 20 times slower here), with
a buffer of 1,000,000 rows (13,000 steps of CRM's 77 rows, every step of the others)."""
WATER_QUICK_HRM = dataclasses.replace(
    hierarchical(WATER_QUICK_ALGO), batch_size=8, controller_hidden=(64, 64),
    controller_dueling_hidden=(16,),
)  # fmt: skip
"""``--quick``'s deep HRM: options on ``WATER_QUICK_ALGO``'s settings (HRM's counterpart of
it) with batches of 8 rows (32 option experiences where a state has 4 edges, as DQN's 32),
the controller at a quarter of the published width (2 x 64, streams of 16; at the
published 2 x 256 it took two thirds of the run's time)."""


@dataclass(frozen=True)
class LearningStudy:
    """Variants trained side by side on one context set, compared by percentile curves."""

    name: str = "office-crm"
    """Study name."""
    setting: str = "office"
    """Task: its optimal step counts give the score where it has them (office, craft), else
    the best episode of the study does (water; :mod:`rmgeco.experiments.learning_scores`)."""
    context_space: str = "tasks"
    """Context space the contexts are drawn from."""
    num_contexts: int = 4
    """Contexts trained on (office tasks: t1-t4); with ``groups``, per group."""
    context_seed: int = 0
    """Seed of the context draw."""
    task_options: Annotated[tuple[str, ...], tyro.conf.arg(name="task-option"),
                            tyro.conf.UseAppendAction] = ()  # fmt: skip
    """The task's and the space's options, each KEY=VALUE (VALUE read as JSON when it is) or
    one JSON object; repeat the flag. The space and the task check them."""
    groups: tuple[str, ...] = ()
    """Context draws the seeds are split over, evenly, each one more option (KEY=VALUE, as
    task_options): e.g. map=1 ... map=10 gives the reference's runs, each on its own map,
    in one program. (): every seed trains on the same contexts."""
    resolution: str = "1"
    """RM resolution."""
    variants: tuple[str, ...] = ("plain", "RS", "CRM", "CRM+RS")
    """Modification sets, each 'plain' or names joined by '+'."""
    threshold: float = 0.9
    """The median score the study reports the first step of."""
    train: Annotated[TrainConfig, tyro.conf.arg(name="")] = OFFICE_PROTOCOL
    """Every variant's training configuration (the variants set the modifications)."""
    hrm_algo: Annotated[Any, tyro.conf.Suppress] = None
    """The HRM variants' algorithm (an ``hrm`` or ``dhrm`` config); None: the hierarchical
    counterpart of ``train.algo`` (:func:`rmgeco.training.mods.hierarchical`). Set by presets
    (Water's ``--quick``: a smaller controller)."""

    def __post_init__(self) -> None:
        if self.num_contexts < 1:
            raise ValueError(f"num_contexts={self.num_contexts}: must be at least 1")
        if not 0.0 < self.threshold <= 1.0:
            raise ValueError(f"threshold={self.threshold}: a fraction in (0, 1]")
        names = self.variant_names()  # each variant's configuration is built (checked) here
        if not names or len(set(names)) < len(names):
            raise ValueError(f"variants {self.variants}: at least one, each once")
        parse_task_options(self.task_options)
        for group in self.groups:
            parse_task_options((group,))
        if len(set(self.groups)) < len(self.groups):
            raise ValueError(f"groups {self.groups}: each once")
        if self.groups and self.train.num_seeds % len(self.groups):
            raise ValueError(f"num_seeds={self.train.num_seeds}: a multiple of the "
                             f"{len(self.groups)} groups, so each gets as many seeds")  # fmt: skip

    def train_config(self, variant: str) -> TrainConfig:
        """One variant's training configuration: its modifications, then its own algorithm
        settings, if any (:mod:`rmgeco.experiments.algo_options`)."""
        mods, options = split_options(variant)
        # Only the HRM modification reads the algorithm it is given, and keeps an hrm_algo.
        algo = self.train.algo if self.hrm_algo is None else self.hrm_algo
        config = dataclasses.replace(self.train, **mod_fields(mods, algo))
        if not options:
            return config
        return dataclasses.replace(config, algo=with_options(config.algo, options, variant))

    def variant_names(self) -> list[str]:
        """The variants' canonical names, in the study's order."""
        return [canonical(v, self.train_config(v).algo) for v in self.variants]

    def context_groups(self) -> list[ContextSet]:
        """The contexts the variants train (and are evaluated) on: one set per group (one
        set in all without groups)."""
        space = get_context_space(self.context_space, self.setting)
        options = parse_task_options(self.task_options)
        return [space.sample(self.setting, self.num_contexts, 0, self.context_seed,
                             parse_resolution(self.resolution),
                             **options, **(parse_task_options((group,)) if group else {}))
                for group in self.groups or ("",)]  # fmt: skip

    @property
    def seeds_per_group(self) -> int:
        """Seeds that train on each group's contexts (all of them without groups)."""
        return self.train.num_seeds // max(len(self.groups), 1)

    def units(self) -> list[Unit]:
        """One unit per variant."""
        return [Unit("source", name, self.resolution, self.num_contexts)
                for name in self.variant_names()]  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """JSON-able (what the results store hashes), the algorithms' names included. Fields
        added on 2026-12-24 are left out while unset, so older folders still resume."""
        fields = dataclasses.asdict(self)
        for name in ("task_options", "groups", "hrm_algo"):
            if not fields[name]:
                del fields[name]
        if self.hrm_algo is not None:
            fields["hrm_algo"] = {"name": self.hrm_algo.name, **fields["hrm_algo"]}
        return {**fields, "train": self.train.to_dict()}


def _groups_note(study: LearningStudy) -> str:
    if not study.groups:
        return ""
    return f"; {study.seeds_per_group} seeds on each of {', '.join(study.groups)}"


def summary_markdown(study: LearningStudy, rows: Sequence[Mapping[str, Any]],
                     seconds: float | None = None, exact: bool = True) -> str:  # fmt: skip
    """The study's table: steps to the median threshold, and the percentiles along the way;
    ``exact``: scored by the optimal policy (else by the best episode seen). With the
    published metric (``train_score`` rows), its table follows."""
    normaliser = ("the optimal policy's" if exact else "the best rewarded greedy episode's "
                  "of any variant and seed (no exact optimum)")  # fmt: skip
    lines = [f"# {study.name}: learning curves", "",
             f"{study.train.num_seeds} seeds, {study.train.algo.name}, {study.num_contexts} "
             f"{study.setting} contexts ({study.context_space}{_groups_note(study)}), "
             f"{study.train.context_order} order; score: greedy average reward per step / "
             f"{normaliser}, mean over contexts; percentiles over seeds.", "",
             *_curve_table(rows, "score", "steps_to_median", study)]  # fmt: skip
    if any(row["metric"] == TRAIN_SCORE for row in rows):
        best = "the optimal policy's" if exact else "the best training episode's of the study"
        lines += ["", f"The published metric: each of a seed's last {study.train.recent_episodes:,} "
                  f"training episodes' reward per step / {best}, averaged over the episodes; "
                  "percentiles over seeds.", "",
                  *_curve_table(rows, TRAIN_SCORE, f"{TRAIN_SCORE}_steps_to_median",
                                study)]  # fmt: skip
    if seconds is not None:
        lines += ["", f"Wall time: {seconds / 60:.1f} min."]
    return "\n".join(lines) + "\n"


def _curve_table(rows: Sequence[Mapping[str, Any]], metric: str, reach: str,
                 study: LearningStudy) -> list[str]:  # fmt: skip
    """A Markdown table of ``metric``'s percentiles at a quarter, half and all of the run,
    with the first step where its median reaches the study's threshold (the ``reach``
    rows); one row per variant, in the study's order."""
    by: dict[str, dict[tuple[str, Any], Any]] = defaultdict(dict)
    for row in rows:
        if row["metric"] in (metric, reach):
            by[row["variant"]][(row["statistic"], row["step"])] = row["value"]
    steps = sorted({r["step"] for r in rows if r["metric"] == metric})
    marks = [s for s in steps if s in {steps[len(steps) // 4], steps[len(steps) // 2], steps[-1]}]
    head = " | ".join(f"p25 / p50 / p75 at {s:,}" for s in marks)
    lines = [f"| variant | first step with median >= {study.threshold} | {head} |",
             "| --- | --- |" + " --- |" * len(marks)]  # fmt: skip
    order = {variant: i for i, variant in enumerate(study.variant_names())}  # others after
    for variant, values in sorted(by.items(), key=lambda item: order.get(item[0], len(order))):
        first = values.get(("value", None))
        cells = [" / ".join(f"{values[(f'p{p}', s)]:.2f}" for p in PERCENTILES) for s in marks]
        lines.append(f"| {variant} | {'never' if first is None else f'{first:,}'} | "
                     + " | ".join(cells) + " |")  # fmt: skip
    return lines


EPISODES = "episodes.json"
"""Each unit's blob of its last training episodes (``Results.episode_rows``)."""
TRAIN_SCORE = "train_score"
"""``metrics.csv``'s published metric: the last training episodes' normalised reward per
step (:func:`rmgeco.experiments.learning_scores.training_curves`)."""


def run_learning_study(
    study: LearningStudy, out: Path, resume: bool = False,
    report: Callable[[str], None] = print,
) -> str:  # fmt: skip
    """Run (or resume) ``study`` into ``out``; write and return its summary."""
    groups = study.context_groups()
    exact = [optimal_rates(contexts) for contexts in groups]
    label = resolution_label(study.resolution)
    sets = {label: groups[0].to_json()} if not study.groups else {
        f"{label} {group}": contexts.to_json() for group, contexts in zip(study.groups, groups,
                                                                          strict=True)}  # fmt: skip
    store = ResultsStore.open(out, study.to_dict(), seeds=list(range(study.train.num_seeds)),
                              context_sets=sets, resume=resume)  # fmt: skip
    began = time.perf_counter()
    units = study.units()
    todo = [unit for unit in units if not store.is_done(unit.name)]
    if len(todo) < len(units):
        report(f"resuming: {len(units) - len(todo)} of {len(units)} runs already done")
    progress = StudyProgress(len(todo), report)
    for unit in todo:
        progress.starting(unit.name)
        started = time.perf_counter()
        config = study.train_config(unit.variant)
        if study.groups:
            setup, arrays, eval_sets = make_grouped_setup(config, groups)
        else:
            setup, arrays, eval_sets = make_setup(config, groups[0], ("source",))
        results = Runner(setup, arrays, eval_sets).run(config)
        rows = store_rows(unit, results, False)
        if study.groups:
            for row in (*rows, *results.episode_rows):
                row["group"] = int(row["seed"]) // study.seeds_per_group
        blob = json.dumps(results.episode_rows).encode()
        store.save_unit(unit.name, rows, {EPISODES: blob} if config.recent_episodes else None)
        progress.done(unit.name, time.perf_counter() - started)
    store.write_evals()
    evals = store.read_evals()
    known = [r for r in exact if r is not None]
    rates = (np.stack(known) if len(known) == len(exact)
             else best_rates(evals, len(groups), study.num_contexts))  # fmt: skip
    rows = percentile_rows(score_curves(evals, rates), study.threshold)
    if study.train.recent_episodes:
        last = [{**row, "variant": unit.variant} for unit in units
                for row in store.decode_blob(unit.name, EPISODES, json.loads)]  # fmt: skip
        by_best = best_training_rates(last, len(groups), study.num_contexts)
        curves = training_curves(last, rates if len(known) == len(exact) else by_best)
        rows += percentile_rows(curves, study.threshold, TRAIN_SCORE)
    store.write_metrics(rows)
    text = summary_markdown(study, rows, time.perf_counter() - began,
                            exact=exact[0] is not None)  # fmt: skip
    store.write_summary(text)
    return text
