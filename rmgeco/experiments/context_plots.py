"""Learning curves per context (``rmgeco plot FOLDER --per-context``): one figure per
variant, ``contexts__<variant>.png|pdf``. One row per cell of the study (resolution x
source-set size), two panels: source training on each source context (left) and training
on each target context after transfer (right). Each context is a thin line (the mean over
seeds), coloured by context; the mean over contexts, which the ``curves`` figure shows, is
the thick black line; the from-scratch runs on each target context are grey dotted lines. A
context the agent never learns, or one it learns late, stands out.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rmgeco.experiments.plot_encoding import encoding, resolution_name, resolution_order

Row = Mapping[str, Any]
Cell = tuple[str, int]  # (resolution, source-set size)
PerContext = dict[int, dict[int, dict[int, float]]]  # context -> seed -> step -> return


def _per_context(rows: Sequence[Row], variant: str, phase: str, context_set: str,
                 cell: Cell) -> PerContext:  # fmt: skip
    table: PerContext = defaultdict(lambda: defaultdict(dict))
    resolution, size = cell
    for r in rows:
        if (r["variant"], r["phase"], r["context_set"]) != (variant, phase, context_set):
            continue
        if resolution_name(r["sector_size"]) != resolution or int(r["source_size"]) != size:
            continue
        if r["return"] is not None:
            table[int(r["context"])][int(r["seed"])][int(r["step"])] = float(r["return"])
    return table


def _seed_mean(per_seed: Mapping[int, Mapping[int, float]]) -> tuple[list[int], np.ndarray]:
    """Steps every seed has, and the mean over seeds at each."""
    steps = sorted(set.intersection(*(set(s) for s in per_seed.values())))
    return steps, np.array([[per_seed[s][t] for t in steps] for s in per_seed]).mean(axis=0)


def _panel(ax: Axes, table: PerContext, title: str, scratch: PerContext | None = None) -> None:
    for context, per_seed in sorted((scratch or {}).items()):
        steps, mean = _seed_mean(per_seed)
        ax.plot(steps, mean, color="grey", linewidth=0.9, linestyle=":",
                label=f"scratch, context {context}")  # fmt: skip
    contexts = sorted(table)
    cmap = colormaps["tab10" if len(contexts) <= 10 else "tab20"]
    curves = []
    for index, context in enumerate(contexts):
        steps, mean = _seed_mean(table[context])
        curves.append((steps, mean))
        ax.plot(steps, mean, color=cmap(index % cmap.N), linewidth=1.0, alpha=0.85,
                label=f"context {context}")  # fmt: skip
    if len(curves) > 1:
        common = sorted(set.intersection(*(set(s) for s, _ in curves)))
        means = [np.interp(common, s, m) for s, m in curves]
        ax.plot(common, np.mean(means, axis=0), color="black", linewidth=2.2, label="mean")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("return (mean over seeds)")
    ax.grid(alpha=0.3)
    if contexts:
        ax.legend(fontsize=6, ncols=2 if len(contexts) > 8 else 1, loc="lower right")


def context_figures(rows: Sequence[Row]) -> dict[str, Figure]:
    """One figure per variant (key: the variant's name), as the module docstring says."""
    enc = encoding(rows)
    trained = [r for r in rows if r["phase"] != "scratch"]
    cells = sorted({(resolution_name(r["sector_size"]), int(r["source_size"])) for r in trained},
                   key=lambda c: (resolution_order(c[0]), c[1]))  # fmt: skip
    figures = {}
    for variant in enc.styles:
        fig = Figure(figsize=(11.0, 3.3 * len(cells) + 0.6), layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(len(cells), 2, squeeze=False)
        for (left, right), cell in zip(axes, cells, strict=True):
            name = f"{enc.resolutions.get(cell[0], cell[0])}, {enc.label('source_size', cell[1])}"
            _panel(left, _per_context(rows, variant, "source", "source", cell),
                   f"{name}: source training, per source context")  # fmt: skip
            _panel(right, _per_context(rows, variant, "transfer", "target", cell),
                   f"{name}: after transfer, per target context",
                   _per_context(rows, variant, "scratch", "target", (cell[0], 0)))  # fmt: skip
        fig.suptitle(f"{variant}: per context", fontsize=12)
        figures[variant] = fig
    return figures
