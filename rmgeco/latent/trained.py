"""A trained agent read back from disk: its setup, context sets and one seed's parameters.

Two sources: an ``rmgeco train`` folder (its checkpoint's best parameters) or a source unit
of a study (``rmgeco reproduce`` / ``transfer``: the weights its transfer started from,
saved in the results store)."""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import numpy as np
from flax import serialization

from rmgeco.algorithms.inputs import Params
from rmgeco.core.context_sets import load_context_set
from rmgeco.core.contexts import ContextSet
from rmgeco.experiments.run_folder import CONTEXTS_FILE, RUN_FILE
from rmgeco.experiments.store import MANIFEST, ResultsStore
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.units import context_set, plan
from rmgeco.training.checkpoint import CHECKPOINT
from rmgeco.training.setup import ContextArrays, Setup, make_setup
from rmgeco.training.train_config import TrainConfig

CHECKPOINT_FOLDER = "checkpoint"
"""Where ``rmgeco train`` keeps its checkpoint inside ``--out``."""


@dataclass(frozen=True, eq=False)
class TrainedRun:
    """One seed of a trained run."""

    folder: Path
    setup: Setup
    contexts: ContextSet
    sets: dict[str, ContextArrays]
    """The evaluation sets (``source``, and ``target`` when the run has one)."""
    params: Params
    """The seed's parameters (no seed axis)."""
    seed: int
    best_step: int
    """The step whose evaluation these parameters had (the best one, or the last)."""


def load_trained(folder: str | Path, seed: int = 0, unit: str | None = None) -> TrainedRun:
    """Seed ``seed`` of the ``rmgeco train`` run in ``folder``, or of source ``unit`` of the
    study in ``folder``; a ValueError that says what is missing."""
    folder = Path(folder)
    if (folder / MANIFEST).is_file():
        if unit is None:
            raise ValueError(f"{folder} is a study: name one of its source runs with --unit, "
                             f"e.g. --unit {_source_units(folder)[0]}")  # fmt: skip
        return _study_unit(folder, unit, seed)
    if unit is not None:
        raise ValueError(f"--unit {unit}: {folder} is not a study folder (no {MANIFEST})")
    return _train_run(folder, seed)


def _train_run(folder: Path, seed: int) -> TrainedRun:
    for name in (RUN_FILE, CONTEXTS_FILE, f"{CHECKPOINT_FOLDER}/{CHECKPOINT}"):
        if not (folder / name).is_file():
            raise ValueError(f"{folder} is neither a study nor an rmgeco train folder with a "
                             f"checkpoint (no {name}): give the --out of `rmgeco train`, "
                             "`reproduce` or `transfer`")  # fmt: skip
    config = TrainConfig.from_dict(json.loads((folder / RUN_FILE).read_text())["config"])
    _check_seed(seed, config)
    saved = serialization.msgpack_restore((folder / CHECKPOINT_FOLDER / CHECKPOINT).read_bytes())
    best_step = int(np.asarray(saved["early"]["best_step"])[seed])
    contexts = load_context_set(folder / CONTEXTS_FILE)
    return _trained(folder, config, contexts, saved["best"], seed, best_step)


def _source_units(folder: Path) -> list[str]:
    config = ExperimentConfig.from_dict(ResultsStore.load(folder).manifest["config"])
    return [u.name for u in plan(config) if u.phase == "source"]


def _study_unit(folder: Path, name: str, seed: int) -> TrainedRun:
    store = ResultsStore.load(folder)
    config = ExperimentConfig.from_dict(store.manifest["config"])
    unit = next((u for u in plan(config) if u.phase == "source" and u.name == name), None)
    if unit is None:
        raise ValueError(f"--unit {name!r}: not a source run of {folder}; its source runs: "
                         f"{', '.join(_source_units(folder))}")  # fmt: skip
    if not store.is_done(unit.name):
        raise ValueError(f"--unit {name}: not finished in {folder} (rerun the study with --resume)")
    train_config = config.train_config(unit.variant, "source")
    _check_seed(seed, train_config)
    rows = [r for r in store.read_unit(unit.name) if r["seed"] == seed]
    by_step: dict[int, list[float]] = defaultdict(list)
    for row in rows:
        if row["context_set"] == "source":
            by_step[int(row["step"])].append(float(row["return"]))
    steps = sorted(by_step)
    if config.transfer_from == "final":
        step = steps[-1]
    else:  # the run keeps the first evaluation of the highest mean source return
        means = [np.mean(by_step[s]) for s in steps]
        step = steps[int(np.argmax(means))]
    contexts = context_set(config, unit.resolution, unit.source_size)
    saved = store.decode_blob(unit.name, "params", serialization.msgpack_restore)
    return _trained(folder, train_config, contexts, saved, seed, step)


def _check_seed(seed: int, config: TrainConfig) -> None:
    if not 0 <= seed < config.num_seeds:
        raise ValueError(f"--seed {seed}: the run has seeds 0..{config.num_seeds - 1}")


def _trained(
    folder: Path, config: TrainConfig, contexts: ContextSet, saved: dict[str, Any], seed: int,
    step: int,
) -> TrainedRun:  # fmt: skip
    """``saved``: the seed-batched ``Params`` as msgpack restored them (nested dicts)."""
    setup, _, sets = make_setup(config, contexts, ("source", "target"))
    one = lambda tree: jax.tree.map(lambda leaf: np.asarray(leaf)[seed], tree)  # noqa: E731
    embed = saved.get("embed")
    params = Params(q=one(saved["q"]), embed=one(embed) if embed else None)
    return TrainedRun(folder, setup, contexts, sets, params, seed, step)
