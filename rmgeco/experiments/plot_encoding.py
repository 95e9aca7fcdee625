"""How a study's curves are told apart: which axis (resolution, source-set size or variant)
takes the colours, which makes the rows of panels, and each value's colour, style and label.
Shared by the study's figures (:mod:`.plots`) and the per-context ones (:mod:`.context_plots`)."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

Row = Mapping[str, Any]
RESOLUTION_COLOURS = {"whole": "tab:green", "2x2": "tab:blue", "1x1": "tab:red"}  # paper: 3/6/18
PALETTE = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
           "tab:pink", "tab:olive", "tab:cyan", "tab:gray")  # fmt: skip
CHART = (("jumpstart", "jumpstart (normalised score)"), ("time_to_threshold", "time to threshold (steps)"),
         ("transfer_ratio", "transfer ratio"))  # fmt: skip
_GRID = re.compile(r"([0-9]+)(?:x\1)?")


def is_geco(variant: str) -> bool:
    """Whether a variant uses GECO (or GECOUPT): drawn solid; the others dotted."""
    return "GECO" in variant.upper()


def resolution_name(value: Any) -> str:
    """A resolution's one spelling: ``2``, ``"2"`` and ``"2x2"`` are ``"2x2"``."""
    text = "" if value is None else str(value)
    grid = _GRID.fullmatch(text)
    return f"{grid[1]}x{grid[1]}" if grid else text


def resolution_order(resolution: str) -> tuple[int, float, str]:
    """Coarse to fine: the whole map, then resolutions by decreasing size, then anything else."""
    if resolution == "whole":
        return (0, 0.0, resolution)
    grid = _GRID.fullmatch(resolution)
    return (1, -float(grid[1]), resolution) if grid else (2, 0.0, resolution)


@dataclass(frozen=True)
class Encoding:
    """Which axis is coloured, which makes the rows, and each value's colour and label."""

    colour_axis: str  # "resolution", "source_size" or "variant"
    row_axis: str
    rows: list[Any]  # resolutions, source sizes, or (source size, resolution) pairs
    colours: dict[Any, str]
    labels: dict[Any, str]  # legend labels of the colours
    styles: dict[str, Any]  # variant -> matplotlib line style
    resolutions: dict[str, str]  # resolution -> its name

    def label(self, axis: str, value: Any) -> str:
        """A row title: a resolution's name, ``5 source contexts``, or both."""
        if axis == "resolution":
            return self.resolutions.get(value, str(value))
        if axis == "source_size":
            return f"{value} source context{'' if value == 1 else 's'}"
        size, resolution = value
        return f"{self.resolutions.get(resolution, str(resolution))}, {self.label('source_size', size)}"

    def lines(self, row: Any) -> list[Curve]:
        """The curves of one row: one per colour and variant, or one per variant when the
        variants are coloured."""
        if self.colour_axis == "variant":
            size, resolution = row
            return [Curve(v, size, resolution, self.colours[v], self.styles[v], v)
                    for v in self.styles]  # fmt: skip
        curves = []
        for colour in self.colours:
            both = {self.row_axis: row, self.colour_axis: colour}
            size, resolution = int(both["source_size"]), both["resolution"]
            curves += [Curve(v, size, resolution, self.colours[colour], self.styles[v],
                             f"{v}, {self.labels[colour]}") for v in self.styles]  # fmt: skip
        return curves


@dataclass(frozen=True)
class Curve:
    """One line of a panel: which runs, and how it is drawn."""

    variant: str
    source_size: int
    resolution: str
    colour: str
    style: Any
    label: str


def _resolution_title(resolution: str, states: Mapping[str, int]) -> str:
    """``resolution 2x2``, or ``2x2 (6-state RM)`` when the RM's state count is known."""
    if resolution in states:
        return f"{resolution} ({states[resolution]}-state RM)"
    return f"resolution {resolution}"


def encoding(rows: Sequence[Row], colour_by: str | None = None) -> Encoding:
    """The encoding of evaluation rows (see the module docstring); ``colour_by``
    (``"resolution"``, ``"source_size"`` or ``"variant"``) overrides the automatic choice. An optional
    ``rm_states`` column (the RM's state count) names resolutions by their state counts."""
    if colour_by not in (None, "resolution", "source_size", "variant"):
        raise ValueError(f"colour_by is 'resolution', 'source_size' or 'variant', not "
                         f"{colour_by!r}")  # fmt: skip
    trained = [r for r in rows if r["phase"] != "scratch"] or list(rows)
    resolutions = sorted({resolution_name(r["sector_size"]) for r in trained}, key=resolution_order)
    sizes = sorted({int(r["source_size"]) for r in trained if r["source_size"]})
    states = {resolution_name(r["sector_size"]): int(r["rm_states"]) for r in rows
              if r.get("rm_states") is not None}  # fmt: skip
    variants = sorted({str(r["variant"]) for r in rows}, key=lambda v: (is_geco(v), v))
    solid, dotted = iter(("-", "--") * 9), iter((":", (0, (1, 4)), "-.") * 9)
    styles: dict[str, Any] = {v: next(solid if is_geco(v) else dotted) for v in variants}
    names = {s: _resolution_title(s, states) for s in resolutions}
    if colour_by is None and len(resolutions) == 1 and len(sizes) <= 1 and len(variants) > 2:
        colour_by = "variant"  # an ablation: one cell, many variants
    if colour_by == "variant":
        colours = {v: PALETTE[i % len(PALETTE)] for i, v in enumerate(variants)}
        cells = [(n, s) for s in resolutions for n in sizes or [0]]
        return Encoding("variant", "cell", cells, colours, {v: v for v in variants}, styles, names)
    if (colour_by or ("resolution" if len(resolutions) > 1 else "source_size")) == "resolution":
        free = [c for c in PALETTE if c not in RESOLUTION_COLOURS.values()]
        colours = {s: RESOLUTION_COLOURS.get(s) or free.pop(0) for s in resolutions}
        return Encoding("resolution", "source_size", sizes, colours, names, styles, names)
    by_size = {n: PALETTE[i % len(PALETTE)] for i, n in enumerate(sizes)}
    labels = {n: f"n = {n}" for n in sizes}
    return Encoding("source_size", "resolution", resolutions, by_size, labels, styles, names)
