"""The Office options are checked at the door: ``max_steps``, ``objects`` and ``task`` of
the wrong type or out of range raise ValueError naming the option and the value."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from rmgeco.core.registry import make_task
from rmgeco.envs.office import office_params
from rmgeco.envs.office.spaces import TASKS_SPACE
from rmgeco.envs.step_limit import MAX_STEPS


@pytest.mark.parametrize("value", [True, 1.5, 10.0, "10", None, 0, MAX_STEPS + 1])
def test_max_steps_must_be_an_int_in_range(value: Any) -> None:
    with pytest.raises(ValueError) as info:
        office_params(max_steps=value)
    assert f"max_steps: {value!r}" in str(info.value)
    assert f"an int from 1 to {MAX_STEPS}" in str(info.value)


def test_max_steps_accepts_python_and_numpy_ints() -> None:
    assert int(office_params(max_steps=MAX_STEPS).max_steps) == MAX_STEPS
    assert int(office_params(max_steps=np.int64(7)).max_steps) == 7


@pytest.mark.parametrize(
    ("objects", "fragments"),
    [
        ([("e", (2, 2))], ["objects: [('e', (2, 2))]", "a mapping letter"]),
        ({"e": (2, 2)}, ["object 'e': cell 2 is not an (x, y) pair"]),
        ({"e": "22"}, ["object 'e': '22'", "a list of (x, y) cells"]),
        ({"e": [(2.5, 2)]}, ["object 'e': cell (2.5, 2) is not an (x, y) pair", "two ints"]),
        ({"e": [(True, 2)]}, ["object 'e': cell (True, 2)"]),
        ({"e": [None]}, ["object 'e': cell None"]),
        ({"E": [(2, 2)]}, ["unknown object 'E'", "allowed: a, b"]),
    ],
)
def test_bad_objects_are_refused(objects: Any, fragments: list[str]) -> None:
    with pytest.raises(ValueError) as info:
        office_params(objects)
    for fragment in fragments:
        assert fragment in str(info.value), (fragment, str(info.value))


@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        ({"task": ["t1"]}, "unknown Office task ['t1']; allowed: t1, t2, t3, t4"),
        ({"task": 1}, "unknown Office task 1"),
        ({"max_steps": 2.5}, "max_steps: 2.5"),
        ({"objects": {"g": [(12, 0)]}}, "'g': cell (12, 0) is outside the grid"),
    ],
)
def test_task_options_are_checked_when_the_task_is_made(options: dict, fragment: str) -> None:
    with pytest.raises(ValueError) as info:
        make_task("office", options, 1)
    assert fragment in str(info.value)


def test_a_context_description_is_checked_too() -> None:
    task = make_task("office", {}, 1)
    with pytest.raises(ValueError, match=r"unknown Office task \{'t': 1\}"):
        task.context({"task": {"t": 1}})
    with pytest.raises(ValueError, match=r"object 'f': cell \(1, 2, 3\)"):
        task.context({"objects": {"f": [[1, 2, 3]]}})


@pytest.mark.parametrize(
    ("args", "options", "fragment"),
    [
        ((True, 1), {}, "num_source=True, num_target=1: need ints >= 1, >= 0"),
        ((2, 1.0), {}, "num_target=1.0"),
        ((2, 1), {"max_draws": 0}, "max_draws: 0; give an int >= 1"),
        ((2, 1), {"max_draws": "9"}, "max_draws: '9'"),
        ((2, 1), {"max_steps": True}, "max_steps: True"),
    ],
)
def test_sample_arguments_are_checked(args: tuple, options: dict, fragment: str) -> None:
    with pytest.raises(ValueError) as info:
        TASKS_SPACE.sample("office", *args, **options)
    assert fragment in str(info.value)
    with pytest.raises(ValueError, match=r"seed: -1; give an int >= 0"):
        TASKS_SPACE.sample("office", 2, 1, seed=-1)


def test_the_tasks_option_limits_what_is_drawn() -> None:
    drawn = TASKS_SPACE.sample("office", 1, 0, seed=3, tasks=["t3"])
    assert [c.description for c in drawn.source] == [{"task": "t3"}]
    with pytest.raises(ValueError, match=r"tasks: 't3'; give a list of distinct task names "
                       "out of t1, t2, t3, t4"):  # fmt: skip
        TASKS_SPACE.sample("office", 1, 0, tasks="t3")
