"""The Office pictures: the ANSI text exactly, the RGB array's pixels."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from rmgeco.envs.office import office_params
from rmgeco.envs.office.render import AGENT, OBJECT_COLOURS, WALL, render_rgb

from .conftest import DEFAULT, ENV, at

DEFAULT_PICTURE = """\
+-+-+-+-+-+-+-+-+-+-+-+-+
|. . .|. . .|. . .|. . .|
+     +     +     +     +
|. b . . n . . n . . c .|
+     +     +     +     +
|. . .|f . .|. . .|. . .|
+-+ +-+-+ +-+-+ +-+-+ +-+
|. . .|. . .|. . .|. . .|
+     +     +     +     +
|. n .|. g .|. e .|. n .|
+     +     +     +     +
|. . .|. . .|. . .|. . .|
+-+ +-+-+-+-+-+-+-+-+ +-+
|. . .|. . .|. . f|. . .|
+     +     +     +     +
|. a A . n . . n . . d .|
+     +     +     +     +
|. . .|. . .|. . .|. . .|
+-+-+-+-+-+-+-+-+-+-+-+-+
agent (2, 1), time 0, labels -"""


def test_ansi_picture_of_the_start():
    _, state = ENV.reset(jax.random.key(0), DEFAULT)
    assert ENV.render(state, DEFAULT) == DEFAULT_PICTURE


def test_ansi_letters_sit_at_their_coordinates():
    params = office_params({"g": [(0, 0)], "c": [(11, 8)], "e": [(5, 4)]})
    lines = ENV.render(at(5, 4, time=7), params).splitlines()
    assert len(lines) == 20 and all(len(line) == 25 for line in lines[:19])
    # Cell (x, y) is line 2 * (8 - y) + 1, column 2 * x + 1: y = 8 on top.
    assert lines[17][1] == "g" and lines[1][23] == "c"
    assert lines[9][11] == "A"  # the agent hides the e it stands on
    assert lines[19] == "agent (5, 4), time 7, labels e"
    letters = [ch for line in lines[:19] for ch in line if ch.isalpha()]
    assert sorted(letters) == ["A", "c", "g"]


def test_rgb_picture():
    image = ENV.render(at(2, 1), DEFAULT, "rgb_array")
    assert isinstance(image, np.ndarray)
    assert image.shape == (144, 192, 3) and image.dtype == np.uint8
    # Pixel row of cell y is (8 - y) * 16 ..; the agent's centre, coffee's inner square.
    assert tuple(image[7 * 16 + 8, 2 * 16 + 8]) == AGENT
    assert tuple(image[6 * 16 + 4, 8 * 16 + 4]) == OBJECT_COLOURS[5]  # f at (8, 2)
    assert tuple(image[0, 5]) == WALL  # the top border
    assert tuple(image[7 * 16 + 8, 2 * 16 + 15]) != WALL  # the door 2|3 at y = 1
    assert tuple(image[6 * 16 + 8, 2 * 16 + 15]) == WALL  # the wall 2|3 at y = 2
    moved = np.asarray(jax.jit(render_rgb)(at(3, 1), DEFAULT))
    assert tuple(moved[7 * 16 + 8, 2 * 16 + 8]) != AGENT
    assert tuple(moved[7 * 16 + 8, 3 * 16 + 8]) == AGENT


def test_unknown_render_mode():
    with pytest.raises(ValueError, match="render mode 'human'; allowed: 'ansi', 'rgb_array'"):
        ENV.render(at(2, 1), DEFAULT, "human")
