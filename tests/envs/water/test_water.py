"""The Water world: hand-built trajectories (exact positions, velocities, walls, labels), the
shipped start states, one program for a batch of them, and the reference's rules replayed
independently (its one-step label lag included)."""

from __future__ import annotations

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.envs.water import (
    WORLDS,
    Water,
    WaterWorld,
    load_world,
    make_water,
    saved_world,
    water_params,
)

NONE, UP, RIGHT, DOWN, LEFT = range(5)
KEY = jax.random.key(0)


def still_world(agent=(100.0, 200.0), ball=(200.0, 200.0), ball_velocity=(-30.0, 0.0)):
    """The agent at rest, ball 1 (colour a) where asked, the other 11 at rest far away."""
    positions = [agent, ball] + [(350.0, 30.0 + 25.0 * k) for k in range(11)]
    velocities = [(0.0, 0.0), ball_velocity] + [(0.0, 0.0)] * 11
    return WaterWorld(np.array(positions), np.array(velocities))


def run(world: WaterWorld, actions, max_steps: int = 600):
    env, params = make_water(world, max_steps)
    step = jax.jit(env.step)
    _, state = env.reset(KEY, params)
    states = [state]
    for action in actions:
        _, state = step(KEY, state, jnp.int32(action), params)[:2]
        states.append(state)
    return states


def letters(state) -> str:
    return "".join(np.asarray(["a", "b", "c", "d", "e", "f"])[np.asarray(state.label)])


def test_a_ball_passing_through_the_agent_is_labelled_once_per_contact() -> None:
    # Ball a closes in at 3 per step from 100 away: touching (<= 30) from step 24 (28 apart)
    # to step 43 (29 past), through the agent; it bounces off the left wall at step 62
    # (x 14 -> 15, velocity flipped) and touches again from step 81 (x 72).
    states = run(still_world(), [NONE] * 90)
    labelled = {t: letters(s) for t, s in enumerate(states) if letters(s)}
    assert labelled == {24: "a", 81: "a"}
    touching = [t for t, s in enumerate(states) if bool(s.contacts[0])]
    assert touching == [*range(24, 44), *range(81, 91)]
    np.testing.assert_allclose(np.asarray(states[24].positions[1]), (128.0, 200.0), atol=1e-3)
    np.testing.assert_allclose(np.asarray(states[62].positions[1]), (15.0, 200.0), atol=1e-3)
    assert np.asarray(states[61].velocities[1]).tolist() == [-30.0, 0.0]
    assert np.asarray(states[62].velocities[1]).tolist() == [30.0, 0.0]
    np.testing.assert_allclose(np.asarray(states[63].positions[1]), (18.0, 200.0), atol=1e-3)
    # The agent never moved; the other balls never did either.
    assert np.asarray(states[-1].positions[0]).tolist() == [100.0, 200.0]
    assert all(s.time == t for t, s in enumerate(states))


def test_actions_push_the_agent_the_speed_is_clipped_and_walls_flip_it() -> None:
    states = run(still_world(agent=(200.0, 200.0), ball=(40.0, 380.0), ball_velocity=(0, 0)),
                 [RIGHT] * 4 + [UP, NONE, DOWN, DOWN, LEFT])  # fmt: skip
    agent = [np.asarray(s.velocities[0]).tolist() for s in states]
    assert agent == [[0, 0], [30, 0], [60, 0], [90, 0], [90, 0], [90, 30], [90, 30], [90, 0],
                     [90, -30], [60, -30]]  # fmt: skip
    xs = [float(s.positions[0, 0]) for s in states]
    np.testing.assert_allclose(xs[:5], [200, 203, 209, 218, 227], atol=1e-3)
    # Against the right wall: a centre past 385 is put back at 385, vx flips, whatever y does.
    states = run(still_world(agent=(380.0, 200.0)), [RIGHT, RIGHT, NONE, UP])
    np.testing.assert_allclose(np.asarray(states[1].positions[0]), (383, 200), atol=1e-3)
    np.testing.assert_allclose(np.asarray(states[2].positions[0]), (385, 200), atol=1e-3)
    assert np.asarray(states[2].velocities[0]).tolist() == [-60.0, 0.0]
    np.testing.assert_allclose(np.asarray(states[3].positions[0]), (379, 200), atol=1e-3)
    np.testing.assert_allclose(np.asarray(states[4].positions[0]), (373, 203), atol=1e-3)


def test_the_observation_is_the_agent_then_each_ball_relative_to_it() -> None:
    env, params = make_water(still_world(agent=(100.0, 200.0)))
    obs, state = env.reset(KEY, params)
    obs, *_ = env.step(KEY, state, jnp.int32(RIGHT), params)
    obs = np.asarray(obs)
    assert obs.shape == (52,) and obs.dtype == np.float32
    # The agent at (103, 200) with velocity (30, 0); ball a at (197, 200) with (-30, 0).
    np.testing.assert_allclose(obs[:4], [103 / 400, 0.5, 30 / 90, 0], atol=1e-6)
    np.testing.assert_allclose(obs[4:8], [94 / 400, 0, -60 / 120, 0], atol=1e-6)
    np.testing.assert_allclose(obs[8:12], [247 / 400, -170 / 400, -30 / 120, 0], atol=1e-6)


def test_a_contact_present_at_the_reset_is_not_reported_until_it_begins_again() -> None:
    world = still_world(agent=(100.0, 200.0), ball=(110.0, 200.0), ball_velocity=(30.0, 0.0))
    states = run(world, [NONE] * 30)
    assert bool(states[0].contacts[0]) and not np.asarray(states[0].label).any()
    assert all(not letters(s) for s in states)  # it drifts away: 110 + 3t > 130 from t = 7
    assert [bool(s.contacts[0]) for s in states[:9]] == [True] * 7 + [False] * 2


def test_the_shipped_start_states_and_the_balls_the_reference_left_outside() -> None:
    outside = {n: np.flatnonzero(saved_world(n).outside()).tolist() for n in WORLDS}
    # Row 0 is the agent, then a, a, b, b, c, c, d, d, e, e, f, f (the facts file's list).
    assert outside == {0: [7], 1: [10], 2: [10], 3: [3], 4: [], 5: [9, 10], 6: [], 7: [5],
                       8: [0, 2, 7], 9: [], 10: [4, 7]}  # fmt: skip
    for n in WORLDS:
        saved, start = saved_world(n), load_world(n)
        assert not start.outside().any()
        np.testing.assert_array_equal(start.velocities, saved.velocities)
        assert saved.velocities[0].tolist() == [0.0, 0.0]  # the agent starts at rest
        speeds = np.linalg.norm(saved.velocities[1:], axis=1)
        np.testing.assert_allclose(speeds, 30.0, rtol=1e-9)
        moved = np.abs(start.positions - saved.positions).max(axis=1)
        assert (moved > 0).tolist() == saved.outside().tolist()
        assert moved.max() < 15.0
    with pytest.raises(ValueError, match=r"Water map 11; allowed: 0-10"):
        saved_world(11)


def test_one_program_steps_a_batch_of_start_states() -> None:
    env = Water()
    params = jax.tree.map(lambda *leaves: jnp.stack(leaves), *(water_params(n) for n in WORLDS))
    step = jax.jit(jax.vmap(env.step, (None, 0, None, 0)))
    _, states = jax.vmap(env.reset, (None, 0))(KEY, params)
    actions = [RIGHT, UP, UP, LEFT, NONE, DOWN]
    for action in actions:
        obs, states, *_ = step(KEY, states, jnp.int32(action), params)
    assert step._cache_size() == 1 and obs.shape == (len(WORLDS), 52)
    for n in (2, 9):
        alone = run(load_world(n), actions)[-1]
        np.testing.assert_allclose(np.asarray(states.positions[n]),
                                   np.asarray(alone.positions), atol=1e-4)  # fmt: skip


def reference_rollout(world: WaterWorld, actions) -> tuple[np.ndarray, list[str]]:
    """The reference's rules, replayed in float64: the label of a step is read before the
    move, from the contacts of the state the previous step reached (its one-step lag)."""
    pos, vel = world.positions.copy(), world.velocities.copy()
    colours = "aabbccddeeff"

    def touching() -> set[int]:
        return {i for i in range(12) if np.linalg.norm(pos[0] - pos[1 + i]) <= 30}

    old, labels, track = touching(), [], [pos.copy()]
    for action in actions:
        now = touching()
        labels.append("".join(sorted({colours[i] for i in now - old})))
        old = now
        vel[0] = np.clip(vel[0] + 30 * np.array([(0, 0), (0, 1), (1, 0), (0, -1), (-1, 0)][action]),
                         -90, 90)  # fmt: skip
        pos += 0.1 * vel
        for axis in (0, 1):
            out = (pos[:, axis] < 15) | (pos[:, axis] > 385)
            pos[:, axis] = np.clip(pos[:, axis], 15, 385)
            vel[out, axis] *= -1
        track.append(pos.copy())
    return np.asarray(track), labels


def test_the_reference_rules_give_the_same_trajectory_and_labels_one_step_later() -> None:
    actions = list(itertools.islice(itertools.cycle([RIGHT, RIGHT, UP, NONE, LEFT, DOWN, DOWN]),
                                    600))  # fmt: skip
    world = load_world(1)
    states = run(world, actions)
    track, reference_labels = reference_rollout(world, actions)
    ours = np.asarray([np.asarray(s.positions) for s in states])
    np.testing.assert_allclose(ours, track, atol=2e-2)  # float32 against float64, 600 steps
    labels = ["".join(sorted(letters(s))) for s in states[1:]]
    assert sum(map(bool, labels)) >= 10  # the tour meets balls
    # The reference reports on step t + 1 what began on step t; its first label is empty.
    assert reference_labels[0] == "" and reference_labels[1:] == labels[:-1]
