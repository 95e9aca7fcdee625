"""Sectors and reward machines: exact sizes, edges and formulas; random episodes through the
labelling functions and the machines never hit a missing edge."""

from __future__ import annotations

import warnings
from functools import cache, partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.envs.taxi.labels import true_propositions
from rmgeco.envs.taxi.machines import build_machine
from rmgeco.envs.taxi.multi_taxi import MultiTaxi, stack_params
from rmgeco.envs.taxi.navigation import move_table, shortest_path
from rmgeco.envs.taxi.sectors import make_sectors, sector_index
from rmgeco.envs.taxi.settings import get_setting
from rmgeco.envs.taxi.types import Event
from rmgeco.rm.formula import evaluate

KEY = jax.random.key(0)
# Cells of SMALL_4X4_RMGECO with exactly two open neighbours: the 1x1 machine has 60 edges.
TWO_NEIGHBOURS = [(0, 0), (0, 1), (0, 2), (0, 3), (2, 2), (2, 3), (3, 2), (3, 3)]


def _machine(setting: str, sector_size, **pins):
    _, params = get_setting(setting).make_env(**pins)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no unreachable states
        return build_machine(setting, params, sector_size)


def _edges(machine) -> set[tuple[str, str, str, float]]:
    name = machine.name
    return {(name(e.source), name(e.target), str(e.formula), e.reward) for e in machine.edges}


def test_sector_index_blocks_and_remainders():
    assert sector_index(4, 4, 2).tolist() == [
        [0, 0, 1, 1],
        [0, 0, 1, 1],
        [2, 2, 3, 3],
        [2, 2, 3, 3],
    ]
    assert sector_index(4, 4, 3).tolist() == [[0, 0, 0, 1]] * 3 + [[2, 2, 2, 3]]
    assert sector_index(4, 4, 1).max() == 15
    assert sector_index(4, 4, "whole").tolist() == [[0] * 4] * 4
    with pytest.raises(ValueError, match="resolution: 0; allowed: 1 to 100"):
        sector_index(4, 4, 0)


def test_sector_adjacency_respects_walls():
    _, params = get_setting("gn").make_env()
    sectors = make_sectors(params, 2)
    # Rows 2 and 3 are walled between columns 1 and 2: the bottom sectors do not touch.
    assert [sectors.neighbours(k) for k in range(4)] == [[1, 2], [0, 3], [0], [1]]
    cells = make_sectors(params, 1)
    assert cells.neighbours(cells.of((3, 1))) == [9]  # (3, 1) only opens north, to (2, 1)
    assert int(cells.adjacency.sum()) == 38  # 19 passable borders, both ways


def test_gn_machine_sizes_match_the_paper():
    sizes = [_machine("gn", s, passenger_start_cells=[(0, 0)]) for s in ("whole", 2, 1)]
    assert [m.num_states for m in sizes] == [3, 6, 18]
    assert [len(m.edges) for m in sizes] == [5, 14, 60]
    for cell in TWO_NEIGHBOURS:
        assert len(_machine("gn", 1, passenger_start_cells=[cell]).edges) == 60
    # 16 self-loops + 38 sector edges + on_passenger loop + pickup + 2 per open neighbour.
    assert len(_machine("gn", 1, passenger_start_cells=[(1, 1)]).edges) == 56 + 2 * 4
    assert len(_machine("gn", 1, passenger_start_cells=[(3, 0)]).edges) == 56 + 2 * 1


def test_gn_machine_edges_and_formulas():
    machine = _machine("gn", 2, passenger_start_cells=[(0, 0)])
    assert machine.state_names == ("S0", "S1", "S2", "S3", "on_passenger", "picked_up")
    edges = _edges(machine)
    assert ("S0", "S1", "!s0 & s1 & !s2 & !on_passenger", 0.0) in edges
    assert ("S0", "on_passenger", "on_passenger", 0.0) in edges
    assert ("S3", "S3", "!s1 & s3", 0.0) in edges
    assert ("on_passenger", "on_passenger", "on_passenger & !picked_up", 0.0) in edges
    assert ("on_passenger", "picked_up", "picked_up", 1.0) in edges
    assert not any(s == "S2" and t == "S3" for s, t, _, _ in edges)  # walled apart
    assert [e.reward for e in machine.edges].count(1.0) == 1
    assert machine.start_state({"s3"}) == 3
    assert machine.start_state({"s0", "on_passenger"}) == 4


def test_whole_map_gn_machine_is_the_same_in_every_context():
    machines = [_machine("gn", None, passenger_start_cells=[c]) for c in [(0, 0), (2, 1), (3, 3)]]
    assert _edges(machines[0]) == _edges(machines[1]) == _edges(machines[2])
    assert _edges(machines[0]) == _edges(_machine("gn", None))  # unpinned passenger too
    assert (
        len(
            _edges(_machine("gn", 2, passenger_start_cells=[(3, 3)]))
            ^ _edges(_machine("gn", 2, passenger_start_cells=[(0, 0)]))
        )
        > 0
    )


def test_other_settings_sizes_and_stage_edges():
    apples = {"passenger_start_cells": [(0, 0), (2, 1), (3, 3)]}
    pins = {"passenger_start_cells": [(0, 0)], "passenger_destinations": [(3, 3)]}
    assert [_machine("ap", s, **apples).num_states for s in (None, 2, 1)] == [7, 16, 52]
    assert [_machine("pd", s, **pins).num_states for s in (None, 2, 1)] == [5, 11, 35]
    assert [_machine("pdfc", s, **pins).num_states for s in (None, 2, 1)] == [9, 21, 69]
    pd = _edges(_machine("pd", 2, **pins))
    assert (
        "on_passenger",
        "carrying_S0",
        "s0 & picked_up & !at_destination & !delivered",
        0.0,
    ) in pd
    assert ("carrying_at_destination", "delivered", "delivered", 1.0) in pd
    pdfc = _edges(_machine("pdfc", None, **pins))
    assert ("low_at_station", "S0", "s0 & !on_passenger & !fuel_low", 0.0) in pdfc  # refuel
    assert ("carrying_low_S0", "delivered", "delivered", 1.0) in pdfc  # delivered while low
    assert not any(s.startswith("low_S") and t == "S0" for s, t, _, _ in pdfc)
    ap = _edges(_machine("ap", None, **apples))
    assert ("picked2_on_apple", "all_picked", "picked_ge3", 1.0) in ap


def test_builders_reject_what_their_machines_cannot_follow():
    _, params = get_setting("pd").make_env(no_intermediate_dropoff=False)
    with pytest.raises(ValueError, match="no_intermediate_dropoff"):
        build_machine("pd", params, 2)
    _, params = get_setting("pd").make_env(num_passengers=2)
    with pytest.raises(ValueError, match="pickup_order"):
        build_machine("pd", params, 2)
    with pytest.raises(ValueError, match="allowed: 'gn'"):
        build_machine("taxi", params, 2)


def _policy(env: MultiTaxi, params, state, key, to_station):
    """Mostly random, but pick up, drop off and refuel where they work, and head for a station
    when fuel is low, so that stages and refuels happen often (a uniform policy rarely
    delivers with fuel). ``to_station``: int[R, C], a move toward the nearest station."""
    names = env.action_names()
    cell = state.taxi_cell[0]
    low = state.fuel[0] <= params.max_fuel[0] // 2
    on_waiting = ((state.passenger_cell == cell).all(1) & (state.passenger_taxi < 0)).any()
    on_goal = ((state.passenger_destination == cell).all(1) & (state.passenger_taxi == 0)).any()
    station = params.station_type[cell[0], cell[1]] == params.fuel_type[0]
    wants = [
        ("pickup", on_waiting),
        ("dropoff", on_goal),
        ("refuel", station & low),
    ]
    move_key, any_key, coin_key = jax.random.split(key, 3)
    action = jax.random.randint(move_key, (), 0, 4)
    action = jnp.where(
        low & (jax.random.uniform(move_key) < 0.7), to_station[cell[0], cell[1]], action
    )
    for name, wanted in wants:
        if name in names:
            action = jnp.where(wanted, names.index(name), action)
    noise = jax.random.randint(any_key, (), 0, env.num_actions)
    return jnp.where(jax.random.uniform(coin_key) < 0.2, noise, action)


@partial(jax.jit, static_argnums=(0, 3))
def _rollouts(env: MultiTaxi, params, keys, num_steps: int, to_station):
    """States after reset and after every step of episodes, one per key and context."""

    def episode(params, key):
        _, state = env.reset(key, params)

        def body(state, key):
            action = _policy(env, params, state, key, to_station)
            _, state, _, term, trunc, info = env.step(key, state, action, params)
            return state, (state, term | trunc, info["events"][0, Event.OBJECTIVE])

        keys = jax.random.split(key, num_steps)
        _, (states, done, met) = jax.lax.scan(body, state, keys)
        first = jax.tree.map(lambda x: x[None], state)
        states = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), first, states)
        return states, done, met

    return jax.vmap(episode)(params, keys)


CONTEXTS = {
    "gn": [{"passenger_start_cells": [c]} for c in [(0, 0), (2, 1), (1, 3)]],
    "ap": [
        {"passenger_start_cells": [(0, 0), (2, 1), (3, 3)]},
        {"passenger_start_cells": [(0, 3), (1, 1), (3, 0)]},
    ],
    "pd": [
        {"passenger_start_cells": [p], "passenger_destinations": [d]}
        for p, d in [((0, 0), (3, 3)), ((3, 1), (0, 2))]
    ],
    "pd2": [
        {
            "num_passengers": 2,
            "pickup_order": (0, 1),
            "max_capacity": 1,
            "passenger_start_cells": [(0, 0), (3, 2)],
            "passenger_destinations": [(2, 1), (0, 3)],
        }
    ],
    "pdfc": [
        {"passenger_start_cells": [p], "passenger_destinations": [d], "max_fuel": 30}
        for p, d in [((0, 0), (3, 3)), ((3, 1), (0, 2))]
    ],
}


def _to_station(params) -> np.ndarray:
    """int[R, C]: the first move of a shortest path to the nearest F station (0 if none)."""
    table = move_table(params)
    stations = [tuple(int(v) for v in c) for c in np.argwhere(np.asarray(params.station_type) == 1)]
    out = np.zeros(params.blocked.shape, dtype=np.int32)
    for cell in np.ndindex(*out.shape):
        paths = [shortest_path(table, cell, s) for s in stations if s != cell]
        if paths:
            out[cell] = min(paths, key=len)[0]
    return out


@cache
def _trajectories(setting: str):
    task = get_setting(setting.rstrip("2"))  # pd2: pd with two passengers
    envs = [task.make_env(**pins) for pins in CONTEXTS[setting]]
    env = envs[0][0]
    episodes = 48 if setting == "pd2" else 24  # two deliveries finish less often
    params = stack_params([p for _, p in envs for _ in range(episodes)])
    keys = jax.random.split(jax.random.key(7), len(envs) * episodes)
    states, done, met = _rollouts(env, params, keys, 150, jnp.asarray(_to_station(envs[0][1])))
    return env, [p for _, p in envs], episodes, states, np.asarray(done), np.asarray(met)


def _run(machine, names, labels, done, met) -> tuple[bool, set[tuple[int, int]]]:
    """Step the Python machine through one episode; check its terminal matches the objective."""
    state = machine.start_state(true_propositions(names, labels[0]))
    used = set()
    for t in range(len(done)):
        nxt, reward = machine.step(state, true_propositions(names, labels[t + 1]))
        used.add((state, nxt))
        assert (reward == 1.0) == bool(met[t]) == machine.is_terminal(nxt)
        state = nxt
        if done[t]:
            break
    return machine.is_terminal(state), used


@pytest.mark.parametrize("setting", ["gn", "ap", "pd", "pd2", "pdfc"])
def test_random_episodes_never_miss_an_edge(setting):
    env, contexts, episodes, states, done, met = _trajectories(setting)
    setting = setting.rstrip("2")
    task = get_setting(setting)
    for sector_size in ("whole", 3, 2, 1):
        names = task.propositions(env.config, sector_size)
        labels_of = jax.vmap(task.labels(env.config, sector_size), (0, None))  # over time
        labeller = jax.jit(jax.vmap(labels_of, (0, None)))  # over episodes
        finished, used = 0, set()
        for c, params in enumerate(contexts):
            machine = build_machine(setting, params, sector_size)
            rows = slice(c * episodes, (c + 1) * episodes)
            batch = jax.tree.map(lambda x, rows=rows: x[rows], states)
            labels = np.asarray(labeller(batch, params))
            for e in range(episodes):
                ended, edges = _run(machine, names, labels[e], done[rows][e], met[rows][e])
                finished += ended
                used |= {(c, u, v) for u, v in edges}
        assert finished > 0, f"{setting} at {sector_size}: no random episode finished the task"
        if setting == "pdfc":
            names_of = build_machine(setting, contexts[0], sector_size).name
            refuels = [
                (u, v)
                for _, u, v in used
                if names_of(u).endswith("low_at_station") and "low" not in names_of(v)
            ]
            assert refuels, "no refuel while low was exercised"


STEP = jax.jit(MultiTaxi.step, static_argnums=0)


def _classes(machine, label: set[str]) -> list[int]:
    return [u for u, f in enumerate(machine.state_formulas) if f is not None and evaluate(f, label)]


@pytest.mark.parametrize(
    ("setting", "pins"),
    [
        ("ap", {"passenger_start_cells": [(0, 0), (0, 1), (1, 1)]}),
        (
            "pdfc",
            {"passenger_start_cells": [(0, 0)], "passenger_destinations": [(3, 1)], "max_fuel": 6},
        ),
    ],
)
def test_machine_state_is_always_the_class_of_the_label(setting, pins):
    """Over every reachable env state and action (breadth-first, every start cell), exactly
    one state formula holds for each label and the machine steps to the next label's state."""
    task = get_setting(setting)
    env, params = task.make_env(**pins)
    sizes = ("whole", 2, 1)
    labellers = {z: jax.jit(task.labels(env.config, z)) for z in sizes}
    machines = {z: build_machine(setting, params, z) for z in sizes}
    names = {z: task.propositions(env.config, z) for z in sizes}

    def labels(state):
        return {z: true_propositions(names[z], labellers[z](state, params)) for z in sizes}

    _, base = env.reset(jax.random.key(0), params)
    frontier = [
        base.replace(taxi_cell=jnp.asarray([cell], dtype=jnp.int32)) for cell in np.ndindex(4, 4)
    ]
    seen = {_key(s) for s in frontier}
    while frontier:
        fresh = []
        for state in frontier:
            before = labels(state)
            for action in range(env.num_actions):
                _, nxt, _, term, trunc, info = STEP(env, KEY, state, action, params)
                after, met = labels(nxt), bool(info["events"][0, Event.OBJECTIVE])
                for z, machine in machines.items():
                    (u,) = _classes(machine, before[z])
                    v, reward = machine.step(u, after[z])
                    assert (reward == 1.0) == met == machine.is_terminal(v)
                    assert met or _classes(machine, after[z]) == [v]
                if not (term or trunc) and _key(nxt) not in seen:
                    seen.add(_key(nxt))
                    fresh.append(nxt)
        frontier = fresh
    assert len(seen) > 100


def _key(state) -> tuple[bytes, ...]:
    """A state's identity, steps and time left out (they do not change labels)."""
    parts = (state.taxi_cell, state.fuel, state.passenger_taxi, state.picked_up, state.arrived)
    return tuple(np.asarray(x).tobytes() for x in parts)
