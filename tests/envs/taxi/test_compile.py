"""One compiled step serves any params and any batch of maps of the same size, without retracing."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi import Event, make_env, stack_params

EAST = 2
FIVE_BY_FIVE = [
    "+---------+",
    "| : : :X: |",
    "| | : : : |",
    "| : : : : |",
    "| : :X: : |",
    "| : : : | |",
    "+---------+",
]
MAPS = ["SMALL_MAP", "SMALL_NO_OBS_MAP", FIVE_BY_FIVE]


def _env_and_params(maps: list[Any], **kwargs: Any) -> tuple[Any, list[Any]]:
    pairs = [make_env(domain_map=m, **kwargs) for m in maps]
    env = pairs[0][0]
    assert all(other == env for other, _ in pairs), "same size maps give one static config"
    return env, [params for _, params in pairs]


def test_jitted_step_is_traced_once_for_params_of_different_maps() -> None:
    env, (small, no_obs) = _env_and_params(["SMALL_MAP", "SMALL_NO_OBS_MAP"], max_steps=50)
    traces = {"reset": 0, "step": 0}

    def reset(key: jax.Array, params: Any) -> Any:
        traces["reset"] += 1
        return env.reset(key, params)

    def step(key: jax.Array, state: Any, actions: jax.Array, params: Any) -> Any:
        traces["step"] += 1
        return env.step(key, state, actions, params)

    jit_reset, jit_step = jax.jit(reset), jax.jit(step)
    for seed, params in enumerate([small, no_obs, small]):
        _, state = jit_reset(jax.random.key(seed), params)
        for action in range(env.num_actions):
            _, state, *_ = jit_step(
                jax.random.key(action), state, jnp.asarray([action], jnp.int32), params
            )
    # Params from a different (same-shaped) map with other limits and pinned cells too.
    _, pinned = make_env(
        domain_map=FIVE_BY_FIVE,
        max_steps=7,
        taxi_start_cells=[(0, 1)],
        reward_table={"step": -2.0},
    )
    jit_step(jax.random.key(9), state, jnp.asarray([0], jnp.int32), pinned)
    assert traces == {"reset": 1, "step": 1}
    assert jit_step._cache_size() == 1  # type: ignore[attr-defined]
    assert jit_reset._cache_size() == 1  # type: ignore[attr-defined]
    # Control: the counter does count, a leaf of another dtype is a new signature.
    other_dtype = small.replace(reward_table=small.reward_table.astype(jnp.float16))
    jit_step(jax.random.key(9), state, jnp.asarray([0], jnp.int32), other_dtype)
    assert traces["step"] == 2 and jit_step._cache_size() == 2  # type: ignore[attr-defined]


def test_vmapped_step_over_map_batches_is_traced_once_and_maps_differ() -> None:
    # Taxi pinned at (0, 1): SMALL_MAP has a wall east of it, the other maps do not, and
    # FIVE_BY_FIVE has an X cell at (0, 3) (so east from (0, 2) is blocked there only).
    env, batch = _env_and_params(MAPS, taxi_start_cells=[(0, 1)])
    traces = {"step": 0}

    def step(key: jax.Array, state: Any, actions: jax.Array, params: Any) -> Any:
        traces["step"] += 1
        return env.step(key, state, actions, params)

    reset = jax.jit(jax.vmap(env.reset))
    vstep = jax.jit(jax.vmap(step))
    params = stack_params(batch)
    assert params.wall_east.shape == (3, 5, 5)
    keys = jax.random.split(jax.random.key(0), 3)
    _, state = reset(keys, params)
    np.testing.assert_array_equal(state.taxi_cell[:, 0], [[0, 1]] * 3)

    east = jnp.full((3, 1), EAST, jnp.int32)
    _, state, reward, _, _, info = vstep(keys, state, east, params)
    # One call, one action, three maps: blocked by the wall in SMALL_MAP only.
    np.testing.assert_array_equal(state.taxi_cell[:, 0], [[0, 1], [0, 2], [0, 2]])
    np.testing.assert_array_equal(info["events"][:, 0, Event.HIT_OBSTACLE], [True, False, False])
    np.testing.assert_array_equal(info["events"][:, 0, Event.MOVE], [True, True, True])
    np.testing.assert_array_equal(reward[:, 0], [-1.0, -1.0, -1.0])

    _, state, *_ = vstep(keys, state, east, params)
    # SMALL_MAP: still walled; SMALL_NO_OBS_MAP: (0, 3); FIVE_BY_FIVE: X at (0, 3) blocks.
    np.testing.assert_array_equal(state.taxi_cell[:, 0], [[0, 1], [0, 3], [0, 2]])

    # A new batch of different maps (other order, a repeat) reuses the same compiled step.
    other = stack_params([batch[2], batch[2], batch[0]])
    _, state2 = reset(keys, other)
    _, state2, *_ = vstep(keys, state2, east, other)
    np.testing.assert_array_equal(state2.taxi_cell[:, 0], [[0, 2], [0, 2], [0, 1]])
    assert traces["step"] == 1
    assert vstep._cache_size() == 1 and reset._cache_size() == 1  # type: ignore[attr-defined]


def test_params_leaves_have_fixed_dtypes_across_maps() -> None:
    """The reason nothing retraces: every params leaf has the same shape and dtype."""
    _, batch = _env_and_params(MAPS, max_fuel=[5])
    shapes = [[(leaf.shape, leaf.dtype) for leaf in jax.tree.leaves(p)] for p in batch]
    assert shapes[0] == shapes[1] == shapes[2]
