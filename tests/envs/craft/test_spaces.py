"""Craft's context spaces: ``tasks`` (which task on one map) and ``maps`` (which map for one
task) draw distinct, reproducible context sets; the space names are Craft's own."""

from __future__ import annotations

import numpy as np
import pytest

from rmgeco.core.context_sets import load_context_set
from rmgeco.core.registry import get_context_space, spaces_for
from rmgeco.envs.craft.grid import load_map
from rmgeco.envs.craft.task import TASKS, task_machine


def test_tasks_draws_every_task_on_the_map_of_the_option(tmp_path) -> None:
    space = get_context_space("tasks", "craft")
    contexts = space.sample("craft", 9, 1, seed=0, map=3)
    names = [c.description["task"] for c in (*contexts.target, *contexts.source)]
    assert sorted(names) == sorted(TASKS)
    walls = np.asarray(load_map(3).walls)
    for context in (*contexts.source, *contexts.target):
        assert context.machine == task_machine(context.description["task"])
        np.testing.assert_array_equal(np.asarray(context.params.walls), walls)
    smaller = space.sample("craft", 1, 1, seed=0, map=3)
    assert smaller.target[0].description == contexts.target[0].description  # targets first
    contexts.save(tmp_path / "craft.json")
    again = load_context_set(tmp_path / "craft.json")
    assert [c.description for c in again.source] == [c.description for c in contexts.source]
    with pytest.raises(ValueError, match="11 distinct contexts requested, but only 10 exist"):
        space.sample("craft", 10, 1, seed=0)


def test_the_tasks_option_limits_the_draw_to_the_published_single_task() -> None:
    space = get_context_space("tasks", "craft")
    single = space.sample("craft", 1, 0, seed=5, map=2, tasks=["t10"])
    assert [c.description for c in single.source] == [{"task": "t10"}]
    assert single.options == {"map": 2, "tasks": ["t10"]}  # recorded, so it draws again
    for bad in (["t11"], "t10", [], ["t1", "t1"]):
        with pytest.raises(ValueError, match=r"tasks: .*give a list of distinct task names"):
            space.sample("craft", 1, 0, tasks=bad)


def test_maps_draws_maps_for_t10_unless_told() -> None:
    space = get_context_space("maps", "craft")
    contexts = space.sample("craft", 4, 2, seed=1)
    maps = [c.description["map"] for c in (*contexts.target, *contexts.source)]
    assert len(set(maps)) == 6 and all(0 <= m <= 10 for m in maps)
    assert {c.machine for c in contexts.source} == {task_machine("t10")}
    first = contexts.source[0]
    np.testing.assert_array_equal(np.asarray(first.params.object_grid),
                                  load_map(first.description["map"]).objects)  # fmt: skip
    t3 = space.sample("craft", 2, 0, seed=1, task="t3")
    assert {c.machine for c in t3.source} == {task_machine("t3")}
    with pytest.raises(ValueError, match="option 'map' is what this space draws"):
        space.sample("craft", 1, 0, map=1)
    with pytest.raises(ValueError, match="12 distinct contexts requested, but only 11 exist"):
        space.sample("craft", 12, 0)


def test_space_names_belong_to_their_environment() -> None:
    assert spaces_for("craft") == ["tasks", "maps"] and spaces_for("office") == ["tasks", "objects"]
    assert get_context_space("tasks", "craft") is not get_context_space("tasks", "office")
    assert get_context_space("tasks", "office").sample("office", 1, 0).task.name == "office"
    with pytest.raises(ValueError, match="unknown context space 'objects' for task 'craft'; "
                                         "allowed: tasks, maps"):  # fmt: skip
        get_context_space("objects", "craft")
    with pytest.raises(ValueError, match="draws craft contexts; setting 'office'"):
        get_context_space("maps", "craft").sample("office", 1, 0)
