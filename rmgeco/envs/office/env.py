"""The Office world as pure functions over (state, params), in the gymnax style."""

from __future__ import annotations

import numbers
import reprlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.office.grid import (
    ACTION_NAMES,
    DEFAULT_OBJECTS,
    HEIGHT,
    NEXT_CELL,
    PROPOSITIONS,
    START,
    WIDTH,
)
from rmgeco.envs.office.render import render_ansi, render_rgb
from rmgeco.envs.office.state import OfficeParams, OfficeState
from rmgeco.envs.step_limit import check_max_steps

NO_OBJECT = -1
"""``object_grid`` entry of a cell without an object."""
Cell = tuple[int, int] | Sequence[int]


_show = reprlib.repr  # a bad value in a message, cut short


def _is_int(value: object) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _cell(letter: str, cell: object) -> tuple[int, int]:
    values = list(cell) if isinstance(cell, list | tuple | np.ndarray) else None
    if values is None or len(values) != 2 or not all(_is_int(v) for v in values):
        shown = tuple(cell) if isinstance(cell, list | tuple) else cell
        raise ValueError(
            f"object {letter!r}: cell {_show(shown)} is not an (x, y) pair; give two ints"
        )
    x, y = int(values[0]), int(values[1])
    if not (0 <= x < WIDTH and 0 <= y < HEIGHT):
        raise ValueError(
            f"object {letter!r}: cell ({x}, {y}) is outside the grid; "
            f"allowed: 0 <= x < {WIDTH}, 0 <= y < {HEIGHT}"
        )
    if (x, y) == START:
        raise ValueError(f"object {letter!r}: cell ({x}, {y}) is the start cell; use another")
    return x, y


def object_grid(objects: Mapping[str, Sequence[Cell]]) -> np.ndarray:
    """int32[WIDTH, HEIGHT] of proposition indices from letter -> cells (ValueError if bad)."""
    if not isinstance(objects, Mapping):
        raise ValueError(
            f"objects: {_show(objects)}; give a mapping letter -> list of (x, y) cells"
        )
    grid = np.full((WIDTH, HEIGHT), NO_OBJECT, dtype=np.int32)
    for letter, cells in objects.items():
        if not isinstance(letter, str) or letter not in PROPOSITIONS:
            raise ValueError(f"unknown object {letter!r}; allowed: {', '.join(PROPOSITIONS)}")
        if not isinstance(cells, list | tuple):
            raise ValueError(f"object {letter!r}: {_show(cells)}; give a list of (x, y) cells")
        for raw in cells:
            x, y = _cell(letter, raw)
            if grid[x, y] != NO_OBJECT:
                other = PROPOSITIONS[grid[x, y]]
                raise ValueError(f"cell ({x}, {y}) holds both {other!r} and {letter!r}")
            grid[x, y] = PROPOSITIONS.index(letter)
    return grid


def office_params(
    objects: Mapping[str, Sequence[Cell]] | None = None, max_steps: int = 1000
) -> OfficeParams:
    """The params of one context: the objects (letter -> cells; default the published map)
    and the step limit.

    >>> params = office_params({"f": [(8, 2)], "g": [(4, 4)]}, max_steps=200)
    """
    steps = check_max_steps(max_steps)
    grid = object_grid(DEFAULT_OBJECTS if objects is None else objects)
    return OfficeParams(object_grid=jnp.asarray(grid), max_steps=jnp.asarray(steps, jnp.int32))


@dataclass(frozen=True)
class Office:
    """Office: the grid world of the reward-machine papers (QRM, CRM), in pure JAX.

    Description:
        A 12 x 9 grid (y grows upward) of twelve 3 x 3 rooms joined by doors (see
        :mod:`rmgeco.envs.office.grid`). Objects lie on some cells: corner marks a-d, mail
        e, coffee f, office g, plants n. The agent starts at (2, 1). The object holds no
        configuration: a context is an :class:`OfficeParams` (the objects and the step
        limit), so one compiled ``step`` serves any batch of contexts.

    Actions (``Discrete(4)``, see ``action_names()``):
        0 up (y+1), 1 right (x+1), 2 down (y-1), 3 left (x-1); deterministic. A move into a
        wall or the outer border leaves the agent where it is.

    Observation:
        int32[2], the agent's cell (x, y). ``labels`` gives the proposition vector.

    Rewards:
        Always 0.0: the task's reward machine pays, reading ``labels``.

    Termination:
        Never terminated (the reward machine ends episodes); ``truncated`` once ``time``
        reaches ``params.max_steps``.

    Options:
        ``objects`` (letter -> cells, default the published map) and ``max_steps`` (default
        1000), both given to :func:`office_params` / :func:`make_office`.

    Version history:
        v0: first release; the map, doors, objects and start of the reference
        implementation.
    """

    @property
    def num_actions(self) -> int:
        """4: up, right, down, left."""
        return len(ACTION_NAMES)

    def action_names(self) -> list[str]:
        """Name of every action index."""
        return list(ACTION_NAMES)

    @property
    def observation_sizes(self) -> tuple[int, int]:
        """The observation (x, y) is discrete: x in [0, WIDTH), y in [0, HEIGHT) (tables,
        e.g. tabular Q-learning, index it)."""
        return WIDTH, HEIGHT

    def propositions(self) -> tuple[str, ...]:
        """The letters of ``labels``' entries."""
        return PROPOSITIONS

    def reset(self, key: jax.Array, params: OfficeParams) -> tuple[jax.Array, OfficeState]:
        """A new episode at START, time 0: ``(obs, state)`` (deterministic; ``key`` unused)."""
        state = OfficeState(
            position=jnp.asarray(START, dtype=jnp.int32), time=jnp.zeros((), jnp.int32)
        )
        return state.position, state

    def step(
        self, key: jax.Array, state: OfficeState, action: jax.Array, params: OfficeParams
    ) -> tuple[jax.Array, OfficeState, jax.Array, jax.Array, jax.Array, dict[str, jax.Array]]:
        """One move: ``(obs, state, reward 0.0, terminated False, truncated, {})``."""
        # One gather in the static move table is the whole transition.
        position = jnp.asarray(NEXT_CELL)[state.position[0], state.position[1], action]
        time = state.time + 1
        state = OfficeState(position=position, time=time)
        truncated = time >= params.max_steps
        return position, state, jnp.float32(0.0), jnp.bool_(False), truncated, {}

    def max_steps(self, params: OfficeParams) -> jax.Array:
        """The step limit of the context (int32)."""
        return params.max_steps

    def labels(self, state: OfficeState, params: OfficeParams) -> jax.Array:
        """bool[8]: one-hot of the object letter on the agent's cell (all False if none)."""
        index = params.object_grid[state.position[0], state.position[1]]
        return index == jnp.arange(len(PROPOSITIONS))

    def render(
        self, state: OfficeState, params: OfficeParams, mode: str = "ansi"
    ) -> str | np.ndarray:
        """``"ansi"``: the text picture; ``"rgb_array"``: uint8[H, W, 3]."""
        if mode == "ansi":
            return render_ansi(state, params)
        if mode == "rgb_array":
            return np.asarray(_jit_rgb(state, params))
        raise ValueError(f"render mode {mode!r}; allowed: 'ansi', 'rgb_array'")


_jit_rgb = jax.jit(render_rgb)


def make_office(
    objects: Mapping[str, Sequence[Cell]] | None = None, max_steps: int = 1000
) -> tuple[Office, OfficeParams]:
    """The env and the params of one context (see :func:`office_params`).

    >>> env, params = make_office(max_steps=100)
    >>> obs, state = env.reset(jax.random.key(0), params)
    """
    return Office(), office_params(objects, max_steps)
