"""The paper's figures from a results store alone (``rmgeco plot runs/fig3``).

:func:`plot_store` writes ``curves`` and ``metrics`` (PNG and PDF) to ``<folder>/plots/``.
Curves: one row per value of the row axis, source training on the source contexts (left) and
training on the target after transfer (right, with the from-scratch baseline as thin lines);
the mean over seeds of the mean return over contexts, with a 95 % percentile-bootstrap band
over seeds. Encoding: colour by resolution when there are several, else by source-set size
(the row axis is the other one), or by variant for an ablation (one resolution, one
source-set size, more than two variants: one row); solid lines with GECO (or GECOUPT), dotted
without. Metrics: jumpstart, time to threshold and transfer ratio from ``metrics.csv``, mean
with its CI. A learning study (``office-crm``) gets its percentile curves instead,
``learning`` (:mod:`rmgeco.experiments.learning_plot`). No pyplot: figures are drawn with the
Agg canvas and written atomically.
"""

from __future__ import annotations

import io
import json
import os
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from rmgeco.atomic import write_bytes_atomic
from rmgeco.experiments.context_plots import context_figures
from rmgeco.experiments.learning_plot import is_learning_metrics, learning_figure
from rmgeco.experiments.plot_encoding import (
    CHART,
    Encoding,
    Row,
    encoding,
    is_geco,
    resolution_name,
)
from rmgeco.experiments.store import (
    EVALS,
    MANIFEST,
    METRICS,
    ResultsStore,
    read_table,
    unit_file_name,
)


def mean_band(
    scores: np.ndarray, resamples: int = 2000, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds of ``scores`` ``[S, T]`` and its 95 % percentile-bootstrap band over
    seeds (vectorised: multinomial resampling weights, a fixed ``seed``)."""
    scores = np.asarray(scores, dtype=np.float64)
    count = scores.shape[0]
    weights = np.random.default_rng(seed).multinomial(count, np.full(count, 1 / count), resamples)
    boot = (weights / count) @ scores  # [resamples, T]
    low, high = np.percentile(boot, [2.5, 97.5], axis=0)
    return scores.mean(axis=0), low, high


Index = dict[tuple[str, str, str, int, str], dict[int, dict[int, list[float]]]]


def _index(rows: Sequence[Row]) -> Index:
    """(phase, context_set, variant, source_size, resolution) -> seed -> step -> returns; scratch
    rows are filed under source size 0, as they are shared by every source size."""
    index: Index = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for r in rows:
        if r["return"] is None:
            continue
        size = 0 if r["phase"] == "scratch" else int(r["source_size"])
        key = (
            r["phase"],
            r["context_set"],
            str(r["variant"]),
            size,
            resolution_name(r["sector_size"]),
        )
        index[key][int(r["seed"])][int(r["step"])].append(float(r["return"]))
    return index


def _draw(ax: Axes, runs: Any, colour: Any, style: Any, label: str, band: bool = True,
          width: float = 1.8) -> None:  # fmt: skip
    """One curve: mean over contexts per seed, on the steps every seed has."""
    if not runs:
        return
    steps = sorted(set.intersection(*(set(per_step) for per_step in runs.values())))
    if not steps:
        return
    scores = np.array([[sum(runs[s][t]) / len(runs[s][t]) for t in steps] for s in sorted(runs)])
    middle, low, high = mean_band(scores)
    ax.plot(steps, middle, color=colour, linestyle=style, linewidth=width, label=label)
    if band:
        ax.fill_between(steps, low, high, color=colour, alpha=0.15, linewidth=0)


def _legend_columns(handles: list[Line2D]) -> int:
    """Up to 6 columns, fewer for long labels (variant names with GNN options)."""
    longest = max((len(str(h.get_label())) for h in handles), default=0)
    return max(1, min(len(handles), 6, 110 // max(longest + 6, 1)))


def _pale(colour: str) -> Any:
    return 0.5 * (np.array(to_rgb(colour)) + 0.5)


def _scratch_lines(enc: Encoding, row: Any) -> list[tuple[str, str, Any]]:
    """(variant, resolution, colour) of the from-scratch baselines drawn in one row."""
    if enc.colour_axis == "variant":
        return [(v, row[1], _pale(c)) for v, c in enc.colours.items()]
    if enc.colour_axis == "resolution":
        return [(v, s, _pale(c)) for s, c in enc.colours.items() for v in enc.styles]
    return [(v, row, "grey") for v in enc.styles]


def curves_figure(rows: Sequence[Row], colour_by: str | None = None) -> Figure:
    """The curves figure of evaluation rows: per row, source (left) and target (right)."""
    enc, index = encoding(rows, colour_by), _index(rows)
    fig = Figure(figsize=(11.0, 3.3 * len(enc.rows) + 0.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(enc.rows), 2, squeeze=False)
    for (left, right), row in zip(axes, enc.rows, strict=True):
        title = enc.label(enc.row_axis, row)
        left.set_title(f"{title}: source training, source contexts", fontsize=10)
        right.set_title(f"{title}: after transfer, target context", fontsize=10)
        for line in enc.lines(row):
            v, size, resolution = line.variant, line.source_size, line.resolution
            _draw(left, index.get(("source", "source", v, size, resolution)), line.colour,
                  line.style, line.label)  # fmt: skip
            _draw(right, index.get(("transfer", "target", v, size, resolution)), line.colour,
                  line.style, line.label)  # fmt: skip
        for v, resolution, grey in _scratch_lines(enc, row):
            _draw(right, index.get(("scratch", "target", v, 0, resolution)), grey, enc.styles[v],
                  f"scratch: {v}, {enc.resolutions[resolution]}", band=False, width=0.9)  # fmt: skip
        for ax in (left, right):
            ax.set_xlabel("environment steps")
            ax.set_ylabel("average return")
            ax.grid(alpha=0.3)
    if enc.colour_axis == "variant":
        handles = [Line2D([], [], color=enc.colours[v], linestyle=s, linewidth=2, label=v)
                   for v, s in enc.styles.items()]  # fmt: skip
    else:
        handles = [Line2D([], [], color=c, linewidth=2, label=enc.labels[k])
                   for k, c in enc.colours.items()]  # fmt: skip
        handles += [Line2D([], [], color="black", linestyle=s, label=v)
                    for v, s in enc.styles.items()]  # fmt: skip
    handles.append(Line2D([], [], color="grey", linewidth=0.9, label="from scratch on target"))
    fig.legend(handles=handles, loc="outside upper center", ncols=_legend_columns(handles))
    return fig


def metrics_figure(
    rows: Sequence[Row], evals: Sequence[Row], colour_by: str | None = None
) -> Figure:
    """JS, TT and TR: per (row axis, colour, variant) the mean with its ``ci_low``/``ci_high``;
    ``evals`` gives the encoding. Censored time-to-threshold counts are written at the point."""
    enc = encoding(evals, colour_by)
    stats: dict[tuple[str, str, str, int], dict[str, float]] = defaultdict(dict)
    for r in rows:
        size = int(r.get("source_size") or 0)
        key = (r["metric"], str(r["variant"]), resolution_name(r.get("sector_size")), size)
        stats[key][r["statistic"]] = float(r["value"]) if r["value"] is not None else np.nan
    width = 0.8 / max(len(enc.lines(enc.rows[0])) if enc.rows else 1, 1)
    markers = {v: "os^Dv"[i % 5] for i, v in enumerate(enc.styles)}
    fig = Figure(figsize=(5.0 * len(CHART), 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    for ax, (metric, title) in zip(fig.subplots(1, len(CHART), squeeze=False)[0], CHART,
                                   strict=True):  # fmt: skip
        censored = skipped = 0
        for g, row in enumerate(enc.rows):
            lines = enc.lines(row)
            for j, line in enumerate(lines):
                v, c = line.variant, line.colour
                s = stats.get((metric, v, line.resolution, line.source_size), {})
                x, m = g + (j - (len(lines) - 1) / 2) * width, s.get("mean", np.nan)
                if not np.isfinite(m):
                    skipped += bool(s)
                    continue
                lo, hi = s.get("ci_low", m), s.get("ci_high", m)
                err = [[m - lo if np.isfinite(lo) else 0], [hi - m if np.isfinite(hi) else 0]]
                ax.errorbar([x], [m], yerr=err, fmt=markers[v], color=c, capsize=2,
                            markerfacecolor=c if is_geco(v) else "white")  # fmt: skip
                cens = int(s.get("censored") or 0)
                if cens:
                    censored += cens
                    n = f"/{int(s['n'])}" if s.get("n") else ""
                    ax.annotate(f"{cens}{n} cens.", (x, m), fontsize=6, rotation=90,
                                textcoords="offset points", xytext=(0, 6), ha="center")  # fmt: skip
        notes = [f"{censored} censored runs"] if censored else []
        notes += [f"{skipped} not finite, not drawn"] if skipped else []
        ax.set_title(title + (f" ({'; '.join(notes)})" if notes else ""), fontsize=10)
        ax.set_xticks(range(len(enc.rows)), [enc.label(enc.row_axis, r) for r in enc.rows])
        if metric != "time_to_threshold":
            ax.axhline(0.0, color="grey", linewidth=0.8)
        ax.grid(alpha=0.3, axis="y")
    handles = [] if enc.colour_axis == "variant" else [
        Line2D([], [], color=c, marker="o", linestyle="", label=enc.labels[k])
        for k, c in enc.colours.items()]  # fmt: skip
    black = {v: enc.colours[v] if enc.colour_axis == "variant" else "black" for v in enc.styles}
    handles += [Line2D([], [], color=black[v], marker=markers[v], linestyle="", label=v,
                       markerfacecolor=black[v] if is_geco(v) else "white") for v in enc.styles]  # fmt: skip
    fig.legend(handles=handles, loc="outside upper center", ncols=_legend_columns(handles))
    return fig


def check_formats(formats: Sequence[str]) -> None:
    """Refuse, before anything is drawn or written, an empty list of picture formats or one
    that matplotlib cannot write."""
    from matplotlib.backend_bases import FigureCanvasBase

    allowed = sorted(FigureCanvasBase.get_supported_filetypes())
    if not formats:
        raise ValueError(f"--formats: none given; give one or more of {', '.join(allowed)}")
    unknown = [f for f in formats if f not in allowed]
    if unknown:
        raise ValueError(f"--formats {' '.join(unknown)}: not a picture format matplotlib "
                         f"writes; allowed: {', '.join(allowed)}")  # fmt: skip


def save_figure(fig: Figure, path: Path, fmt: str) -> Path:
    """Write ``fig`` to ``path`` in format ``fmt`` atomically (a PDF without its date, so the
    same figure gives the same bytes)."""
    buffer = io.BytesIO()
    meta = {"CreationDate": None} if fmt == "pdf" else {}  # same data, same bytes
    fig.savefig(buffer, format=fmt, dpi=150, metadata=meta)
    write_bytes_atomic(path, buffer.getvalue())
    return path


def _threshold(folder: Path) -> float | None:
    """A learning study's threshold, from its manifest (None when it names none)."""
    try:
        value = json.loads((folder / MANIFEST).read_text())["config"]["threshold"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return float(value) if isinstance(value, int | float) else None


def plot_store(
    folder: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    formats: Sequence[str] = ("png", "pdf"),
    colour_by: str | None = None,
    per_context: bool = False,
) -> list[Path]:
    """Draw ``curves`` (and ``metrics``, if ``metrics.csv`` exists) of the store in ``folder``
    into ``out`` (default ``<folder>/plots``), once per format; returns the files written.
    A learning study's folder gets ``learning`` (its percentile curves) instead.
    ``colour_by`` overrides the automatic colour axis (see :func:`encoding`);
    ``per_context`` adds ``contexts__<variant>``, the curves of every context
    (:mod:`rmgeco.experiments.context_plots`)."""
    folder = Path(folder)
    check_formats(formats)
    # A study's store refuses a manifest edited by hand or damaged, and an evals.csv that
    # does not hold its units' rows.
    store = ResultsStore.load(folder) if (folder / MANIFEST).is_file() else None
    if not (folder / EVALS).is_file():
        raise ValueError(f"{folder} has no {EVALS}: run `rmgeco reproduce <preset> --out "
                         f"{folder}` (or `rmgeco transfer ... --out {folder}`) first")  # fmt: skip
    evals = read_table(folder / EVALS) if store is None else store.read_evals()
    if not evals:
        raise ValueError(f"{folder / EVALS} has no evaluation rows: nothing to plot")
    target = folder / "plots" if out is None else Path(out)
    metrics = read_table(folder / METRICS) if (folder / METRICS).is_file() else None
    if metrics is not None and is_learning_metrics(metrics):
        if per_context:
            raise ValueError(f"{folder} is a learning study: --per-context draws transfer "
                             "studies' source and target contexts")  # fmt: skip
        figures = {"learning": learning_figure(metrics, _threshold(folder))}
    else:
        figures = {"curves": curves_figure(evals, colour_by)}
        if metrics is not None:
            figures["metrics"] = metrics_figure(metrics, evals, colour_by)
        if per_context:
            for variant, fig in context_figures(evals).items():
                figures[f"contexts__{unit_file_name(variant)}"] = fig
    target.mkdir(parents=True, exist_ok=True)
    return [save_figure(fig, target / f"{name}.{fmt}", fmt)
            for name, fig in figures.items() for fmt in formats]  # fmt: skip
