"""Several context draws: the hierarchical bootstrap, the stacking of draws' metrics and
the combined summary with the zero-shot target and the claims."""

from __future__ import annotations

import numpy as np
import pytest

from rmgeco.experiments import metrics as m
from rmgeco.experiments.claims import Scope
from rmgeco.experiments.draws import (
    draws_markdown,
    goal_word,
    hierarchical_ci,
    hierarchical_difference_ci,
    stack_draws,
)
from rmgeco.experiments.presets import PRESETS, ZERO_SHOT_LEVERS, get_preset
from rmgeco.experiments.study_config import ExperimentConfig


def test_the_hierarchical_ci_covers_what_another_draw_would_give() -> None:
    # Draw 0's seeds all score 0, draw 1's all 1: seeds alone say nothing of the spread.
    values = np.array([[0.0, 1.0]] * 4)  # [S=4, D=2]
    mean, low, high = hierarchical_ci(values)
    assert (mean, low, high) == (0.5, 0.0, 1.0)  # resampled draws: both 0s, both 1s, one each
    assert m.bootstrap_ci(values) == (0.5, 0.5)  # stratified by draw: no spread at all
    constant = np.full((3, 5), 0.25)
    assert hierarchical_ci(constant) == (0.25, 0.25, 0.25)


def test_seeds_within_a_draw_are_resampled_too() -> None:
    values = np.array([[0.0, 0.0], [1.0, 1.0]])  # each draw: one seed at 0, one at 1
    mean, low, high = hierarchical_ci(values)
    assert mean == 0.5 and low == pytest.approx(0.0) and high == pytest.approx(1.0)


def test_differences_resample_the_draws_jointly() -> None:
    rng = np.random.default_rng(1)
    base = rng.normal(size=(5, 4)) + np.arange(4)  # draws differ a lot
    diff, low, high = hierarchical_difference_ci(base + 0.3, base)
    assert diff == pytest.approx(0.3)
    # The draws' spread cancels (both sides draw the same draws); the seeds' does not.
    assert low < 0.3 < high and high - low < 2.5
    with pytest.raises(ValueError, match="the same draws"):
        hierarchical_difference_ci(base, base[:, :3])


def test_stack_draws_gives_seeds_by_draws_and_fills_censored_times() -> None:
    key = ("1x1", "AS+RS", 10)
    censored = m.TimeToThreshold(np.array([100.0, np.inf]), np.array([False, True]), 500.0)
    per_draw = [
        {key: {"jumpstart": np.array([0.1, 0.2]), "time_to_threshold": censored},
         ("1x1", "AS+RS+GECO", 10): {"jumpstart": np.array([0.5, 0.5])}},
        {key: {"jumpstart": np.array([0.3, 0.4]), "time_to_threshold": censored}},
    ]  # fmt: skip
    stacked = stack_draws(per_draw)
    assert list(stacked) == [key]  # a key only one draw has is left out
    np.testing.assert_array_equal(stacked[key]["jumpstart"], [[0.1, 0.3], [0.2, 0.4]])
    np.testing.assert_array_equal(stacked[key]["time_to_threshold"], [[100, 100], [500, 500]])


def test_the_combined_summary_says_whether_the_zero_shot_target_is_met() -> None:
    shape = (4, 3)
    high, low = np.full(shape, 0.6), np.full(shape, 0.05)
    assert goal_word(high) == "met" and goal_word(low) == "not met"
    assert goal_word(np.array([[0.9, 0.1, 0.9]] * 4)) == "not met"  # mean 0.63, CI from 0.1

    def cells(js: np.ndarray) -> dict[str, np.ndarray]:
        return {"jumpstart": js, "time_to_threshold": np.full(shape, 500.0),
                "final": np.ones(shape), "source_final": np.ones(shape)}  # fmt: skip

    stacked = {("1x1", "AS+RS", 10): cells(low), ("1x1", "AS+RS+GECO", 10): cells(high)}
    text = draws_markdown("zs", [0, 1, 2], stacked, Scope(("1x1",), {"1x1": 18}), 60.0)
    assert "over 3 context draws" in text and "Context seeds 0, 1, 2" in text
    assert "| 1x1 | AS+RS+GECO | 10 | 0.60 [0.60, 0.60] | met |" in text
    assert "| 1x1 | AS+RS | 10 | 0.05 [0.05, 0.05] | not met |" in text
    assert (
        "| C3 | several sources, 18-state RM: GECO transfers better (JS) | 1x1 | 10 | "
        "AS+RS+GECO vs AS+RS | jumpstart | +0.55 [+0.55, +0.55] | 1.00 | holds |" in text
    )


def test_context_draws_must_be_positive() -> None:
    with pytest.raises(ValueError, match="context_draws=0: must be at least 1"):
        ExperimentConfig(context_draws=0)


def test_the_zero_shot_presets_are_fig7_s_protocol_on_several_draws() -> None:
    zero_shot = PRESETS["zero-shot"]
    assert (zero_shot.context_space, zero_shot.resolution_names, zero_shot.source_sizes) == (
        "fixed-entities", ("1",), (10,))  # fmt: skip
    assert (zero_shot.context_draws, zero_shot.num_target, zero_shot.train.num_seeds) == (3, 5, 15)
    assert zero_shot.all_variants() == ZERO_SHOT_LEVERS  # written canonical
    levers = {v: zero_shot.train_config(v, "source") for v in ZERO_SHOT_LEVERS}
    both = levers["AS+RS+GECO@successors,features=placed"]
    assert (both.gnn_readout, both.gnn_features) == ("successors", "placed")
    assert levers["AS+RS+GECO"].gnn_readout == "current"
    assert PRESETS["zero-shot-observed"].context_space == "changing-entities"
    worlds = PRESETS["zero-shot-worlds"]
    assert (worlds.context_space, worlds.source_sizes, worlds.num_target) == (
        "walls-entities", (200,), 20)  # fmt: skip
    assert worlds.train.gnn_encode == "rows" and worlds.space_options == {"domain_map": "SMALL_MAP"}
    assert worlds.eval_sources == 20 and PRESETS["zero-shot"].eval_sources is None
    assert (
        worlds.train.num_seeds == 5
        and worlds.variants[-1] == "AS+RS+GECO@successors,features=placed"
    )
    assert get_preset("zero-shot", quick_run=True).context_draws == 3  # the quick form keeps them
