"""The Water world's constants and its 11 published start states, read from the shipped data.

The start states are those of the reference implementation (RodrigoToroIcarte/reward_machines,
``envs/water/maps/world_0..10.pkl``), shipped as ``worlds.json``: the agent's and the 12 balls'
centres and velocities (2 balls per colour, in the order a, a, b, b, ..., f, f). The reference
drew some centres too close to the wall, so those balls start partly outside the box
(``WaterWorld.outside``); :func:`load_world` puts them back inside (see ``docs/water.md``).
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from importlib import resources

import numpy as np

BOX = 400.0
"""The box's side: x grows rightward, y upward, both from 0 to 400."""
RADIUS = 15.0
"""The radius of every ball and of the agent."""
CONTACT = 2 * RADIUS
"""Two balls touch when their centres are this close or closer."""
SPEED_STEP = 30.0
"""What one action adds to (or takes from) one component of the agent's velocity."""
MAX_SPEED = 90.0
"""Each component of the agent's velocity is clipped to [-90, 90]."""
BALL_SPEED = 30.0
"""The speed of every ball (set by the map files)."""
DT = 0.1
"""Time per step: every position moves by 0.1 x its velocity."""

PROPOSITIONS = ("a", "b", "c", "d", "e", "f")
"""The labels, one per ball colour: a red, b green, c blue, d yellow, e cyan, f magenta."""
BALLS_PER_COLOUR = 2
"""Two balls per colour, next to each other (``Water.step`` reads the pairs)."""
BALL_COLOURS = np.repeat(np.arange(len(PROPOSITIONS)), BALLS_PER_COLOUR)
"""int[12]: ball i's colour (index into :data:`PROPOSITIONS`)."""
NUM_BALLS = len(BALL_COLOURS)

ACTION_NAMES = ("none", "up", "right", "down", "left")
"""Action index -> name: none keeps the velocity, up +y, right +x, down -y, left -x."""
ACTION_DELTAS = np.array([(0, 0), (0, 1), (1, 0), (0, -1), (-1, 0)], np.float32) * SPEED_STEP
"""ACTION_DELTAS[action]: the change of the agent's velocity (vx, vy)."""

WORLDS = tuple(range(11))
"""The shipped start states, by number; the published runs use 1-10."""


@dataclass(frozen=True)
class WaterWorld:
    """One start state: row 0 is the agent, rows 1-12 the balls in :data:`BALL_COLOURS`'
    order; ``positions`` and ``velocities`` float64[13, 2] (x, y)."""

    positions: np.ndarray
    velocities: np.ndarray

    def outside(self) -> np.ndarray:
        """bool[13]: which of them start partly outside the box."""
        return np.asarray(((self.positions < RADIUS) | (self.positions > BOX - RADIUS)).any(axis=1))

    def inside(self) -> WaterWorld:
        """The same start with every centre moved into the box (velocities unchanged)."""
        return WaterWorld(np.clip(self.positions, RADIUS, BOX - RADIUS), self.velocities)


@functools.cache
def _worlds() -> dict[str, dict]:
    text = (resources.files("rmgeco.envs.water") / "worlds.json").read_text(encoding="utf-8")
    return json.loads(text)


def saved_world(number: int) -> WaterWorld:
    """Start state ``number`` (0-10) exactly as the reference saved it (some balls outside)."""
    if isinstance(number, bool) or not isinstance(number, int) or number not in WORLDS:
        raise ValueError(f"Water map {number!r}; allowed: {WORLDS[0]}-{WORLDS[-1]} (the "
                         "shipped start states)")  # fmt: skip
    data = _worlds()[f"world_{number}"]
    colours = [PROPOSITIONS.index(ball["color"]) for ball in data["balls"]]
    if colours != BALL_COLOURS.tolist():  # the shipped data's own invariant
        raise ValueError(f"world {number}: ball colours {colours}, expected {BALL_COLOURS}")
    bodies = [data["agent"], *data["balls"]]
    return WaterWorld(np.array([b["pos"] for b in bodies], np.float64),
                      np.array([b["vel"] for b in bodies], np.float64))  # fmt: skip


def load_world(number: int) -> WaterWorld:
    """Start state ``number`` (0-10) as intended: every ball inside the box."""
    return saved_world(number).inside()
