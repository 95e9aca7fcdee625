"""Water's tasks: the reference's machines over all 64 label sets, the explicit fall-off of t9
and t10 (where the reference pays 1), the task's options, contexts and context spaces."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rmgeco.core.registry import get_context_space, make_task
from rmgeco.envs.water import PROPOSITIONS, TASKS, load_world, task_machine

LABEL_SETS = [frozenset(c) for n in range(7) for c in itertools.combinations(PROPOSITIONS, n)]


def failure_terminal(machine) -> int:
    """The terminal no rewarding edge enters: the explicit fall-off (rmgeco.rm.falloff)."""
    rewarded = {machine.step(u, label)[0] for u in range(machine.num_states)
                if not machine.is_terminal(u) for label in LABEL_SETS
                if machine.step(u, label)[1] > 0}  # fmt: skip
    (failure,) = set(machine.terminals) - rewarded
    return failure


def test_the_machines_have_the_published_sizes_and_t1_to_t8_never_fall_off() -> None:
    machines = {name: task_machine(name) for name in TASKS}
    assert len(LABEL_SETS) == 64
    assert all(m.propositions == PROPOSITIONS for m in machines.values())
    live = {n: m.num_states - len(m.terminals) for n, m in machines.items()}
    assert [live[n] for n in TASKS] == [2, 2, 2, 8, 8, 8, 26, 15, 3, 3]  # 77 in all
    for name in TASKS[:8]:  # complete: no failure terminal was needed
        machine = machines[name]
        assert len(machine.terminals) == 1
        for u in range(machine.num_states):
            if not machine.is_terminal(u):
                for label in LABEL_SETS:
                    v, reward = machine.step(u, label)
                    assert (reward == 1.0) == machine.is_terminal(v)
    t4 = machines["t4"]
    # a and c at once from the start: the file makes a win (its edge needs a; c's needs !a).
    assert t4.step(t4.initial, frozenset("ac")) == t4.step(t4.initial, frozenset("a"))
    assert t4.step(t4.initial, frozenset("ac")) != t4.step(t4.initial, frozenset("c"))


@pytest.mark.parametrize(("name", "order"), [("t9", "abc"), ("t10", "def")])
def test_t9_and_t10_fail_on_a_wrong_ball_where_the_reference_pays_one(name, order) -> None:
    machine = task_machine(name)
    failure, u = failure_terminal(machine), machine.initial
    states = [u]
    for letter in order[:2]:
        u, reward = machine.step(u, frozenset(letter))
        assert reward == 0.0 and not machine.is_terminal(u)
        states.append(u)
    last = states[-1]
    assert machine.step(last, frozenset(order[2])) == (machine.step(last, frozenset(order[2]))[0],
                                                      1.0)  # fmt: skip
    assert machine.is_terminal(machine.step(last, frozenset(order[2]))[0])
    # From the last state a wrong ball, or the right one with another, fails with reward 0;
    # the reference's merged terminal pays 1 for both (its known issue #50).
    wrong = next(c for c in PROPOSITIONS if c not in order)
    assert len(machine.terminals) == 2  # the goal and the explicit failure
    for label in (frozenset(wrong), frozenset(order[2] + wrong), frozenset(order[0])):
        assert machine.step(last, label) == (failure, 0.0)
    for u in states:
        assert machine.step(u, frozenset()) == (u, 0.0)  # no contact: stay
        falls = [label for label in LABEL_SETS if machine.step(u, label)[0] == failure]
        assert len(falls) == 62  # only "no contact" and exactly the awaited colour go on


def test_a_context_is_a_task_from_a_start_state_and_bad_options_are_named() -> None:
    task = make_task("water", {"max_steps": 300}, 1)
    context = task.context({"task": "t4", "map": 8})
    assert context.machine == task_machine("t4")
    np.testing.assert_allclose(np.asarray(context.params.start_positions),
                               load_world(8).positions, atol=1e-4)  # fmt: skip
    assert int(context.params.max_steps) == 300
    assert task.return_bounds(context) is None  # no exact optimum in a continuous world
    assert "no exact optimum" in task.describe_optimum(context)
    with pytest.raises(ValueError, match="unknown Water task 't11'; allowed: t1, t2"):
        make_task("water", {"task": "t11"}, 1)
    with pytest.raises(ValueError, match=r"map: 12; allowed: 0-10"):
        make_task("water", {"map": 12}, 1)
    with pytest.raises(ValueError, match="max_steps: 0; give a positive number of steps"):
        make_task("water", {"max_steps": 0}, 1)
    with pytest.raises(ValueError, match=r"water: unknown option.*'world'; allowed: map"):
        make_task("water", {"world": 2}, 1)
    with pytest.raises(ValueError, match=r"water context: unknown key.*'objects'"):
        task.context({"objects": {}})
    with pytest.raises(ValueError, match="resolution: 2; allowed: 1"):
        make_task("water", {}, 2)


def test_the_spaces_draw_tasks_on_a_map_and_maps_for_a_task() -> None:
    tasks = get_context_space("tasks", "water").sample("water", 9, 1, seed=0, map=3)
    drawn = [c.description["task"] for c in (*tasks.target, *tasks.source)]
    assert sorted(drawn) == sorted(TASKS)
    np.testing.assert_allclose(np.asarray(tasks.source[0].params.start_positions),
                               load_world(3).positions, atol=1e-4)  # fmt: skip
    single = get_context_space("tasks", "water").sample("water", 1, 0, seed=0, tasks=["t10"])
    assert [c.description for c in single.source] == [{"task": "t10"}]
    maps = get_context_space("maps", "water").sample("water", 10, 1, seed=4)
    numbers = [c.description["map"] for c in (*maps.target, *maps.source)]
    assert sorted(numbers) == list(range(11))
    assert all(c.machine == task_machine("t10") for c in maps.source)  # the default task
    with pytest.raises(ValueError, match="option 'map' is what this space draws"):
        get_context_space("maps", "water").sample("water", 2, 1, map=3)
    with pytest.raises(ValueError, match="unknown context space 'objects' for task 'water'"):
        get_context_space("objects", "water")
