"""``rmgeco train``: train one configuration on a drawn (or saved) context set, many seeds.

Writes to ``--out``: ``run.json`` (the command and its configuration, checked by
``--resume``), ``contexts.json`` (the context set), ``eval.csv`` (one row per step,
seed, context set and context: greedy return, success, length), ``train.csv`` (per chunk and
seed: training episodes and update diagnostics), ``summary.json`` (config, timings, best
steps), and checkpoints (``checkpoint/``) from which ``--resume`` continues bit for bit; with
``--log tensorboard`` also TensorBoard event files in ``tensorboard/seed_<i>``
(:mod:`rmgeco.agents.tensorboard`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from rmgeco.agents.config import AlgoName, algo_preset
from rmgeco.agents.mods import mod_fields, variant_name
from rmgeco.agents.runner import Results, run
from rmgeco.agents.setup import make_setup
from rmgeco.agents.tensorboard import LogFormat, check_tensorboard, write_events
from rmgeco.agents.train_config import TrainConfig
from rmgeco.commands.run_folder import check_folder, start_folder
from rmgeco.core.contexts import ContextSet
from rmgeco.core.task import parse_resolution
from rmgeco.registry import get_context_space

COMMAND_TRAINING = TrainConfig(num_seeds=4, total_steps=100_000, eval_interval=5_000)
"""``rmgeco train``'s training defaults."""


@dataclass(frozen=True)
class TrainCommand:
    """What to train, on which contexts, and where to write it; ``train`` holds every
    hyperparameter (flags without prefix: ``--num-seeds``, ``--total-steps``,
    ``--gnn-layer``, ``--algo.learning-rate``)."""

    setting: str = "gn"
    """Task: gn, ap, pd, pdfc (Multi-Taxi) or office."""
    context_space: str = "obstacles"
    """Context space: obstacles, fixed-entities, changing-entities (Multi-Taxi), tasks, objects (Office)."""
    num_source: int = 10
    """Source contexts (trained on)."""
    num_target: int = 1
    """Target contexts (evaluated on as well)."""
    sector_size: str = "1"
    """Sector side in cells of the reward machines, or 'whole'."""
    context_seed: int = 0
    """Seed of the context draw."""
    contexts: Path | None = None
    """A saved context set (rmgeco contexts sample) instead of drawing one."""
    mods: tuple[str, ...] = ()
    """Modifications: any of AS RS GECO GECOUPT CRM (none: the plain algorithm)."""
    algo_name: Annotated[AlgoName, tyro.conf.arg(name="algo")] = "dqn"
    """Algorithm and its defaults: dqn, dqn-paper (the original's DQN exactly), dqn-office
    (gamma 0.9), qlearning, pqn (docs/algorithms.md); --algo.FIELD sets a hyperparameter."""
    out: Path = Path("runs/train")
    """Output folder."""
    resume: bool = False
    """Continue from the checkpoint in --out."""
    progress: bool = True
    """Show a progress bar."""
    log: LogFormat = "csv"
    """csv (eval.csv, train.csv), or tensorboard: those and TensorBoard event files in
    --out/tensorboard/seed_<i> (the tensorboard extra)."""
    train: Annotated[TrainConfig, tyro.conf.arg(name="")] = COMMAND_TRAINING
    """The training configuration (its flags have no prefix: --num-seeds, --algo.gamma)."""

    @classmethod
    def defaults(cls, algo: str | None = None) -> TrainCommand:
        """The command's defaults, with algorithm ``algo``'s (see ``--algo``)."""
        command = cls()
        if algo is None:
            return command
        train = dataclasses.replace(command.train, algo=algo_preset(algo))
        return dataclasses.replace(command, algo_name=algo, train=train)  # type: ignore[arg-type]

    def train_config(self) -> TrainConfig:
        """The TrainConfig these options describe."""
        return dataclasses.replace(
            self.train, checkpoint_dir=str(self.out / "checkpoint"),
            checkpoint_interval=self.train.eval_interval, resume=self.resume,
            progress=self.progress, **mod_fields(self.mods),
        )  # fmt: skip

    def context_set(self) -> ContextSet:
        """The saved set, or one drawn from the options."""
        if self.contexts is not None:
            return ContextSet.load(self.contexts)
        return get_context_space(self.context_space).sample(
            self.setting, self.num_source, self.num_target, self.context_seed,
            parse_resolution(self.sector_size),
        )  # fmt: skip


def run_train(command: TrainCommand) -> tuple[Results, str]:
    """Train, write everything to ``command.out``, and return a short report. Everything is
    checked (options, contexts, the folder: :mod:`rmgeco.commands.run_folder`) before the
    first file is written."""
    config, contexts = command.train_config(), command.context_set()
    setup, source, sets = make_setup(config, contexts, ("source", "target"))
    if command.log == "tensorboard":
        check_tensorboard()
    check_folder(command.out, config, contexts, command.resume)
    start_folder(command.out, config, contexts)
    results = run(setup, source, sets)
    results.save(command.out)
    if command.log == "tensorboard":
        write_events(command.out / "tensorboard", results.train_rows, results.eval_rows)
    final = max(row["step"] for row in results.eval_rows)
    report = [f"{variant_name(command.mods)} on {contexts.setting} / {contexts.space}: "
              f"{config.num_seeds} seeds, {final:,} steps -> {command.out}"]  # fmt: skip
    for name in ("source", "target"):
        rows = [r for r in results.eval_rows if r["step"] == final and r["set"] == name]
        if rows:
            success = sum(r["success"] for r in rows) / len(rows)
            ret = sum(r["return"] for r in rows) / len(rows)
            report.append(f"  {name}: greedy success {success:.2f}, return {ret:.1f}")
    report.append(f"  {results.timings['steps_per_second']:,.0f} env steps/s (all seeds)")
    return results, "\n".join(report)
