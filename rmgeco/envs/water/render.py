"""Pictures of a Water world state: a coarse text grid (ANSI) and an RGB image."""

from __future__ import annotations

import numpy as np

from rmgeco.envs.water.world import BALL_COLOURS, BOX, PROPOSITIONS, RADIUS

TEXT_CELL = 20.0
"""Units of the box per character of the text picture (a 20 x 20 grid)."""
PIXELS_PER_UNIT = 0.5
"""The RGB picture is 200 x 200 pixels for the 400 x 400 box."""
BACKGROUND, AGENT = (255, 255, 255), (0, 0, 0)
BALL_RGB = ((255, 0, 0), (0, 200, 0), (0, 0, 255), (230, 230, 0), (0, 230, 230), (255, 0, 255))
"""RGB per colour a-f: red, green, blue, yellow, cyan, magenta (the reference's)."""


def render_ansi(positions: np.ndarray) -> str:
    """A 20 x 20 character grid framed by ``#``, y upward: each ball's letter at its centre's
    cell, ``@`` the agent (drawn last, on top)."""
    side = int(BOX // TEXT_CELL)
    chars = np.full((side, side), ".", dtype="<U1")

    def cell(x: float, y: float) -> tuple[int, int]:
        col = min(max(int(x // TEXT_CELL), 0), side - 1)
        row = min(max(int((BOX - y) // TEXT_CELL), 0), side - 1)
        return row, col

    for (x, y), colour in zip(positions[1:], BALL_COLOURS, strict=True):
        chars[cell(x, y)] = PROPOSITIONS[colour]
    chars[cell(*positions[0])] = "@"
    border = "#" * (side + 2)
    return "\n".join([border, *("#" + "".join(line) + "#" for line in chars), border]) + "\n"


def render_rgb(positions: np.ndarray) -> np.ndarray:
    """uint8[200, 200, 3]: white box, each ball a disc of its colour, the agent black on top."""
    side = int(BOX * PIXELS_PER_UNIT)
    centres = (np.arange(side) + 0.5) / PIXELS_PER_UNIT  # pixel centres in box units
    xs, ys = np.meshgrid(centres, BOX - centres)  # row 0 is the top (y = 400)
    image = np.empty((side, side, 3), np.uint8)
    image[:] = BACKGROUND
    colours = [BALL_RGB[c] for c in BALL_COLOURS]
    for (x, y), rgb in zip(positions[::-1], [*colours[::-1], AGENT], strict=True):
        image[(xs - x) ** 2 + (ys - y) ** 2 <= RADIUS**2] = rgb
    return image
