"""Exact optimal returns on hand-counted cases; optimal plans replayed in the env."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from rmgeco.envs.taxi.multi_taxi import MultiTaxi, make_env
from rmgeco.envs.taxi.optimum import optimal_return
from rmgeco.envs.taxi.settings import get_setting

STEP = jax.jit(MultiTaxi.step, static_argnums=0)
NO_OBS_GN = {"domain_map": "SMALL_NO_OBS_MAP", "pickup_only": True, "max_steps": 100}
PINNED = {"passenger_start_cells": [(0, 0)], "passenger_destinations": [(3, 3)]}


def _replay(options: dict, start, plan) -> tuple[float, bool]:
    """Total reward and terminated flag of a plan run in the env from a pinned start."""
    env, params = make_env(**{**options, "taxi_start_cells": [start]})
    _, state = env.reset(jax.random.key(0), params)
    total, terminated = 0.0, False
    for action in plan:
        _, state, reward, term, trunc, _ = STEP(env, jax.random.key(1), state, action, params)
        total += float(reward[0])
        terminated = bool(term)
        if term or trunc:
            break
    return total, terminated


def test_gn_two_moves_and_a_pickup():
    result = optimal_return(
        {**NO_OBS_GN, "passenger_start_cells": [(0, 0)], "taxi_start_cells": [(0, 2)]}
    )
    assert result.per_start == {(0, 2): 97.0}
    assert result.mean == result.worst == 97.0
    assert result.plans[(0, 2)] == (3, 3, 4)  # west, west, pickup


def test_gn_random_start_mean_and_worst():
    result = optimal_return({**NO_OBS_GN, "passenger_start_cells": [(0, 0)]})
    assert len(result.per_start) == 25
    assert result.per_start[(0, 0)] == 99.0  # already on the passenger: one pickup
    assert result.per_start[(4, 3)] == 92.0  # 7 moves + pickup
    # Sum of (row + col) over the 5 x 5 cells is 100: mean 99 - 100 / 25.
    assert result.mean == pytest.approx(95.0)
    assert result.worst == 91.0  # from (4, 4)


def test_gn_wall_detours_on_the_paper_map():
    options = {**get_setting("gn").env_options, "passenger_start_cells": [(3, 1)]}
    result = optimal_return(options)
    assert result.per_start[(3, 0)] == 96.0  # walled east: north, east, south, pickup
    assert result.per_start[(3, 2)] == 94.0  # around (2, 2), walled both sides: 5 moves
    assert result.per_start[(2, 1)] == 98.0


def test_max_steps_cuts_the_episode():
    options = {**NO_OBS_GN, "passenger_start_cells": [(0, 0)], "taxi_start_cells": [(0, 2)]}
    assert optimal_return({**options, "max_steps": 3}).mean == 97.0
    assert optimal_return({**options, "max_steps": 2}).mean == -2.0


def test_pd_pickup_moves_and_dropoff():
    pins = {"passenger_start_cells": [(0, 0)], "passenger_destinations": [(0, 3)]}
    result = optimal_return({**get_setting("pd").env_options, **pins, "taxi_start_cells": [(0, 0)]})
    # pickup, 5 moves around the wall between (0, 1) and (0, 2), dropoff.
    assert result.mean == 93.0


def test_ap_picks_every_apple():
    options = {**NO_OBS_GN, "num_passengers": 3, "taxi_start_cells": [(0, 0)]}
    options["passenger_start_cells"] = [(0, 0), (0, 1), (0, 2)]
    assert optimal_return(options).mean == 3 * 100 - 5  # 3 pickups and 2 moves


def test_pdfc_refuel_when_the_tank_is_one_short():
    base = {**get_setting("pdfc").env_options, **PINNED, "taxi_start_cells": [(0, 0)]}
    # pickup, 6 moves, dropoff: 8 actions; the 8th empties a tank of 8 as the task ends.
    assert optimal_return({**base, "max_fuel": 8}).mean == 92.0
    # A tank of 7 needs one refuel at (1, 1), on the way: 9 actions.
    assert optimal_return({**base, "max_fuel": 7}).mean == 91.0
    # Far from the station with 2 units: two steps, then stranded (-100).
    stranded = {**base, "max_fuel": 2, "taxi_start_cells": [(3, 3)]}
    assert optimal_return(stranded).mean == -102.0


@pytest.mark.parametrize("setting", ["gn", "pdfc"])
def test_plans_replayed_in_the_env_earn_the_optimum(setting):
    options = {**get_setting(setting).env_options, **PINNED, "max_fuel": 7}
    if setting == "gn":
        options = {**get_setting("gn").env_options, "passenger_start_cells": [(3, 1)]}
    result = optimal_return(options)
    for start in [(0, 0), (3, 2), (2, 3)]:
        total, terminated = _replay(options, start, result.plans[start])
        assert total == result.per_start[start]
        assert terminated
    assert result.worst == min(result.per_start.values())
    assert result.mean == pytest.approx(np.mean(list(result.per_start.values())))


def test_unsupported_contexts_are_refused():
    with pytest.raises(ValueError, match="random passenger cells"):
        optimal_return("gn")
    with pytest.raises(ValueError, match="intermediate dropoffs"):
        optimal_return(
            {**get_setting("pd").env_options, **PINNED, "no_intermediate_dropoff": False}
        )
