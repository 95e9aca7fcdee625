"""A transfer study over several context draws, summarised with a hierarchical bootstrap.

A study transfers to the targets of one draw of contexts (``context_seed``): its CIs are
over training seeds, for that draw. With ``context_draws = D`` the study runs on D draws
(seeds ``context_seed`` to ``context_seed + D - 1``, each drawing its own sources and
targets) and the summary's CIs come from a **hierarchical** bootstrap: each resample draws D
of the draws with replacement, then, within each drawn draw, its seeds with replacement; the
statistic is the mean over all of them. So a CI covers both what another draw of contexts
and what other seeds would give. Differences (the claims) resample the draws jointly for
the two variants (they ran on the same draws) and the seeds of each side on their own.

Per-seed values are ``[S, D]`` arrays (seeds x draws), as :mod:`rmgeco.experiments.metrics`
reads ``[S, K]``; a time to threshold that was never reached counts as the budget.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rmgeco.experiments import metrics as m
from rmgeco.experiments.analysis import Key
from rmgeco.experiments.claims import Scope, claim_rows, claims_markdown

RESAMPLES = 10_000
ZERO_SHOT_GOAL, ZERO_SHOT_FLOOR = 0.5, 0.3
"""The zero-shot target (``docs/zero-shot.md``): a jumpstart of at least 0.5 on unseen
targets, the 95 % CI's low end above 0.3."""


def _resample(values: np.ndarray, draws: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Means of ``values [S, D]`` over the draws ``draws [R, D]`` and, within each, seeds
    drawn again: ``[R]``."""
    seeds = values.shape[0]
    rows = rng.integers(0, seeds, (*draws.shape, seeds))  # [R, D, S]
    return values.T[draws[..., None], rows].mean(axis=(1, 2))


def _draw_indices(num_draws: int, rng: np.random.Generator) -> np.ndarray:
    return rng.integers(0, num_draws, (RESAMPLES, num_draws))


def _percentiles(samples: np.ndarray, confidence: float) -> tuple[float, float]:
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(samples, [tail, 100 - tail])
    return float(low), float(high)


def hierarchical_ci(
    values: np.ndarray, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """``(mean, low, high)`` of ``values [S, D]``: the percentile CI of the mean under the
    hierarchical bootstrap (draws, then seeds within a draw)."""
    values = np.asarray(values, np.float64)
    rng = np.random.default_rng(seed)
    samples = _resample(values, _draw_indices(values.shape[1], rng), rng)
    return (float(values.mean()), *_percentiles(samples, confidence))


def hierarchical_difference_ci(
    x: np.ndarray, y: np.ndarray, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """``(mean(x) - mean(y), low, high)`` for ``[S, D]`` values of two variants on the same
    draws: the draws resampled jointly, each side's seeds on their own."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"values on {x.shape[1]} and {y.shape[1]} draws: the same draws needed")
    rng = np.random.default_rng(seed)
    draws = _draw_indices(x.shape[1], rng)
    samples = _resample(x, draws, rng) - _resample(y, draws, rng)
    return (float(x.mean() - y.mean()), *_percentiles(samples, confidence))


def _filled(values: Any) -> np.ndarray:
    return values.filled() if isinstance(values, m.TimeToThreshold) else np.asarray(values)


def stack_draws(per_draw: Sequence[Mapping[Key, Mapping[str, Any]]]) -> dict[Key, dict]:
    """Each draw's per-seed metrics ``{key: {metric: [S]}}`` as ``{key: {metric: [S, D]}}``,
    for the keys and metrics every draw has."""
    keys = set(per_draw[0]).intersection(*per_draw[1:])
    out: dict[Key, dict] = {}
    for key in sorted(keys):
        names = set(per_draw[0][key]).intersection(*(d[key] for d in per_draw[1:]))
        out[key] = {name: np.stack([_filled(d[key][name]) for d in per_draw], axis=1)
                    for name in sorted(names)}  # fmt: skip
    return out


def _cell(values: np.ndarray, form: str = "{:.2f}") -> str:
    mean, low, high = hierarchical_ci(values)
    return f"{form.format(mean)} [{form.format(low)}, {form.format(high)}]"


def goal_word(values: np.ndarray) -> str:
    """Whether jumpstarts ``[S, D]`` meet the zero-shot target (:data:`ZERO_SHOT_GOAL`)."""
    mean, low, _ = hierarchical_ci(values)
    return "met" if mean >= ZERO_SHOT_GOAL and low > ZERO_SHOT_FLOOR else "not met"


def draws_markdown(
    name: str, seeds: Sequence[int], stacked: Mapping[Key, Mapping[str, np.ndarray]],
    scope: Scope, seconds: float | None = None,
) -> str:  # fmt: skip
    """The combined ``summary.md``: the metrics, the zero-shot target and the claims, every
    CI hierarchical over the draws ``seeds`` (context seeds) and the training seeds."""
    num_seeds = next(iter(next(iter(stacked.values())).values())).shape[0] if stacked else 0
    lines = [f"# {name}: transfer metrics over {len(seeds)} context draws", "",
             f"Context seeds {', '.join(map(str, seeds))} (each draw: its own sources and "
             f"targets, `draw-<seed>/summary.md`), {num_seeds} training seeds each; "
             "normalised target scores; mean [95 % CI of a hierarchical bootstrap: draws, "
             "then seeds within a draw]; a time to threshold never reached counts as the "
             "budget.", "",
             "| resolution | variant | n | JS | zero-shot target | TT | final | source final |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for (resolution, variant, n), values in stacked.items():
        if "jumpstart" not in values:
            continue
        source = _cell(values["source_final"]) if "source_final" in values else "-"
        lines.append(f"| {resolution} | {variant} | {n} | {_cell(values['jumpstart'])} | "
                     f"{goal_word(values['jumpstart'])} | "
                     f"{_cell(values['time_to_threshold'], '{:,.0f}')} | "
                     f"{_cell(values['final'])} | {source} |")  # fmt: skip
    lines += ["", f"The zero-shot target: JS at least {ZERO_SHOT_GOAL}, the CI's low end above "
              f"{ZERO_SHOT_FLOOR}."]  # fmt: skip
    if seconds is not None:
        lines += ["", f"Wall time: {seconds / 60:.1f} min."]
    rows = claim_rows(stacked, scope, difference=hierarchical_difference_ci)
    note = ("GECO minus its baseline [95 % CI, hierarchical bootstrap]; P: probability of "
            "improvement, the mean over draws of its value within a draw.")  # fmt: skip
    text = claims_markdown(rows, "The paper's claims, over the draws", note)
    return "\n".join(lines) + "\n" + text


__all__ = [
    "ZERO_SHOT_FLOOR", "ZERO_SHOT_GOAL", "draws_markdown",
    "goal_word", "hierarchical_ci", "hierarchical_difference_ci", "stack_draws",
]  # fmt: skip
