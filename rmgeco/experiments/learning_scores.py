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


def best_training_rates(
    rows: Iterable[Mapping[str, Any]], num_groups: int, num_contexts: int
) -> np.ndarray:
    """``[G, C]``: per group and context, the best reward per step of any training episode
    of any variant and seed (``episodes.csv``'s ``best_rate``), the published Water
    normaliser; ``inf`` where none was rewarded."""
    best = np.full((num_groups, num_contexts), -np.inf)
    for row in rows:
        if row["best_rate"] is not None:
            cell = int(row.get("group") or 0), int(row["context"])
            best[cell] = max(best[cell], float(row["best_rate"]))
    return np.where(best > 0, best, np.inf)


def training_curves(rows: Iterable[Mapping[str, Any]], rates: np.ndarray) -> dict[str, Any]:
    """The published metric, ``{variant: (steps [T], scores [S, T])}``: at each chunk end,
    the mean over a seed's last training episodes (``episodes.csv``) of each one's reward per
    step over its context's normaliser (``rates``, ``[C]`` or ``[G, C]``). Episodes are
    averaged, not contexts, as published; a seed with no episode yet scores 0."""
    rates = np.atleast_2d(rates)
    Pairs = list[tuple[float, int]]  # (normalised mean rate, episodes) per context
    cells: dict[str, dict[tuple[int, int], Pairs]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        cell = cells[row["variant"]][(int(row["seed"]), int(row["step"]))]
        count = int(row["episodes"])
        if count:
            normaliser = rates[int(row.get("group") or 0), int(row["context"])]
            cell.append((float(row["rate"]) / normaliser, count))
    out = {}
    for variant, table in cells.items():
        seeds, steps = sorted({s for s, _ in table}), sorted({t for _, t in table})
        scores = np.array([[_episode_mean(table[(s, t)]) for t in steps] for s in seeds])
        out[variant] = (np.asarray(steps), scores)
    return out


def _episode_mean(pairs: list[tuple[float, int]]) -> float:
    """The episode-weighted mean of (score, episodes) pairs (0 when there are none)."""
    if not pairs:
        return 0.0
    scores, counts = np.asarray(pairs, np.float64).T
    return float((scores * counts).sum() / counts.sum())


def percentile_rows(
    curves: Mapping[str, Any], threshold: float, metric: str = "score"
) -> list[dict[str, Any]]:
    """``metrics.csv`` rows: percentiles of ``metric`` per step and the steps to the median
    threshold (``steps_to_median``, or ``train_score_steps_to_median`` for another metric)."""
    rows: list[dict[str, Any]] = []
    reach = "steps_to_median" if metric == "score" else f"{metric}_steps_to_median"
    for variant, (steps, scores) in curves.items():
        bands = np.percentile(scores, PERCENTILES, axis=0)
        for step, values in zip(steps, bands.T, strict=True):
            rows += [{"variant": variant, "metric": metric, "statistic": f"p{p}",
                      "value": float(v), "step": int(step)}
                     for p, v in zip(PERCENTILES, values, strict=True)]  # fmt: skip
        reached = np.flatnonzero(bands[1] >= threshold)
        first = int(steps[reached[0]]) if reached.size else None
        rows.append({"variant": variant, "metric": reach, "statistic": "value",
                     "value": first, "step": None})  # fmt: skip
    return rows
