"""The Office world's params (one context) and state (what changes each step)."""

from __future__ import annotations

import flax.struct
import jax


class OfficeParams(flax.struct.PyTreeNode):
    """One context of the Office world (a batch of contexts has a leading axis on each leaf)."""

    object_grid: jax.Array
    """int32[WIDTH, HEIGHT]: index into ``PROPOSITIONS`` of the object on each cell, or -1."""
    max_steps: jax.Array
    """int32 scalar: the step at which an episode is truncated."""


class OfficeState(flax.struct.PyTreeNode):
    """Where the agent is and how many steps the episode has taken."""

    position: jax.Array
    """int32[2]: the agent's cell (x, y)."""
    time: jax.Array
    """int32 scalar: steps taken since the reset."""
