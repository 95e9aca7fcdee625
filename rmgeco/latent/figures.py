"""Scatter pictures of projected latent points, one panel per colouring."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from rmgeco.latent.projection import Projection

TITLES = {"context": "context", "rm_state_name": "RM state", "region": "region",
          "label": "label"}  # fmt: skip
MAX_LEGEND = 20
"""Panels with more categories than this get a colour scale instead of a legend."""


def category(row: dict[str, Any], key: str) -> str:
    """The category of ``row`` for a colouring: ``"source 3"`` for contexts, else the value."""
    return f"{row['set']} {row['context']}" if key == "context" else str(row[key])


def _natural(value: str) -> list[Any]:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", value)]


def scatter_figure(
    projection: Projection, rows: Sequence[dict[str, Any]], colour_by: Sequence[str],
    title: str,
) -> Figure:  # fmt: skip
    """One panel per key of ``colour_by``; target points are crosses, source points dots."""
    fig = Figure(figsize=(4.2 * len(colour_by), 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    xy = projection.coords
    target = np.array([row["set"] == "target" for row in rows], bool)
    axis_names = _axis_names(projection)
    for index, key in enumerate(colour_by):
        ax = fig.add_subplot(1, len(colour_by), index + 1)
        values = [category(row, key) for row in rows]
        names = sorted(set(values), key=_natural)
        cmap = colormaps[
            "tab10" if len(names) <= 10 else "tab20" if len(names) <= MAX_LEGEND else "viridis"
        ]
        colour_of = {n: cmap(i / max(len(names) - 1, 1)) if len(names) > MAX_LEGEND
                     else cmap(i) for i, n in enumerate(names)}  # fmt: skip
        colours = np.array([colour_of[v] for v in values]).reshape(-1, 4)
        for marker, chosen in (("o", ~target), ("x", target)):
            ax.scatter(xy[chosen, 0], xy[chosen, 1], c=colours[chosen], s=14, marker=marker,
                       linewidths=1.0, alpha=0.8)  # fmt: skip
        ax.set_title(f"by {TITLES.get(key, key)}", fontsize=10)
        ax.set_xlabel(axis_names[0], fontsize=9)
        ax.set_ylabel(axis_names[1], fontsize=9)
        ax.tick_params(labelsize=8)
        if len(names) <= MAX_LEGEND:
            handles = [Line2D([], [], color=colour_of[n], marker="o", linestyle="", label=n)
                       for n in names]  # fmt: skip
            ax.legend(handles=handles, fontsize=6, ncols=2 if len(names) > 10 else 1,
                      loc="best", framealpha=0.6)  # fmt: skip
        else:
            ax.text(0.02, 0.98, f"{len(names)} categories (colour scale)",
                    transform=ax.transAxes, fontsize=7, va="top")  # fmt: skip
    fig.suptitle(f"{title} (dots: source, crosses: target)", fontsize=11)
    return fig


def _axis_names(projection: Projection) -> tuple[str, str]:
    ratio = projection.explained_variance_ratio
    if projection.method == "pca" and ratio is not None:
        return f"PC1 ({ratio[0]:.0%} of variance)", f"PC2 ({ratio[1]:.0%})"
    return f"{projection.method.upper()} 1", f"{projection.method.upper()} 2"
