"""From an experiment's evaluation table to its transfer metrics (``docs/metrics.md``).

Scores are normalised per target context: ``(return - worst) / (optimal - worst)`` clipped to
[0, 1], with ``optimal`` the exact solver's optimum of the context (mean over start cells,
the task's solver, e.g. ``rmgeco.envs.taxi.optimum``) and ``worst`` the return of an episode that earns nothing but the
step cost until ``max_steps``. A seed's curve is the mean over the target contexts. Then, per
resolution, variant and source size, against the variant's scratch baseline on the target:
jumpstart (JS), time-to-threshold (TT, censored where never reached), transfer ratio (TR),
AUC and final score of the transfer curves; each summarised over seeds (mean, IQM, bootstrap
95 % CI) and, for every GECO variant, the probability that it improves on the same
modifications without GECO.

The source side (the paper's claims C4 and C5 are about source training) gets the same
statistics from the source runs' curves on their own source contexts, normalised the same
way per source context: ``source_time_to_threshold``, ``source_auc`` and ``source_final``.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from rmgeco.core.contexts import ContextSet
from rmgeco.experiments import metrics as m
from rmgeco.experiments.claims import Scope
from rmgeco.experiments.study_config import ExperimentConfig, resolution_label
from rmgeco.experiments.units import context_set
from rmgeco.experiments.variants import baseline_name

METRICS = ("jumpstart", "time_to_threshold", "transfer_ratio", "auc", "final")
SOURCE_METRICS = ("source_time_to_threshold", "source_auc", "source_final")
Key = tuple[str, str, int]  # (resolution label, variant, source size)
Bounds = tuple[np.ndarray, np.ndarray]  # (worst, optimal) return per context


def score_bounds(config: ExperimentConfig) -> Bounds:
    """``(worst, optimal)`` returns of each target context, ``[num_target]`` each (the
    task's ``return_bounds``)."""
    contexts = context_set(config, config.resolution_names[0], min(config.source_sizes))
    return _bounds(contexts, "target")


def source_bounds(config: ExperimentConfig) -> dict[tuple[str, int], Bounds]:
    """``{(resolution label, source size): (worst, optimal)}`` of each source set's contexts."""
    return {(resolution_label(resolution), n): _bounds(context_set(config, resolution, n), "source")
            for resolution in config.resolution_names for n in config.source_sizes}  # fmt: skip


def claim_scope(config: ExperimentConfig) -> Scope:
    """The study's resolutions (coarse to fine) and each one's machine size: the most states
    of a source context's machine at the largest source size."""
    largest = max(config.source_sizes)
    states = {resolution_label(r): max(m.num_states for m in context_set(config, r, largest)
                                       .machines("source"))
              for r in config.resolution_names}  # fmt: skip
    return Scope(tuple(resolution_label(r) for r in config.resolution_names), states)


def _bounds(contexts: ContextSet, which: str) -> Bounds:
    worst, optimal = [], []
    for i, context in enumerate(contexts.contexts(which)):  # type: ignore[arg-type]
        bounds = contexts.task.return_bounds(context)
        if bounds is None:
            raise ValueError(f"task {contexts.setting!r} has no exact optimum for {which} "
                             f"context {i}: normalised metrics need one")  # fmt: skip
        worst.append(bounds.worst)
        optimal.append(bounds.optimal)
    return np.asarray(worst), np.asarray(optimal)


def curves(rows: Iterable[dict[str, Any]], bounds: tuple[np.ndarray, np.ndarray]) -> dict:
    """``{(phase, resolution, variant, n): (steps [T], scores [S, T])}``: normalised target
    curves, each seed's the mean over target contexts."""
    return _normalised_curves(
        rows, lambda r: r["context_set"] == "target" and r["phase"] != "source",
        lambda r: (r["phase"], str(r["sector_size"]), r["variant"], int(r["source_size"])),
        lambda r: bounds,
    )  # fmt: skip


def source_curves(rows: Iterable[dict[str, Any]], bounds: dict[tuple[str, int], Bounds]) -> dict:
    """``{(resolution, variant, n): (steps [T], scores [S, T])}``: the source runs' normalised
    curves on their own source contexts, each seed's the mean over them."""
    return _normalised_curves(
        rows, lambda r: r["phase"] == "source" and r["context_set"] == "source",
        lambda r: (str(r["sector_size"]), r["variant"], int(r["source_size"])),
        lambda r: bounds[(str(r["sector_size"]), int(r["source_size"]))],
    )  # fmt: skip


def _normalised_curves(
    rows: Iterable[dict[str, Any]], keep: Callable[[dict[str, Any]], bool],
    key_of: Callable[[dict[str, Any]], tuple], bounds_of: Callable[[dict[str, Any]], Bounds],
) -> dict:  # fmt: skip
    """The kept rows' scores, normalised by their context's bounds, grouped by ``key_of``
    into per-seed curves (:func:`_seed_curves`)."""
    table: dict[tuple, dict[tuple[int, int], list[float]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        if not keep(row):
            continue
        worst, optimal = bounds_of(row)
        c = int(row["context"])
        score = m.normalise(row["return"], worst[c], optimal[c])
        table[key_of(row)][(int(row["seed"]), int(row["step"]))].append(float(score))
    return {key: _seed_curves(cells) for key, cells in table.items()}


def _seed_curves(cells: dict[tuple[int, int], list[float]]) -> tuple[np.ndarray, np.ndarray]:
    seeds = sorted({s for s, _ in cells})
    steps = sorted({t for _, t in cells})
    scores = np.array([[np.mean(cells[(s, t)]) for t in steps] for s in seeds])
    return np.asarray(steps, np.float64), scores


def source_metrics(config: ExperimentConfig, by_curve: dict) -> dict[Key, dict[str, Any]]:
    """Per-seed source-side values ``{(resolution, variant, n): {metric: values [S]}}``: steps
    to ``config.threshold`` on the source contexts (censored where never reached), AUC and
    final score of the source curves."""
    return {key: {"source_time_to_threshold": m.time_to_threshold(steps, scores, config.threshold),
                  "source_auc": m.area_under_curve(steps, scores),
                  "source_final": m.final_performance(scores)}
            for key, (steps, scores) in sorted(by_curve.items())}  # fmt: skip


def transfer_metrics(config: ExperimentConfig, by_curve: dict) -> dict[Key, dict[str, Any]]:
    """Per-seed metric values ``{(resolution, variant, n): {metric: values [S]}}`` (TT as a
    :class:`metrics.TimeToThreshold`)."""
    out: dict[Key, dict[str, Any]] = {}
    for (phase, resolution, variant, n), (steps, scores) in sorted(by_curve.items()):
        if phase != "transfer":
            continue
        _, scratch = by_curve[("scratch", resolution, variant, 0)]
        auc, scratch_auc = m.area_under_curve(steps, scores), m.area_under_curve(steps, scratch)
        out[(resolution, variant, n)] = {
            "jumpstart": m.jumpstart(scores, scratch, config.jumpstart_evals),
            "time_to_threshold": m.time_to_threshold(steps, scores, config.threshold),
            "transfer_ratio": m.transfer_ratio(auc, scratch_auc),
            "auc": auc,
            "final": m.final_performance(scores),
        }
    return out


def study_metrics(config: ExperimentConfig, rows: Sequence[dict[str, Any]]) -> dict[Key, dict]:
    """Every per-seed metric of a study's evaluation rows: the transfer metrics on the target
    and the source-side ones, merged per (resolution, variant, source size)."""
    per_seed = transfer_metrics(config, curves(rows, score_bounds(config)))
    source = source_metrics(config, source_curves(rows, source_bounds(config)))
    for key, values in source.items():
        per_seed.setdefault(key, {}).update(values)
    return per_seed


def _finite(values: Any) -> np.ndarray:
    if isinstance(values, m.TimeToThreshold):
        return values.filled()
    return np.asarray(values, np.float64)


def metric_rows(per_seed: dict[Key, dict[str, Any]]) -> list[dict[str, Any]]:
    """``metrics.csv`` rows: variant, metric, statistic, value, resolution, source_size."""
    rows = []
    for (resolution, variant, n), values in per_seed.items():
        where = {"sector_size": resolution, "source_size": n}
        for metric in (name for name in (*METRICS, *SOURCE_METRICS) if name in values):
            data = _finite(values[metric])
            if not np.isfinite(data).all():  # an infinite transfer ratio: report the mean only
                stats = {"mean": float(np.mean(data)), "n": len(data)}
            else:
                stats = m.summarise(data)
            if isinstance(values[metric], m.TimeToThreshold):
                stats["censored"] = int(values[metric].censored.sum())
            baseline = (resolution, baseline_name(variant), n)
            if baseline != (resolution, variant, n) and metric in per_seed.get(baseline, {}):
                other = _finite(per_seed[baseline][metric])
                x, y = (other, data) if metric.endswith("time_to_threshold") else (data, other)
                stats[f"p_improvement_vs_{baseline[1]}"] = m.probability_of_improvement(x, y)
            rows += [{"variant": variant, "metric": metric, "statistic": k, "value": v, **where}
                     for k, v in stats.items()]  # fmt: skip
    return rows


def _cell(stats: dict[str, float], form: str = "{:.2f}") -> str:
    text = form.format(stats["mean"])
    if "ci_low" in stats:
        text += f" [{form.format(stats['ci_low'])}, {form.format(stats['ci_high'])}]"
    return text


def summary_markdown(
    config: ExperimentConfig,
    rows: Sequence[dict[str, Any]],
    seconds: float | None = None,
    unit_seconds: Mapping[str, Mapping[str, float]] | None = None,
) -> str:
    """``summary.md``: one table row per (resolution, variant, source size), metrics as
    ``mean [CI]``; ``seconds``: this process's wall time; ``unit_seconds``: each run's
    (``ResultsStore.unit_seconds``), summed with their compile time."""
    cells: dict[tuple, dict[str, dict[str, float]]] = defaultdict(lambda: defaultdict(dict))
    for row in rows:
        key = (str(row["sector_size"]), row["variant"], int(row["source_size"]))
        cells[key][row["metric"]][row["statistic"]] = row["value"]
    head = ["resolution", "variant", "n", "JS", "TT (censored)", "TR", "AUC", "final"]
    lines = [f"# {config.name}: transfer metrics", "",
             f"{config.train.num_seeds} seeds; normalised target scores (0 = worst, 1 = optimal return); "
             f"TT threshold {config.threshold}; mean [95 % bootstrap CI].", "",
             "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]  # fmt: skip
    for (resolution, variant, n), stats in sorted(cells.items()):
        if "jumpstart" not in stats:
            continue  # a source run without its transfer
        js, tr, auc, final = (_cell(stats[k]) for k in ("jumpstart", "transfer_ratio", "auc",
                                                          "final"))  # fmt: skip
        tt = stats["time_to_threshold"]
        tt_text = _cell(tt, "{:,.0f}") + f" ({tt['censored']:.0f})"
        lines.append(
            f"| {resolution} | {variant} | {n} | {js} | {tt_text} | {tr} | {auc} | {final} |"
        )
    sourced = {k: v for k, v in sorted(cells.items()) if "source_auc" in v}
    if sourced:
        lines += ["", "## Source training", "",
                  f"The source runs on their own source contexts: steps to {config.threshold} "
                  "(censored: never), AUC and final normalised score; mean [95 % bootstrap CI].",
                  "", "| resolution | variant | n | steps to threshold (censored) | AUC | final |",
                  "| --- | --- | --- | --- | --- | --- |"]  # fmt: skip
        for (resolution, variant, n), stats in sourced.items():
            tt = stats["source_time_to_threshold"]
            lines.append(f"| {resolution} | {variant} | {n} | {_cell(tt, '{:,.0f}')} "
                         f"({tt['censored']:.0f}) | {_cell(stats['source_auc'])} | "
                         f"{_cell(stats['source_final'])} |")  # fmt: skip
    if seconds is not None:
        lines += ["", f"Wall time: {seconds / 60:.1f} min."]
    if unit_seconds:
        wall = sum(s["wall"] for s in unit_seconds.values())
        compiling = sum(s["compile"] for s in unit_seconds.values())
        lines += ["", f"Runs: {len(unit_seconds)}, {wall / 60:.1f} min in all, of which "
                  f"{compiling / 60:.1f} min ({compiling / max(wall, 1e-9):.0%}) compiling "
                  "programs (tracing, lowering, XLA or the compile cache)."]  # fmt: skip
    return "\n".join(lines) + "\n"
