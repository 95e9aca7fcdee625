"""Office's context spaces: ``tasks`` and ``objects`` draw distinct, feasible, reproducible
context sets, saved and loaded as JSON."""

from __future__ import annotations

import numpy as np
import pytest

from rmgeco.core.context_sets import load_context_set
from rmgeco.core.registry import get_context_space
from rmgeco.envs.office.grid import DEFAULT_OBJECTS, PROPOSITIONS, START
from rmgeco.envs.office.task import optimal_steps


def test_tasks_draws_distinct_tasks_targets_first():
    space = get_context_space("tasks", "office")
    contexts = space.sample("office", 3, 1, seed=0)
    names = [c.description["task"] for c in (*contexts.target, *contexts.source)]
    assert sorted(names) == ["t1", "t2", "t3", "t4"]
    one = space.sample("office", 1, 1, seed=0)
    assert one.target[0].description == contexts.target[0].description
    assert one.source[0].description == contexts.source[0].description
    # every context's machine is its task's; the map is the published one
    grids = {
        np.asarray(c.params.object_grid).tobytes() for c in (*contexts.source, *contexts.target)
    }
    assert len(grids) == 1
    with pytest.raises(ValueError, match="5 distinct contexts requested, but only 4 exist"):
        space.sample("office", 4, 1, seed=0)


def test_objects_draws_feasible_maps_with_fixed_marks_and_plants():
    contexts = get_context_space("objects", "office").sample("office", 5, 1, seed=3, max_steps=200)
    everything = (*contexts.source, *contexts.target)
    grids = [np.asarray(c.params.object_grid) for c in everything]
    assert len({g.tobytes() for g in grids}) == 6
    for context, grid in zip(everything, grids, strict=True):
        for letter in "abcdn":
            cells = {tuple(c) for c in np.argwhere(grid == PROPOSITIONS.index(letter))}
            assert cells == set(DEFAULT_OBJECTS[letter])
        counts = {p: int((grid == i).sum()) for i, p in enumerate(PROPOSITIONS)}
        assert (counts["e"], counts["f"], counts["g"]) == (1, 2, 1)
        assert grid[START] == -1
        steps = optimal_steps(context.params, context.machine)
        assert steps is not None and steps <= 200
    assert contexts.env_options == {"task": "t3", "max_steps": 200}


def test_office_sets_round_trip_through_json(tmp_path):
    contexts = get_context_space("objects", "office").sample("office", 2, 1, seed=1, task="t1")
    contexts.save(tmp_path / "contexts.json")
    loaded = load_context_set(tmp_path / "contexts.json")
    assert loaded.to_json() == contexts.to_json()
    assert loaded.task.name == "office" and loaded.source[0].machine == contexts.source[0].machine
    for a, b in zip(loaded.source, contexts.source, strict=True):
        assert np.array_equal(np.asarray(a.params.object_grid), np.asarray(b.params.object_grid))


def test_spaces_refuse_what_they_draw_and_other_tasks():
    with pytest.raises(ValueError, match="option 'task' is what this space draws"):
        get_context_space("tasks", "office").sample("office", 1, 1, task="t2")
    with pytest.raises(ValueError, match="option 'objects' is what this space draws"):
        get_context_space("objects", "office").sample("office", 1, 1, objects={})
    with pytest.raises(ValueError, match="setting 'gn', allowed: office"):
        get_context_space("objects", "office").sample("gn", 1, 1)
    assert not get_context_space("obstacles", "gn").supports("office")
