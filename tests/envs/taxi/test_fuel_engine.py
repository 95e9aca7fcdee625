"""Hand-built scenarios for fuel, refuelling, engine control and standby (MAP_A, see conftest).

MAP_A (3 x 4): G at (0, 0); a wall between (0, 1) and (0, 2); X at (2, 2); F at (2, 3).
Every test uses one static config (max_fuel 5, standby, engine control), so one compile.
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from rmgeco.envs.taxi.types import Event
from tests.envs.taxi.conftest import cells, env_on, run, scenario, step

FUEL: dict[str, Any] = {
    "max_fuel": 5,
    "has_standby_action": True,
    "has_engine_control": True,
    "taxi_start_cells": [(1, 1)],
    "passenger_start_cells": [(1, 1)],
    "passenger_destinations": [(1, 0)],
}
F_STATION, G_STATION = (2, 3), (0, 0)


def fuel_env(**options):
    return env_on(**{**FUEL, **options})


def test_finite_max_fuel_adds_the_refuel_action_last():
    env, _ = env_on(max_fuel=5)
    assert env.action_names() == ["south", "north", "east", "west", "pickup", "dropoff", "refuel"]
    env, _ = env_on(max_fuel=math.inf)
    assert "refuel" not in env.action_names()
    env, _ = fuel_env()
    assert env.action_names()[-4:] == ["standby", "engine_on", "engine_off", "refuel"]


def test_every_engine_on_step_costs_one_fuel():
    env, params = fuel_env()
    actions = ["pickup", "east", "dropoff", "standby"]
    outs = run(env, params, scenario(env, params), actions)
    assert [int(o.state.fuel[0]) for o in outs] == [4, 3, 2, 1]
    assert [o.reward.tolist() for o in outs] == [[-1.0]] * 4


def test_blocked_move_costs_one_fuel():
    env, params = fuel_env()
    out = step(env, params, scenario(env, params, taxi_cell=[(0, 1)]), "east")
    assert out.happened() == {Event.STEP, Event.MOVE, Event.HIT_OBSTACLE}
    assert cells(out.state.taxi_cell) == [(0, 1)]
    assert out.state.fuel.tolist() == [4]
    assert out.reward.tolist() == [-1.0]


@pytest.mark.parametrize(("fuel_type", "station"), [("F", F_STATION), ("G", G_STATION)])
def test_refuel_at_own_station_type_fills_tank_without_cost(fuel_type, station):
    env, params = fuel_env(fuel_type=fuel_type)
    out = step(env, params, scenario(env, params, taxi_cell=[station], fuel=[2]), "refuel")
    assert out.happened() == {Event.STEP, Event.REFUEL}
    assert out.state.fuel.tolist() == [5]
    assert out.reward.tolist() == [-1.0]


@pytest.mark.parametrize(
    ("fuel_type", "station", "event"),
    [
        ("F", G_STATION, Event.BAD_FUEL),
        ("G", F_STATION, Event.BAD_FUEL),
        ("F", (1, 1), Event.BAD_REFUEL),
        ("G", (1, 1), Event.BAD_REFUEL),
    ],
)
def test_refuel_fails_at_wrong_station_type_or_off_station(fuel_type, station, event):
    env, params = fuel_env(fuel_type=fuel_type)
    out = step(env, params, scenario(env, params, taxi_cell=[station], fuel=[3]), "refuel")
    assert out.happened() == {Event.STEP, event}
    assert out.state.fuel.tolist() == [2]  # a failed refuel is an engine-on step
    assert out.reward.tolist() == [-1.0]


def test_empty_tank_off_station_is_stuck_dead_and_terminates():
    env, params = fuel_env()
    out = step(env, params, scenario(env, params, fuel=[1]), "east")
    assert out.happened() == {Event.STEP, Event.MOVE, Event.STUCK_WITHOUT_FUEL}
    assert out.reward.tolist() == [-101.0]
    assert out.state.fuel.tolist() == [0]
    assert out.state.stuck.tolist() == [True]
    assert out.state.dead.tolist() == [True]
    assert out.terminated and not out.truncated


def test_empty_tank_on_own_station_is_stuck_without_can_refuel_without_fuel():
    env, params = fuel_env()
    out = step(env, params, scenario(env, params, taxi_cell=[(1, 3)], fuel=[1]), "south")
    assert cells(out.state.taxi_cell) == [F_STATION]
    assert out.happened() == {Event.STEP, Event.MOVE, Event.STUCK_WITHOUT_FUEL}
    assert out.terminated


def test_can_refuel_without_fuel_survives_on_own_station_and_refuels():
    env, params = fuel_env(can_refuel_without_fuel=True)
    state = scenario(env, params, taxi_cell=[(1, 3)], fuel=[1])
    outs = run(env, params, state, ["south", "north", "refuel", "north"])
    assert outs[0].happened() == {Event.STEP, Event.MOVE}
    assert outs[0].state.fuel.tolist() == [0]
    assert outs[0].state.dead.tolist() == [False]
    assert not outs[0].terminated
    # With the tank empty the taxi cannot move, but it stays alive on the station.
    assert outs[1].happened() == {Event.STEP, Event.MOVE, Event.USE_ENGINE_WHILE_NO_FUEL}
    assert cells(outs[1].state.taxi_cell) == [F_STATION]
    assert outs[1].state.fuel.tolist() == [0]
    assert outs[2].happened() == {Event.STEP, Event.REFUEL}
    assert outs[2].state.fuel.tolist() == [5]
    assert cells(outs[3].state.taxi_cell) == [(1, 3)]
    assert outs[3].state.fuel.tolist() == [4]


def test_can_refuel_without_fuel_does_not_save_a_taxi_on_the_wrong_station():
    env, params = fuel_env(can_refuel_without_fuel=True)
    out = step(env, params, scenario(env, params, taxi_cell=[(1, 0)], fuel=[1]), "north")
    assert cells(out.state.taxi_cell) == [G_STATION]
    assert out.happened() == {Event.STEP, Event.MOVE, Event.STUCK_WITHOUT_FUEL}
    assert out.state.stuck.tolist() == [True]


def test_empty_tank_when_the_objective_is_met_is_not_stuck():
    env, params = fuel_env()
    state = scenario(
        env, params, taxi_cell=[(1, 0)], fuel=[1], passenger_cell=[(1, 0)], passenger_taxi=[0]
    )
    out = step(env, params, state, "dropoff")
    assert out.state.fuel.tolist() == [0]
    assert out.happened() == {Event.STEP, Event.FINAL_DROPOFF, Event.OBJECTIVE}
    assert out.reward.tolist() == [99.0]
    assert out.state.stuck.tolist() == [False]
    assert out.terminated and not out.truncated


# --- engine control ------------------------------------------------------------------------


def test_engine_off_blocks_moves_and_burns_no_fuel():
    env, params = fuel_env()
    actions = ["engine_off", "east", "standby", "engine_off", "pickup"]
    outs = run(env, params, scenario(env, params), actions)
    assert outs[0].happened() == {Event.STEP, Event.TURN_ENGINE_OFF}
    assert outs[0].state.engine_on.tolist() == [False]
    assert outs[1].happened() == {Event.STEP, Event.MOVE, Event.USE_ENGINE_WHILE_OFF}
    assert cells(outs[1].state.taxi_cell) == [(1, 1)]
    assert outs[2].happened() == {Event.STEP, Event.STANDBY_ENGINE_OFF}
    assert outs[3].happened() == {Event.STEP, Event.USE_ENGINE_WHILE_OFF}
    assert outs[4].happened() == {Event.STEP, Event.PICKUP}  # pickup needs no engine
    assert [int(o.state.fuel[0]) for o in outs] == [5] * 5
    assert [o.reward.tolist() for o in outs] == [[-1.0]] * 5


def test_engine_on_again_allows_moves_and_burns_fuel():
    env, params = fuel_env()
    actions = ["engine_off", "engine_on", "engine_on", "east"]
    outs = run(env, params, scenario(env, params), actions)
    assert outs[1].happened() == {Event.STEP, Event.TURN_ENGINE_ON}
    assert outs[1].state.engine_on.tolist() == [True]
    assert outs[2].happened() == {Event.STEP, Event.ENGINE_ALREADY_ON}
    assert outs[3].happened() == {Event.STEP, Event.MOVE}
    assert cells(outs[3].state.taxi_cell) == [(1, 2)]
    assert [int(o.state.fuel[0]) for o in outs] == [5, 4, 3, 2]


def test_engine_off_on_empty_tank_turns_engine_off_at_zero():
    env, params = fuel_env(engine_off_on_empty_tank=True, can_refuel_without_fuel=True)
    state = scenario(env, params, taxi_cell=[(1, 3)], fuel=[1])
    outs = run(env, params, state, ["south", "engine_on", "refuel", "north", "engine_on"])
    assert outs[0].state.engine_on.tolist() == [False]
    assert outs[0].state.fuel.tolist() == [0]
    assert outs[1].happened() == {Event.STEP, Event.USE_ENGINE_WHILE_NO_FUEL}
    assert outs[1].state.engine_on.tolist() == [False]
    assert outs[2].happened() == {Event.STEP, Event.REFUEL}
    assert outs[2].state.fuel.tolist() == [5]
    assert outs[3].happened() == {Event.STEP, Event.MOVE, Event.USE_ENGINE_WHILE_OFF}
    assert outs[4].happened() == {Event.STEP, Event.TURN_ENGINE_ON}
    assert outs[4].state.fuel.tolist() == [4]
    assert not any(o.terminated for o in outs)


def test_without_engine_off_on_empty_tank_the_engine_stays_on_at_zero():
    env, params = fuel_env(can_refuel_without_fuel=True)
    out = step(env, params, scenario(env, params, taxi_cell=[(1, 3)], fuel=[1]), "south")
    assert out.state.fuel.tolist() == [0]
    assert out.state.engine_on.tolist() == [True]


# --- standby -------------------------------------------------------------------------------


def test_standby_keeps_taxi_in_place_and_burns_fuel_with_engine_on():
    env, params = fuel_env()
    state = scenario(env, params, passenger_taxi=[0])
    out = step(env, params, state, "standby")
    assert out.happened() == {Event.STEP, Event.STANDBY_ENGINE_ON}
    assert cells(out.state.taxi_cell) == [(1, 1)]
    assert cells(out.state.passenger_cell) == [(1, 1)]
    assert out.state.fuel.tolist() == [4]
    assert out.reward.tolist() == [-1.0]
