"""The paper's claims a study can speak to, each judged from the study's own numbers.

A claim compares a GECO variant with its baseline (AS+RS+GECO with AS+RS for C1-C4, GECO
with plain DQN for Fig. 6, the current-state readout with the mean readout for C5) on one
metric, where its scope holds (resolution
size, source-set size). Per comparison: the difference of the means over seeds (GECO minus
its baseline; time-to-threshold values censored at the horizon count as the horizon, a
lower bound), its 95 % percentile-bootstrap CI (seeds resampled within each side), the
probability of improvement, and the word the CI supports, computed each time:

- a claimed direction (``higher`` / ``lower``): *holds* when the CI excludes 0 on the claimed
  side, *contradicted* when it excludes 0 on the other, *not shown* otherwise;
- ``par`` (no effect): *holds* when the CI lies within +-``PAR_MARGIN`` (normalised score),
  *contradicted* when it excludes 0, *not shown* otherwise.

The claims (``reference/paper-rm-geco.txt``): C1 with one source context GECO is on par with
AS+RS; C2 with the coarsest machine (the paper's 3-state RM, the whole map) GECO changes
little; C3 with several source contexts and the finest machine (the paper's 18-state RM,
1x1) GECO is higher on the source and transfers better; C4 GECO delays convergence on the
source (more at high resolution: compare the resolution rows); C5 the current-state readout
converges faster on the source at high resolution; F6 (Fig. 6) a slight boost in jumpstart
and time-to-threshold with more than one source context. "Coarsest" and "finest" are the
study's own first and last resolutions, and a statement names the state count of the
study's machine there (:class:`Scope`), so it says what the study ran, on any task.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from rmgeco.experiments import metrics as m
from rmgeco.experiments.variants import parse_variant

Direction = Literal["higher", "lower", "par"]
PAR_MARGIN = 0.1
"""Half-width, in normalised score, within which a ``par`` claim's CI must lie to hold."""
Key = tuple[str, str, int]  # (resolution label, variant, source size)


@dataclass(frozen=True)
class Scope:
    """Where a study's claims apply: its resolutions' labels, coarse to fine, and the state
    count of each one's machine (the largest over its contexts)."""

    resolutions: tuple[str, ...]
    states: Mapping[str, int]

    @property
    def coarsest(self) -> str:
        return self.resolutions[0]

    @property
    def finest(self) -> str:
        return self.resolutions[-1]

    def size(self, resolution: str) -> str:
        """``18-state RM`` (or ``RM`` when the count is not known)."""
        count = self.states.get(resolution)
        return "RM" if count is None else f"{count}-state RM"


@dataclass(frozen=True)
class Claim:
    """One claim: its id and words, the metric and direction, where it applies."""

    name: str
    statement: str
    """The words; ``{coarse}`` and ``{fine}`` become the study's machine sizes there."""
    metric: str
    direction: Direction
    scope: Callable[[Scope, str, int], bool]  # (scope, resolution label, source size) -> applies
    baseline: Literal["AS+RS", "plain", "mean readout"] = "AS+RS"
    """What GECO is compared with: the variant without GECO when that is AS+RS (or plain),
    or the same variant with the mean readout."""


CLAIMS = (
    Claim("C1", "one source context: GECO on par with AS+RS", "jumpstart", "par",
          lambda scope, resolution, n: n == 1),
    Claim("C2", "{coarse}: little effect", "jumpstart", "par",
          lambda scope, resolution, n: resolution == scope.coarsest == "whole"),
    Claim("C3", "several sources, {fine}: GECO higher on the source", "source_final",
          "higher", lambda scope, resolution, n: resolution == scope.finest and n > 1),
    Claim("C3", "several sources, {fine}: GECO transfers better (JS)", "jumpstart",
          "higher", lambda scope, resolution, n: resolution == scope.finest and n > 1),
    Claim("C3", "several sources, {fine}: GECO transfers better (TT)", "time_to_threshold",
          "lower", lambda scope, resolution, n: resolution == scope.finest and n > 1),
    Claim("C4", "GECO delays convergence on the source", "source_time_to_threshold", "higher",
          lambda scope, resolution, n: True),
    Claim("C5", "current-state readout converges faster on the source ({fine})",
          "source_time_to_threshold", "lower",
          lambda scope, resolution, n: resolution == scope.finest, baseline="mean readout"),
    Claim("F6", "more than one source context: slight boost in JS", "jumpstart", "higher",
          lambda scope, resolution, n: n > 1, baseline="plain"),
    Claim("F6", "more than one source context: slight boost in TT", "time_to_threshold",
          "lower", lambda scope, resolution, n: n > 1, baseline="plain"),
)  # fmt: skip


def word(low: float, high: float, direction: Direction, margin: float = PAR_MARGIN) -> str:
    """The word a CI ``[low, high]`` of (GECO - baseline) supports (module docstring)."""
    if direction == "par":
        if -margin <= low and high <= margin:
            return "holds"
        return "contradicted" if low > 0 or high < 0 else "not shown"
    if low > 0:
        return "holds" if direction == "higher" else "contradicted"
    if high < 0:
        return "holds" if direction == "lower" else "contradicted"
    return "not shown"


def difference_ci(
    x: np.ndarray, y: np.ndarray, confidence: float = 0.95, resamples: int = 10_000, seed: int = 0
) -> tuple[float, float, float]:
    """``(mean(x) - mean(y), low, high)``: the percentile-bootstrap CI of the difference of
    means, the seeds of each side resampled on their own."""
    rng = np.random.default_rng(seed)
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    bx = x[rng.integers(0, len(x), (resamples, len(x)))].mean(axis=1)
    by = y[rng.integers(0, len(y), (resamples, len(y)))].mean(axis=1)
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(bx - by, [tail, 100 - tail])
    return float(x.mean() - y.mean()), float(low), float(high)


def _values(values: Any) -> np.ndarray:
    return values.filled() if isinstance(values, m.TimeToThreshold) else np.asarray(values)


def _pairs(claim: Claim, per_seed: Mapping[Key, Any], scope: Scope) -> list[tuple[Key, Key]]:
    """(GECO variant, its baseline) keys the claim compares, where its scope holds."""
    pairs = []
    for key in sorted(per_seed):
        resolution, name, n = key
        variant = parse_variant(name)
        if (
            "GECO" not in variant.mods
            or not variant.is_default_gnn
            or not claim.scope(scope, resolution, n)
        ):
            continue  # claims are about GECO with the study's GNN and the current readout
        if claim.baseline == "mean readout":
            other = (resolution, dataclasses.replace(variant, readout="mean").name, n)
        elif variant.baseline.name == claim.baseline:
            other = (resolution, variant.baseline.name, n)
        else:
            continue
        if other in per_seed and claim.metric in per_seed[key]:
            pairs.append((key, other))
    return pairs


def claim_rows(
    per_seed: Mapping[Key, Mapping[str, Any]], scope: Scope,
    difference: Callable[[np.ndarray, np.ndarray], tuple[float, float, float]] = difference_ci,
) -> list[dict[str, Any]]:  # fmt: skip
    """One row per (claim, comparison) the study can speak to (see the module docstring);
    ``difference`` gives ``(difference, low, high)`` of two variants' per-seed values (over
    several context draws: :func:`rmgeco.experiments.draws.hierarchical_difference_ci`)."""
    rows = []
    for claim in CLAIMS:
        statement = claim.statement.format(coarse=scope.size(scope.coarsest),
                                           fine=scope.size(scope.finest))  # fmt: skip
        for key, other in _pairs(claim, per_seed, scope):
            x, y = _values(per_seed[key][claim.metric]), _values(per_seed[other][claim.metric])
            diff, low, high = difference(x, y)
            better = (y, x) if claim.metric.endswith("time_to_threshold") else (x, y)
            rows.append({
                "claim": claim.name, "statement": statement, "resolution": key[0],
                "source_size": key[2], "variant": key[1], "baseline": other[1],
                "metric": claim.metric, "difference": diff, "ci_low": low, "ci_high": high,
                "p_improvement": m.probability_of_improvement(*better),
                "word": word(low, high, claim.direction),
            })  # fmt: skip
    return rows


SEEDS_NOTE = ("GECO minus its baseline, mean over seeds [95 % bootstrap CI]; P: probability of "
              "improvement; the word from the CI (`rmgeco/experiments/claims.py`).")  # fmt: skip


def claims_markdown(
    rows: list[dict[str, Any]], title: str = "The paper's claims", note: str = SEEDS_NOTE
) -> str:
    """The claims table that ends a study's ``summary.md`` (empty when no claim applies)."""
    if not rows:
        return ""
    lines = ["", f"## {title}", "", note, "",
             "| claim | statement | resolution | n | variant vs baseline | metric | difference | P | word |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for r in rows:
        form = "{:,.0f}" if r["metric"].endswith("time_to_threshold") else "{:+.2f}"
        diff = (f"{form.format(r['difference'])} [{form.format(r['ci_low'])}, "
                f"{form.format(r['ci_high'])}]")  # fmt: skip
        lines.append(f"| {r['claim']} | {r['statement']} | {r['resolution']} | "
                     f"{r['source_size']} | {r['variant']} vs {r['baseline']} | {r['metric']} "
                     f"| {diff} | {r['p_improvement']:.2f} | {r['word']} |")  # fmt: skip
    return "\n".join(lines) + "\n"
