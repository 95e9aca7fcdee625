"""``rmgeco latent RUN``: pictures and tables of a trained agent's latent space.

For one seed of an ``rmgeco train`` folder, at its best weights (those a transfer starts
from), or of a study's source run (``--unit``, at the weights its transfer started from):
the GNN's embedding of every RM node of every context (GECO runs), and the
Q-network's penultimate layer at the states greedy episodes visit (:mod:`rmgeco.latent`),
projected with PCA (and UMAP with the ``umap`` extra). Writes to ``--out`` (default
``RUN/latent``):

- ``gnn.csv``, ``q.csv``: one row per point: what it is (set, context, RM state, ...) and
  its coordinates (``pca1``, ``pca2``, and ``umap1``, ``umap2`` with UMAP);
- ``gnn-<method>.png|pdf``, ``q-<method>.png|pdf``: the points coloured by context, RM state
  and (visited states) region or label;
- ``latent.json``: the seed, its best step, point counts and PCA's explained variance.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import tyro

from rmgeco.atomic import write_text_atomic
from rmgeco.experiments.plots import check_formats, save_figure
from rmgeco.experiments.store import unit_file_name
from rmgeco.latent.figures import scatter_figure
from rmgeco.latent.points import NONE, Points, gnn_points, q_points
from rmgeco.latent.projection import Method, Projection, project
from rmgeco.latent.trained import load_trained

METHODS: dict[str, tuple[Method, ...]] = {"pca": ("pca",), "umap": ("umap",),
                                          "both": ("pca", "umap")}  # fmt: skip


@dataclass(frozen=True)
class LatentCommand:
    """Which run, which seed, how many episodes, which projections, where to write."""

    run: tyro.conf.Positional[Path]
    """An ``rmgeco train`` folder, or a study's (``rmgeco reproduce`` / ``transfer``) with --unit."""
    unit: str | None = None
    """In a study: which source run, e.g. ``source/AS+RS+GECO/1x1/n=10`` (its weights are
    those the transfer started from)."""
    seed: int = 0
    """Which of the run's seeds."""
    episodes: int | None = None
    """Greedy episodes per context for the visited states (default: the run's eval_episodes,
    i.e. the episodes of its evaluation at the best step)."""
    max_points: int = 4000
    """At most this many visited states (a seeded random subset of them when there are more)."""
    method: Literal["pca", "umap", "both"] = "pca"
    """Projection: pca, umap (the umap extra) or both."""
    out: Path | None = None
    """Output folder (default: RUN/latent, or RUN/latent/<unit> for a study's run)."""
    formats: tuple[str, ...] = ("png", "pdf")
    """Picture formats."""


def run_latent(command: LatentCommand) -> tuple[list[Path], str]:
    """Compute, project, draw and save; the files written and a short report."""
    if command.max_points < 1:
        raise ValueError(f"--max-points {command.max_points}: at least 1")
    check_formats(command.formats)
    run = load_trained(command.run, command.seed, command.unit)
    methods = METHODS[command.method]
    kinds: dict[str, Points] = {}
    gnn = gnn_points(run)
    if gnn is not None:
        kinds["gnn"] = gnn
    kinds["q"] = q_points(run, command.episodes, command.max_points)
    out = command.out
    if out is None:
        out = command.run / "latent"
        out = out / unit_file_name(command.unit) if command.unit else out
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    summary: dict[str, Any] = {"run": str(command.run), "unit": command.unit, "seed": run.seed,
                               "best_step": run.best_step, "points": {}, "pca": {}}  # fmt: skip
    where = f"{command.run}" + (f" {command.unit}" if command.unit else "")
    report = [f"{where}, seed {run.seed}, weights of step {run.best_step:,}:"]
    for kind, points in kinds.items():
        projections = [project(points.vectors, m) for m in methods]
        files.append(_write_csv(out / f"{kind}.csv", points, projections))
        for projection in projections:
            fig = scatter_figure(projection, points.rows, _colourings(kind, points),
                                 _title(kind, points))  # fmt: skip
            files += [save_figure(fig, out / f"{kind}-{projection.method}.{fmt}", fmt)
                      for fmt in command.formats]  # fmt: skip
            if projection.explained_variance_ratio is not None:
                summary["pca"][kind] = list(projection.explained_variance_ratio)
        summary["points"][kind] = len(points.rows)
        line = f"  {kind}: {len(points.rows)} points of dimension {points.vectors.shape[1]}"
        if kind in summary["pca"]:
            first, second = summary["pca"][kind]
            line += f"; PCA explains {first:.0%} + {second:.0%} of the variance"
        report.append(line)
    if gnn is None:
        report.append("  gnn: none (the run has no GECO)")
    write_text_atomic(out / "latent.json", json.dumps(summary, indent=2) + "\n")
    files.append(out / "latent.json")
    report.append(f"  -> {out}")
    return files, "\n".join(report)


def _colourings(kind: str, points: Points) -> tuple[str, ...]:
    if kind == "gnn":
        return ("context", "rm_state_name")
    has_regions = any(row["region"] != NONE for row in points.rows)
    return ("context", "rm_state_name", "region" if has_regions else "label")


def _title(kind: str, points: Points) -> str:
    if kind == "gnn":
        return f"GNN node embeddings ({len(points.rows)} RM states)"
    return f"Q-network penultimate layer ({len(points.rows)} visited states)"


def _write_csv(path: Path, points: Points, projections: list[Projection]) -> Path:
    text = io.StringIO()
    columns = [*points.rows[0]] if points.rows else []
    columns += [f"{p.method}{i}" for p in projections for i in (1, 2)]
    writer = csv.DictWriter(text, fieldnames=columns)
    writer.writeheader()
    for index, row in enumerate(points.rows):
        coords = {f"{p.method}{i + 1}": float(p.coords[index, i])
                  for p in projections for i in (0, 1)}  # fmt: skip
        writer.writerow({**row, **coords})
    write_text_atomic(path, text.getvalue())
    return path
