"""Several taxis (dead taxis, collisions, fumbles), stochastic actions and reset (MAP_A).

MAP_A (3 x 4): G at (0, 0); a wall between (0, 1) and (0, 2); X at (2, 2); F at (2, 3).
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.envs.taxi.multi_taxi import MultiTaxi
from rmgeco.envs.taxi.types import Event
from tests.envs.taxi.conftest import RESET, action_ids, cells, env_on, run, scenario, step

TWO: dict[str, Any] = {
    "num_taxis": 2,
    "taxi_start_cells": [(1, 0), (1, 2)],
    "passenger_start_cells": [(1, 0)],
    "passenger_destinations": [(0, 3)],
}
MOVED = {Event.STEP, Event.MOVE}
CRASHED = {Event.STEP, Event.MOVE, Event.COLLISION}


def two_taxis(**options):
    return env_on(**{**TWO, **options})


# --- dead taxis and collisions -------------------------------------------------------------


def test_dead_taxi_gets_dead_reward_and_does_not_move():
    env, params = two_taxis(can_collide=True, max_steps=[1, math.inf])
    outs = run(env, params, scenario(env, params), [("north", "north")] + [("east", "south")] * 2)
    assert outs[0].happened(0) == {Event.STEP, Event.MOVE, Event.OUT_OF_TIME}
    assert outs[0].state.dead.tolist() == [True, False]
    assert not outs[0].terminated and not outs[0].truncated
    for out in outs[1:]:
        assert out.happened(0) == {Event.DEAD}
        assert out.reward.tolist() == [-1.0, -1.0]
        assert cells(out.state.taxi_cell)[0] == (0, 0)
        assert out.state.steps.tolist()[0] == 1
    assert cells(outs[1].state.taxi_cell)[1] == (1, 2)
    assert outs[1].happened(1) == MOVED
    assert outs[2].happened(1) == {Event.STEP, Event.MOVE, Event.HIT_OBSTACLE}  # X at (2, 2)
    assert cells(outs[2].state.taxi_cell) == [(0, 0), (1, 2)]


def test_all_taxis_out_of_time_truncates():
    env, params = two_taxis(can_collide=True, max_steps=[1, 2])
    outs = run(env, params, scenario(env, params), [("north", "north")] * 2)
    assert (outs[0].terminated, outs[0].truncated) == (False, False)
    assert (outs[1].terminated, outs[1].truncated) == (False, True)
    assert outs[1].happened(0) == {Event.DEAD}
    assert outs[1].happened(1) == {Event.STEP, Event.MOVE, Event.HIT_OBSTACLE, Event.OUT_OF_TIME}


def test_collision_on_one_cell_kills_both_and_terminates():
    env, params = two_taxis(can_collide=True)
    out = step(env, params, scenario(env, params), ("east", "west"))
    assert cells(out.state.taxi_cell) == [(1, 1), (1, 1)]
    assert out.happened(0) == out.happened(1) == CRASHED
    assert out.reward.tolist() == [-101.0, -101.0]
    assert out.state.collided.tolist() == [True, True]
    assert out.terminated and not out.truncated


def test_collision_by_swapping_cells_kills_both():
    env, params = two_taxis(can_collide=True)
    state = scenario(env, params, taxi_cell=[(1, 0), (1, 1)])
    out = step(env, params, state, ("east", "west"))
    assert cells(out.state.taxi_cell) == [(1, 1), (1, 0)]
    assert out.happened(0) == out.happened(1) == CRASHED
    assert out.reward.tolist() == [-101.0, -101.0]
    assert out.terminated


def test_moving_onto_a_standing_taxi_collides_both():
    env, params = two_taxis(can_collide=True)
    state = scenario(env, params, taxi_cell=[(1, 0), (1, 1)])
    out = step(env, params, state, ("east", "pickup"))
    assert out.happened(0) == CRASHED
    assert out.happened(1) == {Event.STEP, Event.BAD_PICKUP, Event.COLLISION}
    assert out.reward.tolist() == [-101.0, -101.0]


@pytest.mark.parametrize("can_collide", [False, [True, False]])
def test_taxis_without_can_collide_pass_through_each_other(can_collide):
    env, params = two_taxis(can_collide=can_collide)
    outs = run(env, params, scenario(env, params), [("east", "west"), ("east", "west")])
    assert cells(outs[0].state.taxi_cell) == [(1, 1), (1, 1)]
    assert cells(outs[1].state.taxi_cell) == [(1, 2), (1, 0)]  # swap back past each other
    for out in outs:
        assert out.happened(0) == out.happened(1) == MOVED
        assert out.reward.tolist() == [-1.0, -1.0]
        assert not out.terminated
    assert outs[1].state.collided.tolist() == [False, False]


def test_two_taxis_picking_up_one_passenger_the_lower_index_wins():
    env, params = two_taxis()
    state = scenario(env, params, taxi_cell=[(1, 0), (1, 0)])
    out = step(env, params, state, ("pickup", "pickup"))
    assert out.happened(0) == {Event.STEP, Event.PICKUP}
    assert out.happened(1) == {Event.STEP, Event.BAD_PICKUP}
    assert out.state.passenger_taxi.tolist() == [0]


@pytest.mark.parametrize(("fumble", "taxi_after"), [(True, -1), (False, 0)])
def test_passenger_fumble_drops_a_dead_taxis_passengers_on_its_cell(fumble, taxi_after):
    env, params = two_taxis(can_collide=True, passenger_fumble=fumble)
    state = scenario(env, params, passenger_taxi=[0], picked_up=[True])
    out = step(env, params, state, ("east", "west"))
    assert out.state.collided.tolist() == [True, True]
    assert out.state.passenger_taxi.tolist() == [taxi_after]
    assert cells(out.state.passenger_cell) == [(1, 1)]
    assert out.state.arrived.tolist() == [False]


def test_reward_table_per_taxi():
    env, params = two_taxis(reward_table=[{"step": -3.0}, {"move": 1.0, "bad_pickup": -10.0}])
    out = step(env, params, scenario(env, params), ("east", "pickup"))
    assert out.reward.tolist() == [-3.0, -11.0]
    out = step(env, params, scenario(env, params), ("pickup", "west"))
    assert out.reward.tolist() == [-3.0, 0.0]


def test_reward_table_per_taxi_list_must_match_num_taxis():
    with pytest.raises(ValueError, match="reward_table: got 3 values for 2 taxis"):
        two_taxis(reward_table=[{}, {}, {}])


# --- stochastic actions --------------------------------------------------------------------

NOISE = {"north": {"north": 0.75, "west": 0.25}}


@cache
def _batched_step(env: MultiTaxi):
    return jax.jit(
        jax.vmap(lambda key, state, actions, params: env.step(key, state, actions, params)[1:])
    )


def test_stochastic_actions_follow_the_given_probabilities():
    env, params = env_on(
        stochastic_actions=NOISE, taxi_start_cells=[(1, 1)], passenger_start_cells=[(0, 3)]
    )
    num = 4000
    keys = jax.random.split(jax.random.key(7), num)
    state = scenario(env, params)
    batch = jax.tree.map(lambda x: jnp.broadcast_to(x, (num, *x.shape)), state)
    batch_params = jax.tree.map(lambda x: jnp.broadcast_to(x, (num, *x.shape)), params)
    for desired, expected in [("north", {"north": 0.75, "west": 0.25}), ("south", {"south": 1.0})]:
        actions = jnp.broadcast_to(action_ids(env, desired), (num, 1))
        new_state, _, _, _, info = _batched_step(env)(keys, batch, actions, batch_params)
        performed = np.asarray(info["performed_action"])[:, 0]
        assert (np.asarray(info["desired_action"]) == env.action_names().index(desired)).all()
        names = env.action_names()
        for name, probability in expected.items():
            share = (performed == names.index(name)).mean()
            assert abs(share - probability) < 0.03, (desired, name, share)
        assert set(performed.tolist()) == {names.index(n) for n in expected}
        # The taxi really performed the drawn action.
        end = {"north": (0, 1), "west": (1, 0), "south": (2, 1)}
        got = np.asarray(new_state.taxi_cell)[:, 0]
        want = np.asarray([end[names[a]] for a in performed])
        assert (got == want).all()


def test_deterministic_env_reports_performed_equal_to_desired():
    env, params = env_on(taxi_start_cells=[(1, 1)], passenger_start_cells=[(0, 3)])
    out = step(env, params, scenario(env, params), "north")
    assert out.info["performed_action"].tolist() == out.info["desired_action"].tolist() == [1]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"north": {"north": 0.7, "west": 0.2}}, r"stochastic_actions\['north'\].*sum to 1"),
        ({"north": {"north": 1.2, "west": -0.2}}, r"must be >= 0"),
        ({"fly": {"north": 1.0}}, r"unknown action 'fly'"),
        ({"north": {"teleport": 1.0}}, r"unknown action 'teleport'.*south, north"),
        ({"north": {"standby": 1.0}}, r"unknown action 'standby'"),  # standby not enabled
    ],
)
def test_invalid_stochastic_actions_raise_value_error(spec, message):
    with pytest.raises(ValueError, match=message):
        env_on(stochastic_actions=spec)


# --- reset ---------------------------------------------------------------------------------


@cache
def _batched_reset(env: MultiTaxi):
    return jax.jit(jax.vmap(lambda key, params: env.reset(key, params)[1], in_axes=(0, None)))


def _many_resets(env, params, num=300):
    states = _batched_reset(env)(jax.random.split(jax.random.key(3), num), params)
    return jax.tree.map(np.asarray, states)


def hourglass_env():
    """HOURGLASS (7 x 12, with X cells), three taxis and three passengers, all random."""
    return env_on("HOURGLASS", num_taxis=3, num_passengers=3)


def test_reset_uses_pinned_cells():
    env, params = env_on(
        num_passengers=2,
        taxi_start_cells=[(2, 3)],
        passenger_start_cells=[(0, 0), (1, 2)],
        passenger_destinations=[(0, 3), (2, 0)],
        max_fuel=4,
    )
    for seed in range(3):
        _, state = RESET(env, jax.random.key(seed), params)
        assert cells(state.taxi_cell) == [(2, 3)]
        assert cells(state.passenger_cell) == [(0, 0), (1, 2)]
        assert cells(state.passenger_destination) == [(0, 3), (2, 0)]
        assert state.fuel.tolist() == [4]
        assert state.engine_on.tolist() == [True]
        assert state.passenger_taxi.tolist() == [-1, -1]
        assert state.arrived.tolist() == state.picked_up.tolist() == [False, False]
        assert state.steps.tolist() == [0] and int(state.time) == 0


def test_random_reset_cells_are_free_and_distinct():
    env, params = hourglass_env()
    states = _many_resets(env, params)
    blocked = np.asarray(params.blocked)
    for group in (states.taxi_cell, states.passenger_cell, states.passenger_destination):
        assert not blocked[group[..., 0], group[..., 1]].any()
        flat = group[..., 0] * 100 + group[..., 1]  # int[N, K]
        assert all(len(set(row)) == len(row) for row in flat.tolist())
    assert (states.passenger_cell != states.passenger_destination).any(axis=-1).all()
    # Random cells spread over the free cells (not a constant draw).
    assert len({tuple(c) for c in states.taxi_cell[:, 0].tolist()}) > 20


def test_random_reset_avoids_pinned_cells_of_the_same_kind():
    env, params = env_on(
        num_taxis=2,
        num_passengers=2,
        taxi_start_cells=[(1, 1), None],
        passenger_start_cells=[None, (0, 3)],
        passenger_destinations=[(2, 0), None],
    )
    states = _many_resets(env, params)
    assert (states.taxi_cell[:, 0] == (1, 1)).all()
    assert (states.taxi_cell[:, 1] != (1, 1)).any(axis=-1).all()
    assert (states.passenger_cell[:, 1] == (0, 3)).all()
    assert (states.passenger_cell[:, 0] != (0, 3)).any(axis=-1).all()
    assert (states.passenger_destination[:, 0] == (2, 0)).all()
    assert (states.passenger_destination[:, 1] != (2, 0)).any(axis=-1).all()


@pytest.mark.parametrize(("can_collide", "distinct"), [(True, True), (False, False)])
def test_collidable_taxis_start_distinct_even_without_distinct_taxi_starts(can_collide, distinct):
    env, params = env_on(num_taxis=2, distinct_taxi_starts=False, can_collide=can_collide)
    states = _many_resets(env, params)
    repeats = (states.taxi_cell[:, 0] == states.taxi_cell[:, 1]).all(axis=-1)
    assert not repeats.any() if distinct else repeats.any()


def test_destination_never_equals_start_with_either_pinned():
    env, params = env_on(passenger_destinations=[(1, 1)])
    states = _many_resets(env, params)
    assert (states.passenger_destination[:, 0] == (1, 1)).all()
    assert (states.passenger_cell[:, 0] != (1, 1)).any(axis=-1).all()
    env, params = env_on(passenger_start_cells=[(1, 1)])
    states = _many_resets(env, params)
    assert (states.passenger_cell[:, 0] == (1, 1)).all()
    assert (states.passenger_destination[:, 0] != (1, 1)).any(axis=-1).all()


def test_seeded_reset_is_reproducible_and_keys_differ():
    env, params = hourglass_env()
    same = [RESET(env, jax.random.key(11), params)[1] for _ in range(2)]
    for a, b in zip(jax.tree.leaves(same[0]), jax.tree.leaves(same[1]), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    others = [RESET(env, jax.random.key(seed), params)[1] for seed in (12, 13)]
    for other in others:
        leaves = zip(jax.tree.leaves(other), jax.tree.leaves(same[0]), strict=True)
        assert not all(np.array_equal(np.asarray(a), np.asarray(b)) for a, b in leaves)
