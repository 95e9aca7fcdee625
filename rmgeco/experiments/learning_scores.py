"""The scores of a learning study (:mod:`rmgeco.experiments.learning`): each greedy episode's
average reward per step over a normaliser, per context, then percentiles over seeds.

The normaliser is the optimal policy's reward per step where the task knows its exact optimum
(Office and Craft: 1 / the fewest steps, by search), else the best reward per step of any
rewarded greedy episode of any variant and seed in the study (Water: a continuous world with
no search; the published protocol takes the best training episode of any run the same way),
so there a score of 1 is the best the study has seen, not an optimum, and adding a variant
can lower the others' scores.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from rmgeco.core.contexts import ContextSet

PERCENTILES = (25, 50, 75)


def optimal_rates(contexts: ContextSet) -> np.ndarray | None:
    """The optimal policy's average reward per step of each context, ``[num_contexts]``;
    None when the task has no ``optimal_steps`` (then :func:`best_rates` normalises)."""
    optimal_steps = getattr(contexts.task, "optimal_steps", None)
    if optimal_steps is None:
        return None
    rates = []
    for i, context in enumerate(contexts.source):
        steps = optimal_steps(context)
        if steps is None:
            raise ValueError(f"context {i} cannot be solved: it has no optimal rate")
        rates.append(1.0 / steps)  # the machine pays 1, once, at the end
    return np.asarray(rates)


def best_rates(rows: Iterable[Mapping[str, Any]], num_groups: int, num_contexts: int) -> np.ndarray:
    """``[G, C]``: per group and context, the best average reward per step of any rewarded
    source episode in ``rows`` (every variant's and seed's); ``inf`` where none was
    rewarded, so that context scores 0 everywhere."""
    best = np.full((num_groups, num_contexts), -np.inf)
    for row in rows:
        if row["context_set"] == "source" and row["success"]:
            cell = int(row.get("group") or 0), int(row["context"])
            best[cell] = max(best[cell], float(row["return"]) / max(int(row["length"]), 1))
    return np.where(best > 0, best, np.inf)


def score_curves(rows: Iterable[Mapping[str, Any]], rates: np.ndarray) -> dict[str, Any]:
    """``{variant: (steps [T], scores [S, T])}``: each seed's mean normalised reward per
    step over the contexts (see the module docstring). ``rates``: ``[C]``, or ``[G, C]``
    per group (the rows' ``group`` column)."""
    rates = np.atleast_2d(rates)
    cells: dict[str, dict[tuple[int, int], list[float]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        if row["context_set"] != "source":
            continue
        length = max(int(row["length"]), 1)
        rate = float(row["return"]) / length if row["success"] else 0.0
        optimal = rates[int(row.get("group") or 0), int(row["context"])]
        cells[row["variant"]][(int(row["seed"]), int(row["step"]))].append(rate / optimal)
    out = {}
    for variant, table in cells.items():
        seeds, steps = sorted({s for s, _ in table}), sorted({t for _, t in table})
        scores = np.array([[np.mean(table[(s, t)]) for t in steps] for s in seeds])
        out[variant] = (np.asarray(steps), scores)
    return out


def percentile_rows(curves: Mapping[str, Any], threshold: float) -> list[dict[str, Any]]:
    """``metrics.csv`` rows: percentiles per step and the steps to the median threshold."""
    rows: list[dict[str, Any]] = []
    for variant, (steps, scores) in curves.items():
        bands = np.percentile(scores, PERCENTILES, axis=0)
        for step, values in zip(steps, bands.T, strict=True):
            rows += [{"variant": variant, "metric": "score", "statistic": f"p{p}",
                      "value": float(v), "step": int(step)}
                     for p, v in zip(PERCENTILES, values, strict=True)]  # fmt: skip
        reached = np.flatnonzero(bands[1] >= threshold)
        first = int(steps[reached[0]]) if reached.size else None
        rows.append({"variant": variant, "metric": "steps_to_median", "statistic": "value",
                     "value": first, "step": None})  # fmt: skip
    return rows
