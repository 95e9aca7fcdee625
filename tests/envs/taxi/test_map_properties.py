"""Property tests of the map parser: any input either parses or raises MapError, quickly,
and whatever parses round trips exactly (parse -> format -> parse)."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rmgeco.envs.taxi.maps import (
    CELL_CHARS,
    SEPARATOR_CHARS,
    MapArrays,
    MapError,
    format_map,
    parse_map,
)

# No per-example deadline (a shared machine's speed varies several-fold); few examples keep
# the file fast.
PROPERTY = settings(deadline=None, max_examples=150)
MAP_ALPHABET = "".join(CELL_CHARS) + "".join(SEPARATOR_CHARS) + "+-\n?x"


@st.composite
def valid_maps(draw: st.DrawFn) -> list[str]:
    """The rows of a valid map: random cells and separators, at least one free cell."""
    rows, cols = draw(st.integers(1, 6)), draw(st.integers(1, 6))
    cells = st.sampled_from(sorted(CELL_CHARS))
    grid = [[draw(cells) for _ in range(cols)] for _ in range(rows)]
    if all(c == "X" for row in grid for c in row):
        grid[draw(st.integers(0, rows - 1))][draw(st.integers(0, cols - 1))] = " "
    border = "+" + "-" * (2 * cols - 1) + "+"
    lines = [border]
    for row in grid:
        seps = [draw(st.sampled_from(sorted(SEPARATOR_CHARS))) for _ in range(cols - 1)] + ["|"]
        lines.append("|" + "".join(c + s for c, s in zip(row, seps, strict=True)))
    return [*lines, border]


@st.composite
def mutated_maps(draw: st.DrawFn) -> list[str]:
    """A valid map with one character replaced, or one row dropped, doubled or cut."""
    rows = draw(valid_maps())
    r = draw(st.integers(0, len(rows) - 1))
    kind = draw(st.sampled_from(["char", "drop", "double", "cut"]))
    if kind == "char":
        c = draw(st.integers(0, len(rows[r]) - 1))
        rows[r] = rows[r][:c] + draw(st.characters()) + rows[r][c + 1 :]
    elif kind == "drop":
        del rows[r]
    elif kind == "double":
        rows.insert(r, rows[r])
    else:
        rows[r] = rows[r][: draw(st.integers(0, len(rows[r])))]
    return rows


def _equal(a: MapArrays, b: MapArrays) -> bool:
    return all(
        np.array_equal(getattr(a, f), getattr(b, f))
        for f in ("blocked", "wall_east", "station_type")
    )


def _parses_or_map_error(lines: Any) -> None:
    try:
        arrays = parse_map(lines)
    except MapError:
        return
    rows = format_map(arrays)
    expected = lines.strip("\n").split("\n") if isinstance(lines, str) else list(lines)
    assert rows == expected
    assert _equal(parse_map(rows), arrays)


@PROPERTY
@given(st.text(alphabet=MAP_ALPHABET, max_size=80) | st.text(max_size=80))
def test_any_text_parses_or_raises_map_error(text: str) -> None:
    _parses_or_map_error(text)


JUNK = st.none() | st.booleans() | st.integers() | st.floats() | st.binary(max_size=5)


@PROPERTY
@given(
    st.lists(st.text(alphabet=MAP_ALPHABET, max_size=12) | JUNK, max_size=6)
    | st.tuples(st.text(max_size=5), JUNK)
    | JUNK
    | st.dictionaries(st.text(max_size=3), st.text(max_size=3), max_size=3)
)
def test_any_value_parses_or_raises_map_error(value: Any) -> None:
    _parses_or_map_error(value)


@PROPERTY
@given(valid_maps())
def test_valid_maps_round_trip_exactly(rows: list[str]) -> None:
    arrays = parse_map(rows)
    assert format_map(arrays) == rows
    assert _equal(parse_map("\n".join(format_map(arrays))), arrays)


@PROPERTY
@given(mutated_maps())
def test_mutated_maps_parse_or_raise_map_error(rows: list[str]) -> None:
    _parses_or_map_error(rows)
    _parses_or_map_error("\n".join(rows))
