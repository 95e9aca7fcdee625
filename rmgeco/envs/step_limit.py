"""The step limit that the worlds of the reward-machine literature (Office, Craft, Water) take as
an option: one check, one bound."""

from __future__ import annotations

import reprlib

import numpy as np

MAX_STEPS = 2**30
"""Largest ``max_steps`` (int32-safe with headroom: ``time`` counts up to it)."""


def check_max_steps(max_steps: object) -> int:
    """``max_steps`` as an int; ValueError unless an int from 1 to ``MAX_STEPS``."""
    if (
        isinstance(max_steps, bool)
        or not isinstance(max_steps, int | np.integer)
        or not (1 <= max_steps <= MAX_STEPS)
    ):
        raise ValueError(
            f"max_steps: {reprlib.repr(max_steps)}; give a positive number of steps, an int "
            f"from 1 to {MAX_STEPS}"
        )
    return int(max_steps)
