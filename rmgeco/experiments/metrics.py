"""Transfer metrics over learning curves, and statistics over seeds (see ``docs/metrics.md``).

Curves are ``steps`` of shape ``[T]`` (strictly increasing) and ``scores`` of shape ``[S, T]``
(seeds x evaluations; a ``[T]`` array is one seed). Per-seed metrics return arrays of shape
``[S]``; the statistics reduce ``[S]`` values, or ``[S, K]`` values (seeds x tasks/contexts).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.stats
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
Statistic = Callable[..., "Array | float"]


def _curves(scores: ArrayLike, name: str = "scores") -> Array:
    arr = np.asarray(scores, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.size == 0:
        raise ValueError(
            f"{name} must have shape [S, T] (seeds x evaluations) or [T], "
            f"non-empty; got shape {np.shape(scores)}"
        )
    if np.isnan(arr).any():
        raise ValueError(f"{name} contains NaN")
    return arr


def _steps(steps: ArrayLike, num_evals: int) -> Array:
    arr = np.asarray(steps, dtype=np.float64)
    if arr.shape != (num_evals,):
        raise ValueError(f"steps must have shape [T] = ({num_evals},); got shape {arr.shape}")
    if not np.isfinite(arr).all() or (np.diff(arr) <= 0).any():
        raise ValueError("steps must be finite and strictly increasing")
    return arr


def _values(values: ArrayLike) -> Array:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim not in (1, 2) or arr.size == 0:
        raise ValueError(
            f"values must have shape [S] (seeds) or [S, K] (seeds x tasks), non-empty; "
            f"got shape {arr.shape}"
        )
    if np.isnan(arr).any():
        raise ValueError("values contain NaN")
    return arr


def _check_k(k: int, num_evals: int) -> None:
    if not 1 <= k <= num_evals:
        raise ValueError(f"k must be in [1, {num_evals}] (the number of evaluations); got {k}")


def _is_constant(arr: Array) -> bool:
    """All values equal; mean / IQM then return the value exactly (averaging can round)."""
    return arr.size > 0 and bool((arr == arr.flat[0]).all())


def normalise(returns: ArrayLike, worst: ArrayLike, optimal: ArrayLike) -> Array:
    """``clip((R - worst) / (optimal - worst), 0, 1)``; worst / optimal broadcast (per context)."""
    r = np.asarray(returns, dtype=np.float64)
    lo, hi = np.asarray(worst, dtype=np.float64), np.asarray(optimal, dtype=np.float64)
    if np.isnan(r).any():
        raise ValueError("returns contain NaN")
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (hi > lo).all()):
        raise ValueError("optimal must be finite and strictly greater than worst")
    return np.asarray(np.clip((r - lo) / (hi - lo), 0.0, 1.0), dtype=np.float64)


def jumpstart(transfer: ArrayLike, scratch: ArrayLike, k: int = 1, paired: bool = False) -> Array:
    """Per transfer seed s: ``mean(transfer[s, :k]) - mean_r mean(scratch[r, :k])``.

    Column 0 of ``transfer`` is its first evaluation after transfer (target step 0, zero-shot);
    column 0 of ``scratch`` is the scratch baseline at step 0. ``paired=True`` subtracts scratch
    seed ``s`` from transfer seed ``s`` instead (needs equal seed counts).
    """
    tr, sc = _curves(transfer, "transfer"), _curves(scratch, "scratch")
    _check_k(k, min(tr.shape[1], sc.shape[1]))
    head_tr, head_sc = tr[:, :k].mean(axis=1), sc[:, :k].mean(axis=1)
    if paired:
        if tr.shape[0] != sc.shape[0]:
            raise ValueError(
                f"paired jumpstart needs equal seed counts; got {tr.shape}, {sc.shape}"
            )
        return head_tr - head_sc
    return head_tr - head_sc.mean()


@dataclass(frozen=True)
class TimeToThreshold:
    """First step reaching the threshold per seed; censored runs never reached it.

    ``steps[s]`` is ``inf`` when ``censored[s]``; ``horizon`` is the last evaluated step.
    """

    steps: Array
    censored: NDArray[np.bool_]
    horizon: float

    def filled(self) -> Array:
        """Steps with censored runs set to ``horizon``: a lower bound on their true time."""
        return np.where(self.censored, self.horizon, self.steps)

    @property
    def fraction_reached(self) -> float:
        return float(1.0 - self.censored.mean())


def time_to_threshold(
    steps: ArrayLike, scores: ArrayLike, threshold: ArrayLike, tol: float = 1e-9
) -> TimeToThreshold:
    """``TT_s = min{t_i : scores[s, i] >= threshold - tol}``; ``inf`` and censored if none.

    ``threshold`` is a scalar or one per seed ``[S]``.
    """
    sc = _curves(scores)
    st = _steps(steps, sc.shape[1])
    thr = np.asarray(threshold, dtype=np.float64)
    if thr.ndim > 1 or (thr.ndim == 1 and thr.shape != (sc.shape[0],)):
        raise ValueError(
            f"threshold must be a scalar or shape [S] = ({sc.shape[0]},); got shape {thr.shape}"
        )
    hit = sc >= (np.reshape(thr, (-1, 1)) - tol)
    reached = hit.any(axis=1)
    first = np.where(reached, st[np.argmax(hit, axis=1)], np.inf)
    return TimeToThreshold(first, np.logical_not(reached), horizon=float(st[-1]))


def area_under_curve(steps: ArrayLike, scores: ArrayLike) -> Array:
    """Per seed: ``trapezoid(scores[s], steps) / (steps[-1] - steps[0])``, a mean score.

    A single evaluation (zero span) gives that evaluation's score.
    """
    sc = _curves(scores)
    st = _steps(steps, sc.shape[1])
    if sc.shape[1] == 1:
        return sc[:, 0].copy()
    return np.asarray(np.trapezoid(sc, st, axis=1) / (st[-1] - st[0]), dtype=np.float64)


def transfer_ratio(transfer_auc: ArrayLike, scratch_auc: ArrayLike, paired: bool = False) -> Array:
    """Per transfer seed s: ``(AUC_tr[s] - A) / A``, ``A = mean(AUC_scratch)`` (paired: seed s).

    AUCs must be of normalised scores, in [0, 1]. If ``A == 0``: 0 where ``AUC_tr == 0``, else
    ``+inf`` (the baseline never left the worst return).
    """
    tr, sc = _values(transfer_auc).ravel(), _values(scratch_auc).ravel()
    for name, a in (("transfer_auc", tr), ("scratch_auc", sc)):
        if (a < 0).any() or (a > 1).any():
            raise ValueError(f"{name} must be AUCs of normalised scores, in [0, 1]")
    if paired and tr.shape != sc.shape:
        raise ValueError(f"paired transfer ratio needs equal shapes; got {tr.shape}, {sc.shape}")
    base = sc if paired else np.full_like(tr, sc.mean())
    diff = tr - base
    safe = np.where(base > 0, base, 1.0)
    return np.where(base > 0, diff / safe, np.where(diff > 0, np.inf, 0.0))


def final_performance(scores: ArrayLike, k: int = 1) -> Array:
    """Per seed: mean of the last ``k`` evaluations, ``mean(scores[s, -k:])``."""
    sc = _curves(scores)
    _check_k(k, sc.shape[1])
    return np.asarray(sc[:, -k:].mean(axis=1), dtype=np.float64)


def mean(values: ArrayLike, axis: int | None = None) -> Array | float:
    """Arithmetic mean (over all values when ``axis`` is None)."""
    arr = np.asarray(values, dtype=np.float64)
    if axis is None:
        return float(arr.flat[0]) if _is_constant(arr) else float(np.mean(arr))
    return np.asarray(np.mean(arr, axis=axis))


def iqm(values: ArrayLike, axis: int | None = None) -> Array | float:
    """Interquartile mean: mean after trimming 25 % each side (``scipy.stats.trim_mean``)."""
    arr = np.asarray(values, dtype=np.float64)
    if axis is None and _is_constant(arr):
        return float(arr.flat[0])
    out = scipy.stats.trim_mean(arr, 0.25, axis=axis)
    return float(out) if axis is None else np.asarray(out)


def bootstrap_ci(
    values: ArrayLike,
    statistic: Statistic = mean,
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int | np.random.Generator | None = 0,
) -> tuple[float, float]:
    """Percentile bootstrap CI of ``statistic(values, axis=-1)`` (``scipy.stats.bootstrap``).

    ``[S]`` resamples seeds; ``[S, K]`` is stratified: seeds are resampled within each task
    (column) and the statistic is taken over all ``S * K`` values. Strata that are all constant
    (e.g. a single seed) give the CI ``(stat, stat)`` without resampling.
    """
    arr = _values(values)
    if not np.isfinite(arr).all():
        raise ValueError(
            "values must be finite for a bootstrap CI (censored time-to-threshold: use "
            "TimeToThreshold.filled() or report the censored fraction)"
        )
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1); got {confidence}")
    strata = arr.reshape(arr.shape[0], -1).T  # [K, S]
    if all(_is_constant(s) for s in strata):  # every resample equals the data
        point = float(statistic(arr.ravel(), axis=None))
        return point, point

    def stat(*samples: Array, axis: int = -1) -> Array | float:
        return statistic(np.concatenate(samples, axis=axis), axis=axis)

    res = scipy.stats.bootstrap(
        tuple(strata),
        stat,
        n_resamples=resamples,
        confidence_level=confidence,
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def probability_of_improvement(x: ArrayLike, y: ArrayLike) -> float:
    """``P(X > Y) + 0.5 P(X = Y)`` over all seed pairs; for ``[S, K]`` the mean over tasks.

    For lower-is-better metrics (time-to-threshold) use ``probability_of_improvement(y, x)``.
    """
    a, b = _values(x), _values(y)
    if a.ndim != b.ndim or (a.ndim == 2 and a.shape[1] != b.shape[1]):
        raise ValueError(
            f"x and y must both be [S] or both [S, K] with the same K; got {a.shape}, {b.shape}"
        )
    a, b = a.reshape(a.shape[0], 1, -1), b.reshape(1, b.shape[0], -1)  # [S_x, S_y, K] pairs
    return float(np.mean((a > b) + 0.5 * (a == b)))  # equal pairs per task: task mean = mean


def summarise(
    values: ArrayLike,
    statistic: Statistic = mean,
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int | np.random.Generator | None = 0,
) -> dict[str, float]:
    """``{mean, iqm, ci_low, ci_high, n}``: CI of ``statistic`` (default the mean), n = seeds."""
    arr = _values(values)
    low, high = bootstrap_ci(arr, statistic, confidence, resamples, seed)
    return {
        "mean": float(mean(arr)),
        "iqm": float(iqm(arr)),
        "ci_low": low,
        "ci_high": high,
        "n": arr.shape[0],
    }
