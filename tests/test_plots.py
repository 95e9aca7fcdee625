"""Plots from a results store: files, layout, encoding (colour, GECO solid), bands, errors."""

from __future__ import annotations

import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import same_color

from rmgeco.experiments.context_plots import context_figures
from rmgeco.experiments.plots import curves_figure, encoding, mean_band, plot_store
from rmgeco.experiments.store import ResultsStore, read_table

STEPS = (0, 100, 200, 300)
SEEDS = (0, 1, 2)


def eval_rows(phase: str, variant: str, size: int, sector: str, contexts: str) -> list[dict]:
    """Noisy rising curves, one row per seed, step and context (two source contexts)."""
    rng = np.random.default_rng(zlib.crc32(f"{phase}{variant}{size}{sector}".encode()))
    ids = (0, 1) if contexts == "source" else (7,)
    return [
        {"phase": phase, "variant": variant, "source_size": size, "sector_size": sector,
         "seed": seed, "step": step, "context_set": contexts, "context": c,
         "return": float(step / 100 + rng.normal()), "success": 0.5, "length": 20.0}
        for seed in SEEDS for step in STEPS for c in ids
    ]  # fmt: skip


def build(folder: Path, variants: tuple[str, ...], sectors: tuple[str, ...],
          sizes: tuple[int, ...], metrics: list[dict] | None = None) -> ResultsStore:  # fmt: skip
    """A synthetic store as the protocol writes it: source, transfer and scratch units."""
    store = ResultsStore.open(folder, {"test": True}, seeds=SEEDS)
    for v in variants:
        for sector in sectors:
            for n in sizes:
                store.save_unit(f"source/{v}/{sector}/{n}", eval_rows("source", v, n, sector,
                                "source") + eval_rows("source", v, n, sector, "target"))  # fmt: skip
                store.save_unit(f"transfer/{v}/{sector}/{n}",
                                eval_rows("transfer", v, n, sector, "target"))  # fmt: skip
            store.save_unit(f"scratch/{v}/{sector}", eval_rows("scratch", v, 0, sector, "target"))
    store.write_evals()
    if metrics is not None:
        store.write_metrics(metrics)
    return store


def metric_rows(variants: tuple[str, ...], sectors: tuple[str, ...], sizes: tuple[int, ...]):
    rows: list[dict[str, Any]] = []
    for metric in ("jumpstart", "time_to_threshold", "transfer_ratio", "auc", "final"):
        for v in variants:
            for sector in sectors:
                for n in sizes:
                    stats = {"mean": 1.0, "iqm": 1.0, "ci_low": 0.5, "ci_high": 1.5, "n": 3,
                             "censored": 2 if metric == "time_to_threshold" else 0}  # fmt: skip
                    rows += [{"variant": v, "metric": metric, "statistic": k, "value": x,
                              "sector_size": sector.split("x")[0], "source_size": n}
                             for k, x in stats.items()]  # fmt: skip
    return rows


FIG3 = (("AS+RS", "AS+RS+GECO"), ("whole", "2x2", "1x1"), (1, 5))  # the protocol's spelling
FIG6 = (("plain", "GECO"), ("2",), (1, 2, 5))  # "2" is "2x2"


def test_plot_store_writes_png_and_pdf(tmp_path: Path) -> None:
    build(tmp_path / "fig3", *FIG3, metrics=metric_rows(*FIG3))
    paths = plot_store(tmp_path / "fig3")
    names = {p.name for p in paths}
    assert names == {"curves.png", "curves.pdf", "metrics.png", "metrics.pdf"}
    for path in paths:
        assert path.parent == tmp_path / "fig3" / "plots"
        data = path.read_bytes()
        assert data.startswith(b"\x89PNG" if path.suffix == ".png" else b"%PDF")
        assert len(data) > 10_000
    again = plot_store(tmp_path / "fig3", out=tmp_path / "elsewhere", formats=("pdf",))
    assert [p.name for p in again] == ["curves.pdf", "metrics.pdf"]
    assert again[0].read_bytes() == (tmp_path / "fig3/plots/curves.pdf").read_bytes()


def test_curves_colour_by_sector_and_geco_solid(tmp_path: Path) -> None:
    rows = build(tmp_path / "s", *FIG3).read_evals()
    fig = curves_figure(rows)
    axes = fig.get_axes()
    assert len(axes) == 4  # 2 source sizes x (source, target)
    for left, right in (axes[0:2], axes[2:4]):
        assert len(left.lines) == 6  # 2 variants x 3 sector sizes
        assert len(right.lines) == 12  # the same after transfer, plus 6 scratch lines
        assert len(left.collections) == 6  # one band per curve
        assert left.get_xlabel() == "environment steps" and left.get_ylabel() == "average return"
    lines = {line.get_label(): line for line in axes[0].lines}
    for sector in ("resolution whole", "resolution 2x2", "resolution 1x1"):
        solid, dotted = lines[f"AS+RS+GECO, {sector}"], lines[f"AS+RS, {sector}"]
        assert solid.get_linestyle() == "-" and dotted.get_linestyle() == ":"
        assert same_color(solid.get_color(), dotted.get_color())
    colours = [lines[f"AS+RS, resolution {s}"].get_color() for s in ("whole", "2x2", "1x1")]
    assert not any(same_color(a, b) for i, a in enumerate(colours) for b in colours[i + 1 :])
    assert "1 source context:" in axes[0].get_title() and "5 source contexts" in axes[2].get_title()
    scratch = [line for line in axes[1].lines if str(line.get_label()).startswith("scratch")]
    assert len(scratch) == 6 and all(line.get_linewidth() < 1 for line in scratch)


def test_curves_colour_by_source_size_when_one_sector(tmp_path: Path) -> None:
    rows = build(tmp_path / "fig6", *FIG6).read_evals()
    enc = encoding(rows)
    assert enc.colour_axis == "source_size" and enc.rows == ["2x2"]
    axes = curves_figure(rows).get_axes()
    assert len(axes) == 2  # one row
    assert len(axes[0].lines) == 6 and len(axes[1].lines) == 6 + 2  # grey scratch per variant
    lines = {line.get_label(): line for line in axes[1].lines}
    assert lines["GECO, n = 5"].get_linestyle() == "-"
    assert lines["plain, n = 5"].get_linestyle() == ":"
    assert not same_color(lines["GECO, n = 1"].get_color(), lines["GECO, n = 2"].get_color())
    assert same_color(lines["scratch: GECO, resolution 2x2"].get_color(), "grey")


def test_state_counts_name_resolutions(tmp_path: Path) -> None:
    rows = build(tmp_path / "s", *FIG3).read_evals()
    counts = {"whole": 3, "2x2": 6, "1x1": 18}
    enc = encoding([{**r, "rm_states": counts[str(r["sector_size"])]} for r in rows])
    assert list(enc.labels.values()) == [
        "whole (3-state RM)", "2x2 (6-state RM)", "1x1 (18-state RM)"
    ]  # fmt: skip


def test_metrics_chart_notes_censored(tmp_path: Path) -> None:
    from rmgeco.experiments.plots import metrics_figure

    store = build(tmp_path / "s", *FIG3, metrics=metric_rows(*FIG3))
    fig = metrics_figure(store.read_metrics(), store.read_evals())
    js, tt, tr = fig.get_axes()
    assert "jumpstart" in js.get_title() and "transfer ratio" in tr.get_title()
    assert "24 censored runs" in tt.get_title()  # 2 in each of 12 groups
    assert sum("2/3 cens." in t.get_text() for t in tt.texts) == 12
    assert not any("cens." in t.get_text() for t in js.texts)
    assert len(js.containers) == 12  # one errorbar per (source size, sector, variant)


def test_mean_band() -> None:
    scores = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])
    mean, low, high = mean_band(scores)
    assert np.allclose(mean, [2.0, 3.0])
    assert (low <= mean).all() and (mean <= high).all() and (low < high).all()
    assert np.array_equal(mean_band(scores)[1], low)  # fixed seed: reproducible
    same = mean_band(np.ones((4, 3)))
    assert all(np.allclose(x, 1.0) for x in same)


def test_missing_evals_is_a_clear_error(tmp_path: Path) -> None:
    folder = tmp_path / "nothing-here"
    folder.mkdir()
    with pytest.raises(ValueError, match=r"nothing-here has no evals\.csv: run `rmgeco reproduce"):
        plot_store(folder)
    with pytest.raises(ValueError, match=r"absent has no evals\.csv"):
        plot_store(tmp_path / "absent")


def test_bad_formats_are_refused_before_anything_is_written(tmp_path: Path) -> None:
    build(tmp_path / "s", *FIG6)
    with pytest.raises(
        ValueError, match=r"^--formats jpeg2000: not a picture format .*allowed: .*png"
    ):
        plot_store(tmp_path / "s", formats=("png", "jpeg2000"))
    with pytest.raises(ValueError, match=r"^--formats: none given; give one or more of"):
        plot_store(tmp_path / "s", formats=())
    assert not (tmp_path / "s" / "plots").exists()


def test_without_metrics_only_curves(tmp_path: Path) -> None:
    build(tmp_path / "s", *FIG6)
    assert [p.name for p in plot_store(tmp_path / "s", formats=("png",))] == ["curves.png"]


def test_colour_by_source_size_with_several_sectors(tmp_path: Path) -> None:
    rows = build(tmp_path / "s", ("plain", "GECO"), ("whole", "2x2"), (1, 5)).read_evals()
    enc = encoding(rows, colour_by="source_size")
    assert enc.rows == ["whole", "2x2"] and list(enc.colours) == [1, 5]
    axes = curves_figure(rows, colour_by="source_size").get_axes()
    assert len(axes) == 4 and "resolution 2x2" in axes[2].get_title()
    assert len(axes[3].lines) == 4 + 2
    with pytest.raises(ValueError, match="colour_by"):
        encoding(rows, colour_by="seed")


def test_an_ablation_colours_its_variants(tmp_path: Path) -> None:
    from rmgeco.experiments.plots import metrics_figure

    grid = (("AS+RS", "AS+RS+GECO", "AS+RS+GECO,depth=6"), ("1x1",), (10,))
    store = build(tmp_path / "s", *grid, metrics=metric_rows(*grid))
    rows = store.read_evals()
    enc = encoding(rows)
    assert enc.colour_axis == "variant" and enc.rows == [(10, "1x1")]
    left, right = curves_figure(rows).get_axes()
    assert "resolution 1x1, 10 source contexts" in left.get_title()
    lines = {line.get_label(): line for line in left.lines}
    assert set(lines) == set(grid[0])
    colours = [lines[v].get_color() for v in grid[0]]
    assert not any(same_color(a, b) for i, a in enumerate(colours) for b in colours[i + 1 :])
    assert lines["AS+RS"].get_linestyle() == ":" and lines["AS+RS+GECO"].get_linestyle() == "-"
    assert len(right.lines) == 3 + 3  # transfer, and each variant's scratch
    js = metrics_figure(store.read_metrics(), rows).get_axes()[0]
    assert len(js.containers) == 3
    assert encoding(rows, colour_by="source_size").colour_axis == "source_size"


def test_per_context_curves_one_figure_per_variant(tmp_path: Path) -> None:
    build(tmp_path / "s", ("AS+RS", "AS+RS+GECO@mean"), ("whole", "1x1"), (1, 5))
    paths = plot_store(tmp_path / "s", formats=("png",), per_context=True)
    assert [p.name for p in paths] == ["curves.png", "contexts__AS+RS.png",
                                       "contexts__AS+RS+GECO_mean.png"]  # fmt: skip
    figures = context_figures(read_table(tmp_path / "s" / "evals.csv"))
    axes = figures["AS+RS"].get_axes()
    assert len(axes) == 2 * 2 * 2  # (whole, 1x1) x (1, 5) cells, source and target panels
    left, right = axes[0], axes[1]
    assert (
        left.get_title()
        == "resolution whole, 1 source context: source training, per source context"
    )
    labels = [line.get_label() for line in left.get_lines()]
    assert labels == ["context 0", "context 1", "mean"]
    # Each context's line is its mean over seeds; the black one their mean.
    rows = eval_rows("source", "AS+RS", 1, "whole", "source")
    for context, line in zip((0, 1), left.get_lines(), strict=False):
        expected = [np.mean([r["return"] for r in rows if r["context"] == context
                             and r["step"] == step]) for step in STEPS]  # fmt: skip
        assert list(line.get_xdata()) == list(STEPS)
        assert line.get_ydata() == pytest.approx(expected)
    mean = left.get_lines()[2].get_ydata()
    assert mean == pytest.approx(
        (left.get_lines()[0].get_ydata() + left.get_lines()[1].get_ydata()) / 2
    )
    assert [line.get_label() for line in right.get_lines()] == ["scratch, context 7", "context 7"]


def test_per_context_is_refused_for_a_learning_study(tmp_path: Path) -> None:
    store = build(tmp_path / "s", ("CRM",), ("1x1",), (1,))
    store.write_metrics(
        [{"variant": "CRM", "metric": "score", "statistic": "p50", "value": 1.0, "step": 0}]
    )  # a learning study's percentile curve
    with pytest.raises(ValueError, match="is a learning study: --per-context"):
        plot_store(tmp_path / "s", per_context=True)
