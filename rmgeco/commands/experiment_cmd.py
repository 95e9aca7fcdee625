"""``rmgeco reproduce PRESET``, ``rmgeco transfer`` and ``rmgeco plot FOLDER``.

``reproduce`` and ``transfer`` run a transfer study into a results store (``--out``), then
compute its metrics (``metrics.csv``, ``summary.md``) and print the table; ``--resume``
continues an interrupted study in the same folder, redoing only unfinished runs.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path

import tyro

from rmgeco.experiments.analysis import (
    curves,
    metric_rows,
    score_bounds,
    summary_markdown,
    transfer_metrics,
)
from rmgeco.experiments.config import ExperimentConfig, sector_label
from rmgeco.experiments.presets import PRESETS, get_preset
from rmgeco.experiments.protocol import context_set, run_experiment
from rmgeco.experiments.store import ResultsStore


def context_sets(config: ExperimentConfig) -> dict[str, object]:
    """Every context set of the study, as JSON (for the manifest)."""
    return {
        f"{sector_label(sector)}/n={n}": json.loads(context_set(config, sector, n).to_json())
        for sector in config.sector_sizes
        for n in config.source_sizes
    }


def run_study(
    config: ExperimentConfig, out: Path, resume: bool = False,
    report: Callable[[str], None] = print,
) -> str:  # fmt: skip
    """Run (or resume) the study into ``out``; write and return its metrics summary."""
    store = ResultsStore.open(out, config.to_dict(), seeds=list(range(config.seeds)),
                              context_sets=context_sets(config), resume=resume)  # fmt: skip
    began = time.perf_counter()
    run_experiment(config, store, report)
    rows = metric_rows(transfer_metrics(config, curves(store.read_evals(), score_bounds(config))))
    store.write_metrics(rows)
    text = summary_markdown(config, rows, time.perf_counter() - began)
    store.write_summary(text)
    return text


def _flags(args: list[str], prog: str) -> tuple[argparse.Namespace, list[str]]:
    parser = argparse.ArgumentParser(prog=prog, add_help=False)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--out", type=Path)
    return parser.parse_known_args(args)


def reproduce(args: list[str]) -> int:
    """``rmgeco reproduce PRESET [--quick] [--out runs/PRESET] [--resume] [--FIELD VALUE]``."""
    if not args or args[0].startswith("-"):
        names = ", ".join(PRESETS)
        print(f"usage: rmgeco reproduce PRESET [--quick] [--out DIR] [--resume] [fields]\n"
              f"presets: {names}; `rmgeco reproduce fig3 --help` lists the fields")  # fmt: skip
        return 2
    flags, rest = _flags(args[1:], "rmgeco reproduce")
    preset = get_preset(args[0], flags.quick)
    config = tyro.cli(ExperimentConfig, default=preset, args=rest,
                      prog=f"rmgeco reproduce {args[0]} [--quick] [--out DIR] [--resume]",
                      description=f"Run the {args[0]} preset; every field can be overridden.")  # fmt: skip
    suffix = "-quick" if flags.quick else ""
    out = flags.out or Path("runs") / f"{config.name}{suffix}"
    print(run_study(config, out, flags.resume))
    print(f"results in {out}; plot them with `rmgeco plot {out}`")
    return 0


def transfer(args: list[str]) -> int:
    """``rmgeco transfer [--FIELD VALUE ...] --out DIR [--resume]``: a custom study."""
    flags, rest = _flags(args, "rmgeco transfer")
    config = tyro.cli(ExperimentConfig, args=rest,
                      prog="rmgeco transfer [--out DIR] [--resume]",
                      description="A custom transfer study: any setting, space, variants, "
                      "sector and source sizes, seeds.")  # fmt: skip
    out = flags.out or Path("runs") / config.name
    print(run_study(config, out, flags.resume))
    print(f"results in {out}; plot them with `rmgeco plot {out}`")
    return 0


def plot(args: list[str]) -> int:
    """``rmgeco plot FOLDER [--out DIR]``: the paper's layout from the store alone."""
    if not args or args[0].startswith("-"):
        print("usage: rmgeco plot FOLDER [--out DIR]")
        return 2
    from rmgeco.experiments.plots import plot_store

    flags, _ = _flags(args[1:], "rmgeco plot")
    for path in plot_store(Path(args[0]), flags.out):
        print(path)
    return 0
