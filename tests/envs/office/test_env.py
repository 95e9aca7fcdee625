"""The Office env: reset, step, labels, truncation, params and contexts, jit and vmap."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.core.environment import Environment, observation_spec
from rmgeco.envs.office import (
    DEFAULT_OBJECTS,
    PROPOSITIONS,
    Office,
    make_office,
    object_grid,
    office_params,
)

from .conftest import DEFAULT, DOWN, ENV, KEY, LEFT, RIGHT, STEP, UP, at, cell, letters, walk

# The objects as the facts table lists them.
FACT_OBJECTS = {
    (1, 1): "a",
    (1, 7): "b",
    (10, 7): "c",
    (10, 1): "d",
    (7, 4): "e",
    (8, 2): "f",
    (3, 6): "f",
    (4, 4): "g",
    **{c: "n" for c in [(4, 1), (7, 1), (4, 7), (7, 7), (1, 4), (10, 4)]},
}
TO_COFFEE = [UP, LEFT, UP, RIGHT, UP, UP, LEFT, UP, RIGHT, UP, RIGHT, DOWN]


def test_satisfies_the_environment_protocol():
    env, params = make_office()
    assert isinstance(env, Environment) and env == Office()
    assert env.num_actions == 4
    assert env.action_names() == ["up", "right", "down", "left"]
    assert PROPOSITIONS == ("a", "b", "c", "d", "e", "f", "g", "n")
    spec = observation_spec(env, params)
    assert spec.shape == (2,) and spec.dtype == jnp.int32
    assert int(env.max_steps(params)) == 1000


def test_reset_puts_the_agent_on_the_start():
    obs, state = ENV.reset(jax.random.key(7), DEFAULT)
    assert obs.tolist() == [2, 1] and cell(state) == (2, 1)
    assert int(state.time) == 0 and state.position.dtype == jnp.int32


def test_step_outputs():
    obs, state, reward, terminated, truncated, info = STEP(KEY, at(2, 1), UP, DEFAULT)
    assert obs.tolist() == [2, 2] and obs.dtype == jnp.int32
    assert cell(state) == (2, 2) and int(state.time) == 1
    assert reward.dtype == jnp.float32 and float(reward) == 0.0
    assert terminated.dtype == jnp.bool_ and not bool(terminated)
    assert truncated.dtype == jnp.bool_ and not bool(truncated)
    assert info == {}


def test_jitted_step_equals_the_plain_one():
    state = at(3, 6, time=4)
    for action in range(4):
        plain = ENV.step(KEY, state, action, DEFAULT)
        jitted = STEP(KEY, state, jnp.int32(action), DEFAULT)
        for a, b in zip(jax.tree.leaves(plain), jax.tree.leaves(jitted), strict=True):
            assert np.array_equal(a, b)


def test_trajectory_to_coffee_then_office():
    cells = walk([*TO_COFFEE, RIGHT, DOWN, DOWN])
    assert cells == [
        (2, 2), (1, 2), (1, 3), (2, 3), (2, 4), (2, 5), (1, 5), (1, 6), (2, 6), (2, 7),
        (3, 7), (3, 6), (4, 6), (4, 5), (4, 4),
    ]  # fmt: skip
    assert letters(at(*cells[11])) == ["f"] and letters(at(*cells[-1])) == ["g"]
    assert all(letters(at(*c)) == [] for c in cells[:11])


def test_labels_on_every_object_cell_and_nowhere_else():
    for x in range(12):
        for y in range(9):
            expected = [FACT_OBJECTS[(x, y)]] if (x, y) in FACT_OBJECTS else []
            assert letters(at(x, y)) == expected, (x, y)
    flags = ENV.labels(at(7, 4), DEFAULT)
    assert flags.dtype == jnp.bool_ and flags.tolist() == [0, 0, 0, 0, 1, 0, 0, 0]


def test_default_objects_are_the_facts():
    cells = {c: letter for letter, cs in DEFAULT_OBJECTS.items() for c in cs}
    assert cells == FACT_OBJECTS
    grid = object_grid(DEFAULT_OBJECTS)
    assert grid.shape == (12, 9) and grid.dtype == np.int32
    assert grid[8, 2] == grid[3, 6] == 5 and grid[2, 1] == -1 and (grid >= 0).sum() == 14


def test_truncation_exactly_at_max_steps():
    params = office_params(max_steps=3)
    _, state = ENV.reset(KEY, params)
    flags = []
    for _ in range(4):
        _, state, _, terminated, truncated, _ = STEP(KEY, state, RIGHT, params)
        flags.append((int(state.time), bool(terminated), bool(truncated)))
    assert flags == [(1, False, False), (2, False, False), (3, False, True), (4, False, True)]
    _, _, _, _, truncated, _ = STEP(KEY, at(2, 1), UP, office_params(max_steps=1))
    assert bool(truncated)


def test_custom_objects_change_the_labels():
    params = office_params({"g": [(2, 2)], "n": [(0, 0), (11, 8)]}, max_steps=50)
    assert letters(at(2, 2), params) == ["g"] and letters(at(2, 2)) == []
    assert letters(at(11, 8), params) == ["n"] and letters(at(4, 4), params) == []
    assert letters(at(8, 2), office_params({})) == []
    assert int(params.max_steps) == 50


def test_batched_params_give_per_context_labels_and_limits():
    contexts = [office_params(), office_params({"e": [(2, 2)]}, max_steps=1)]
    batch = jax.tree.map(lambda *leaves: jnp.stack(leaves), *contexts)
    assert batch.object_grid.shape == (2, 12, 9) and batch.max_steps.shape == (2,)
    states = jax.tree.map(lambda *leaves: jnp.stack(leaves), at(2, 1), at(2, 1))
    keys = jax.random.split(KEY, 2)
    step = jax.jit(jax.vmap(ENV.step))
    obs, states, reward, terminated, truncated, _ = step(keys, states, jnp.array([UP, UP]), batch)
    assert obs.tolist() == [[2, 2], [2, 2]] and reward.tolist() == [0.0, 0.0]
    assert truncated.tolist() == [False, True] and terminated.tolist() == [False, False]
    labels = jax.vmap(ENV.labels)(states, batch)
    assert labels[0].tolist() == [False] * 8
    assert labels[1].tolist() == [False, False, False, False, True, False, False, False]
    # Indexing the batch picks one context.
    second = jax.tree.map(lambda leaf: leaf[1], batch)
    assert letters(at(2, 2), second) == ["e"] and int(ENV.max_steps(second)) == 1


@pytest.mark.parametrize(
    ("objects", "max_steps", "message"),
    [
        ({"z": [(0, 0)]}, 10, r"unknown object 'z'; allowed: a, b, c, d, e, f, g, n"),
        ({"e": [(12, 0)]}, 10, r"'e': cell \(12, 0\) is outside the grid; allowed: 0 <= x < 12"),
        ({"e": [(3, -1)]}, 10, r"cell \(3, -1\) is outside the grid"),
        ({"e": [(7, 4)], "g": [(7, 4)]}, 10, r"cell \(7, 4\) holds both 'e' and 'g'"),
        ({"a": [(2, 1)]}, 10, r"'a': cell \(2, 1\) is the start cell"),
        ({"a": [(1, 2, 3)]}, 10, r"'a': cell \(1, 2, 3\) is not an \(x, y\) pair"),
        (None, 0, r"max_steps: 0; give a positive number"),
    ],
)
def test_office_params_rejects_bad_values(objects, max_steps, message):
    with pytest.raises(ValueError, match=message):
        office_params(objects, max_steps)
