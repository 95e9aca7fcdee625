"""``make demo`` until the experiment commands exist: one scripted Pickup-and-Drop-off episode
on the paper's 4x4 map, printed frame by frame with its return."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import jax
import tyro

from rmgeco.envs.taxi import make_env
from rmgeco.envs.taxi.navigation import move_table, shortest_path

DEMO_OPTIONS: dict[str, Any] = {"domain_map": "SMALL_4X4_RMGECO", "max_steps": 100}


@dataclass(frozen=True)
class DemoConfig:
    """``rmgeco demo [SEED]``."""

    seed: tyro.conf.Positional[int] = 0
    """Seed of the episode's start (taxi, passenger and destination cells)."""


def scripted_episode(seed: int = 0, show: Callable[[str], None] = print) -> float:
    """Drive the taxi along shortest paths to the passenger and on to the destination.

    Returns the episode's return (the environment's reward summed over the steps).
    """
    env, params = make_env(**DEMO_OPTIONS)
    _, state = env.reset(jax.random.key(seed), params)
    step = jax.jit(env.step)
    table = move_table(params)

    def cell(array: jax.Array) -> tuple[int, int]:
        return int(array[0]), int(array[1])

    to_passenger = shortest_path(table, cell(state.taxi_cell[0]), cell(state.passenger_cell[0]))
    to_destination = shortest_path(
        table, cell(state.passenger_cell[0]), cell(state.passenger_destination[0])
    )
    names = env.action_names()
    plan = [*to_passenger, names.index("pickup"), *to_destination, names.index("dropoff")]
    show(f"start (seed {seed}):\n{env.render_text(state, params)}\n")
    total = 0.0
    key = jax.random.key(seed + 1)
    for t, action in enumerate(plan):
        key, subkey = jax.random.split(key)
        _, state, reward, terminated, truncated, info = step(subkey, state, action, params)
        total += float(reward[0])
        events = [env.event_names()[e] for e, flag in enumerate(info["events"][0]) if flag]
        show(f"step {t + 1}: {names[action]}, reward {float(reward[0]):+g}, events {events}")
        show(env.render_text(state, params) + "\n")
        if terminated or truncated:
            break
    show(f"return: {total:g} ({'terminated' if terminated else 'not finished'})")
    return total
