"""Context spaces: distinct, seeded, disjoint source / target sets; connected obstacle maps;
hidden or observed pinned cells; exact counts; JSON round trips that rebuild everything."""

from __future__ import annotations

import itertools
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.core.context_sets import load_context_set
from rmgeco.envs.taxi import draws as walls
from rmgeco.envs.taxi.maps import parse_map
from rmgeco.envs.taxi.multi_taxi import make_env
from rmgeco.envs.taxi.navigation import move_table, shortest_path
from rmgeco.envs.taxi.options import TaxiOptions
from rmgeco.envs.taxi.spaces import CONTEXT_SPACES, ContextSet, get_context_space

GN, PD = "gn", "pd"  # Grid Navigation (pickup only) and Pickup-and-Drop-off, 4x4 map
BASE = parse_map(
    ["+-------+", "| : | : |", "| : : : |", "| : | | |", "| | | : |", "+-------+"]
)  # SMALL_4X4_RMGECO


def sample(space: str, num_source: int = 10, num_target: int = 1, seed: int = 0, **options):
    return get_context_space(space).sample(GN, num_source, num_target, seed, **options)


@pytest.fixture(scope="module")
def obstacles() -> ContextSet:
    return sample("obstacles")


@pytest.fixture(scope="module")
def fixed() -> ContextSet:
    return sample("fixed-entities", 8, 2)


def keys(context_set: ContextSet, which: str) -> list[str]:
    return [json.dumps(c.description, sort_keys=True) for c in context_set.contexts(which)]


@pytest.mark.parametrize("name", ["obstacles", "fixed"])
def test_contexts_are_distinct_and_targets_disjoint_from_sources(name, request) -> None:
    context_set = request.getfixturevalue(name)
    source, target = keys(context_set, "source"), keys(context_set, "target")
    assert len(set(source)) == len(source) == len(context_set.source)
    assert len(set(target)) == len(target)
    assert not set(source) & set(target)


def test_same_seed_gives_the_same_set_and_other_seeds_differ(fixed) -> None:
    again = sample("fixed-entities", 8, 2)
    assert again.to_json() == fixed.to_json()
    other = sample("fixed-entities", 8, 2, seed=1)
    assert keys(other, "source") != keys(fixed, "source")
    obstacles_a = sample("obstacles", 3, 1, seed=5)
    obstacles_b = sample("obstacles", 3, 1, seed=6)
    assert keys(obstacles_a, "source") != keys(obstacles_b, "source")


def test_targets_do_not_depend_on_num_source_and_sources_nest(fixed) -> None:
    small = sample("fixed-entities", 3, 2)
    assert keys(small, "target") == keys(fixed, "target")
    assert keys(small, "source") == keys(fixed, "source")[:3]


def test_every_obstacle_map_is_connected_and_the_passenger_reachable_from_every_cell(
    obstacles,
) -> None:
    passenger = (0, 0)  # the documented default: the first free cell
    for context in (*obstacles.source, *obstacles.target):
        assert np.asarray(context.params.passenger_start).tolist() == [list(passenger)]
        arrays = parse_map(context.description["domain_map"])
        assert (arrays.wall_east == np.asarray(context.params.wall_east)).all()
        for column in range(3):  # no separator column is fully walled
            assert not arrays.wall_east[:, column].all()
        table = move_table(context.params)
        for cell in itertools.product(range(4), range(4)):
            path = shortest_path(table, cell, passenger)  # raises if unreachable
            back = shortest_path(table, passenger, cell)
            assert len(path) >= abs(cell[0]) + abs(cell[1]) and len(back) == len(path)


def test_obstacles_share_everything_but_the_walls(obstacles) -> None:
    first = obstacles.source[0].params
    for context in obstacles.source[1:]:
        for name in ("blocked", "station_type", "passenger_start", "taxi_start"):
            assert (
                np.asarray(getattr(context.params, name)) == np.asarray(getattr(first, name))
            ).all()
    walls_seen = {np.asarray(c.params.wall_east).tobytes() for c in obstacles.source}
    assert len(walls_seen) == len(obstacles.source)


def test_a_fully_walled_separator_column_loses_exactly_one_wall() -> None:
    slots = walls.wall_slots(BASE)
    assert len(slots) == 12
    column_one = {(r, 1) for r in range(4)}
    chosen = column_one | {(0, 0), (2, 2)}
    repaired = walls.repair_full_columns(np.random.default_rng(0), chosen, slots)
    removed = chosen - repaired
    assert len(removed) == 1 and removed <= column_one and repaired <= chosen
    untouched = {(0, 0), (1, 0), (2, 0)}  # column 0 has a gap: nothing to repair
    assert walls.repair_full_columns(np.random.default_rng(0), untouched, slots) == untouched
    rng = np.random.default_rng(1)
    for _ in range(300):
        drawn = set(walls.draw_walls(rng, slots))
        assert all(not {(r, c) for r in range(4)} <= drawn for c in range(3))


def test_wall_pattern_count_matches_brute_force_on_a_small_map() -> None:
    arrays = parse_map(["+-----+", "| : : |", "| : : |", "+-----+"])  # 2 x 3: 4 slots
    slots = walls.wall_slots(arrays)
    params = make_env(domain_map=["+-----+", "| : : |", "| : : |", "+-----+"])[1]
    connected = 0
    for size in range(len(slots) + 1):
        for chosen in itertools.combinations(slots, size):
            wall_east = walls.with_walls(arrays, chosen).wall_east
            connected += walls.is_connected(params.replace(wall_east=jnp.asarray(wall_east)))
    assert walls.count_wall_patterns(arrays, slots) == connected == 9
    assert walls.count_wall_patterns(BASE, walls.wall_slots(BASE)) == 15**3


def test_pin_count_matches_brute_force() -> None:
    free = [(0, c) for c in range(4)]
    for pickup_only, distinct in itertools.product([True, False], [True, False]):
        options = TaxiOptions(
            num_passengers=2, pickup_only=pickup_only, distinct_destinations=distinct
        )
        found, rng = set(), np.random.default_rng(0)
        for _ in range(4000):
            pins = walls.draw_pins(rng, free, options)
            if pins is not None:
                found.add(json.dumps(pins, sort_keys=True))
        assert walls.count_pins(len(free), options) == len(found)


def test_fixed_entities_share_the_map_differ_in_pins_and_hide_them(fixed) -> None:
    first = fixed.source[0].params
    pins = set()
    for context in (*fixed.source, *fixed.target):
        assert (np.asarray(context.params.wall_east) == BASE.wall_east).all()
        assert (np.asarray(context.params.blocked) == np.asarray(first.blocked)).all()
        start = np.asarray(context.params.passenger_start).tolist()
        assert start == context.description["passenger_start_cells"]
        pins.add(json.dumps(start))
    assert len(pins) == len(fixed.source) + len(fixed.target)
    meanings = fixed.env().observation_meanings()
    assert meanings == ["taxi_row", "taxi_col", "taxi_is_dead", "passenger0_picked_up"]


def test_changing_entities_observe_the_pins_and_observe_entities_overrides() -> None:
    changing = sample("changing-entities", 2, 1)
    assert changing.env().observation_meanings() == [
        "taxi_row", "taxi_col", "taxi_is_dead", "passenger0_row", "passenger0_col",
        "passenger0_picked_up",
    ]  # fmt: skip
    hidden = sample("changing-entities", 2, 1, observe_entities=False)
    shown = sample("fixed-entities", 2, 1, observe_entities=True)
    assert "passenger0_row" not in hidden.env().observation_meanings()
    assert "passenger0_row" in shown.env().observation_meanings()
    assert keys(hidden, "source") == keys(changing, "source")  # the switch changes only the obs
    pd = get_context_space("fixed-entities").sample(PD, 2, 1, seed=0)
    assert not any("destination" in m for m in pd.env().observation_meanings())
    assert all("passenger_destinations" in c.description for c in pd.source)


def test_batched_params_reset_into_the_pinned_cells(fixed) -> None:
    env, params = fixed.env(), fixed.params("source")
    assert params.passenger_start.shape == (len(fixed.source), 1, 2)
    keys_ = jax.random.split(jax.random.key(0), len(fixed.source))
    _, states = jax.vmap(env.reset)(keys_, params)
    assert (np.asarray(states.passenger_cell) == np.asarray(params.passenger_start)).all()


@pytest.mark.parametrize("name", ["obstacles", "fixed"])
def test_json_round_trip_rebuilds_equal_params_and_machines(name, request, tmp_path) -> None:
    context_set = request.getfixturevalue(name)
    path = tmp_path / "contexts.json"
    context_set.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["contexts.json"]  # no temp file left
    loaded = load_context_set(path)
    assert loaded.to_json() == context_set.to_json()
    for which in ("source", "target"):
        for old, new in zip(context_set.contexts(which), loaded.contexts(which), strict=True):
            assert new.description == old.description
            assert new.machine == old.machine
            for a, b in zip(jax.tree.leaves(old.params), jax.tree.leaves(new.params), strict=True):
                assert a.dtype == b.dtype and np.array_equal(a, b)


def test_impossible_requests_raise_with_the_count() -> None:
    with pytest.raises(ValueError, match="17 distinct contexts requested, but only 16 exist"):
        sample("fixed-entities", 16, 1)
    with pytest.raises(ValueError, match="only 240 exist"):
        get_context_space("changing-entities").sample(PD, 240, 1)
    with pytest.raises(ValueError, match="only 3375 exist"):
        sample("obstacles", 3375, 1)
    with pytest.raises(ValueError, match=r"found only .* in 3 draws"):
        sample("obstacles", 10, 1, max_draws=3)
    assert len(sample("fixed-entities", 15, 1).source) == 15  # every cell, none left over


def test_bad_names_and_options_are_refused() -> None:
    with pytest.raises(ValueError, match="obstacles, fixed-entities, changing-entities"):
        get_context_space("changing-map")
    with pytest.raises(ValueError, match="option 'passenger_start_cells' is not allowed"):
        sample("fixed-entities", passenger_start_cells=[(0, 0)])
    with pytest.raises(ValueError, match="option 'walls' is not allowed"):
        sample("obstacles", walls=3)
    assert set(CONTEXT_SPACES) == {"obstacles", "fixed-entities", "changing-entities",
                                   "walls-entities"}  # fmt: skip


def test_obstacle_pins_can_be_chosen_or_drawn() -> None:
    pinned = sample("obstacles", 2, 1, passenger_start_cells=[(2, 3)])
    assert all(np.asarray(c.params.passenger_start).tolist() == [[2, 3]] for c in pinned.source)
    drawn = [sample("obstacles", 1, 1, seed=s, entity_placement="drawn") for s in range(6)]
    cells = {json.dumps(d.env_options["passenger_start_cells"]) for d in drawn}
    assert len(cells) > 1


def test_machines_differ_per_context_at_sector_size_1_and_not_for_the_whole_map() -> None:
    for space in ("obstacles", "fixed-entities"):
        fine = sample(space, 4, 1, resolution=1).machines("source")
        assert all(a != b for a, b in itertools.combinations(fine, 2))
        whole = sample(space, 4, 1, resolution=None).machines("source")
        assert all(m == whole[0] for m in whole) and whole[0].num_states == 3


def test_walls_entities_draws_walls_and_hidden_pins_per_context() -> None:
    worlds = sample("walls-entities", 30, 5, domain_map="SMALL_MAP")
    contexts = (*worlds.source, *worlds.target)
    assert len(set(keys(worlds, "source")) | set(keys(worlds, "target"))) == 35
    walled = {json.dumps(c.description["domain_map"]) for c in contexts}
    cells = {json.dumps(c.description["passenger_start_cells"]) for c in contexts}
    assert len(walled) > 25 and len(cells) > 10  # both vary (5 x 5: 25 cells)
    for context in contexts:
        passenger = tuple(context.description["passenger_start_cells"][0])
        assert np.asarray(context.params.passenger_start).tolist() == [list(passenger)]
        table = move_table(context.params)
        for cell in itertools.product(range(5), range(5)):
            shortest_path(table, cell, passenger)  # connected: raises if unreachable
    assert worlds.env().observation_meanings() == [
        "taxi_row", "taxi_col", "taxi_is_dead", "passenger0_picked_up"]  # fmt: skip
