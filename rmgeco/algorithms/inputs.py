"""What a value network reads (:class:`Inputs`) and what an agent trains (:class:`Params`),
shared by every algorithm and by the loop that builds them."""

from __future__ import annotations

from typing import Any

import jax
from flax import struct


class Inputs(struct.PyTreeNode):
    """What the Q-network reads: observation, [abstract state (AS)], [embedding (GECO)];
    and the RM id and state as integers (for tables; a Q-network ignores them)."""

    obs: Any
    abstract_state: jax.Array | None = None
    embedding: jax.Array | None = None
    rm_id: jax.Array | None = None
    rm_state: jax.Array | None = None
    rm_edges: jax.Array | None = None
    """int32[..., E]: where each edge slot out of the current RM state leads, -1 where the
    slot holds no edge or a self-loop (for algorithms with ``Supports.options``: HRM)."""


class Params(struct.PyTreeNode):
    """The agent's trainable parameters: the Q-network's and the context embedding's."""

    q: Any
    embed: Any = None
