"""``eval_sources``: every phase evaluates the study's sources on the first so many only,
trains on all of them, and evaluates every target."""

from __future__ import annotations

import csv
import dataclasses

import pytest

from rmgeco.commands.experiment_cmd import run_study
from rmgeco.experiments.presets import PRESETS
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.training.train_config import TrainConfig

SMOKE = PRESETS["smoke"]


def test_the_sources_are_evaluated_on_their_first_few_in_every_phase(tmp_path) -> None:
    config = dataclasses.replace(
        SMOKE, variants=("AS+RS",), source_sizes=(3,), num_target=3, eval_sources=2,
        target_steps=500,
        train=TrainConfig(num_seeds=1, total_steps=500, eval_interval=500, eval_episodes=1),
    )  # fmt: skip
    run_study(config, tmp_path / "study", report=lambda _: None)
    with open(tmp_path / "study" / "evals.csv") as file:
        rows = list(csv.DictReader(file))
    seen: dict[tuple[str, str], set[str]] = {}
    for row in rows:
        seen.setdefault((row["phase"], row["context_set"]), set()).add(row["context"])
    assert seen == {
        ("source", "source"): {"0", "1"},
        ("source", "target"): {"0", "1", "2"},
        ("transfer", "source"): {"0", "1"},
        ("transfer", "target"): {"0", "1", "2"},
        ("scratch", "source"): {"0"},
        ("scratch", "target"): {"0", "1", "2"},
    }  # fmt: skip  (a scratch run's set has one source: fewer than the limit)


@pytest.mark.parametrize("value", [0, -1, 2.5])
def test_a_bad_count_is_named(value) -> None:
    with pytest.raises(ValueError, match=f"eval_sources={value!r}: None"):
        ExperimentConfig(eval_sources=value)
