"""The Craft world's params (one context: a map and a step limit) and state."""

from __future__ import annotations

import flax.struct
import jax


class CraftParams(flax.struct.PyTreeNode):
    """One context of the Craft world (a batch of contexts has a leading axis on each leaf;
    maps of one shape batch, as the shipped 41 x 41 ones do)."""

    walls: jax.Array
    """bool[rows, cols]: the wall cells."""
    next_cell: jax.Array
    """int32[rows, cols, 4, 2]: where each action leads from each cell (the walls as a move
    table, :meth:`CraftMap.next_cells`: a step is one gather)."""
    object_grid: jax.Array
    """int32[rows, cols]: index into ``PROPOSITIONS`` of each cell's letter, or -1."""
    start: jax.Array
    """int32[2]: the agent's cell (row, col) at every reset."""
    max_steps: jax.Array
    """int32 scalar: the step at which an episode is truncated."""


class CraftState(flax.struct.PyTreeNode):
    """Where the agent is and how many steps the episode has taken."""

    position: jax.Array
    """int32[2]: the agent's cell (row, col)."""
    time: jax.Array
    """int32 scalar: steps taken since the reset."""
