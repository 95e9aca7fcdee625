"""Pictures of reward machines with matplotlib (no display needed; nothing uses pyplot).

States are circles named by ``rm.name(u)``, terminal states have a double ring, the initial
state has an incoming "start" arrow. Each transition is an arrow labelled with its formula,
its reward ``r`` and its shaped reward ``r'`` (shaping discount ``gamma``); parallel edges
bend apart, self-loops are loops above the state, implicit no-match self-loops are dashed.
The layout is deterministic: states in columns by breadth-first distance from the initial
state (unreachable states in a last column), in index order within a column.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import networkx as nx
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrowPatch
from matplotlib.path import Path as MplPath

from rmgeco.rm.graph import to_networkx
from rmgeco.rm.machine import RewardMachine

NODE_RADIUS = 0.22
_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}
Point = tuple[float, float]


def layout(rm: RewardMachine) -> dict[int, Point]:
    """Deterministic positions: column = breadth-first depth from the initial state."""
    graph = nx.DiGraph((e.source, e.target) for e in rm.edges)
    graph.add_nodes_from(range(rm.num_states))
    depth = nx.single_source_shortest_path_length(graph, rm.initial)
    last = max(depth.values()) + 1
    columns: dict[int, list[int]] = defaultdict(list)
    for state in range(rm.num_states):
        columns[depth.get(state, last)].append(state)
    positions = {}
    for x, states in columns.items():
        for i, state in enumerate(states):
            positions[state] = (1.6 * x, 1.2 * ((len(states) - 1) / 2 - i))
    return positions


def _draw_states(ax: Axes, rm: RewardMachine, positions: dict[int, Point]) -> dict[int, Circle]:
    circles = {}
    for state, (x, y) in positions.items():
        initial = state == rm.initial
        circle = Circle((x, y), NODE_RADIUS, fc="#dbe9f6" if initial else "white", ec="black")
        ax.add_patch(circle)
        circles[state] = circle
        if rm.is_terminal(state):
            ax.add_patch(Circle((x, y), 0.8 * NODE_RADIUS, fill=False, ec="black"))
        ax.text(x, y, rm.name(state), ha="center", va="center", fontsize=8, zorder=4)
    x, y = positions[rm.initial]
    ax.add_patch(
        FancyArrowPatch(
            (x - 3 * NODE_RADIUS, y),
            (x - NODE_RADIUS, y),
            arrowstyle="-|>",
            color="black",
            mutation_scale=12,
        )
    )
    ax.text(x - 3 * NODE_RADIUS, y, "start ", ha="right", va="center", fontsize=8)
    return circles


def _label(data: dict) -> str:
    formula = "(no match)" if data["implicit"] else data["formula"]
    return f"{formula}\nr={data['reward']:g}  r'={data['shaped_reward']:.3g}"


def _bends(graph: nx.MultiDiGraph) -> dict[tuple[int, int, int], float]:
    """An arc3 ``rad`` per edge: parallel and opposite edges of one pair bend apart."""
    pairs: dict[tuple[int, int], list[tuple[int, int, int]]] = defaultdict(list)
    for u, v, key in graph.edges(keys=True):
        if u != v:
            pairs[(min(u, v), max(u, v))].append((u, v, key))
    bends = {}
    for (low, _), edges in pairs.items():
        for i, (u, v, key) in enumerate(edges):
            rad = 0.3 * (i - (len(edges) - 1) / 2) if len(edges) > 1 else 0.0
            # arc3 bends relative to the direction of travel: flip for the reverse direction.
            bends[(u, v, key)] = rad if u == low else -rad
    return bends


def _skips(start: Point, end: Point, positions: dict[int, Point]) -> bool:
    """Whether a straight line between the points passes through another state."""
    a, b = np.array(start), np.array(end)
    for p in positions.values():
        point = np.array(p)
        t = np.dot(point - a, b - a) / np.dot(b - a, b - a)
        if 0.05 < t < 0.95 and np.linalg.norm(a + t * (b - a) - point) < 1.5 * NODE_RADIUS:
            return True
    return False


def _draw_arc(
    ax: Axes, start: Point, end: Point, rad: float, circles: tuple, dashed: bool, text: str
) -> None:
    style = "--" if dashed else "-"
    ax.add_patch(
        FancyArrowPatch(
            start,
            end,
            connectionstyle=f"arc3,rad={rad}",
            arrowstyle="-|>",
            color="black",
            mutation_scale=12,
            patchA=circles[0],
            patchB=circles[1],
            linestyle=style,
            zorder=2,
        )
    )
    (x1, y1), (x2, y2) = start, end
    # Midpoint of arc3's quadratic Bezier: the chord's midpoint moved rad/2 along (dy, -dx).
    mid = ((x1 + x2) / 2 + rad / 2 * (y2 - y1), (y1 + y2) / 2 - rad / 2 * (x2 - x1))
    ax.text(
        *mid,
        text,
        ha="center",
        va="center",
        fontsize=6,
        zorder=3,
        bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 0.5},
    )


def _draw_loop(ax: Axes, centre: Point, size: int, dashed: bool, text: str) -> float:
    """A loop above the state (the ``size``-th loop there is bigger); returns its top."""
    x, y = centre
    r, h = NODE_RADIUS, 0.25 * (1 + 0.7 * size)
    vertices = [
        (x - 0.5 * r, y + 0.87 * r),
        (x - h, y + r + 1.4 * h),
        (x + h, y + r + 1.4 * h),
        (x + 0.5 * r, y + 0.87 * r),
    ]
    codes = [MplPath.MOVETO, MplPath.CURVE4, MplPath.CURVE4, MplPath.CURVE4]
    ax.add_patch(
        FancyArrowPatch(
            path=MplPath(vertices, codes),
            arrowstyle="-|>",
            color="black",
            mutation_scale=10,
            linestyle="--" if dashed else "-",
            zorder=2,
        )
    )
    top = y + 0.87 * r / 4 + 0.75 * (r + 1.4 * h)  # the Bezier curve at t = 1/2
    ax.text(
        x,
        top,
        text,
        ha="center",
        va="bottom",
        fontsize=6,
        zorder=3,
        bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 0.5},
    )
    return top


def _draw_edges(
    ax: Axes, graph: nx.MultiDiGraph, positions: dict[int, Point], circles: dict[int, Circle]
) -> float:
    """Draws every transition; returns the highest point a loop label reaches."""
    loops: dict[int, int] = defaultdict(int)
    bends, top = _bends(graph), max(p[1] for p in positions.values())
    for u, v, key, data in graph.edges(keys=True, data=True):
        if u == v:
            top = max(top, _draw_loop(ax, positions[u], loops[u], data["implicit"], _label(data)))
            loops[u] += 1
            continue
        rad = bends[(u, v, key)]
        if rad == 0.0 and _skips(positions[u], positions[v], positions):
            rad = 0.35
        _draw_arc(
            ax,
            positions[u],
            positions[v],
            rad,
            (circles[u], circles[v]),
            data["implicit"],
            _label(data),
        )
    return top


def draw(
    rm: RewardMachine, path: str | Path | None = None, gamma: float = 0.9, ax: Axes | None = None
) -> Figure:
    """Draw the machine (see the module docstring) into ``ax`` or a new figure; save it to
    ``path`` when given, as PNG, PDF or SVG by its suffix. Returns the figure."""
    if path is not None and Path(path).suffix.lower() not in _FORMATS:
        raise ValueError(f"cannot save {path}: use one of {sorted(_FORMATS)}")
    positions = layout(rm)
    xs, ys = zip(*positions.values(), strict=True)
    if ax is None:
        width, height = max(xs) - min(xs) + 3.0, max(ys) - min(ys) + 2.5
        figure = Figure(figsize=(max(4.0, 1.6 * width), max(3.0, 1.6 * height)))
        ax = figure.add_subplot()
    circles = _draw_states(ax, rm, positions)
    top = _draw_edges(ax, to_networkx(rm, gamma), positions, circles)
    ax.set_xlim(min(xs) - 1.2, max(xs) + 0.8)
    ax.set_ylim(min(ys) - 0.9, top + 0.5)
    ax.set_aspect("equal")
    ax.axis("off")
    result = ax.get_figure(root=True)
    assert isinstance(result, Figure)
    if path is not None:
        result.savefig(
            path, format=_FORMATS[Path(path).suffix.lower()], bbox_inches="tight", dpi=150
        )
    return result
