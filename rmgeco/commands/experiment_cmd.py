"""``rmgeco reproduce PRESET``, ``rmgeco transfer`` and ``rmgeco plot FOLDER``.

``reproduce`` and ``transfer`` run a transfer study into a results store (``--out``), then
compute its metrics (``metrics.csv``, ``summary.md``) and print the table; ``--resume``
continues an interrupted study in the same folder, redoing only unfinished runs.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import tyro

from rmgeco.algorithms import algo_preset
from rmgeco.atomic import check_can_write, write_text_atomic
from rmgeco.commands.algo_flag import parse_command, selector
from rmgeco.experiments.analysis import claim_scope, metric_rows, study_metrics, summary_markdown
from rmgeco.experiments.claims import claim_rows, claims_markdown
from rmgeco.experiments.draws import draws_markdown, stack_draws
from rmgeco.experiments.executor_options import ExecutorOptions
from rmgeco.experiments.executors import Executor
from rmgeco.experiments.learning import LearningStudy, run_learning_study
from rmgeco.experiments.legacy import study_identity
from rmgeco.experiments.presets import PRESETS, Study, get_preset, preset_listing
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.study_config import ExperimentConfig, resolution_label
from rmgeco.experiments.transfer_protocol import make_executor, run_experiment
from rmgeco.experiments.units import check_units, context_set, plan
from rmgeco.training.tensorboard import LogFormat, check_tensorboard


def context_sets(config: ExperimentConfig) -> dict[str, object]:
    """Every context set of the study, as JSON (for the manifest)."""
    return {
        f"{resolution_label(resolution)}/n={n}": json.loads(
            context_set(config, resolution, n).to_json()
        )
        for resolution in config.resolution_names
        for n in config.source_sizes
    }


def run_study(
    config: ExperimentConfig, out: Path, resume: bool = False,
    report: Callable[[str], None] = print, log: LogFormat = "csv",
    executor: Executor | None = None,
) -> str:  # fmt: skip
    """Run (or resume) the study into ``out`` with ``executor`` (default: local); write and
    return its metrics summary. With ``log="tensorboard"`` every run also writes TensorBoard
    event files into ``out/tensorboard/<unit>/seed_<i>``. With ``context_draws`` > 1,
    one study per draw in ``out/draw-<seed>``, and a combined summary
    (:mod:`rmgeco.experiments.draws`)."""
    if config.context_draws > 1:
        return run_draws(config, out, resume, report, log, executor)
    return _run_one(config, out, resume, report, log, executor)[0]


def _run_one(
    config: ExperimentConfig, out: Path, resume: bool, report: Callable[[str], None],
    log: LogFormat, executor: Executor | None,
) -> tuple[str, dict]:  # fmt: skip
    """One draw's study: its summary text and per-seed metrics."""
    if log == "tensorboard":
        check_tensorboard()
        check_can_write(out / "tensorboard", "the TensorBoard event files (--log tensorboard)")
    check_units(config, plan(config))
    store = ResultsStore.open(out, study_identity(config, out),
                              seeds=list(range(config.train.num_seeds)),
                              context_sets=context_sets(config), resume=resume)  # fmt: skip
    began = time.perf_counter()
    events = out / "tensorboard" if log == "tensorboard" else None
    run_experiment(config, store, report, events, executor)
    per_seed = study_metrics(config, store.read_evals())
    rows = metric_rows(per_seed)
    store.write_metrics(rows)
    text = summary_markdown(config, rows, time.perf_counter() - began, store.unit_seconds())
    text += claims_markdown(claim_rows(per_seed, claim_scope(config)))
    store.write_summary(text)
    return text, per_seed


def run_draws(
    config: ExperimentConfig, out: Path, resume: bool = False,
    report: Callable[[str], None] = print, log: LogFormat = "csv",
    executor: Executor | None = None,
) -> str:  # fmt: skip
    """The study on each of its context draws (:func:`run_study` into ``out/draw-<seed>``,
    resumable draw by draw), then ``out/summary.md`` over all of them."""
    began = time.perf_counter()
    seeds = [config.context_seed + i for i in range(config.context_draws)]
    per_draw = []
    for i, seed in enumerate(seeds):
        report(f"draw {i + 1}/{len(seeds)}: context seed {seed}")
        draw = dataclasses.replace(config, context_seed=seed, context_draws=1)
        per_draw.append(_run_one(draw, out / f"draw-{seed}", resume, report, log, executor)[1])
    text = draws_markdown(config.name, seeds, stack_draws(per_draw), claim_scope(config),
                          time.perf_counter() - began)  # fmt: skip
    write_text_atomic(out / "summary.md", text)
    return text


@dataclass(frozen=True)
class StudyCommand:
    """A study and where it goes; ``study`` holds every field (flags without prefix:
    ``--variants``, ``--num-seeds``, ``--algo.learning-rate``)."""

    study: Annotated[Study, tyro.conf.arg(name="")]
    """The study: contexts, variants, sizes and the runs' training configuration."""
    algo_name: Annotated[str | None, tyro.conf.arg(name="algo")] = None
    """Algorithm and its defaults, a registered name (listed under the usage line); None:
    the preset's. --algo.FIELD sets a hyperparameter."""
    out: Path | None = None
    """Results folder (default: runs/NAME, runs/NAME-quick with --quick)."""
    resume: bool = False
    """Continue the study in --out, redoing only unfinished runs."""
    quick: bool = False
    """The preset's minutes-long version (reproduce; fewer seeds, steps and sizes)."""
    log: LogFormat = "csv"
    """csv (the store), or tensorboard: also TensorBoard event files per run and seed in
    --out/tensorboard (transfer studies; the tensorboard extra)."""
    run_on: Annotated[ExecutorOptions, tyro.conf.arg(name="")] = dataclasses.field(
        default_factory=ExecutorOptions
    )
    """Where the runs go: --executor local (default) or ray, and Ray's options."""

    def with_algo(self, name: str | None, variants: Sequence[str] | None = None) -> StudyCommand:
        """The command with algorithm ``name``'s defaults (None: unchanged). ``variants``
        (the command line's, when given) replace the study's in the same step: a preset's
        own variants may need an algorithm the new one is not (HRM on a one-hot DQN)."""
        if name is None:
            return self
        train = dataclasses.replace(self.study.train, algo=algo_preset(name))
        changes: dict[str, Any] = {"train": train}
        if variants:
            changes["variants"] = tuple(variants)
        study = dataclasses.replace(self.study, **changes)
        return dataclasses.replace(self, study=study, algo_name=name)


def _run(command: StudyCommand, default_out: Path) -> int:
    out = command.out or default_out
    study = command.study
    if isinstance(study, LearningStudy):
        if command.run_on.executor != "local":
            raise ValueError(f"--executor {command.run_on.executor}: for transfer studies; "
                             f"{study.name} is a learning study (local only)")  # fmt: skip
        if command.log != "csv":
            raise ValueError(f"--log {command.log}: for transfer studies and rmgeco train; "
                             f"{study.name} is a learning study (csv only)")  # fmt: skip
        print(run_learning_study(study, out, command.resume))
    else:
        # First: Ray starts before this process's JAX computes anything.
        executor = make_executor(command.run_on)
        print(run_study(study, out, command.resume, log=command.log, executor=executor))
    where = out / "draw-<seed>" if getattr(study, "context_draws", 1) > 1 else out
    print(f"results in {out}; plot them with `rmgeco plot {where}`")
    return 0


def reproduce(args: list[str]) -> int:
    """``rmgeco reproduce PRESET [--quick] [--out runs/PRESET] [--resume] [--FIELD VALUE]``."""
    usage = "usage: rmgeco reproduce PRESET [--quick] [--out DIR] [--resume] [--FIELD VALUE ...]"
    if args and args[0] in ("-h", "--help"):
        print(f"{usage}\n\nRun a preset study end to end into --out (default runs/PRESET), "
              "then `rmgeco plot` it; --quick runs a version of it in minutes, --resume goes "
              "on where it stopped. `rmgeco reproduce PRESET --help` lists its fields, any of "
              "which can be set.\n\npresets (wall time in full on a 2-core CPU, measured "
              "2026-12-17 where no other date is given; docs/experiments.md):\n"
              f"{preset_listing()}")  # fmt: skip
        return 0
    if not args or args[0].startswith("-"):
        print(f"rmgeco reproduce: error: a preset is needed: {', '.join(PRESETS)}\n{usage}; "
              "`rmgeco reproduce --help` says what each runs", file=sys.stderr)  # fmt: skip
        return 2
    name, rest = args[0], args[1:]
    quick = bool(selector(rest, "--quick", takes_value=False))
    preset = get_preset(name, quick)
    variants = selector(rest, "--variants", many=True)
    assert variants is None or isinstance(variants, list)
    command = parse_command(
        StudyCommand,
        lambda algo: StudyCommand(preset, quick=quick).with_algo(algo, variants), rest,
        prog=f"rmgeco reproduce {name}",
        description=f"Run the {name} preset; every field can be overridden.",
    )  # fmt: skip
    return _run(command, Path("runs") / f"{command.study.name}{'-quick' if quick else ''}")


def transfer(args: list[str]) -> int:
    """``rmgeco transfer [--FIELD VALUE ...] --out DIR [--resume]``: a custom study."""
    command = parse_command(
        StudyCommand, lambda algo: StudyCommand(ExperimentConfig()).with_algo(algo), args,
        prog="rmgeco transfer",
        description="A custom transfer study: any setting, space, variants, resolution and "
        "source sizes, algorithm, seeds.",
    )  # fmt: skip
    if command.quick:
        raise ValueError("--quick is for `rmgeco reproduce PRESET`; transfer has no preset")
    return _run(command, Path("runs") / command.study.name)


@dataclass(frozen=True)
class PlotCommand:
    """Which study to draw, and how."""

    folder: tyro.conf.Positional[Path]
    """A study's folder (``rmgeco reproduce`` / ``transfer`` --out)."""
    out: Path | None = None
    """Where the pictures go (default: FOLDER/plots)."""
    per_context: bool = False
    """Also draw every context's curves, one figure per variant (contexts__<variant>)."""
    colour_by: Literal["resolution", "source_size", "variant"] | None = None
    """Colour the curves by this axis instead of the automatic choice."""
    formats: tuple[str, ...] = ("png", "pdf")
    """Picture formats."""


def plot(args: list[str]) -> int:
    """``rmgeco plot FOLDER [--out DIR] [--per-context]``: the paper's layout from the store."""
    from rmgeco.experiments.plots import plot_store

    command = tyro.cli(
        PlotCommand, args=args, prog="rmgeco plot",
        description="Draw a study's learning curves (source and after transfer) and its "
        "metrics chart from its results store alone; --per-context adds every context's curves.",
    )  # fmt: skip
    paths = plot_store(command.folder, command.out, command.formats, command.colour_by,
                       command.per_context)  # fmt: skip
    for path in paths:
        print(path)
    return 0
