"""Options: per-taxi values, validation messages, action sets and reward tables."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from rmgeco.envs.taxi.build import build
from rmgeco.envs.taxi.maps import STATION_F, STATION_G
from rmgeco.envs.taxi.options import TaxiOptions
from rmgeco.envs.taxi.types import (
    DEFAULT_REWARDS,
    EVENT_NAMES,
    RANDOM_CELL,
    UNLIMITED,
    ObservationType,
)

SMALL = "SMALL_4X4_RMGECO"


def _build(**kwargs: Any):
    kwargs.setdefault("domain_map", SMALL)
    return build(TaxiOptions(**kwargs))


def _reward(params: Any, event: str, taxi: int = 0) -> float:
    return float(params.reward_table[taxi, EVENT_NAMES.index(event)])


# ---------------------------------------------------------------- defaults and per-taxi values


def test_defaults_match_the_original() -> None:
    config, params = build(TaxiOptions())
    assert (config.num_rows, config.num_cols) == (7, 12)  # DEFAULT_MAP
    assert (config.num_taxis, config.num_passengers) == (1, 1)
    assert not config.pickup_only and not config.has_fuel and not config.observe_is_dead
    assert config.observation_type == ObservationType.SYMBOLIC
    assert config.field_of_view is None
    for limit in (params.max_steps, params.max_capacity, params.max_fuel):
        np.testing.assert_array_equal(limit, [UNLIMITED])
    np.testing.assert_array_equal(params.fuel_type, [STATION_F])
    np.testing.assert_array_equal(params.taxi_start, [[RANDOM_CELL, RANDOM_CELL]])
    np.testing.assert_array_equal(params.pickup_rank, [-1])
    np.testing.assert_array_equal(params.action_noise[0], np.eye(6))
    assert not bool(params.can_collide[0])


def test_per_taxi_scalar_is_broadcast() -> None:
    config, params = _build(num_taxis=3, max_steps=50, max_fuel=7, fuel_type="G")
    assert config.num_taxis == 3
    np.testing.assert_array_equal(params.max_steps, [50, 50, 50])
    np.testing.assert_array_equal(params.max_fuel, [7, 7, 7])
    np.testing.assert_array_equal(params.fuel_type, [STATION_G] * 3)


def test_per_taxi_list_gives_one_value_each() -> None:
    config, params = _build(
        num_taxis=2,
        max_steps=[10, math.inf],
        max_capacity=(1, 3),
        max_fuel=[5, 9],
        fuel_type=["F", "G"],
        passenger_fumble=[True, False],
        can_refuel_without_fuel=[False, True],
        reward_table=[{"step": -2.0}, {"step": -3.0}],
    )
    np.testing.assert_array_equal(params.max_steps, [10, UNLIMITED])
    np.testing.assert_array_equal(params.max_capacity, [1, 3])
    np.testing.assert_array_equal(params.max_fuel, [5, 9])
    np.testing.assert_array_equal(params.fuel_type, [STATION_F, STATION_G])
    np.testing.assert_array_equal(params.passenger_fumble, [True, False])
    np.testing.assert_array_equal(params.can_refuel_without_fuel, [False, True])
    assert _reward(params, "step", 0) == -2.0 and _reward(params, "step", 1) == -3.0
    assert config.has_fuel and config.observe_is_dead


def test_can_collide_needs_two_collidable_taxis() -> None:
    _, one = _build(num_taxis=2, can_collide=[True, False])
    np.testing.assert_array_equal(one.can_collide, [False, False])
    config, both = _build(num_taxis=2, can_collide=True)
    np.testing.assert_array_equal(both.can_collide, [True, True])
    assert config.observe_is_dead


def test_engine_off_on_empty_tank_needs_engine_control() -> None:
    _, without = _build(engine_off_on_empty_tank=True)
    assert not bool(without.engine_off_on_empty_tank[0])
    _, with_control = _build(engine_off_on_empty_tank=True, has_engine_control=True)
    assert bool(with_control.engine_off_on_empty_tank[0])


def test_pinned_cells_and_orders_are_stored() -> None:
    _, params = _build(
        num_taxis=2,
        num_passengers=3,
        taxi_start_cells=[(0, 0), None],
        passenger_start_cells=[(1, 1), (2, 2), None],
        passenger_destinations=[None, (3, 3), [0, 3]],
        pickup_order=[2, 0],
        dropoff_order=[1],
    )
    np.testing.assert_array_equal(params.taxi_start, [[0, 0], [-1, -1]])
    np.testing.assert_array_equal(params.passenger_start, [[1, 1], [2, 2], [-1, -1]])
    np.testing.assert_array_equal(params.passenger_destination, [[-1, -1], [3, 3], [0, 3]])
    np.testing.assert_array_equal(params.pickup_rank, [1, -1, 0])
    np.testing.assert_array_equal(params.dropoff_rank, [-1, 0, -1])


def test_repeated_pins_allowed_when_not_distinct() -> None:
    _, params = _build(num_taxis=2, taxi_start_cells=[(0, 0), (0, 0)], distinct_taxi_starts=False)
    np.testing.assert_array_equal(params.taxi_start, [[0, 0], [0, 0]])


def test_stochastic_actions_rows() -> None:
    config, params = _build(stochastic_actions={"east": {"east": 0.75, "west": 0.25}})
    assert config.stochastic_actions
    noise = np.asarray(params.action_noise[0])
    np.testing.assert_allclose(noise[2], [0, 0, 0.75, 0.25, 0, 0])
    np.testing.assert_array_equal(noise[0], [1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(noise.sum(axis=1), 1.0)


def test_shared_options_accept_equal_lists() -> None:
    config, _ = _build(
        num_taxis=2, has_standby_action=[True, True], observation_type=["image", "image"]
    )
    assert config.has_standby_action and config.observation_type == ObservationType.IMAGE


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "option",
    ["max_steps", "max_capacity", "max_fuel", "fuel_type", "can_collide", "reward_table"],
)
def test_per_taxi_list_of_wrong_length_names_the_option(option: str) -> None:
    values: dict[str, list[Any]] = {
        "max_steps": [1, 2, 3],
        "max_capacity": [1],
        "max_fuel": [1, 2, 3],
        "fuel_type": ["F"],
        "can_collide": [True, True, True],
        "reward_table": [{}],
    }
    with pytest.raises(
        ValueError, match=rf"{option}: got {len(values[option])} values for 2 taxis"
    ):
        _build(num_taxis=2, **{option: values[option]})


@pytest.mark.parametrize(
    "option",
    [
        "has_standby_action",
        "has_engine_control",
        "specify_passenger_pickup",
        "specify_passenger_dropoff",
        "can_see_other_taxi_info",
    ],
)
def test_differing_values_for_shared_options_raise(option: str) -> None:
    with pytest.raises(ValueError, match=rf"{option}: per-taxi values \[True, False\] differ"):
        _build(num_taxis=2, **{option: [True, False]})


def test_differing_observation_types_and_fields_of_view_raise() -> None:
    with pytest.raises(ValueError, match=r"observation_type: .*'symbolic', 'image'.* differ"):
        _build(num_taxis=2, observation_type=["symbolic", "image"])
    with pytest.raises(ValueError, match=r"field_of_view: .*\[3, None\] differ"):
        _build(num_taxis=2, field_of_view=[3, None])


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"fuel_type": "H"}, r"fuel_type: 'H' .*allowed: F, G"),
        ({"num_taxis": 2, "fuel_type": ["F", "g"]}, r"fuel_type\[1\]: 'g'"),
        ({"observation_type": "pixels"}, r"observation_type: 'pixels'.*symbolic, image, mixed"),
        ({"max_steps": 0}, r"max_steps: 0 is not allowed"),
        ({"max_steps": -1}, r"max_steps: -1 is not allowed"),
        ({"max_steps": 2.5}, r"max_steps: 2.5 is not allowed"),
        ({"max_steps": -math.inf}, r"max_steps: -inf is not allowed"),
        ({"max_steps": math.nan}, r"max_steps: nan is not allowed"),
        ({"max_fuel": 0}, r"max_fuel: 0 is not allowed"),
        ({"max_capacity": 1.5}, r"max_capacity: 1.5 is not allowed"),
        ({"field_of_view": 0}, r"field_of_view: 0"),
        (
            {"taxi_start_cells": [(4, 0)]},
            r"taxi_start_cells\[0\]: cell \(4, 0\) is outside the 4x4",
        ),
        ({"taxi_start_cells": [(0, -2)]}, r"taxi_start_cells\[0\]: cell \(0, -2\) is outside"),
        (
            {"passenger_start_cells": [(0, 9)]},
            r"passenger_start_cells\[0\]: cell \(0, 9\) is outside",
        ),
        (
            {"domain_map": "HOURGLASS", "taxi_start_cells": [(2, 0)]},
            r"taxi_start_cells\[0\]: cell \(2, 0\) is an X",
        ),
        (
            {"domain_map": "HOURGLASS", "passenger_destinations": [(3, 11)]},
            r"passenger_destinations\[0\]: cell \(3, 11\) is an X",
        ),
        ({"taxi_start_cells": [(0, 0), (1, 1)]}, r"taxi_start_cells: got 2 cells for 1"),
        (
            {"num_taxis": 2, "taxi_start_cells": (0, 1)},
            r"taxi_start_cells\[0\]: 0 is not a cell",
        ),
        ({"passenger_start_cells": [(0, 1, 2)]}, r"passenger_start_cells\[0\]: \(0, 1, 2\)"),
        (
            {"passenger_start_cells": [(1, 2)], "passenger_destinations": [(1, 2)]},
            r"passenger_start_cells\[0\] and passenger_destinations\[0\].*both \(1, 2\)",
        ),
        (
            {"num_taxis": 2, "taxi_start_cells": [(0, 0), (0, 0)]},
            r"taxi_start_cells: pinned cells \[\(0, 0\), \(0, 0\)\] repeat a cell",
        ),
        (
            {"num_passengers": 2, "passenger_start_cells": [(3, 3), (3, 3)]},
            r"passenger_start_cells: pinned cells \[\(3, 3\), \(3, 3\)\] repeat",
        ),
        (
            {"num_passengers": 2, "passenger_destinations": [(2, 0), (2, 0)]},
            r"passenger_destinations: pinned cells \[\(2, 0\), \(2, 0\)\] repeat",
        ),
        (
            {
                "num_taxis": 2,
                "taxi_start_cells": [(0, 0), (0, 0)],
                "distinct_taxi_starts": False,
                "can_collide": True,
            },
            r"taxi_start_cells: pinned cells .* repeat",
        ),
        ({"num_passengers": 2, "pickup_order": [0, 0]}, r"pickup_order: \[0, 0\] must list"),
        ({"num_passengers": 2, "pickup_order": [0, 2]}, r"pickup_order: \[0, 2\] .*0\.\.1"),
        ({"num_passengers": 2, "pickup_order": [-1]}, r"pickup_order: \[-1\]"),
        ({"num_passengers": 2, "dropoff_order": [1, 1]}, r"dropoff_order: \[1, 1\]"),
        ({"num_taxis": 17}, r"num_taxis=17.*16 free cells"),
        ({"num_passengers": 16}, r"num_passengers=16.*16 free cells"),
        ({"num_taxis": 0}, r"num_taxis: 0"),
        ({"num_passengers": 1.5}, r"num_passengers: 1.5"),
        ({"cell_pixels": 2}, r"cell_pixels: 2"),
        ({"reward_table": {"stpe": -1.0}}, r"reward_table: unknown event 'stpe'"),
        (
            {"stochastic_actions": {"east": {"east": 0.5, "west": 0.4}}},
            r"stochastic_actions\['east'\]: .*sum to 0.9",
        ),
        (
            {"stochastic_actions": {"fly": {"fly": 1.0}}},
            r"stochastic_actions: unknown action 'fly'",
        ),
        (
            {"domain_map": ["+---+", "| :X|", "+---+"], "num_taxis": 2},
            r"num_taxis=2.*1 free cells",
        ),
    ],
)
def test_bad_option_raises_naming_option_and_value(kwargs: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        _build(**kwargs)


def test_pickup_only_needs_no_destination_cell() -> None:
    config, _ = _build(num_passengers=16, pickup_only=True)
    assert config.num_passengers == 16


def test_bad_map_surfaces_as_value_error() -> None:
    with pytest.raises(ValueError, match="unknown cell character"):
        _build(domain_map=["+---+", "|?: |", "+---+"])


# ---------------------------------------------------------------- action sets


def test_default_actions() -> None:
    config, _ = _build()
    assert config.action_names() == ["south", "north", "east", "west", "pickup", "dropoff"]
    assert config.num_actions == 6


def test_pickup_only_actions() -> None:
    config, _ = _build(pickup_only=True)
    assert config.action_names() == ["south", "north", "east", "west", "pickup"]
    assert config.num_actions == 5


def test_the_papers_eight_actions() -> None:
    config, _ = _build(max_fuel=10, has_standby_action=True)
    assert config.action_names() == [
        "south",
        "north",
        "east",
        "west",
        "pickup",
        "dropoff",
        "standby",
        "refuel",
    ]
    assert config.num_actions == 8


def test_refuel_only_with_finite_fuel_of_some_taxi() -> None:
    config, _ = _build(num_taxis=2, max_fuel=[math.inf, 4])
    assert config.has_fuel and config.action_names()[-1] == "refuel"
    config, _ = _build(num_taxis=2, max_fuel=math.inf)
    assert "refuel" not in config.action_names()


def test_engine_control_actions() -> None:
    config, _ = _build(has_engine_control=True)
    assert config.action_names() == [
        "south",
        "north",
        "east",
        "west",
        "pickup",
        "dropoff",
        "engine_on",
        "engine_off",
    ]
    config, _ = _build(has_engine_control=True, has_standby_action=True, max_fuel=3)
    assert config.action_names()[6:] == ["standby", "engine_on", "engine_off", "refuel"]


def test_passenger_specific_actions() -> None:
    config, _ = _build(num_passengers=2, specify_passenger_pickup=True)
    assert config.action_names() == [
        "south",
        "north",
        "east",
        "west",
        "pickup0",
        "pickup1",
        "dropoff",
    ]
    config, _ = _build(num_passengers=2, specify_passenger_dropoff=True)
    assert config.action_names()[4:] == ["pickup", "dropoff0", "dropoff1"]
    config, _ = _build(num_passengers=2, specify_passenger_pickup=True, pickup_only=True)
    assert config.action_names()[4:] == ["pickup0", "pickup1"]


def test_action_noise_has_one_row_per_action() -> None:
    config, params = _build(num_taxis=2, max_fuel=10, has_standby_action=True)
    assert params.action_noise.shape == (2, 8, 8)
    assert config.num_actions == 8


# ---------------------------------------------------------------- reward tables


def test_default_reward_table() -> None:
    _, params = _build()
    assert params.reward_table.shape == (1, len(EVENT_NAMES))
    assert _reward(params, "step") == -1.0
    assert _reward(params, "dead") == -1.0
    assert _reward(params, "final_dropoff") == 100.0
    assert _reward(params, "collision") == -100.0
    assert _reward(params, "stuck_without_fuel") == -100.0
    assert _reward(params, "pickup") == 0.0
    others = set(EVENT_NAMES) - set(DEFAULT_REWARDS)
    assert all(_reward(params, name) == 0.0 for name in others)


def test_pickup_only_reward_table() -> None:
    _, params = _build(pickup_only=True)
    assert _reward(params, "pickup") == 100.0
    assert _reward(params, "step") == -1.0
    assert _reward(params, "final_dropoff") == 100.0
    assert _reward(params, "bad_pickup") == 0.0


def test_reward_table_override_merges_over_the_default() -> None:
    _, params = _build(reward_table={"pickup": 5.0, "hit_obstacle": -2.0})
    assert _reward(params, "pickup") == 5.0
    assert _reward(params, "hit_obstacle") == -2.0
    assert _reward(params, "step") == -1.0
    assert _reward(params, "final_dropoff") == 100.0
    _, pickup_only = _build(pickup_only=True, reward_table={"step": 0.0})
    assert _reward(pickup_only, "step") == 0.0 and _reward(pickup_only, "pickup") == 100.0
