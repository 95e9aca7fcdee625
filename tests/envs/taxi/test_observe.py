"""Observations: the symbolic layout and values, bounds, image and field-of-view windows."""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.envs.taxi import AutoReset, MultiTaxi, make_env
from rmgeco.envs.taxi.observe import symbolic_bounds

GN_LAYOUT = [
    "taxi_row",
    "taxi_col",
    "taxi_is_dead",
    "passenger0_row",
    "passenger0_col",
    "passenger0_picked_up",
]
SOUTH, NORTH, EAST, WEST, PICKUP, DROPOFF = range(6)


@functools.cache
def _jitted(env: MultiTaxi) -> tuple[Any, Any]:
    """One jitted reset and step per static config, shared by the tests of this file."""
    return jax.jit(env.reset), jax.jit(env.step)


def _reset(env: MultiTaxi, params: Any, seed: int = 0) -> tuple[Any, Any]:
    return _jitted(env)[0](jax.random.key(seed), params)


def _step(env: MultiTaxi, state: Any, actions: Any, params: Any, seed: int = 0) -> tuple:
    actions = jnp.asarray(actions, dtype=jnp.int32)
    return _jitted(env)[1](jax.random.key(seed), state, actions, params)


def _gn(**kwargs: Any) -> tuple[MultiTaxi, Any]:
    options: dict[str, Any] = {"domain_map": "SMALL_4X4_RMGECO", "pickup_only": True}
    return make_env(**{**options, "max_steps": 100, **kwargs})


# ---------------------------------------------------------------- symbolic layout


def test_grid_navigation_layout_has_the_six_values_of_the_paper() -> None:
    env, _ = _gn()
    assert env.observation_meanings() == GN_LAYOUT
    low, high = symbolic_bounds(env.config, max_fuel=0)
    np.testing.assert_array_equal(low, [0] * 6)
    np.testing.assert_array_equal(high, [3, 3, 1, 3, 3, 1])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_grid_navigation_values_match_the_state(seed: int) -> None:
    env, params = _gn()
    obs, state = _reset(env, params, seed)
    assert obs.shape == (1, 6) and obs.dtype == jnp.int32
    taxi, passenger = np.asarray(state.taxi_cell[0]), np.asarray(state.passenger_cell[0])
    np.testing.assert_array_equal(obs[0], [*taxi, 0, *passenger, 0])


def test_grid_navigation_picked_up_and_is_dead_flags() -> None:
    env, params = _gn(taxi_start_cells=[(1, 1)], passenger_start_cells=[(1, 1)])
    obs, state = _reset(env, params)
    np.testing.assert_array_equal(obs[0], [1, 1, 0, 1, 1, 0])
    obs, state, reward, terminated, *_ = _step(env, state, [PICKUP], params)
    np.testing.assert_array_equal(obs[0], [1, 1, 0, 1, 1, 1])
    assert float(reward[0]) == 99.0 and bool(terminated)

    # Same static config (so the same compiled step), but a 2-step limit: the taxi dies.
    _, short = _gn(max_steps=2, taxi_start_cells=[(0, 0)], passenger_start_cells=[(3, 3)])
    obs, state = _reset(env, short)
    obs, state, *_ = _step(env, state, [NORTH], short)
    np.testing.assert_array_equal(obs[0], [0, 0, 0, 3, 3, 0])
    obs, state, *_ = _step(env, state, [SOUTH], short)
    np.testing.assert_array_equal(obs[0], [1, 0, 1, 3, 3, 0])


def test_without_passenger_cells_the_entries_are_left_out() -> None:
    env, params = _gn(observe_passenger_cells=False, passenger_start_cells=[(2, 3)])
    assert env.observation_meanings() == [
        "taxi_row",
        "taxi_col",
        "taxi_is_dead",
        "passenger0_picked_up",
    ]
    obs, state = _reset(env, params)
    assert obs.shape == (1, 4)
    np.testing.assert_array_equal(obs[0], [*np.asarray(state.taxi_cell[0]), 0, 0])
    low, high = symbolic_bounds(env.config, max_fuel=0)
    np.testing.assert_array_equal(high, [3, 3, 1, 1])
    assert low.shape == (4,)


def test_pickup_only_never_observes_destinations() -> None:
    env, _ = _gn(observe_destinations=False)
    assert env.observation_meanings() == GN_LAYOUT


def _delivery(**kwargs: Any) -> tuple[MultiTaxi, Any]:
    return make_env(
        domain_map="SMALL_NO_OBS_MAP",
        taxi_start_cells=[(0, 0)],
        passenger_start_cells=[(2, 3)],
        passenger_destinations=[(4, 1)],
        **kwargs,
    )


def test_full_delivery_layout_and_values() -> None:
    env, params = _delivery()
    assert env.observation_meanings() == [
        "taxi_row",
        "taxi_col",
        "passenger0_row",
        "passenger0_col",
        "passenger0_destination_row",
        "passenger0_destination_col",
        "passenger0_arrived",
        "passenger0_in_taxi0",
    ]
    obs, _ = _reset(env, params)
    np.testing.assert_array_equal(obs, [[0, 0, 2, 3, 4, 1, 0, 0]])


def test_without_destinations_the_entries_are_left_out() -> None:
    env, params = _delivery(observe_destinations=False)
    assert env.observation_meanings() == [
        "taxi_row",
        "taxi_col",
        "passenger0_row",
        "passenger0_col",
        "passenger0_arrived",
        "passenger0_in_taxi0",
    ]
    obs, _ = _reset(env, params)
    np.testing.assert_array_equal(obs, [[0, 0, 2, 3, 0, 0]])

    env, params = _delivery(observe_destinations=False, observe_passenger_cells=False)
    assert env.observation_meanings() == [
        "taxi_row",
        "taxi_col",
        "passenger0_arrived",
        "passenger0_in_taxi0",
    ]
    obs, _ = _reset(env, params)
    np.testing.assert_array_equal(obs, [[0, 0, 0, 0]])


def test_fuel_and_engine_fields() -> None:
    env, params = _delivery(max_fuel=10, has_engine_control=True)
    assert env.observation_meanings()[:5] == [
        "taxi_row",
        "taxi_col",
        "taxi_fuel",
        "taxi_engine_on",
        "taxi_is_dead",
    ]
    assert len(env.observation_meanings()) == 5 + 6
    engine_off = env.action_names().index("engine_off")
    obs, state = _reset(env, params)
    np.testing.assert_array_equal(obs[0, :5], [0, 0, 10, 1, 0])
    obs, state, *_ = _step(env, state, [SOUTH], params)
    np.testing.assert_array_equal(obs[0, :5], [1, 0, 9, 1, 0])
    obs, state, *_ = _step(env, state, [engine_off], params)
    np.testing.assert_array_equal(obs[0, :5], [1, 0, 9, 0, 0])
    low, high = symbolic_bounds(env.config, max_fuel=10)
    np.testing.assert_array_equal(high[:5], [4, 4, 10, 1, 1])
    assert (low == 0).all()

    env, _ = _delivery(max_fuel=10)
    assert env.observation_meanings()[:4] == ["taxi_row", "taxi_col", "taxi_fuel", "taxi_is_dead"]
    env, _ = _delivery(has_engine_control=True)
    assert env.observation_meanings()[:3] == ["taxi_row", "taxi_col", "taxi_engine_on"]


def test_other_taxi_info_each_taxi_sees_itself_first() -> None:
    env, params = _gn(num_taxis=2, can_see_other_taxi_info=True, taxi_start_cells=[(0, 1), (3, 2)])
    common = ["passenger0_row", "passenger0_col", "passenger0_picked_up"]
    own = ["taxi_row", "taxi_col", "taxi_is_dead"]
    assert env.observation_meanings(0) == [*own, "taxi1_row", "taxi1_col", "taxi1_is_dead", *common]
    assert env.observation_meanings(1) == [*own, "taxi0_row", "taxi0_col", "taxi0_is_dead", *common]
    obs, state = _reset(env, params)
    passenger = list(np.asarray(state.passenger_cell[0]))
    np.testing.assert_array_equal(obs[0], [0, 1, 0, 3, 2, 0, *passenger, 0])
    np.testing.assert_array_equal(obs[1], [3, 2, 0, 0, 1, 0, *passenger, 0])

    hidden, _ = _gn(num_taxis=2, taxi_start_cells=[(0, 1), (3, 2)])
    assert hidden.observation_meanings(1) == [*own, *common]


def test_passenger_fields_after_pickup_and_dropoff() -> None:
    env, params = make_env(
        domain_map="SMALL_NO_OBS_MAP",
        num_taxis=2,
        num_passengers=2,
        taxi_start_cells=[(0, 0), (4, 4)],
        passenger_start_cells=[(0, 0), (4, 4)],
        passenger_destinations=[(1, 0), (3, 4)],
    )
    assert env.observation_meanings()[2:9] == [
        "passenger0_row",
        "passenger0_col",
        "passenger0_destination_row",
        "passenger0_destination_col",
        "passenger0_arrived",
        "passenger0_in_taxi0",
        "passenger0_in_taxi1",
    ]
    obs, state = _reset(env, params)
    p0, p1 = [0, 0, 1, 0, 0, 0, 0], [4, 4, 3, 4, 0, 0, 0]
    np.testing.assert_array_equal(obs, [[0, 0, *p0, *p1], [4, 4, *p0, *p1]])

    obs, state, *_ = _step(env, state, [PICKUP, PICKUP], params)
    p0, p1 = [0, 0, 1, 0, 0, 1, 0], [4, 4, 3, 4, 0, 0, 1]
    np.testing.assert_array_equal(obs, [[0, 0, *p0, *p1], [4, 4, *p0, *p1]])

    obs, state, *_ = _step(env, state, [SOUTH, NORTH], params)
    p0, p1 = [1, 0, 1, 0, 0, 1, 0], [3, 4, 3, 4, 0, 0, 1]
    np.testing.assert_array_equal(obs, [[1, 0, *p0, *p1], [3, 4, *p0, *p1]])

    obs, state, reward, terminated, *_ = _step(env, state, [DROPOFF, PICKUP], params)
    p0 = [1, 0, 1, 0, 1, 0, 0]
    np.testing.assert_array_equal(obs, [[1, 0, *p0, *p1], [3, 4, *p0, *p1]])
    np.testing.assert_array_equal(reward, [99.0, -1.0])
    assert not bool(terminated)


def test_symbolic_bounds_contain_a_random_rollout() -> None:
    env, params = make_env(
        domain_map="SMALL_FUEL_MAP",
        num_taxis=2,
        num_passengers=2,
        max_fuel=[6, 9],
        fuel_type=["F", "G"],
        has_engine_control=True,
        has_standby_action=True,
        can_see_other_taxi_info=True,
        can_collide=True,
        max_steps=25,
    )
    low, high = symbolic_bounds(env.config, max_fuel=9)
    meanings = env.observation_meanings()
    assert low.shape == high.shape == (len(meanings),)
    assert high[meanings.index("taxi_fuel")] == 9 and high[meanings.index("taxi1_row")] == 3
    wrapped = AutoReset(env)
    num_steps = 400

    @jax.jit
    def rollout(key: jax.Array) -> jax.Array:
        obs, state = wrapped.reset(key, params)
        assert isinstance(obs, jax.Array)

        def body(carry: tuple, key: jax.Array) -> tuple:
            obs, state = carry
            act_key, step_key = jax.random.split(key)
            actions = jax.random.randint(act_key, (2,), 0, env.num_actions)
            obs, state, *_ = wrapped.step(step_key, state, actions, params)
            return (obs, state), obs

        seen: jax.Array
        _, seen = jax.lax.scan(body, (obs, state), jax.random.split(key, num_steps))
        return jnp.concatenate([obs[None], seen])

    seen = np.asarray(rollout(jax.random.key(3))).reshape(-1, len(meanings))
    assert (seen >= low).all() and (seen <= high).all()
    # The rollout does reach the interesting values (so the check is not vacuous).
    assert seen[:, meanings.index("taxi_is_dead")].max() == 1
    assert seen[:, meanings.index("taxi_fuel")].min() < 6
    assert seen[:, meanings.index("taxi_engine_on")].min() == 0


# ---------------------------------------------------------------- images


def test_image_observation_is_the_rgb_render_for_every_taxi() -> None:
    env, params = make_env(
        domain_map="SMALL_MAP", num_taxis=2, observation_type="image", cell_pixels=6
    )
    obs, state = _reset(env, params, seed=4)
    assert obs.shape == (2, 5 * 6, 5 * 6, 3) and obs.dtype == jnp.uint8
    picture = env.render(state, params, "rgb_array")
    assert isinstance(picture, np.ndarray) and picture.shape == (30, 30, 3)
    np.testing.assert_array_equal(obs[0], picture)
    np.testing.assert_array_equal(obs[1], picture)
    obs, state, *_ = _step(env, state, [EAST, SOUTH], params)
    np.testing.assert_array_equal(obs[0], env.render(state, params, "rgb_array"))


def test_field_of_view_window_centred_on_the_taxi() -> None:
    size = 6
    env, params = make_env(
        domain_map="SMALL_MAP",
        num_taxis=3,
        observation_type="image",
        field_of_view=3,
        cell_pixels=size,
        taxi_start_cells=[(0, 0), (2, 2), (4, 3)],
    )
    obs, state = _reset(env, params)
    assert obs.shape == (3, 3 * size, 3 * size, 3) and obs.dtype == jnp.uint8
    full = np.asarray(env.render(state, params, "rgb_array"))
    window = np.asarray(obs)

    # Taxi 0 at (0, 0): the row above and the column left of the map are black.
    assert (window[0, :size] == 0).all() and (window[0, :, :size] == 0).all()
    np.testing.assert_array_equal(window[0, size:, size:], full[: 2 * size, : 2 * size])
    # The centre cell is the taxi's cell.
    np.testing.assert_array_equal(window[0, size : 2 * size, size : 2 * size], full[:size, :size])
    # Taxi 1 at (2, 2): cells (1..3, 1..3).
    np.testing.assert_array_equal(window[1], full[size : 4 * size, size : 4 * size])
    # Taxi 2 at (4, 3): the row below the map is black.
    assert (window[2, 2 * size :] == 0).all()
    np.testing.assert_array_equal(window[2, : 2 * size], full[3 * size :, 2 * size : 5 * size])
    np.testing.assert_array_equal(
        window[2, size : 2 * size, size : 2 * size], full[4 * size :, 3 * size : 4 * size]
    )

    # The window follows the taxi: taxi 0 moves south to (1, 0).
    obs, state, *_ = _step(env, state, [SOUTH, NORTH, NORTH], params)
    np.testing.assert_array_equal(state.taxi_cell, [[1, 0], [1, 2], [3, 3]])
    full = np.asarray(env.render(state, params, "rgb_array"))
    window = np.asarray(obs)
    assert (window[0, :, :size] == 0).all()
    np.testing.assert_array_equal(window[0, :, size:], full[: 3 * size, : 2 * size])


def test_mixed_observation_has_both() -> None:
    options: dict[str, Any] = {
        "domain_map": "SMALL_4X4_RMGECO",
        "pickup_only": True,
        "max_steps": 100,
        "cell_pixels": 5,
    }
    env, params = make_env(observation_type="mixed", **options)
    obs, state = _reset(env, params, seed=7)
    assert isinstance(obs, dict) and set(obs) == {"symbolic", "image"}
    assert obs["symbolic"].shape == (1, 6) and obs["image"].shape == (1, 20, 20, 3)
    taxi, passenger = np.asarray(state.taxi_cell[0]), np.asarray(state.passenger_cell[0])
    np.testing.assert_array_equal(obs["symbolic"][0], [*taxi, 0, *passenger, 0])
    np.testing.assert_array_equal(obs["image"][0], env.render(state, params, "rgb_array"))
    np.testing.assert_array_equal(env.observe(state, params)["symbolic"], obs["symbolic"])

    env, params = make_env(observation_type="mixed", field_of_view=3, **options)
    obs, _ = _reset(env, params, seed=7)
    assert obs["image"].shape == (1, 15, 15, 3)
