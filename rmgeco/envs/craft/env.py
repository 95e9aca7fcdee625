"""The Craft world as pure functions over (state, params), in the gymnax style."""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.craft.grid import ACTION_NAMES, NO_OBJECT, PROPOSITIONS, CraftMap, load_map
from rmgeco.envs.craft.state import CraftParams, CraftState
from rmgeco.envs.step_limit import check_max_steps

DEFAULT_MAX_STEPS = 1000
"""The reference's time limit (``reward_machines/envs/__init__.py``)."""

CELL_PIXELS = 8
FLOOR, WALL, AGENT = (235, 235, 235), (40, 40, 40), (220, 40, 40)
OBJECT_COLOURS = ((150, 90, 40), (120, 120, 200), (200, 150, 60), (60, 170, 70),
                  (130, 130, 130), (90, 90, 110), (160, 80, 200), (240, 200, 60))  # fmt: skip
"""RGB per letter a-h: wood, toolshed, workbench, grass, factory, iron, bridge, axe."""


def craft_params(grid: CraftMap | int = 1, max_steps: int = DEFAULT_MAX_STEPS) -> CraftParams:
    """The params of one context: a map (a :class:`CraftMap`, or the number of a shipped one,
    default 1) and the step limit.

    >>> params = craft_params(3, max_steps=500)
    """
    steps = check_max_steps(max_steps)
    world = load_map(grid) if not isinstance(grid, CraftMap) else grid
    return CraftParams(
        walls=jnp.asarray(world.walls), next_cell=jnp.asarray(world.next_cells()),
        object_grid=jnp.asarray(world.objects),
        start=jnp.asarray(world.start, jnp.int32), max_steps=jnp.asarray(steps, jnp.int32),
    )  # fmt: skip


@dataclass(frozen=True)
class Craft:
    """Craft: the Minecraft-like grid world of the reward-machine papers, in pure JAX.

    Description:
        A grid of walls, empty cells and labelled cells (letters a-h: wood, toolshed,
        workbench, grass, factory, iron, bridge, axe); the shipped maps are 41 x 41 with
        walls on the border only (:mod:`rmgeco.envs.craft.grid`). The agent starts on the
        map's start cell. The object holds no configuration: a context is a
        :class:`CraftParams` (the map and the step limit), so one compiled ``step`` serves any
        batch of maps of one shape. Nothing is random.

    Actions (``Discrete(4)``, see ``action_names()``):
        0 up (row-1), 1 right (col+1), 2 down (row+1), 3 left (col-1); deterministic. A move
        into a wall, or off the grid, leaves the agent where it is.

    Observation:
        int32[2], the agent's cell (row, col). ``labels`` gives the proposition vector.

    Rewards:
        Always 0.0: the task's reward machine pays, reading ``labels``.

    Termination:
        Never terminated (the reward machine ends episodes); ``truncated`` once ``time``
        reaches ``params.max_steps`` (1000 in the reference).

    Version history:
        v0: first release; the maps, moves and start of the reference implementation.
    """

    rows: int = 41
    cols: int = 41
    """The grid's shape: static, every map of a batch has it (the shipped maps' 41 x 41)."""

    @property
    def num_actions(self) -> int:
        """4: up, right, down, left."""
        return len(ACTION_NAMES)

    def action_names(self) -> list[str]:
        """Name of every action index."""
        return list(ACTION_NAMES)

    @property
    def observation_sizes(self) -> tuple[int, int]:
        """The observation (row, col) is discrete: tables (tabular Q-learning) index it."""
        return self.rows, self.cols

    def propositions(self) -> tuple[str, ...]:
        """The letters of ``labels``' entries."""
        return PROPOSITIONS

    def reset(self, key: jax.Array, params: CraftParams) -> tuple[jax.Array, CraftState]:
        """A new episode on the start cell, time 0: ``(obs, state)`` (``key`` unused)."""
        state = CraftState(position=params.start, time=jnp.zeros((), jnp.int32))
        return state.position, state

    def step(
        self, key: jax.Array, state: CraftState, action: jax.Array, params: CraftParams
    ) -> tuple[jax.Array, CraftState, jax.Array, jax.Array, jax.Array, dict[str, jax.Array]]:
        """One move: ``(obs, state, reward 0.0, terminated False, truncated, {})``."""
        position = params.next_cell[state.position[0], state.position[1], action]
        time = state.time + 1
        state = CraftState(position=position, time=time)
        return position, state, jnp.float32(0.0), jnp.bool_(False), time >= params.max_steps, {}

    def max_steps(self, params: CraftParams) -> jax.Array:
        """The step limit of the context (int32)."""
        return params.max_steps

    def labels(self, state: CraftState, params: CraftParams) -> jax.Array:
        """bool[8]: one-hot of the letter on the agent's cell (all False if none). It holds
        on every step spent there (no rising edge), as in the reference."""
        index = params.object_grid[state.position[0], state.position[1]]
        return index == jnp.arange(len(PROPOSITIONS))

    def render(
        self, state: CraftState, params: CraftParams, mode: str = "ansi"
    ) -> str | np.ndarray:
        """``"ansi"``: the map's text with the agent as ``@``; ``"rgb_array"``:
        uint8[rows * 8, cols * 8, 3]."""
        walls, objects = np.asarray(params.walls), np.asarray(params.object_grid)
        row, col = (int(v) for v in np.asarray(state.position))
        if mode == "ansi":
            chars = np.where(walls, "X", " ").astype("<U1")
            lettered = objects != NO_OBJECT
            chars[lettered] = np.asarray(PROPOSITIONS)[objects[lettered]]
            chars[row, col] = "@"
            return "\n".join("".join(line) for line in chars) + "\n"
        if mode == "rgb_array":
            palette = np.asarray((FLOOR, *OBJECT_COLOURS), np.uint8)
            cells = palette[objects + 1]
            cells[walls] = WALL
            cells[row, col] = AGENT
            return np.repeat(np.repeat(cells, CELL_PIXELS, axis=0), CELL_PIXELS, axis=1)
        raise ValueError(f"render mode {mode!r}; allowed: 'ansi', 'rgb_array'")


def make_craft(
    grid: CraftMap | int = 1, max_steps: int = DEFAULT_MAX_STEPS
) -> tuple[Craft, CraftParams]:
    """The env and the params of one context (see :func:`craft_params`).

    >>> env, params = make_craft(2)
    >>> obs, state = env.reset(jax.random.key(0), params)
    """
    params = craft_params(grid, max_steps)
    rows, cols = params.walls.shape
    return Craft(rows, cols), params
