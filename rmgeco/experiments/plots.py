"""The paper's figures from a results store alone (``rmgeco plot runs/fig3``).

:func:`plot_store` writes ``curves`` and ``metrics`` (PNG and PDF) to ``<folder>/plots/``.
Curves: one row per value of the row axis, source training on the source contexts (left) and
training on the target after transfer (right, with the from-scratch baseline as thin lines);
the mean over seeds of the mean return over contexts, with a 95 % percentile-bootstrap band
over seeds. Encoding: colour by sector size when there are several, else by source-set size
(the row axis is the other one), or by variant for an ablation (one sector size, one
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
import re
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from rmgeco.atomic import write_bytes_atomic
from rmgeco.experiments.learning_plot import is_learning_metrics, learning_figure
from rmgeco.experiments.store import EVALS, MANIFEST, METRICS, read_table, unit_file_name

Row = Mapping[str, Any]
SECTOR_COLOURS = {"whole": "tab:green", "2x2": "tab:blue", "1x1": "tab:red"}  # paper: 3/6/18
PALETTE = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:olive", "tab:cyan", "tab:gray")  # fmt: skip
CHART = (("jumpstart", "jumpstart (normalised score)"), ("time_to_threshold", "time to threshold (steps)"),
         ("transfer_ratio", "transfer ratio"))  # fmt: skip
_GRID = re.compile(r"([0-9]+)(?:x\1)?")


def is_geco(variant: str) -> bool:
    """Whether a variant uses GECO (or GECOUPT): drawn solid; the others dotted."""
    return "GECO" in variant.upper()


def sector_name(value: Any) -> str:
    """A sector size's one spelling: ``2``, ``"2"`` and ``"2x2"`` are ``"2x2"``."""
    text = "" if value is None else str(value)
    grid = _GRID.fullmatch(text)
    return f"{grid[1]}x{grid[1]}" if grid else text


def sector_order(sector: str) -> tuple[int, float, str]:
    """Coarse to fine: the whole map, then sectors by decreasing size, then anything else."""
    if sector == "whole":
        return (0, 0.0, sector)
    grid = _GRID.fullmatch(sector)
    return (1, -float(grid[1]), sector) if grid else (2, 0.0, sector)


@dataclass(frozen=True)
class Encoding:
    """Which axis is coloured, which makes the rows, and each value's colour and label."""

    colour_axis: str  # "sector_size", "source_size" or "variant"
    row_axis: str
    rows: list[Any]  # sector sizes, source sizes, or (source size, sector) pairs
    colours: dict[Any, str]
    labels: dict[Any, str]  # legend labels of the colours
    styles: dict[str, Any]  # variant -> matplotlib line style
    sectors: dict[str, str]  # sector size -> its name

    def label(self, axis: str, value: Any) -> str:
        """A row title: a sector size's name, ``5 source contexts``, or both."""
        if axis == "sector_size":
            return self.sectors.get(value, str(value))
        if axis == "source_size":
            return f"{value} source context{'' if value == 1 else 's'}"
        size, sector = value
        return f"{self.sectors.get(sector, str(sector))}, {self.label('source_size', size)}"

    def lines(self, row: Any) -> list[Curve]:
        """The curves of one row: one per colour and variant, or one per variant when the
        variants are coloured."""
        if self.colour_axis == "variant":
            size, sector = row
            return [Curve(v, size, sector, self.colours[v], self.styles[v], v)
                    for v in self.styles]  # fmt: skip
        curves = []
        for colour in self.colours:
            both = {self.row_axis: row, self.colour_axis: colour}
            size, sector = int(both["source_size"]), both["sector_size"]
            curves += [Curve(v, size, sector, self.colours[colour], self.styles[v],
                             f"{v}, {self.labels[colour]}") for v in self.styles]  # fmt: skip
        return curves


@dataclass(frozen=True)
class Curve:
    """One line of a panel: which runs, and how it is drawn."""

    variant: str
    source_size: int
    sector: str
    colour: str
    style: Any
    label: str


def _sector_label(sector: str, states: Mapping[str, int]) -> str:
    """``sector 2x2``, or ``2x2 sectors (6 states)`` when the RM's state count is known."""
    if sector in states:
        grid = "whole map" if sector == "whole" else f"{sector} sectors"
        return f"{grid} ({states[sector]} states)"
    return f"sector {sector}"


def encoding(rows: Sequence[Row], colour_by: str | None = None) -> Encoding:
    """The encoding of evaluation rows (see the module docstring); ``colour_by``
    (``"sector_size"``, ``"source_size"`` or ``"variant"``) overrides the automatic choice. An optional
    ``rm_states`` column (the RM's state count) names sector sizes by their state counts."""
    if colour_by not in (None, "sector_size", "source_size", "variant"):
        raise ValueError(f"colour_by is 'sector_size', 'source_size' or 'variant', not "
                         f"{colour_by!r}")  # fmt: skip
    trained = [r for r in rows if r["phase"] != "scratch"] or list(rows)
    sectors = sorted({sector_name(r["sector_size"]) for r in trained}, key=sector_order)
    sizes = sorted({int(r["source_size"]) for r in trained if r["source_size"]})
    states = {sector_name(r["sector_size"]): int(r["rm_states"]) for r in rows
              if r.get("rm_states") is not None}  # fmt: skip
    variants = sorted({str(r["variant"]) for r in rows}, key=lambda v: (is_geco(v), v))
    solid, dotted = iter(("-", "--") * 9), iter((":", (0, (1, 4)), "-.") * 9)
    styles: dict[str, Any] = {v: next(solid if is_geco(v) else dotted) for v in variants}
    names = {s: _sector_label(s, states) for s in sectors}
    if colour_by is None and len(sectors) == 1 and len(sizes) <= 1 and len(variants) > 2:
        colour_by = "variant"  # an ablation: one cell, many variants
    if colour_by == "variant":
        colours = {v: PALETTE[i % len(PALETTE)] for i, v in enumerate(variants)}
        cells = [(n, s) for s in sectors for n in sizes or [0]]
        return Encoding("variant", "cell", cells, colours, {v: v for v in variants}, styles, names)
    if (colour_by or ("sector_size" if len(sectors) > 1 else "source_size")) == "sector_size":
        free = [c for c in PALETTE if c not in SECTOR_COLOURS.values()]
        colours = {s: SECTOR_COLOURS.get(s) or free.pop(0) for s in sectors}
        return Encoding("sector_size", "source_size", sizes, colours, names, styles, names)
    by_size = {n: PALETTE[i % len(PALETTE)] for i, n in enumerate(sizes)}
    labels = {n: f"n = {n}" for n in sizes}
    return Encoding("source_size", "sector_size", sectors, by_size, labels, styles, names)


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
    """(phase, context_set, variant, source_size, sector) -> seed -> step -> returns; scratch
    rows are filed under source size 0, as they are shared by every source size."""
    index: Index = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for r in rows:
        if r["return"] is None:
            continue
        size = 0 if r["phase"] == "scratch" else int(r["source_size"])
        key = (r["phase"], r["context_set"], str(r["variant"]), size, sector_name(r["sector_size"]))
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
    """(variant, sector, colour) of the from-scratch baselines drawn in one row."""
    if enc.colour_axis == "variant":
        return [(v, row[1], _pale(c)) for v, c in enc.colours.items()]
    if enc.colour_axis == "sector_size":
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
            v, size, sector = line.variant, line.source_size, line.sector
            _draw(left, index.get(("source", "source", v, size, sector)), line.colour,
                  line.style, line.label)  # fmt: skip
            _draw(right, index.get(("transfer", "target", v, size, sector)), line.colour,
                  line.style, line.label)  # fmt: skip
        for v, sector, grey in _scratch_lines(enc, row):
            _draw(right, index.get(("scratch", "target", v, 0, sector)), grey, enc.styles[v],
                  f"scratch: {v}, {enc.sectors[sector]}", band=False, width=0.9)  # fmt: skip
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
        key = (r["metric"], str(r["variant"]), sector_name(r.get("sector_size")), size)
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
                s = stats.get((metric, v, line.sector, line.source_size), {})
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
    if not (folder / EVALS).is_file():
        raise ValueError(f"{folder} has no {EVALS}: run `rmgeco reproduce <preset> --out "
                         f"{folder}` (or `rmgeco transfer ... --out {folder}`) first")  # fmt: skip
    evals = read_table(folder / EVALS)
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
            from rmgeco.experiments.context_plots import context_figures  # it imports this module

            for variant, fig in context_figures(evals).items():
                figures[f"contexts__{unit_file_name(variant)}"] = fig
    target.mkdir(parents=True, exist_ok=True)
    return [save_figure(fig, target / f"{name}.{fmt}", fmt)
            for name, fig in figures.items() for fmt in formats]  # fmt: skip
