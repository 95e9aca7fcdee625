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


class Params(struct.PyTreeNode):
    """The agent's trainable parameters: the Q-network's and the context embedding's."""

    q: Any
    embed: Any = None
