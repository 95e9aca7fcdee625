"""Replay buffer: layout, writes, wrap-around, uniform sampling of filled slots, vmap."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.algorithms import replay_buffer as buffer
from rmgeco.algorithms.replay_buffer import Transition


def _transition(value) -> Transition:
    """A transition whose every field encodes ``value`` (nested obs dict and extras)."""
    value = jnp.asarray(value, jnp.int32)
    return Transition(
        obs={"symbolic": jnp.full(3, value), "image": jnp.full((2, 2, 3), value, jnp.uint8)},
        action=value,
        reward=value.astype(jnp.float32),
        next_obs={"symbolic": jnp.full(3, value + 1), "image": jnp.zeros((2, 2, 3), jnp.uint8)},
        terminated=value % 2 == 0,
        truncated=jnp.bool_(False),
        extras={"rm_state": value * 10, "rm_id": value * 100},
    )


_ADD = jax.jit(lambda state, value: buffer.add(state, _transition(value)))


def _fill(values, capacity):
    state = buffer.init(_transition(0), capacity)
    for value in values:
        state = _ADD(state, value)
    return state


def test_init_layout_and_dtypes():
    state = buffer.init(_transition(0), 7)
    assert state.capacity == 7 and int(state.size) == 0 and int(state.index) == 0
    storage = state.storage
    assert storage.obs["image"].shape == (7, 2, 2, 3) and storage.obs["image"].dtype == jnp.uint8
    assert storage.action.shape == (7,) and storage.action.dtype == jnp.int32
    assert storage.terminated.dtype == jnp.bool_ and storage.reward.dtype == jnp.float32
    assert storage.extras["rm_id"].shape == (7,)


def test_add_writes_in_order():
    state = _fill([1, 2, 3], capacity=5)
    assert int(state.size) == 3 and int(state.index) == 3
    np.testing.assert_array_equal(state.storage.action, [1, 2, 3, 0, 0])
    np.testing.assert_array_equal(state.storage.extras["rm_state"], [10, 20, 30, 0, 0])
    np.testing.assert_array_equal(state.storage.obs["symbolic"][2], [3, 3, 3])
    np.testing.assert_array_equal(state.storage.terminated, [False, True, False, False, False])


def test_wrap_around_overwrites_oldest():
    state = _fill(range(1, 8), capacity=5)  # 1..7 into 5 slots
    assert int(state.size) == 5 and int(state.index) == 2
    np.testing.assert_array_equal(state.storage.action, [6, 7, 3, 4, 5])
    np.testing.assert_array_equal(state.storage.next_obs["symbolic"][:, 0], [7, 8, 4, 5, 6])


def test_add_batch_equals_sequential_adds():
    batch = jax.tree.map(lambda *leaves: jnp.stack(leaves), *[_transition(v) for v in range(1, 5)])
    state = buffer.add_batch(_fill([9, 9], capacity=5), batch)
    expected = _fill([9, 9, 1, 2, 3, 4], capacity=5)
    assert int(state.size) == int(expected.size) == 5
    assert int(state.index) == int(expected.index) == 1
    jax.tree.map(np.testing.assert_array_equal, state.storage, expected.storage)


def test_sample_draws_only_filled_slots_uniformly():
    state = _fill([1, 2, 3], capacity=10)
    sample = jax.jit(buffer.sample, static_argnums=2)(state, jax.random.key(0), 3000)
    actions = np.asarray(sample.action)
    assert set(actions.tolist()) == {1, 2, 3}
    np.testing.assert_allclose(np.bincount(actions)[1:] / 3000, [1 / 3] * 3, atol=0.04)
    # fields of one sampled row stay together
    np.testing.assert_array_equal(sample.extras["rm_state"], actions * 10)
    np.testing.assert_array_equal(sample.obs["symbolic"][:, 0], actions)


def test_sample_after_wrap_covers_all_slots():
    state = _fill(range(1, 9), capacity=4)  # holds 5..8
    actions = np.asarray(buffer.sample(state, jax.random.key(1), 400).action)
    assert set(actions.tolist()) == {5, 6, 7, 8}


def test_buffer_under_vmap_over_three_seeds():
    capacity, steps = 6, 9

    def run(key):
        offset = jax.random.randint(key, (), 0, 1000) * 100  # seed-specific values
        state = buffer.init(_transition(0), capacity)

        def body(state, step):
            return buffer.add(state, _transition(offset + step)), None

        state, _ = jax.lax.scan(body, state, jnp.arange(steps))
        return state, buffer.sample(state, key, 64), offset

    keys = jax.random.split(jax.random.key(3), 3)
    states, samples, offsets = jax.jit(jax.vmap(run))(keys)
    np.testing.assert_array_equal(states.size, [capacity] * 3)
    np.testing.assert_array_equal(states.index, [steps % capacity] * 3)
    assert len(set(np.asarray(offsets).tolist())) == 3
    for seed in range(3):
        held = set((int(offsets[seed]) + np.arange(steps - capacity, steps)).tolist())
        assert set(np.asarray(samples.action[seed]).tolist()) <= held
        np.testing.assert_array_equal(samples.extras["rm_id"][seed], samples.action[seed] * 100)


def test_add_if_writes_only_where_valid() -> None:
    state = buffer.init(_transition(0), capacity=2)
    state = buffer.add_if(state, _transition(5), jnp.bool_(False))
    assert (int(state.index), int(state.size)) == (0, 0)
    assert int(state.storage.action[0]) == 0  # the slot kept what it held
    state = buffer.add_if(state, _transition(5), jnp.bool_(True))
    state = buffer.add_if(state, _transition(6), jnp.bool_(True))
    state = buffer.add_if(state, _transition(7), jnp.bool_(False))  # full: 5 is not overwritten
    assert (int(state.index), int(state.size)) == (0, 2)
    np.testing.assert_array_equal(state.storage.action, [5, 6])
