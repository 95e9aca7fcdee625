"""Hand-built scenarios for moves, pickups, dropoffs and the step limit (MAP_A, see conftest).

MAP_A (3 x 4): G at (0, 0); a wall between (0, 1) and (0, 2); X at (2, 2); F at (2, 3).
"""

from __future__ import annotations

from typing import Any

import pytest

from rmgeco.envs.taxi.types import UNLIMITED, Event
from tests.envs.taxi.conftest import cells, env_on, run, scenario, step

# One passenger waiting on the taxi's start cell (1, 1), destination (1, 0).
PINS: dict[str, Any] = {
    "taxi_start_cells": [(1, 1)],
    "passenger_start_cells": [(1, 1)],
    "passenger_destinations": [(1, 0)],
}
# Two passengers: 0 waits at (1, 1) for (1, 0); 1 waits at (0, 3) for (1, 2).
PINS2: dict[str, Any] = {
    "num_passengers": 2,
    "taxi_start_cells": [(1, 1)],
    "passenger_start_cells": [(1, 1), (0, 3)],
    "passenger_destinations": [(1, 0), (1, 2)],
}
MOVED = {Event.STEP, Event.MOVE}
BLOCKED = {Event.STEP, Event.MOVE, Event.HIT_OBSTACLE}


# --- moves ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("start", "action", "end"),
    [
        ((1, 1), "south", (2, 1)),
        ((1, 1), "north", (0, 1)),
        ((1, 1), "east", (1, 2)),
        ((1, 1), "west", (1, 0)),
        ((0, 1), "south", (1, 1)),  # a wall east of (0, 1) does not stop vertical moves
        ((1, 2), "north", (0, 2)),
    ],
)
def test_move_changes_row_and_col_as_documented(start, action, end):
    env, params = env_on(**PINS)
    out = step(env, params, scenario(env, params, taxi_cell=[start]), action)
    assert cells(out.state.taxi_cell) == [end]
    assert out.reward.tolist() == [-1.0]
    assert out.happened() == MOVED
    assert not out.terminated and not out.truncated
    assert int(out.state.fuel[0]) == UNLIMITED


@pytest.mark.parametrize(
    ("start", "action"),
    [
        ((0, 1), "east"),  # wall
        ((0, 2), "west"),  # the same wall from the other side
        ((1, 2), "south"),  # X below
        ((2, 1), "east"),  # X to the east
        ((2, 3), "west"),  # X to the west
        ((0, 0), "north"),  # border
        ((0, 0), "west"),
        ((2, 3), "south"),
        ((0, 3), "east"),
    ],
)
def test_blocked_move_stays_and_gives_hit_obstacle(start, action):
    env, params = env_on(**PINS)
    out = step(env, params, scenario(env, params, taxi_cell=[start]), action)
    assert cells(out.state.taxi_cell) == [start]
    assert out.reward.tolist() == [-1.0]
    assert out.happened() == BLOCKED
    assert not out.terminated


def test_carried_passenger_moves_with_taxi():
    env, params = env_on(**PINS)
    outs = run(env, params, scenario(env, params), ["pickup", "north"])
    assert cells(outs[1].state.passenger_cell) == [(0, 1)]
    assert outs[1].state.passenger_taxi.tolist() == [0]


# --- pickup ---------------------------------------------------------------------------------


def test_generic_pickup_takes_lowest_index_waiting_passenger_first():
    env, params = env_on(**PINS2)
    state = scenario(env, params, passenger_cell=[(1, 1), (1, 1)])
    first, second = run(env, params, state, ["pickup", "pickup"])
    assert first.state.passenger_taxi.tolist() == [0, -1]
    assert first.state.picked_up.tolist() == [True, False]
    assert first.reward.tolist() == [-1.0]
    assert first.happened() == {Event.STEP, Event.PICKUP}
    assert second.state.passenger_taxi.tolist() == [0, 0]


def test_generic_pickup_skips_passengers_not_on_the_cell():
    env, params = env_on(**PINS2)
    state = scenario(env, params, passenger_cell=[(0, 3), (1, 1)])
    out = step(env, params, state, "pickup")
    assert out.state.passenger_taxi.tolist() == [-1, 0]
    assert out.happened() == {Event.STEP, Event.PICKUP}


def test_bad_pickup_when_no_passenger_on_cell():
    env, params = env_on(**PINS2)
    out = step(env, params, scenario(env, params, taxi_cell=[(1, 0)]), "pickup")
    assert out.state.passenger_taxi.tolist() == [-1, -1]
    assert out.state.picked_up.tolist() == [False, False]
    assert out.reward.tolist() == [-1.0]
    assert out.happened() == {Event.STEP, Event.BAD_PICKUP}


def test_bad_pickup_of_an_arrived_passenger():
    env, params = env_on(**PINS2)
    state = scenario(env, params, passenger_cell=[(1, 1), (0, 3)], arrived=[True, False])
    out = step(env, params, state, "pickup")
    assert out.state.passenger_taxi.tolist() == [-1, -1]
    assert out.happened() == {Event.STEP, Event.BAD_PICKUP}


def test_pickup_beyond_max_capacity_is_bad():
    env, params = env_on(**PINS2, max_capacity=1)
    state = scenario(env, params, passenger_cell=[(1, 1), (1, 1)])
    first, second = run(env, params, state, ["pickup", "pickup"])
    assert first.happened() == {Event.STEP, Event.PICKUP}
    assert second.happened() == {Event.STEP, Event.BAD_PICKUP}
    assert second.reward.tolist() == [-1.0]
    assert second.state.passenger_taxi.tolist() == [0, -1]


def test_specific_pickup_takes_only_the_named_passenger():
    env, params = env_on(**PINS2, specify_passenger_pickup=True)
    assert env.action_names()[4:6] == ["pickup0", "pickup1"]
    state = scenario(env, params, passenger_cell=[(1, 1), (1, 1)])
    outs = run(env, params, state, ["pickup1", "pickup1", "pickup0"])
    assert outs[0].state.passenger_taxi.tolist() == [-1, 0]
    assert outs[0].happened() == {Event.STEP, Event.PICKUP}
    assert outs[1].happened() == {Event.STEP, Event.BAD_PICKUP}  # already aboard
    assert outs[2].state.passenger_taxi.tolist() == [0, 0]


def test_specific_pickup_of_a_passenger_elsewhere_is_bad():
    env, params = env_on(**PINS2, specify_passenger_pickup=True)
    out = step(env, params, scenario(env, params), "pickup1")  # passenger 1 is at (0, 3)
    assert out.state.passenger_taxi.tolist() == [-1, -1]
    assert out.happened() == {Event.STEP, Event.BAD_PICKUP}


def test_pickup_order_refuses_a_later_passenger_first():
    env, params = env_on(**PINS2, specify_passenger_pickup=True, pickup_order=[0, 1])
    state = scenario(env, params, passenger_cell=[(1, 1), (1, 1)])
    outs = run(env, params, state, ["pickup1", "pickup0", "pickup1"])
    assert outs[0].happened() == {Event.STEP, Event.BAD_PICKUP}
    assert outs[0].state.passenger_taxi.tolist() == [-1, -1]
    assert outs[1].state.passenger_taxi.tolist() == [0, -1]
    assert outs[2].happened() == {Event.STEP, Event.PICKUP}
    assert outs[2].state.passenger_taxi.tolist() == [0, 0]


def test_pickup_order_generic_pickup_skips_held_back_passenger():
    env, params = env_on(**PINS2, pickup_order=[0, 1])
    state = scenario(env, params, passenger_cell=[(0, 3), (1, 1)])
    out = step(env, params, state, "pickup")
    assert out.happened() == {Event.STEP, Event.BAD_PICKUP}
    assert out.state.passenger_taxi.tolist() == [-1, -1]


def test_pickup_only_objective_pays_99_and_terminates():
    env, params = env_on(**PINS, pickup_only=True)
    assert "dropoff" not in env.action_names()
    out = step(env, params, scenario(env, params), "pickup")
    assert out.reward.tolist() == [99.0]
    assert out.happened() == {Event.STEP, Event.PICKUP, Event.OBJECTIVE}
    assert out.terminated and not out.truncated
    assert out.state.picked_up.tolist() == [True]


# --- dropoff --------------------------------------------------------------------------------


def test_final_dropoff_pays_99_and_terminates():
    env, params = env_on(**PINS)
    outs = run(env, params, scenario(env, params), ["pickup", "west", "dropoff"])
    assert [o.reward.tolist() for o in outs] == [[-1.0], [-1.0], [99.0]]
    last = outs[-1]
    assert last.happened() == {Event.STEP, Event.FINAL_DROPOFF, Event.OBJECTIVE}
    assert last.state.arrived.tolist() == [True]
    assert last.state.passenger_taxi.tolist() == [-1]
    assert cells(last.state.passenger_cell) == [(1, 0)]
    assert last.terminated and not last.truncated
    assert not outs[1].terminated


def test_final_dropoff_terminates_only_when_every_passenger_arrived():
    env, params = env_on(**PINS2)
    state = scenario(
        env, params, passenger_cell=[(1, 1), (1, 1)], passenger_taxi=[0, 0], picked_up=[1, 1]
    )
    outs = run(env, params, state, ["west", "dropoff", "east", "east", "dropoff"])
    assert outs[1].happened() == {Event.STEP, Event.FINAL_DROPOFF}
    assert outs[1].reward.tolist() == [99.0]
    assert outs[1].state.arrived.tolist() == [True, False]
    assert not outs[1].terminated
    assert outs[4].happened() == {Event.STEP, Event.FINAL_DROPOFF, Event.OBJECTIVE}
    assert outs[4].terminated
    assert cells(outs[4].state.passenger_cell) == [(1, 0), (1, 2)]


def test_generic_dropoff_prefers_a_passenger_at_its_destination():
    env, params = env_on(**PINS2)
    state = scenario(
        env,
        params,
        taxi_cell=[(1, 2)],
        passenger_cell=[(1, 2), (1, 2)],
        passenger_taxi=[0, 0],
        picked_up=[1, 1],
    )
    out = step(env, params, state, "dropoff")
    assert out.happened() == {Event.STEP, Event.FINAL_DROPOFF}
    assert out.state.passenger_taxi.tolist() == [0, -1]
    assert out.state.arrived.tolist() == [False, True]


def test_intermediate_dropoff_leaves_passenger_who_can_be_picked_up_again():
    env, params = env_on(**PINS)
    actions = ["pickup", "east", "dropoff", "west", "east", "pickup", "west", "west", "dropoff"]
    outs = run(env, params, scenario(env, params), actions)
    drop = outs[2]
    assert drop.happened() == {Event.STEP, Event.INTERMEDIATE_DROPOFF}
    assert drop.reward.tolist() == [-1.0]
    assert drop.state.passenger_taxi.tolist() == [-1]
    assert drop.state.arrived.tolist() == [False]
    assert drop.state.picked_up.tolist() == [True]
    assert not drop.terminated
    assert cells(outs[3].state.passenger_cell) == [(1, 2)]  # stays while the taxi leaves
    assert cells(outs[3].state.taxi_cell) == [(1, 1)]
    assert outs[5].happened() == {Event.STEP, Event.PICKUP}
    assert outs[8].happened() == {Event.STEP, Event.FINAL_DROPOFF, Event.OBJECTIVE}
    assert outs[8].terminated


def test_no_intermediate_dropoff_refuses_and_keeps_passenger_aboard():
    env, params = env_on(**PINS, no_intermediate_dropoff=True)
    outs = run(env, params, scenario(env, params), ["pickup", "east", "dropoff"])
    assert outs[2].happened() == {Event.STEP, Event.BAD_DROPOFF}
    assert outs[2].reward.tolist() == [-1.0]
    assert outs[2].state.passenger_taxi.tolist() == [0]


def test_no_intermediate_dropoff_still_allows_final_dropoff():
    env, params = env_on(**PINS, no_intermediate_dropoff=True)
    outs = run(env, params, scenario(env, params), ["pickup", "west", "dropoff"])
    assert outs[2].happened() == {Event.STEP, Event.FINAL_DROPOFF, Event.OBJECTIVE}
    assert outs[2].reward.tolist() == [99.0]


@pytest.mark.parametrize(
    ("path", "distance"), [(["east"], 2), (["east", "north"], 3), (["south"], 2)]
)
def test_intermediate_dropoff_reward_by_distance_is_minus_manhattan_distance(path, distance):
    # An entry for intermediate_dropoff in the table is replaced by the distance, not added.
    env, params = env_on(
        **PINS,
        intermediate_dropoff_reward_by_distance=True,
        reward_table={"intermediate_dropoff": -7.0},
    )
    outs = run(env, params, scenario(env, params), ["pickup", *path, "dropoff"])
    assert outs[-1].happened() == {Event.STEP, Event.INTERMEDIATE_DROPOFF}
    assert outs[-1].reward.tolist() == [-1.0 - distance]


def test_intermediate_dropoff_uses_table_reward_without_by_distance():
    env, params = env_on(**PINS, reward_table={"intermediate_dropoff": -7.0})
    outs = run(env, params, scenario(env, params), ["pickup", "east", "dropoff"])
    assert outs[-1].reward.tolist() == [-8.0]


def test_bad_dropoff_with_empty_taxi():
    env, params = env_on(**PINS)
    out = step(env, params, scenario(env, params), "dropoff")
    assert out.happened() == {Event.STEP, Event.BAD_DROPOFF}
    assert out.reward.tolist() == [-1.0]
    assert out.state.passenger_taxi.tolist() == [-1]


def _both_aboard(env, params, cell):
    return scenario(
        env,
        params,
        taxi_cell=[cell],
        passenger_cell=[cell, cell],
        passenger_taxi=[0, 0],
        picked_up=[1, 1],
    )


def test_specific_dropoff_drops_only_the_named_passenger():
    env, params = env_on(**PINS2, specify_passenger_dropoff=True)
    assert env.action_names()[5:7] == ["dropoff0", "dropoff1"]
    # At passenger 1's destination: dropoff0 is intermediate, dropoff1 final.
    outs = run(env, params, _both_aboard(env, params, (1, 2)), ["dropoff0", "dropoff1"])
    assert outs[0].happened() == {Event.STEP, Event.INTERMEDIATE_DROPOFF}
    assert outs[0].state.passenger_taxi.tolist() == [-1, 0]
    assert outs[1].happened() == {Event.STEP, Event.FINAL_DROPOFF}
    assert outs[1].reward.tolist() == [99.0]
    assert outs[1].state.arrived.tolist() == [False, True]


def test_specific_dropoff_of_a_passenger_not_aboard_is_bad():
    env, params = env_on(**PINS2, specify_passenger_dropoff=True)
    state = scenario(env, params, passenger_cell=[(1, 1), (0, 3)], passenger_taxi=[0, -1])
    out = step(env, params, state, "dropoff1")
    assert out.happened() == {Event.STEP, Event.BAD_DROPOFF}
    assert out.state.passenger_taxi.tolist() == [0, -1]


def test_dropoff_order_refuses_a_later_passenger_at_its_destination():
    env, params = env_on(**PINS2, dropoff_order=[0, 1])
    # At passenger 1's destination (1, 2) first: refused; then 0 at (1, 0), then 1.
    actions = ["dropoff", "west", "west", "dropoff", "east", "east", "dropoff"]
    outs = run(env, params, _both_aboard(env, params, (1, 2)), actions)
    assert outs[0].happened() == {Event.STEP, Event.BAD_DROPOFF}
    assert outs[0].state.passenger_taxi.tolist() == [0, 0]
    assert outs[3].happened() == {Event.STEP, Event.FINAL_DROPOFF}
    assert outs[3].state.arrived.tolist() == [True, False]
    assert outs[6].happened() == {Event.STEP, Event.FINAL_DROPOFF, Event.OBJECTIVE}
    assert outs[6].terminated


def test_specific_dropoff_order_refuses_the_later_passenger():
    env, params = env_on(**PINS2, specify_passenger_dropoff=True, dropoff_order=[1, 0])
    state = _both_aboard(env, params, (1, 0))
    outs = run(env, params, state, ["dropoff0", "east", "east", "dropoff1"])
    assert outs[0].happened() == {Event.STEP, Event.BAD_DROPOFF}
    assert outs[0].state.passenger_taxi.tolist() == [0, 0]
    assert outs[3].happened() == {Event.STEP, Event.FINAL_DROPOFF}
    assert outs[3].state.arrived.tolist() == [False, True]


def test_generic_dropoff_order_picks_the_allowed_passenger_at_a_shared_destination():
    env, params = env_on(**PINS2, dropoff_order=[1, 0])
    state = scenario(
        env,
        params,
        taxi_cell=[(1, 0)],
        passenger_cell=[(1, 0), (1, 0)],
        passenger_destination=[(1, 0), (1, 0)],
        passenger_taxi=[0, 0],
        picked_up=[1, 1],
    )
    first, second = run(env, params, state, ["dropoff", "dropoff"])
    assert first.happened() == {Event.STEP, Event.FINAL_DROPOFF}
    assert first.state.arrived.tolist() == [False, True]
    assert second.happened() == {Event.STEP, Event.FINAL_DROPOFF, Event.OBJECTIVE}
    assert second.terminated


# --- max_steps ------------------------------------------------------------------------------


def test_reaching_max_steps_truncates_not_terminates():
    env, params = env_on(**PINS, max_steps=3)
    outs = run(env, params, scenario(env, params), ["west", "west", "east"])
    assert [(o.terminated, o.truncated) for o in outs] == [(False, False)] * 2 + [(False, True)]
    assert outs[2].happened() == {Event.STEP, Event.MOVE, Event.OUT_OF_TIME}
    assert outs[2].reward.tolist() == [-1.0]
    assert outs[2].state.out_of_time.tolist() == [True]
    assert outs[2].state.steps.tolist() == [3]


def test_objective_on_the_last_step_terminates_not_truncates():
    env, params = env_on(**PINS, max_steps=3)
    outs = run(env, params, scenario(env, params), ["pickup", "west", "dropoff"])
    assert outs[2].terminated and not outs[2].truncated
    assert outs[2].happened() == {Event.STEP, Event.FINAL_DROPOFF, Event.OBJECTIVE}
    assert outs[2].reward.tolist() == [99.0]
    assert outs[2].state.out_of_time.tolist() == [False]


# --- reward table ---------------------------------------------------------------------------


def test_reward_table_overrides_single_events():
    env, params = env_on(**PINS, reward_table={"step": -2.0, "hit_obstacle": -5.0, "move": 0.5})
    outs = run(env, params, scenario(env, params, taxi_cell=[(0, 1)]), ["east", "south"])
    assert outs[0].reward.tolist() == [-6.5]
    assert outs[1].reward.tolist() == [-1.5]


def test_reward_table_unknown_event_raises_listing_allowed_names():
    with pytest.raises(ValueError, match="unknown event 'teleport'") as error:
        env_on(**PINS, reward_table={"teleport": 1.0})
    for name in ("step", "hit_obstacle", "final_dropoff", "stuck_without_fuel"):
        assert name in str(error.value)
