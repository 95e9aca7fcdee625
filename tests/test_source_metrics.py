"""Source-side metrics (the paper's C4 / C5 are about source training) from a hand-made
table of evaluation rows: normalisation per source context, steps to the threshold
(censored), AUC, final, and their rows in metrics.csv and the summary."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rmgeco.experiments.analysis import (
    metric_rows,
    source_curves,
    source_metrics,
    summary_markdown,
)
from rmgeco.experiments.presets import PRESETS
from rmgeco.experiments.study_config import ExperimentConfig


def _row(variant: str, seed: int, step: int, context: int, ret: float, **kw) -> dict:
    return {"phase": "source", "variant": variant, "source_size": 2, "sector_size": "1x1",
            "seed": seed, "step": step, "context_set": "source", "context": context,
            "return": ret, "success": 0.0, "length": 10.0, **kw}  # fmt: skip


def test_source_curves_and_metrics_from_a_hand_made_table() -> None:
    # context 0 scores (r + 100) / 200, context 1 (r + 50) / 100: worst -100 / -50, best 100 / 50
    bounds = {("1x1", 2): (np.array([-100.0, -50.0]), np.array([100.0, 50.0]))}
    rows = []
    for step, (r0, r1) in zip((0, 100, 200), ((-100, -50), (60, 30), (100, 50)), strict=True):
        rows += [_row("AS+RS", 0, step, 0, r0), _row("AS+RS", 0, step, 1, r1)]
        rows += [_row("AS+RS", 1, step, 0, -100), _row("AS+RS", 1, step, 1, -50)]  # never
    rows.append(_row("AS+RS", 0, 100, 0, 100, context_set="target"))  # ignored: not source
    rows.append(_row("AS+RS", 0, 100, 0, 100, phase="transfer"))  # ignored: not a source run
    steps, scores = source_curves(rows, bounds)[("1x1", "AS+RS", 2)]
    assert steps.tolist() == [0, 100, 200]
    np.testing.assert_allclose(scores, [[0.0, 0.8, 1.0], [0.0, 0.0, 0.0]])
    smoke = PRESETS["smoke"]
    assert isinstance(smoke, ExperimentConfig)
    config = dataclasses.replace(smoke, threshold=0.9)
    values = source_metrics(config, {("1x1", "AS+RS", 2): (steps, scores)})[("1x1", "AS+RS", 2)]
    tt = values["source_time_to_threshold"]
    assert tt.censored.tolist() == [False, True]
    assert tt.filled().tolist() == [pytest.approx(200.0), pytest.approx(200.0)]  # censored: the end
    auc = values["source_auc"]
    assert auc.tolist() == pytest.approx([(0.4 + 0.9) / 2, 0.0])  # trapezoids, per unit of steps
    assert values["source_final"].tolist() == [1.0, 0.0]
    table = metric_rows({("1x1", "AS+RS", 2): values})
    means = {r["metric"]: r["value"] for r in table if r["statistic"] == "mean"}
    assert means["source_final"] == pytest.approx(0.5)
    censored = [r["value"] for r in table if r["statistic"] == "censored"]
    assert censored == [1]
    text = summary_markdown(config, table)
    assert "## Source training" in text and "| 1x1 | AS+RS | 2 | 200 [200, 200] (1) |" in text
