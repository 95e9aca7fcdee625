"""Office tasks t1-t4: the shipped machines, the fall-off rule, the exact optimum, and
hand-built trajectories through the training loop's episode functions."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.core.context_sets import make_set
from rmgeco.core.registry import make_task
from rmgeco.envs.office.env import office_params
from rmgeco.envs.office.grid import DEFAULT_OBJECTS, PROPOSITIONS
from rmgeco.envs.office.task import OfficeTask, optimal_steps, task_machine
from rmgeco.training.episodes import new_episode, rm_transition, task_reward_of
from rmgeco.training.setup import make_setup
from rmgeco.training.train_config import TrainConfig

UP, RIGHT, DOWN, LEFT = range(4)
# t1 by hand, 15 steps: (2,1) up (2,2) left (1,2) up (1,3) right (2,3) up (2,4) up (2,5) left
# (1,5) up (1,6) right (2,6) up (2,7) right (3,7) down (3,6)=coffee right (4,6) down (4,5)
# down (4,4)=office, avoiding the plant at (1,4).
T1_PATH = [UP, LEFT, UP, RIGHT, UP, UP, LEFT, UP, RIGHT, UP, RIGHT, DOWN, RIGHT, DOWN, DOWN]


def test_machines_read_the_office_alphabet_with_a_distinct_failure_terminal():
    for name, states in (("t1", 4), ("t2", 4), ("t3", 6), ("t4", 6)):
        machine = task_machine(name)
        assert machine.propositions == PROPOSITIONS
        assert machine.num_states == states and len(machine.terminals) == 2
        fail = machine.num_states - 1
        assert machine.name(fail) == "fail" and fail in machine.terminals
        # every non-terminal state falls off on a plant, with reward 0
        for u in set(range(machine.num_states)) - machine.terminals:
            assert machine.step(u, {"n"}) == (fail, 0.0)


def test_t3_takes_coffee_and_mail_in_either_order():
    machine = task_machine("t3")
    for first, second in (("e", "f"), ("f", "e")):
        run = machine.run([set(), {first}, set(), {second}, {"g"}])
        states = [v for _, v, _ in run]
        rewards = [r for _, _, r in run]
        assert states[-1] in machine.terminals and machine.name(states[-1]) != "fail"
        assert rewards == [0, 0, 0, 0, 1]
    # the office before both deliveries pays nothing and ends nothing
    assert machine.step(0, {"g"}) == (0, 0.0)


def test_optimal_steps_of_the_published_map_and_of_a_custom_one():
    task = OfficeTask({})
    steps = {t: optimal_steps(task.context({"task": t}).params, task_machine(t)) for t in
             ("t1", "t2", "t3", "t4")}  # fmt: skip
    assert steps == {"t1": len(T1_PATH), "t2": 29, "t3": 29, "t4": 30}
    near = {**DEFAULT_OBJECTS, "f": [(2, 2)], "g": [(2, 0)]}
    assert optimal_steps(office_params(near), task_machine("t1")) == 3  # up, down, down
    walled_in = {**DEFAULT_OBJECTS, "n": [(2, 2), (3, 1), (1, 1), (2, 0)], "a": [(0, 0)]}
    assert optimal_steps(office_params(walled_in), task_machine("t1")) is None


def _setup(task_name: str, max_steps: int = 1000):
    contexts = make_set("given", "office", 1, 0, {}, {"max_steps": max_steps},
                        [{"task": task_name}], [])  # fmt: skip
    setup, arrays, _ = make_setup(TrainConfig(progress=False), contexts, ("source",))
    return setup, arrays


def _drive(setup, arrays, actions):
    """Labels, RM states, task rewards, done flags and successes along ``actions``."""
    _, state, context, u, _ = new_episode(setup, arrays, jax.random.key(0))
    params = jax.tree.map(lambda leaf: leaf[0], arrays.params)
    rows = []
    for action in actions:
        _, state, reward, _, truncated, info = setup.env.step(
            jax.random.key(0), state, jnp.int32(action), params
        )
        label, u, rm_reward, _, rm_done = rm_transition(setup, arrays, state, context, u)
        rows.append((tuple(int(v) for v in state.position), [p for p, on in zip(PROPOSITIONS, np.asarray(label), strict=True) if on],
                     int(u), float(task_reward_of(setup, reward, rm_reward)), bool(rm_done),
                     bool(truncated), bool(setup.task.success(info, rm_reward, rm_done))))  # fmt: skip
    return rows


def test_a_hand_built_t1_episode_pays_one_at_the_office_after_coffee():
    setup, arrays = _setup("t1")
    rows = _drive(setup, arrays, T1_PATH)
    assert [r[0] for r in rows][-4:] == [(3, 6), (4, 6), (4, 5), (4, 4)]
    assert [r[1] for r in rows][11] == ["f"] and rows[-1][1] == ["g"]
    assert [r[2] for r in rows] == [0] * 11 + [1] * 3 + [2]
    assert [r[3] for r in rows] == [0.0] * 14 + [1.0]
    assert [r[4] for r in rows] == [False] * 14 + [True]
    assert [r[6] for r in rows] == [False] * 14 + [True]


def test_a_plant_ends_the_episode_in_the_failure_terminal_with_reward_zero():
    setup, arrays = _setup("t3")
    rows = _drive(setup, arrays, [RIGHT, RIGHT])  # (3, 1), then the plant at (4, 1)
    assert rows[-1][:2] == ((4, 1), ["n"])
    assert rows[-1][2] == 5 and rows[-1][3:5] == (0.0, True) and rows[-1][6] is False


def test_truncation_comes_exactly_at_max_steps():
    setup, arrays = _setup("t1", max_steps=5)
    rows = _drive(setup, arrays, [DOWN] * 5)  # (2, 0), then against the border
    assert [r[5] for r in rows] == [False] * 4 + [True]
    assert rows[-1][0] == (2, 0) and not rows[-1][4]


def test_the_factory_names_bad_options_tasks_and_resolutions():
    with pytest.raises(ValueError, match="unknown Office task 't9'; allowed: t1, t2, t3, t4"):
        make_task("office", {"task": "t9"}, 1)
    with pytest.raises(
        ValueError, match=r"unknown option.*'walls'.*allowed: max_steps, objects, task"
    ):
        make_task("office", {"walls": 1}, 1)
    with pytest.raises(ValueError, match="resolution: 2; allowed: 1"):
        make_task("office", {}, 2)
    with pytest.raises(ValueError, match=r"unknown key.*'colour'"):
        make_task("office", {}, 1).context({"colour": "red"})
