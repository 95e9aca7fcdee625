"""Starting a run from trained agents (the transfer phase): :class:`StartFrom`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp

from rmgeco.algorithms.inputs import Params
from rmgeco.training.train import Trainer, TrainState


@dataclass
class StartFrom:
    """Trained agents a run starts from (transfer): seed i starts from ``params`` row i.

    What the rest of the agent state becomes is the algorithm's ``load`` (DQN: the online and
    target networks both get the parameters and Adam starts afresh, as a new SB3 model that
    loads a saved policy's weights). ``buffer`` (seed-batched, optional) carries the replay
    buffer over; epsilon follows the new run's step count, so it restarts unless the
    config's schedule says otherwise."""

    params: Params
    buffer: Any = None

    def apply(self, state: TrainState, trainer: Trainer) -> TrainState:
        """``state`` (fresh, padded seeds) with these agents (padded alike) in it: each
        seed's agent restarted from its parameters by the algorithm's ``load``."""
        count = jax.tree.leaves(state.key)[0].shape[0]
        algorithm = trainer.setup.algorithm
        params = _placed_like(pad_tree(self.params, count), algorithm.params(state.agent))
        buffer = self.buffer
        if buffer is not None:
            buffer = _placed_like(pad_tree(buffer, count), state.agent.buffer)
        load = algorithm.load
        agent = jax.jit(jax.vmap(load))(state.agent, params, buffer)
        state = state.replace(agent=_placed_like(agent, state.agent))
        return trainer.refresh_embeddings(state)  # the loaded GNN's, for acting


def _placed_like(tree: Any, like: Any) -> Any:
    # On the devices the fresh state's seeds live on (split over host devices), so that the
    # jitted programs see one placement.
    return jax.device_put(tree, jax.tree.map(lambda leaf: leaf.sharding, like))


def pad_tree(tree: Any, count: int) -> Any:
    """A seed-batched tree padded to ``count`` seeds with copies of its last seed."""

    def pad(leaf: jax.Array) -> jax.Array:
        extra = count - leaf.shape[0]
        return leaf if extra <= 0 else jnp.concatenate([leaf, jnp.repeat(leaf[-1:], extra, 0)])

    return jax.tree.map(pad, tree)
