"""ASCII maps of the Multi-Taxi world: parsing, validation and the named maps.

Format (as Gymnasium's Taxi): the first and last rows are borders ``+---+``; every inner row is
``|``, then per cell one cell character and one separator. Cell characters: ``' '`` free,
``X`` blocked, ``F`` / ``G`` fuel stations of type F / G. Separators: ``:`` open, ``|`` wall
between horizontally adjacent cells (the last separator of a row is the right border ``|``).
Vertical moves are never walled: only the border and ``X`` cells stop them. Grid cell
``(row, col)`` is the map character at ``(row + 1, 2 * col + 1)``.
"""

from __future__ import annotations

import json
import reprlib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np

CELL_CHARS = {" ": "free", "X": "blocked", "F": "fuel station F", "G": "fuel station G"}
SEPARATOR_CHARS = {":": "open", "|": "wall"}
NO_STATION, STATION_F, STATION_G = 0, 1, 2
FUEL_TYPES = {"F": STATION_F, "G": STATION_G}
MAX_ROWS = 100
"""Most grid rows a map may have (the built-in maps have at most 10)."""
MAX_COLS = 100
"""Most grid columns a map may have (the built-in maps have at most 18)."""
# A map text of more characters cannot fit the limits: refused before it is split.
MAX_TEXT_CHARS = (MAX_ROWS + 2) * (2 * MAX_COLS + 2)


class MapError(ValueError):
    """An ASCII map that does not follow the format; the message names the place and the fix."""


@dataclass(frozen=True)
class MapArrays:
    """A parsed map as arrays of shape ``(num_rows, num_cols)``.

    ``wall_east[r, c]`` is True when a move east from ``(r, c)`` is blocked by a wall or the
    border; a move west from ``(r, c)`` is blocked when ``wall_east[r, c - 1]`` is (or ``c == 0``).
    """

    blocked: np.ndarray
    wall_east: np.ndarray
    station_type: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.blocked.shape  # type: ignore[return-value]

    @property
    def free_cells(self) -> list[tuple[int, int]]:
        rows, cols = np.nonzero(~self.blocked)
        return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True)]


def _fail(row: int, col: int, char: str, problem: str, allowed: str) -> MapError:
    return MapError(f"map row {row}, column {col}: {problem} {char!r}; allowed: {allowed}")


def _check_border(line: str, row: int) -> None:
    for col, char in enumerate(line):
        corner = col in (0, len(line) - 1)
        if char != ("+" if corner else "-"):
            where = "border corner" if corner else "border character"
            allowed = (
                "'+' at both ends of a border row '+-----+'" if corner else "'-' inside '+...+'"
            )
            raise _fail(row, col, char, f"unexpected {where}", allowed)


def _rows(lines: object) -> list[str]:
    """The rows of a map given as one string or a list / tuple of strings (MapError else)."""
    if isinstance(lines, str):
        text = lines.strip("\n")
        if len(text) > MAX_TEXT_CHARS:
            raise MapError(
                f"the map text has {len(text)} characters; a map of at most {MAX_ROWS} x "
                f"{MAX_COLS} cells has at most {MAX_TEXT_CHARS}"
            )
        lines = text.split("\n")
    elif not isinstance(lines, list | tuple):
        raise MapError(
            f"a map is a string or a list of row strings; got {type(lines).__name__} "
            f"{reprlib.repr(lines)}"
        )
    if len(lines) > MAX_ROWS + 2:
        raise MapError(
            f"the map has {len(lines)} rows; allowed: at most {MAX_ROWS} grid rows plus the "
            "two borders"
        )
    for index, line in enumerate(lines):
        if not isinstance(line, str):
            raise MapError(
                f"map row {index}: got {type(line).__name__} {reprlib.repr(line)}; every row "
                "must be a string"
            )
    return list(lines)


def parse_map(lines: Sequence[str] | str) -> MapArrays:
    """Parse and validate an ASCII map (a list of rows, or one string with newlines).

    Raises:
        MapError: for any input that is not a valid map, naming the row, column and
            character at fault and what is allowed there (ragged rows, unknown characters,
            missing borders, a map with no free cell, a row that is not a string, a map of
            more than ``MAX_ROWS`` x ``MAX_COLS`` cells).
    """
    rows = _rows(lines)
    if len(rows) < 3:
        raise MapError(
            f"a map needs a top border, at least one row and a bottom border; got {len(rows)} rows"
        )
    width = len(rows[0])
    for index, line in enumerate(rows):
        if len(line) != width:
            col = min(len(line), width)
            found = f"character {line[col]!r}" if len(line) > width else "the end of the row"
            raise MapError(
                f"map row {index}, column {col}: found {found}; row {index} has {len(line)} "
                f"characters but row 0 has {width}: rows must all have the same length "
                "(ragged map)"
            )
    if width % 2 == 0:
        raise MapError(f"map rows have {width} characters; a map of C cells has 2 * C + 1")
    if width > 2 * MAX_COLS + 1:
        raise MapError(
            f"map rows have {width} characters, {(width - 1) // 2} cells; allowed: at most "
            f"{MAX_COLS} cells ({2 * MAX_COLS + 1} characters)"
        )
    _check_border(rows[0], 0)
    _check_border(rows[-1], len(rows) - 1)
    num_rows, num_cols = len(rows) - 2, (width - 1) // 2
    blocked = np.zeros((num_rows, num_cols), dtype=bool)
    wall_east = np.zeros((num_rows, num_cols), dtype=bool)
    station_type = np.zeros((num_rows, num_cols), dtype=np.int32)
    for r, line in enumerate(rows[1:-1]):
        map_row = r + 1
        if line[0] != "|":
            raise _fail(map_row, 0, line[0], "missing left border, found", "'|'")
        if line[-1] != "|":
            raise _fail(map_row, width - 1, line[-1], "missing right border, found", "'|'")
        for c in range(num_cols):
            char = line[2 * c + 1]
            if char not in CELL_CHARS:
                raise _fail(
                    map_row, 2 * c + 1, char, "unknown cell character", _describe(CELL_CHARS)
                )
            blocked[r, c] = char == "X"
            station_type[r, c] = FUEL_TYPES.get(char, NO_STATION)
            if c + 1 < num_cols:
                sep = line[2 * c + 2]
                if sep not in SEPARATOR_CHARS:
                    raise _fail(
                        map_row, 2 * c + 2, sep, "unknown separator", _describe(SEPARATOR_CHARS)
                    )
                wall_east[r, c] = sep == "|"
        wall_east[r, num_cols - 1] = True
    if blocked.all():
        raise MapError("the map has no free cell: every cell is 'X'")
    return MapArrays(blocked=blocked, wall_east=wall_east, station_type=station_type)


def _describe(chars: dict[str, str]) -> str:
    return ", ".join(f"{c!r} ({meaning})" for c, meaning in chars.items())


def format_map(arrays: MapArrays) -> list[str]:
    """Inverse of :func:`parse_map`: the ASCII rows of a map."""
    num_rows, num_cols = arrays.shape
    station_chars = {NO_STATION: " ", STATION_F: "F", STATION_G: "G"}
    border = "+" + "-" * (2 * num_cols - 1) + "+"
    rows = [border]
    for r in range(num_rows):
        cells = []
        for c in range(num_cols):
            char = "X" if arrays.blocked[r, c] else station_chars[int(arrays.station_type[r, c])]
            sep = "|" if arrays.wall_east[r, c] else ":"
            cells.append(char + sep)
        rows.append("|" + "".join(cells))
    rows.append(border)
    return rows


@cache
def _named_maps() -> dict[str, tuple[str, ...]]:
    text = resources.files("rmgeco.envs.taxi").joinpath("maps.json").read_text()
    return {name: tuple(rows) for name, rows in json.loads(text).items()}


def map_names() -> list[str]:
    """Names of the built-in maps (the original environment's, plus ``SMALL_4X4_RMGECO``)."""
    return sorted(_named_maps())


def named_map(name: str) -> list[str]:
    """The ASCII rows of a built-in map."""
    maps = _named_maps()
    if name not in maps:
        raise KeyError(f"unknown map {name!r}; known maps: {', '.join(sorted(maps))}")
    return list(maps[name])


def resolve_map(domain_map: str | Sequence[str]) -> list[str]:
    """A map given by name or as rows -> its rows (MapError for an unknown name)."""
    if isinstance(domain_map, str) and "\n" not in domain_map:
        if domain_map not in _named_maps():
            raise MapError(f"unknown map {domain_map!r}; known maps: {', '.join(map_names())}")
        return named_map(domain_map)
    return _rows(domain_map)
