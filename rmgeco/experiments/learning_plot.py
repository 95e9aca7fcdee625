"""The figure of a learning study (``rmgeco plot`` on an ``office-crm`` folder).

One panel: per variant the median over seeds of the normalised score (the percentile rows of
``metrics.csv`` that :func:`rmgeco.experiments.learning.percentile_rows` writes) as a line,
the 25-75 % band shaded around it, a dashed line at the study's threshold and a marker at
the first step at which the median reaches it, the way the reward-machine literature draws
its Office results. Drawn from ``metrics.csv`` alone.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

from matplotlib.figure import Figure

Row = Mapping[str, Any]
BANDS = ("p25", "p50", "p75")


def is_learning_metrics(rows: Sequence[Row]) -> bool:
    """Whether ``metrics.csv`` rows are a learning study's (percentile curves of ``score``)."""
    return any(r["metric"] == "score" and r["statistic"] in BANDS for r in rows)


def percentile_curves(rows: Sequence[Row]) -> dict[str, dict[str, list[tuple[int, float]]]]:
    """``{variant: {"p25" | "p50" | "p75": [(step, value), ...] by step}}``."""
    curves: dict[str, dict[str, list[tuple[int, float]]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r["metric"] == "score" and r["statistic"] in BANDS and r["value"] is not None:
            curves[str(r["variant"])][str(r["statistic"])].append(
                (int(r["step"]), float(r["value"]))
            )
    for bands in curves.values():
        missing = [b for b in BANDS if b not in bands]
        if missing:
            raise ValueError(f"metrics.csv lacks the {', '.join(missing)} rows of a variant")
        for points in bands.values():
            points.sort()
    return curves


def learning_figure(rows: Sequence[Row], threshold: float | None = None) -> Figure:
    """The percentile curves of every variant in one panel (see the module docstring).
    ``threshold``: the level marked (default: 0.9, the value learning studies default to)."""
    curves = percentile_curves(rows)
    if not curves:
        raise ValueError("metrics.csv has no percentile rows of 'score': not a learning study")
    reached = {str(r["variant"]): r["value"] for r in rows if r["metric"] == "steps_to_median"}
    level = 0.9 if threshold is None else threshold
    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for i, (variant, bands) in enumerate(sorted(curves.items())):
        colour = f"C{i % 10}"
        steps = [s for s, _ in bands["p50"]]
        ax.fill_between(steps, [v for _, v in bands["p25"]], [v for _, v in bands["p75"]],
                        color=colour, alpha=0.2, linewidth=0)  # fmt: skip
        first = reached.get(variant)
        label = variant + ("" if first is None else f" (median >= {level:g} at {int(first):,})")
        ax.plot(steps, [v for _, v in bands["p50"]], color=colour, label=label)
        if first is not None:
            ax.plot([int(first)], [level], marker="o", color=colour)
    ax.axhline(level, color="grey", linestyle="--", linewidth=0.8)
    ax.set_xlabel("training steps")
    ax.set_ylabel("normalised reward per step")
    ax.set_title("median over seeds, 25-75 % band", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    return fig
