"""ASCII maps: the named maps parse to the right arrays, round trip, and bad maps fail clearly."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest

from rmgeco.envs.taxi.maps import (
    NO_STATION,
    STATION_F,
    STATION_G,
    MapError,
    format_map,
    map_names,
    named_map,
    parse_map,
    resolve_map,
)

NAMED_SHAPES = {
    "DEFAULT_MAP": (7, 12),
    "SMALL_MAP": (5, 5),
    "SMALL_NO_OBS_MAP": (5, 5),
    "SMALL_FUEL_MAP": (4, 4),
    "HOURGLASS": (7, 12),
    "BIG_MAP": (10, 18),
    "BIG_MAP_NO_OBS": (10, 18),
    "SMALL_4X4_RMGECO": (4, 4),
}

GOOD = ["+-----+", "| : : |", "| |X: |", "+-----+"]  # 2x3, wall east of (1, 0), X at (1, 1)


def test_map_names_are_exactly_the_maps_in_maps_json() -> None:
    text = resources.files("rmgeco.envs.taxi").joinpath("maps.json").read_text()
    assert map_names() == sorted(json.loads(text))
    assert set(map_names()) == set(NAMED_SHAPES)


@pytest.mark.parametrize("name", sorted(NAMED_SHAPES))
def test_named_map_parses_with_its_shape(name: str) -> None:
    arrays = parse_map(named_map(name))
    shape = NAMED_SHAPES[name]
    assert arrays.shape == shape
    for array in (arrays.blocked, arrays.wall_east, arrays.station_type):
        assert array.shape == shape
    assert arrays.blocked.dtype == bool and arrays.wall_east.dtype == bool
    # The right border is a wall on every row.
    assert arrays.wall_east[:, -1].all()


@pytest.mark.parametrize("name", sorted(NAMED_SHAPES))
def test_format_map_round_trips_every_named_map(name: str) -> None:
    rows = named_map(name)
    assert format_map(parse_map(rows)) == rows


def test_small_4x4_rmgeco_walls() -> None:
    arrays = parse_map(named_map("SMALL_4X4_RMGECO"))
    expected_walls = np.array(
        [
            [False, True, False, True],
            [False, False, False, True],
            [False, True, True, True],
            [True, True, False, True],
        ]
    )
    np.testing.assert_array_equal(arrays.wall_east, expected_walls)
    assert arrays.wall_east[0, 1] and not arrays.wall_east[1, 1]
    assert not arrays.blocked.any()
    assert (arrays.station_type == NO_STATION).all()
    assert len(arrays.free_cells) == 16


def test_hourglass_blocked_cells() -> None:
    arrays = parse_map(named_map("HOURGLASS"))
    assert arrays.blocked[2, 0] and arrays.blocked[4, 11] and arrays.blocked[3, 3]
    assert not arrays.blocked[2, 4] and not arrays.blocked[0, 0] and not arrays.blocked[5, 0]
    assert arrays.blocked.sum() == 3 * 8
    np.testing.assert_array_equal(np.nonzero(arrays.blocked.any(axis=1))[0], [2, 3, 4])
    assert (arrays.station_type[arrays.blocked] == NO_STATION).all()
    assert (2, 0) not in arrays.free_cells and (0, 0) in arrays.free_cells
    assert len(arrays.free_cells) == 7 * 12 - 24
    assert arrays.station_type[0, 2] == STATION_F and arrays.station_type[0, 10] == STATION_G
    assert arrays.station_type[6, 2] == STATION_G and arrays.station_type[6, 6] == STATION_F


def test_default_map_stations_and_walls() -> None:
    arrays = parse_map(named_map("DEFAULT_MAP"))
    assert arrays.station_type[0, 2] == STATION_F
    assert arrays.station_type[0, 10] == STATION_F
    assert arrays.station_type[6, 2] == STATION_G
    assert arrays.station_type[6, 6] == STATION_G
    assert (arrays.station_type != NO_STATION).sum() == 4
    assert arrays.station_type[0, 0] == NO_STATION
    assert not arrays.blocked.any()
    # "| : |F: | ..." row 0: open between cols 0-1, wall between 1-2.
    assert not arrays.wall_east[0, 0] and arrays.wall_east[0, 1]
    # "| | :G| | | ..." row 6: wall east of col 0, open east of col 1, wall east of col 2.
    assert arrays.wall_east[6, 0] and not arrays.wall_east[6, 1] and arrays.wall_east[6, 2]
    # Row 2 has no inner wall at all.
    assert not arrays.wall_east[2, :-1].any()


def test_big_map_cells() -> None:
    arrays = parse_map(named_map("BIG_MAP"))
    assert arrays.blocked[0, 0] and arrays.blocked[1, 1] and not arrays.blocked[0, 2]
    assert arrays.station_type[0, 1] == STATION_F
    assert arrays.station_type[2, 16] == STATION_G
    assert arrays.wall_east[3, 10] and arrays.blocked[3, 10]


def test_parse_small_custom_map() -> None:
    arrays = parse_map(GOOD)
    assert arrays.shape == (2, 3)
    np.testing.assert_array_equal(arrays.blocked, [[False, False, False], [False, True, False]])
    np.testing.assert_array_equal(arrays.wall_east, [[False, False, True], [True, False, True]])
    assert arrays.free_cells == [(0, 0), (0, 1), (0, 2), (1, 0), (1, 2)]


def test_map_given_as_one_multiline_string() -> None:
    text = "\n" + "\n".join(GOOD) + "\n"
    from_string = parse_map(text)
    from_rows = parse_map(GOOD)
    for name in ("blocked", "wall_east", "station_type"):
        np.testing.assert_array_equal(getattr(from_string, name), getattr(from_rows, name))
    assert resolve_map(text) == GOOD
    assert resolve_map("SMALL_MAP") == named_map("SMALL_MAP")
    assert resolve_map(tuple(GOOD)) == GOOD


def test_named_map_unknown_name_lists_known_names() -> None:
    with pytest.raises(KeyError) as info:
        named_map("NO_SUCH_MAP")
    message = str(info.value)
    assert "NO_SUCH_MAP" in message
    for name in NAMED_SHAPES:
        assert name in message


def test_named_map_returns_a_copy() -> None:
    rows = named_map("SMALL_MAP")
    rows[1] = "changed"
    assert named_map("SMALL_MAP")[1] == "| : | : : |"


@pytest.mark.parametrize(
    ("rows", "fragments"),
    [
        pytest.param(
            ["+-----+", "| : : |", "| : :|", "+-----+"],
            ["row 2", "column 6", "end of the row", "6 characters", "7", "same length"],
            id="ragged-short",
        ),
        pytest.param(
            ["+-----+", "| : : |x", "| : : |", "+-----+"],
            ["row 1", "column 7", "'x'", "8 characters", "same length"],
            id="ragged-long",
        ),
        pytest.param(
            ["+-----+", "| :Q: |", "+-----+"],
            ["row 1", "column 3", "'Q'", "unknown cell character", "'X'", "'F'", "'G'", "' '"],
            id="unknown-cell",
        ),
        pytest.param(
            ["+-----+", "| ; : |", "+-----+"],
            ["row 1", "column 2", "';'", "unknown separator", "':'", "'|'"],
            id="unknown-separator",
        ),
        pytest.param(
            ["+-----+", "  : : |", "+-----+"],
            ["row 1", "column 0", "' '", "left border", "'|'"],
            id="missing-left-border",
        ),
        pytest.param(
            ["+-----+", "| : :  ", "+-----+"],
            ["row 1", "column 6", "' '", "right border", "'|'"],
            id="missing-right-border",
        ),
        pytest.param(
            ["+--=--+", "| : : |", "+-----+"],
            ["row 0", "column 3", "'='", "border", "'-'"],
            id="bad-top-border-char",
        ),
        pytest.param(
            ["|-----+", "| : : |", "+-----+"],
            ["row 0", "column 0", "'|'", "border", "'+'"],
            id="bad-top-border-corner",
        ),
        pytest.param(
            ["+-----+", "| : : |", "+-----|"],
            ["row 2", "column 6", "'|'", "border", "'+'"],
            id="bad-bottom-border-corner",
        ),
        pytest.param(
            ["+-----+", "| : : |", "+- ---+"],
            ["row 2", "column 2", "' '", "border", "'-'"],
            id="bad-bottom-border-char",
        ),
        pytest.param(
            ["+---+", "|X:X|", "|X:X|", "+---+"],
            ["no free cell", "'X'"],
            id="no-free-cell",
        ),
        pytest.param(["+---+", "+---+"], ["at least one row", "2 rows"], id="too-few-rows"),
        pytest.param([], ["at least one row", "0 rows"], id="empty"),
        pytest.param(
            ["+----+", "| : :|", "+----+"], ["6 characters", "2 * C + 1"], id="even-width"
        ),
    ],
)
def test_bad_map_raises_map_error_naming_the_fault(rows: list[str], fragments: list[str]) -> None:
    with pytest.raises(MapError) as info:
        parse_map(rows)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, (fragment, message)


def test_map_error_is_a_value_error() -> None:
    assert issubclass(MapError, ValueError)
    with pytest.raises(ValueError, match="unknown cell character"):
        parse_map("+---+\n|?: |\n+---+")
