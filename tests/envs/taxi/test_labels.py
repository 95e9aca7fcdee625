"""Labelling functions: exact proposition vectors on hand-built states; jit and vmap."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.envs.taxi.labels import make_labeller, propositions, true_propositions
from rmgeco.envs.taxi.multi_taxi import stack_params
from rmgeco.envs.taxi.settings import get_setting
from rmgeco.envs.taxi.state import EnvState

KEY = jax.random.key(0)


def _context(setting: str, **pins):
    env, params = get_setting(setting).make_env(**pins)
    _, state = env.reset(KEY, params)
    return env, params, state


def _labels(setting: str, env, sector_size=2):
    config = env.config
    names = propositions(
        setting, config.num_rows, config.num_cols, config.num_passengers, sector_size
    )
    fn = jax.jit(
        make_labeller(setting, config.num_rows, config.num_cols, config.num_passengers, sector_size)
    )
    return names, lambda state, params: true_propositions(names, fn(state, params))


def _at(state: EnvState, cell, **fields) -> EnvState:
    arrays = {k: jnp.asarray(v, dtype=getattr(state, k).dtype) for k, v in fields.items()}
    return state.replace(taxi_cell=jnp.asarray([cell], dtype=jnp.int32), **arrays)


def test_proposition_names_follow_sectors_and_passengers():
    assert propositions("gn", 4, 4, 1, 2) == ("s0", "s1", "s2", "s3", "on_passenger", "picked_up")
    assert propositions("gn", 4, 4, 1, "whole") == ("s0", "on_passenger", "picked_up")
    assert len(propositions("gn", 4, 4, 1, 1)) == 18
    assert propositions("ap", 4, 4, 3, None) == (
        "s0",
        "on_apple",
        "picked_ge1",
        "picked_ge2",
        "picked_ge3",
    )
    assert propositions("pd", 4, 4, 2, None)[1:4] == ("on_passenger_0", "picked_up_0", "carrying_0")
    assert propositions("pdfc", 4, 4, 1, None)[-2:] == ("fuel_low", "at_station")
    with pytest.raises(ValueError, match="allowed: 'gn', 'ap', 'pd', 'pdfc'"):
        propositions("taxi", 4, 4, 1, None)
    with pytest.raises(ValueError, match="exactly one passenger"):
        propositions("gn", 4, 4, 2, None)


def test_gn_labels_sector_on_passenger_picked_up():
    env, params, state = _context("gn", passenger_start_cells=[(0, 0)])
    _, labels = _labels("gn", env)
    assert labels(_at(state, (2, 3)), params) == {"s3"}
    assert labels(_at(state, (1, 2)), params) == {"s1"}
    assert labels(_at(state, (0, 0)), params) == {"s0", "on_passenger"}
    picked = _at(state, (0, 0), picked_up=[True], passenger_taxi=[0])
    assert labels(picked, params) == {"s0", "picked_up"}
    vector = make_labeller("gn", 4, 4, 1, 1)(_at(state, (3, 2)), params)
    assert np.flatnonzero(np.asarray(vector)).tolist() == [14]


def test_ap_labels_count_apples():
    env, params, state = _context("ap", passenger_start_cells=[(0, 0), (2, 1), (3, 3)])
    _, labels = _labels("ap", env)
    assert labels(_at(state, (2, 1)), params) == {"s2", "on_apple"}
    one = _at(state, (0, 0), picked_up=[True, False, False], passenger_taxi=[0, -1, -1])
    assert labels(one, params) == {"s0", "picked_ge1"}  # its own apple is gone from the cell
    two = _at(state, (3, 3), picked_up=[True, True, False], passenger_taxi=[0, 0, -1])
    assert labels(two, params) == {"s3", "on_apple", "picked_ge1", "picked_ge2"}


def test_pd_labels_carrying_destination_delivered():
    pins = {"passenger_start_cells": [(0, 0)], "passenger_destinations": [(3, 3)]}
    env, params, state = _context("pd", **pins)
    _, labels = _labels("pd", env)
    assert labels(_at(state, (0, 0)), params) == {"s0", "on_passenger"}
    assert labels(_at(state, (3, 3)), params) == {"s3"}  # not carrying: not at_destination
    aboard = {"picked_up": [True], "passenger_taxi": [0]}
    carried = _at(state, (3, 2), passenger_cell=[(3, 2)], **aboard)
    assert labels(carried, params) == {"s3", "picked_up", "carrying"}
    there = _at(state, (3, 3), passenger_cell=[(3, 3)], **aboard)
    assert labels(there, params) == {"s3", "picked_up", "carrying", "at_destination"}
    done = there.replace(passenger_taxi=jnp.asarray([-1]), arrived=jnp.asarray([True]))
    assert labels(done, params) == {"s3", "picked_up", "delivered"}


def test_pdfc_labels_fuel_low_and_own_station():
    pins = {"passenger_start_cells": [(0, 0)], "passenger_destinations": [(3, 3)]}
    env, params, state = _context("pdfc", **pins)
    _, labels = _labels("pdfc", env)
    assert int(params.max_fuel[0]) == 10
    assert labels(_at(state, (1, 1), fuel=[6]), params) == {"s0", "at_station"}
    assert labels(_at(state, (1, 1), fuel=[5]), params) == {"s0", "at_station", "fuel_low"}
    assert labels(_at(state, (1, 0), fuel=[5]), params) == {"s0", "fuel_low"}
    assert labels(_at(state, (0, 3), fuel=[1]), params) == {"s1", "fuel_low"}  # G: wrong type


def test_labels_jit_and_vmap_over_states_and_contexts():
    _, params, state = _context("gn", passenger_start_cells=[(0, 0)])
    _, other = get_setting("gn").make_env(passenger_start_cells=[(3, 3)])
    fn = make_labeller("gn", 4, 4, 1, 2)
    states = jax.tree.map(lambda *xs: jnp.stack(xs), _at(state, (0, 0)), _at(state, (3, 3)))
    states = states.replace(passenger_cell=jnp.asarray([[[0, 0]], [[3, 3]]], dtype=jnp.int32))
    batch = jax.jit(jax.vmap(fn))(states, stack_params([params, other]))
    expected = [[1, 0, 0, 0, 1, 0], [0, 0, 0, 1, 1, 0]]
    assert np.asarray(batch).astype(int).tolist() == expected
    assert batch.dtype == jnp.bool_
