"""``rmgeco train``: train one configuration on a drawn (or saved) context set, many seeds.

Writes to ``--out``: ``run.json`` (the command and its configuration, checked by
``--resume``), ``contexts.json`` (the context set), ``eval.csv`` (one row per step,
seed, context set and context: greedy return, success, length), ``train.csv`` (per chunk and
seed: training episodes and update diagnostics), ``summary.json`` (config, timings, best
steps), and checkpoints (``checkpoint/``) from which ``--resume`` continues bit for bit; with
``--log tensorboard`` also TensorBoard event files in ``tensorboard/seed_<i>``
(:mod:`rmgeco.training.tensorboard`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, cast

import tyro

from rmgeco.algorithms import algo_preset, algo_presets
from rmgeco.commands.algo_flag import selector
from rmgeco.core.context_sets import load_context_set
from rmgeco.core.contexts import ContextSet
from rmgeco.core.registry import get_context_space, task_defaults
from rmgeco.core.task import parse_resolution, parse_task_options
from rmgeco.experiments.run_folder import check_folder, check_outputs, start_folder
from rmgeco.training.mods import mod_fields, variant_name
from rmgeco.training.runner import Results, run
from rmgeco.training.setup import make_setup
from rmgeco.training.tensorboard import LogFormat, check_tensorboard, write_events
from rmgeco.training.train_config import TrainConfig, check_modifications

COMMAND_TRAINING = TrainConfig(num_seeds=4, total_steps=100_000, eval_interval=5_000)
"""``rmgeco train``'s training defaults."""
# The draw options' values where none is given (and no --contexts file holds them).
DEFAULT_SETTING, DEFAULT_NUM_SOURCE, DEFAULT_NUM_TARGET, DEFAULT_CONTEXT_SEED = "gn", 10, 1, 0


@dataclass(frozen=True)
class TrainCommand:
    """What to train, on which contexts, and where to write it; ``train`` holds every
    hyperparameter (flags without prefix: ``--num-seeds``, ``--total-steps``,
    ``--gnn-layer``, ``--algo.learning-rate``)."""

    setting: str | None = None
    """Task: a registered task's name (the list is under the usage line); None: gn (with
    --contexts: the file's)."""
    context_space: str | None = None
    """Context space that draws the task's contexts; None: the task's default."""
    num_source: int | None = None
    """Source contexts (trained on); None: 10."""
    num_target: int | None = None
    """Target contexts (evaluated on as well); None: 1."""
    resolution: str | None = None
    """RM resolution, as the task reads it (Multi-Taxi: a sector side in cells, or 'whole');
    None: the task's finest default."""
    task_options: Annotated[tuple[str, ...], tyro.conf.arg(name="task-option"),
                            tyro.conf.UseAppendAction] = ()  # fmt: skip
    """The task's and the space's options, each KEY=VALUE (VALUE read as JSON when it is) or
    one JSON object; repeat the flag (Multi-Taxi: domain_map=small; Office: max_steps=500).
    The space and the task check them and name what is allowed."""
    context_seed: int | None = None
    """Seed of the context draw; None: 0."""
    contexts: Path | None = None
    """A saved context set (rmgeco contexts sample) instead of drawing one."""
    mods: tuple[str, ...] = ()
    """Modifications: any of AS RS GECO GECOUPT CRM QRM HRM (none: the plain algorithm; QRM:
    CRM with one network per (machine, state), HRM: the algorithm of options)."""
    algo_name: Annotated[str, tyro.conf.arg(name="algo")] = "dqn"
    """Algorithm and its defaults, a registered name (the list is under the usage line);
    --algo.FIELD sets a hyperparameter."""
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

    @staticmethod
    def check_typed_modifications(args: Sequence[str]) -> None:
        """``--mods`` as typed, asked of the ``--algo`` typed, before the rest is parsed: a
        modification the algorithm cannot do is named first, not a default's size that the
        algorithm's config does not fit (the config is built before the mods are applied)."""
        name, mods = selector(args, "--algo"), selector(args, "--mods", many=True)
        asks_help = any(arg in ("-h", "--help") for arg in args)
        if mods and not asks_help and (name is None or name in algo_presets()):
            algo = algo_preset(cast(str, name or "dqn"))
            fields = mod_fields(cast(list[str], mods), algo)
            check_modifications(fields.pop("algo", algo), **fields)

    @classmethod
    def defaults(cls, algo: str | None = None) -> TrainCommand:
        """The command's defaults, with algorithm ``algo``'s (see ``--algo``)."""
        command = cls()
        if algo is None:
            return command
        train = dataclasses.replace(command.train, algo=algo_preset(algo))
        return dataclasses.replace(command, algo_name=algo, train=train)

    def train_config(self) -> TrainConfig:
        """The TrainConfig these options describe."""
        return dataclasses.replace(
            self.train, checkpoint_dir=str(self.out / "checkpoint"),
            checkpoint_interval=self.train.eval_interval, resume=self.resume,
            progress=self.progress, **mod_fields(self.mods, self.train.algo),
        )  # fmt: skip

    def context_set(self) -> ContextSet:
        """The saved set (the options that draw one, where given, must agree with it), or one
        drawn from the options."""
        if self.contexts is not None:
            saved = load_context_set(self.contexts)
            self._check_agrees(saved)
            return saved
        setting = self.setting or DEFAULT_SETTING
        defaults = task_defaults(setting)
        space = self.context_space or defaults.context_space
        return get_context_space(space, setting).sample(
            setting,
            DEFAULT_NUM_SOURCE if self.num_source is None else self.num_source,
            DEFAULT_NUM_TARGET if self.num_target is None else self.num_target,
            DEFAULT_CONTEXT_SEED if self.context_seed is None else self.context_seed,
            parse_resolution(self.resolution or defaults.resolutions[-1]),
            **parse_task_options(self.task_options),
        )  # fmt: skip

    def _check_agrees(self, saved: ContextSet) -> None:
        """A draw option given beside ``--contexts`` must say what the file holds: one that
        differs (another task, another count) would otherwise be ignored without a word."""
        held = {  # flag: (as given, as saved, what the file holds)
            "--setting": (self.setting, saved.setting, f"are of task {saved.setting}"),
            "--context-space": (self.context_space, saved.space,
                                f"were drawn by space {saved.space}"),
            "--num-source": (self.num_source, len(saved.source),
                             f"hold {len(saved.source)} source contexts"),
            "--num-target": (self.num_target, len(saved.target),
                             f"hold {len(saved.target)} target contexts"),
            "--context-seed": (self.context_seed, saved.seed, f"were drawn with seed {saved.seed}"),
            "--resolution": (self.resolution and parse_resolution(self.resolution),
                             saved.resolution, f"have resolution {saved.resolution}"),
        }  # fmt: skip
        for flag, (given, saved_value, holds) in held.items():
            if given is not None and given != saved_value:
                shown = self.resolution if flag == "--resolution" else given
                self._refuse(f"{flag} {shown}", holds, flag)
        for key, value in parse_task_options(self.task_options).items():
            if key not in saved.options or saved.options[key] != value:
                option = f"{key}={saved.options[key]}" if key in saved.options else f"no {key}"
                self._refuse(f"--task-option {key}={value}", f"were drawn with {option}",
                             "--task-option")  # fmt: skip

    def _refuse(self, given: str, held: str, flag: str) -> None:
        raise ValueError(f"{given}: the contexts of --contexts {self.contexts} {held}; drop "
                         f"{flag}, or drop --contexts to draw contexts")  # fmt: skip


def run_train(command: TrainCommand) -> tuple[Results, str]:
    """Train, write everything to ``command.out``, and return a short report. Everything is
    checked (options, contexts, the folder: :mod:`rmgeco.experiments.run_folder`) before the
    first file is written."""
    config, contexts = command.train_config(), command.context_set()
    setup, source, sets = make_setup(config, contexts, ("source", "target"))
    if command.log == "tensorboard":
        check_tensorboard()
    check_folder(command.out, config, contexts, command.resume)
    check_outputs(command.out, command.log == "tensorboard")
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
    if not results.timings["trained_steps"]:  # a resume of a run that had ended
        report.append(f"  nothing left to train: the checkpoint was at step {final:,}")
        return results, "\n".join(report)
    compiling = (
        ", its one chunk with the compile" if results.timings["rate_includes_compile"] else ""
    )
    report.append(
        f"  {results.timings['steps_per_second']:,.0f} env steps/s (all seeds{compiling})"
    )
    return results, "\n".join(report)
