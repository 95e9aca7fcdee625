"""Every Multi-Taxi option and map input is checked at the door: one ValueError (MapError for
maps) whose message names the option or row, the bad value and what is allowed."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rmgeco.envs.taxi.build import build
from rmgeco.envs.taxi.maps import (
    MAX_COLS,
    MAX_ROWS,
    MAX_TEXT_CHARS,
    MapError,
    parse_map,
    resolve_map,
)
from rmgeco.envs.taxi.options import (
    CELL_LISTS,
    FLAGS,
    LIMITS,
    MAX_CELL_PIXELS,
    MAX_FIELD_OF_VIEW,
    MAX_LIMIT,
    PER_TAXI_FLAGS,
    TaxiOptions,
    check_options,
)
from rmgeco.envs.taxi.types import UNLIMITED

SMALL = "SMALL_4X4_RMGECO"


def _refused(fragments: list[str], error_class: type[Exception] = ValueError, **kwargs: Any):
    kwargs.setdefault("domain_map", SMALL)
    with pytest.raises(error_class) as info:
        build(TaxiOptions(**kwargs))
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    return message


# ---------------------------------------------------------------- non-finite numbers


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_reward_is_refused_naming_the_event(value: float) -> None:
    _refused(["reward_table['step']", repr(value), "finite number"], reward_table={"step": value})


def test_non_finite_reward_of_one_taxi_names_the_taxi() -> None:
    _refused(
        ["reward_table[1]['pickup']", "nan", "finite"],
        num_taxis=2,
        reward_table=[{"step": -1.0}, {"pickup": math.nan}],
    )


def test_reward_beyond_float32_is_refused() -> None:
    _refused(["reward_table['step']", "1e+39", "3.4e+38"], reward_table={"step": 1e39})


@pytest.mark.parametrize("value", [math.nan, math.inf, -0.5, 1.5])
def test_bad_probability_is_refused_naming_the_entry(value: float) -> None:
    # A NaN once passed the sum-to-1 check (every comparison with NaN is False).
    spec = {"east": {"east": value, "west": 0.25}}
    fragments = ["stochastic_actions['east']['east']", repr(value), "must be >= 0 and <= 1"]
    _refused(fragments, stochastic_actions=spec)


def test_bad_probability_of_one_taxi_names_the_taxi() -> None:
    spec = [None, {"east": {"east": 1.0, "west": math.nan}}]
    _refused(["stochastic_actions[1]['east']['west']", "nan"], num_taxis=2, stochastic_actions=spec)


# ---------------------------------------------------------------- types: bool is not a number


@pytest.mark.parametrize(
    ("kwargs", "fragments"),
    [
        ({"num_taxis": True}, ["num_taxis: True", "an int"]),
        ({"num_passengers": "2"}, ["num_passengers: '2'", "an int"]),
        ({"num_passengers": 2.0}, ["num_passengers: 2.0", "an int"]),
        ({"max_steps": True}, ["max_steps: True is not allowed", "math.inf"]),
        ({"max_steps": "100"}, ["max_steps: '100' is not allowed"]),
        ({"cell_pixels": True}, ["cell_pixels: True", "from 4 to"]),
        ({"field_of_view": True}, ["field_of_view: True", "or None"]),
        ({"field_of_view": 2.0}, ["field_of_view: 2.0", "an int"]),
        ({"reward_table": {"step": True}}, ["reward_table['step']: True", "finite number"]),
        ({"reward_table": {"step": "-1"}}, ["reward_table['step']: '-1'"]),
        ({"reward_table": [["step", 1]]}, ["reward_table[0]: ['step', 1]", "a mapping"]),
        ({"stochastic_actions": {"east": {"east": True}}}, ["['east']['east']: True"]),
        ({"stochastic_actions": {"east": 1.0}}, ["stochastic_actions['east']: 1.0", "mapping"]),
        ({"stochastic_actions": "east"}, ["stochastic_actions: 'east'", "a mapping"]),
    ],
)
def test_wrong_number_types_are_refused(kwargs: dict[str, Any], fragments: list[str]) -> None:
    _refused(fragments, **kwargs)


@pytest.mark.parametrize(
    "name",
    [
        "pickup_only", "no_intermediate_dropoff", "intermediate_dropoff_reward_by_distance",
        "distinct_taxi_starts", "distinct_passenger_starts", "distinct_destinations",
        "observe_passenger_cells", "observe_destinations", "has_standby_action",
        "has_engine_control", "engine_off_on_empty_tank", "can_refuel_without_fuel",
        "can_collide", "passenger_fumble", "specify_passenger_pickup",
        "specify_passenger_dropoff", "can_see_other_taxi_info",
    ],
)  # fmt: skip
@pytest.mark.parametrize("value", [1, "no", None])
def test_flags_must_be_bools(name: str, value: Any) -> None:
    # bool("no") is True: the flag would have been silently on.
    _refused([f"{name}: {value!r} is not a bool", "True or False"], **{name: value})


def test_per_taxi_flag_names_the_taxi() -> None:
    _refused(["can_collide[1]: 'yes' is not a bool"], num_taxis=2, can_collide=[True, "yes"])


# ---------------------------------------------------------------- ranges


@pytest.mark.parametrize("name", ["max_steps", "max_capacity", "max_fuel"])
def test_limits_stay_below_the_unlimited_stand_in(name: str) -> None:
    _refused([f"{name}: {UNLIMITED}", f"up to {MAX_LIMIT}"], **{name: UNLIMITED})
    _, params = build(TaxiOptions(domain_map=SMALL, **{name: MAX_LIMIT}))
    assert getattr(params, name).tolist() == [MAX_LIMIT]


def test_whole_float_numpy_and_none_limits_are_still_accepted() -> None:
    _, params = build(
        TaxiOptions(domain_map=SMALL, max_steps=50.0, max_fuel=[np.int64(7)], max_capacity=None)
    )
    assert params.max_steps.tolist() == [50] and params.max_fuel.tolist() == [7]
    assert params.max_capacity.tolist() == [UNLIMITED]


def test_image_sizes_are_bounded() -> None:
    _refused([f"cell_pixels: {MAX_CELL_PIXELS + 1}", f"from 4 to {MAX_CELL_PIXELS}"],
             cell_pixels=MAX_CELL_PIXELS + 1)  # fmt: skip
    _refused([f"field_of_view: {MAX_FIELD_OF_VIEW + 1}", f"from 1 to {MAX_FIELD_OF_VIEW}"],
             field_of_view=MAX_FIELD_OF_VIEW + 1)  # fmt: skip


# ---------------------------------------------------------------- strings and structures


@pytest.mark.parametrize(
    ("kwargs", "fragments"),
    [
        ({"fuel_type": 1}, ["fuel_type: 1 is not a station type", "allowed: F, G"]),
        ({"fuel_type": ["F"]}, []),
        ({"observation_type": ["image"]}, []),
        ({"observation_type": {"symbolic": 1}}, ["observation_type: {'symbolic': 1}", "mixed"]),
        ({"pickup_order": "0"}, ["pickup_order: '0'", "passenger indices"]),
        ({"dropoff_order": [0.0]}, ["dropoff_order: [0.0]", "(ints)"]),
        ({"taxi_start_cells": "ab"}, ["taxi_start_cells: 'ab'", "(row, col)"]),
        ({"taxi_start_cells": [(0.5, 1)]}, ["taxi_start_cells[0]: (0.5, 1) is not a cell"]),
        ({"taxi_start_cells": [(True, 1)]}, ["taxi_start_cells[0]: (True, 1) is not a cell"]),
        ({"passenger_destinations": [{"row": 0}]}, ["passenger_destinations[0]: {'row': 0}"]),
        ({"reward_table": {"stpe": 1.0}}, ["reward_table: unknown event 'stpe'", "events are"]),
    ],
)
def test_wrong_structures_are_refused(kwargs: dict[str, Any], fragments: list[str]) -> None:
    if fragments:
        _refused(fragments, **kwargs)
    else:
        build(TaxiOptions(domain_map=SMALL, **kwargs))


def test_check_options_needs_no_map() -> None:
    check_options(TaxiOptions(domain_map="not even a map name"))
    with pytest.raises(ValueError, match=r"max_steps\[1\]: 0 is not allowed"):
        check_options(TaxiOptions(num_taxis=2, max_steps=[5, 0]))


# ---------------------------------------------------------------- maps


@pytest.mark.parametrize(
    ("domain_map", "fragments"),
    [
        (5, ["domain_map: a map is a string or a list of row strings", "int 5"]),
        (None, ["domain_map:", "NoneType None"]),
        ({"rows": 3}, ["domain_map:", "dict"]),
        (b"+-+\n| |\n+-+", ["domain_map:", "bytes"]),
        (["+---+", 3, "+---+"], ["domain_map: map row 1: got int 3", "must be a string"]),
        (["+---+", None, "+---+"], ["map row 1: got NoneType None"]),
        ("NO_SUCH_MAP", ["domain_map: unknown map 'NO_SUCH_MAP'", "SMALL_4X4_RMGECO"]),
        ([], ["at least one row", "0 rows"]),
        ("\n\n", ["at least one row", "1 rows"]),
    ],
)
def test_bad_maps_raise_map_error(domain_map: Any, fragments: list[str]) -> None:
    _refused(fragments, MapError, domain_map=domain_map)


def _grid(rows: int, cols: int) -> list[str]:
    border = "+" + "-" * (2 * cols - 1) + "+"
    return [border] + ["|" + " :" * (cols - 1) + " |"] * rows + [border]


def test_maps_up_to_the_size_limit_parse_and_larger_ones_are_refused() -> None:
    assert parse_map(_grid(MAX_ROWS, MAX_COLS)).shape == (MAX_ROWS, MAX_COLS)
    with pytest.raises(MapError, match=rf"{MAX_ROWS + 3} rows; allowed: at most {MAX_ROWS}"):
        parse_map(_grid(MAX_ROWS + 1, 2))
    with pytest.raises(MapError, match=rf"{MAX_COLS + 1} cells; allowed: at most {MAX_COLS}"):
        parse_map(_grid(2, MAX_COLS + 1))
    with pytest.raises(MapError, match=rf"{MAX_ROWS + 3} rows"):
        parse_map("\n".join(_grid(MAX_ROWS + 1, 1)))
    with pytest.raises(MapError, match=rf"at most {MAX_TEXT_CHARS}"):
        parse_map("+" + "-" * MAX_TEXT_CHARS + "+\n|X|\n+-+")


def test_huge_inputs_are_refused_quickly() -> None:
    import time

    start = time.perf_counter()
    for huge in (["+-+"] * 10**6, "x" * 10**7, ["+" + "-" * 10**7 + "+"] * 3):
        with pytest.raises(MapError):
            parse_map(huge)
    assert time.perf_counter() - start < 2.0


def test_resolve_map_keeps_names_and_rows() -> None:
    assert resolve_map(("+-+", "| |", "+-+")) == ["+-+", "| |", "+-+"]
    with pytest.raises(MapError, match="unknown map 'nope'"):
        resolve_map("nope")


# ---------------------------------------------------------------- any JSON value for any option

OPTION_NAMES = sorted(
    {*FLAGS, *PER_TAXI_FLAGS, *LIMITS, *CELL_LISTS}
    | {"num_taxis", "num_passengers", "domain_map", "pickup_order", "dropoff_order"}
    | {"fuel_type", "reward_table", "stochastic_actions", "observation_type", "field_of_view"}
    | {"cell_pixels"}
)
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 20) | st.floats() | st.text(max_size=6)
    | st.sampled_from(["inf", "east", "west", "step", "image", "F", SMALL]),
    lambda children: st.lists(children, max_size=3)
    | st.dictionaries(st.sampled_from(["east", "west", "step", "pickup", "x"]), children,
                      max_size=3),
    max_leaves=8,
)  # fmt: skip


def test_every_option_is_in_the_property_below() -> None:
    from dataclasses import fields

    assert set(OPTION_NAMES) == {f.name for f in fields(TaxiOptions)}


@settings(deadline=None, max_examples=150)  # no deadline: JAX compiles in examples
@given(st.dictionaries(st.sampled_from(OPTION_NAMES), JSON_VALUES, min_size=1, max_size=3))
def test_any_values_build_or_raise_value_error(options: dict[str, Any]) -> None:
    options.setdefault("domain_map", SMALL)
    try:
        build(TaxiOptions(**options))
    except ValueError as error:
        assert str(error)


def test_an_unknown_keyword_is_named_with_the_allowed_options() -> None:
    from rmgeco.envs.taxi import make_env

    allowed = (
        r"; the options are the fields of rmgeco.TaxiOptions: can_collide, .*, taxi_start_cells$"
    )
    with pytest.raises(TypeError, match=r"^unknown option\(s\) \['bogus'\]" + allowed):
        make_env(bogus=1)
    with pytest.raises(TypeError, match=r"^unknown option\(s\) \['max_step'\]"):
        make_env(TaxiOptions(domain_map=SMALL), max_step=10)
