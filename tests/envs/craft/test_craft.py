"""The Craft world: its maps as shipped, moves and walls, labels, the step limit, pictures,
the tasks' machines and their exact optima against an independent count."""

from __future__ import annotations

import heapq

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.envs.craft import (
    MAPS,
    PROPOSITIONS,
    TASKS,
    Craft,
    craft_params,
    craft_task,
    load_map,
    make_craft,
    parse_map,
    task_machine,
)
from rmgeco.envs.craft.grid import CraftMap
from rmgeco.rm.machine import RewardMachine

SMALL = "XXXXXX\nXA aXX\nX  b X\nXXXXXX\n"
"""Rows 0-3, columns 0-5: the start at (1, 1), a at (1, 3), a wall at (1, 4), b at (2, 3)."""
UP, RIGHT, DOWN, LEFT = range(4)


def test_the_shipped_maps_are_the_references() -> None:
    for number in MAPS:
        world = load_map(number)
        assert world.shape == (41, 41) and world.start == (20, 20)
        border = np.ones((41, 41), bool)
        border[1:-1, 1:-1] = False
        assert np.array_equal(world.walls, border)  # walls on the border only
        counts = np.bincount(world.objects[world.objects >= 0], minlength=len(PROPOSITIONS))
        assert counts.tolist() == [5, 2, 2, 5, 2, 5, 2, 2]  # a x5, b x2, ... h x2
    assert load_map(1).objects[1, 29] == PROPOSITIONS.index("f")  # row 1 of map_1.txt
    with pytest.raises(ValueError, match="Craft map 11; allowed: 0-10"):
        load_map(11)


def test_a_map_that_cannot_be_read_is_refused_where_it_is_wrong() -> None:
    with pytest.raises(ValueError, match=r"m.txt: row 1, column 2: 'z'; allowed: 'X', a space"):
        parse_map("XXX\nXAz\n", source="m.txt")
    with pytest.raises(ValueError, match="row 1 has 2 columns, row 0 has 3"):
        parse_map("XXX\nXA\n")
    with pytest.raises(ValueError, match="0 start cells"):
        parse_map("XXX\nX X\n")
    with pytest.raises(ValueError, match="2 start cells"):
        parse_map("XAA\n")


def test_moves_stop_at_walls_and_the_grid_edge_and_label_the_cell_reached() -> None:
    env, params = make_craft(parse_map(SMALL), max_steps=5)
    assert (env.rows, env.cols) == (4, 6) and env.observation_sizes == (4, 6)
    step = jax.jit(env.step)
    obs, state = env.reset(jax.random.key(0), params)
    assert obs.tolist() == [1, 1] and not env.labels(state, params).any()
    path = []
    for action in (UP, LEFT, RIGHT, RIGHT, RIGHT):  # wall, wall, free, onto a, wall
        obs, state, reward, terminated, truncated, _ = step(
            jax.random.key(1), state, action, params
        )
        path.append((obs.tolist(), float(reward), bool(terminated), bool(truncated)))
    assert [p[0] for p in path] == [[1, 1], [1, 1], [1, 2], [1, 3], [1, 3]]
    assert all(p[1:3] == (0.0, False) for p in path)
    assert [p[3] for p in path] == [False] * 4 + [True]  # truncated at the 5th step
    label = env.labels(state, params)
    assert label.tolist() == [letter == "a" for letter in PROPOSITIONS]  # on a, still
    # A grid without walls on its border: a move off the grid stays too.
    open_env, open_params = make_craft(parse_map("Ab\n"))
    _, there, *_ = open_env.step(jax.random.key(0), open_env.reset(None, open_params)[1],
                                 jnp.int32(LEFT), open_params)  # fmt: skip
    assert there.position.tolist() == [0, 0]


def test_one_program_steps_a_batch_of_maps() -> None:
    env = Craft(41, 41)
    params = jax.tree.map(lambda *leaves: jnp.stack(leaves), craft_params(1), craft_params(2))
    step = jax.jit(jax.vmap(env.step, (None, 0, None, 0)))
    _, states = jax.vmap(env.reset, (None, 0))(jax.random.key(0), params)
    for _ in range(3):
        obs, states, *_ = step(jax.random.key(0), states, jnp.int32(DOWN), params)
    assert obs.tolist() == [[23, 20], [23, 20]]
    assert step._cache_size() == 1


def test_pictures_of_a_state() -> None:
    env, params = make_craft(parse_map(SMALL))
    _, state = env.reset(jax.random.key(0), params)
    assert env.render(state, params) == "XXXXXX\nX@ aXX\nX  b X\nXXXXXX\n"
    rgb = env.render(state, params, "rgb_array")
    assert rgb.shape == (32, 48, 3) and rgb.dtype == np.uint8
    assert rgb[12, 12].tolist() == [220, 40, 40] and rgb[4, 4].tolist() == [40, 40, 40]
    with pytest.raises(ValueError, match="render mode 'human'; allowed: 'ansi', 'rgb_array'"):
        env.render(state, params, "human")


def test_the_machines_are_the_references_read_first_match() -> None:
    machines = {name: task_machine(name) for name in TASKS}
    assert all(m.propositions == PROPOSITIONS for m in machines.values())
    non_terminal = {n: m.num_states - len(m.terminals) for n, m in machines.items()}
    assert [non_terminal[n] for n in TASKS] == [2, 2, 2, 2, 4, 6, 6, 4, 5, 7]  # 40 in all
    t5 = machines["t5"]
    # a and f at once (never seen in Craft): the file's first edge, f, wins.
    assert t5.step(0, frozenset("af")) == t5.step(0, frozenset("f")) != t5.step(0, frozenset("a"))
    # Every state is complete for the labels Craft gives (one letter, or none): no failure
    # terminal was needed, and no label leads to a terminal but by the rewarding edge, so
    # the reference's fall-off rule (pay the goal edge's reward) never fires here.
    for machine in machines.values():
        assert len(machine.terminals) == 1
        for u in range(machine.num_states):
            if not machine.is_terminal(u):
                for label in (frozenset(), *(frozenset(x) for x in PROPOSITIONS)):
                    u_next, reward = machine.step(u, label)
                    assert not machine.is_terminal(u_next) or reward == 1.0


def letter_optimum(world: CraftMap, machine: RewardMachine) -> int | None:
    """The fewest steps, counted from one letter cell to the next (Manhattan distance: the
    shipped maps have no walls inside), over the orders the machine accepts: Dijkstra over
    (cell, machine state). A letter passed on the way never hurts (every state loops on the
    letters it does not await), so this is the optimum."""
    cells = [((i, j), PROPOSITIONS[k]) for (i, j), k in np.ndenumerate(world.objects) if k >= 0]
    first, goal = (world.start, machine.initial), ((-1, -1), -1)
    best, queue = {first: 0}, [(0, first)]
    while queue:
        cost, (at, u) = heapq.heappop(queue)
        if (at, u) == goal:
            return cost
        if cost > best[(at, u)]:
            continue
        for cell, letter in cells:
            v, reward = machine.step(u, frozenset(letter))
            if v == u or (machine.is_terminal(v) and reward <= 0):
                continue
            node = goal if machine.is_terminal(v) else (cell, v)
            total = cost + abs(cell[0] - at[0]) + abs(cell[1] - at[1])
            if total < best.get(node, 2**31):
                best[node] = total
                heapq.heappush(queue, (total, node))
    return None


def test_the_optimum_of_each_task_is_the_shortest_tour_of_its_letters() -> None:
    task = craft_task({}, 1)
    pairs = [(1, name) for name in TASKS] + [(number, "t1") for number in range(2, 11)]
    for number, name in pairs:
        context = task.context({"task": name, "map": number})
        expected = letter_optimum(load_map(number), context.machine)
        assert task.optimal_steps(context) == expected, (number, name)
    assert task.optimal_steps(task.context({"task": "t2", "map": 1})) == 11
    bounds = task.return_bounds(task.context({"task": "t10", "map": 1}))
    assert (bounds.worst, bounds.optimal) == (0.0, 1.0)
    short = craft_task({"max_steps": 10}, 1)
    assert short.return_bounds(short.context({"task": "t2", "map": 1})).optimal == 0.0


def test_bad_options_and_descriptions_are_named() -> None:
    with pytest.raises(ValueError, match="unknown Craft task 't11'; allowed: t1, t2"):
        craft_task({"task": "t11"}, 1)
    with pytest.raises(ValueError, match=r"map: 12; allowed: 0-10"):
        craft_task({"map": 12}, 1)
    with pytest.raises(ValueError, match="max_steps: 0; give a positive number of steps"):
        craft_task({"max_steps": 0}, 1)
    with pytest.raises(ValueError, match="unknown option\\(s\\) 'objects'; allowed: map"):
        craft_task({"objects": {}}, 1)
    with pytest.raises(ValueError, match="resolution: 2; allowed: 1"):
        craft_task({}, 2)
    task = craft_task({"task": "t3", "map": 4}, 1)
    with pytest.raises(ValueError, match="unknown key\\(s\\) 'walls'; allowed: map, task"):
        task.context({"walls": 1})
    context = task.context({})
    assert context.machine is task_machine("t3") and context.description == {}
    assert np.array_equal(np.asarray(context.params.object_grid), load_map(4).objects)
    assert task.describe_optimum(context).startswith("t3: optimal ")
