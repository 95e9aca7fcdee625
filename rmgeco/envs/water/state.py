"""The Water world's params (one context: a start state and a step limit) and state."""

from __future__ import annotations

import flax.struct
import jax


class WaterParams(flax.struct.PyTreeNode):
    """One context of the Water world (a batch of contexts has a leading axis on each leaf).
    Row 0 of each array is the agent, rows 1-12 the balls (``BALL_COLOURS``' order)."""

    start_positions: jax.Array
    """float32[13, 2]: the centres (x, y) at every reset."""
    start_velocities: jax.Array
    """float32[13, 2]: the velocities at every reset (the agent's is 0 in the shipped ones)."""
    max_steps: jax.Array
    """int32 scalar: the step at which an episode is truncated."""


class WaterState(flax.struct.PyTreeNode):
    """Where the agent and the balls are, which balls touch the agent, what was just touched."""

    positions: jax.Array
    """float32[13, 2]: the centres (x, y), agent first."""
    velocities: jax.Array
    """float32[13, 2]: the velocities, agent first."""
    contacts: jax.Array
    """bool[12]: which balls touch the agent now."""
    label: jax.Array
    """bool[6]: the colours of the balls that began to touch the agent on the last step."""
    time: jax.Array
    """int32 scalar: steps taken since the reset."""
