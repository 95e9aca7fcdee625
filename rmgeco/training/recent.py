"""The last training episodes of each seed, as the reward-machine literature reports them.

Its published curves (``reference/craft-water-hrm-facts.md``, section 5) read no greedy
evaluation: each training episode's reward per step, normalised per task, averaged over the
last 1,000 episodes (multi-task) or 100 (single task). :class:`RecentEpisodes` keeps, per
seed, a ring of the last ``TrainConfig.recent_episodes`` episodes (context, reward per step)
and every context's best episode so far (Water's normaliser is the best episode of any run);
:func:`recent_table` reads it at a chunk end. The normalising is the study's
(:mod:`rmgeco.experiments.learning_scores`).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct


class RecentEpisodes(struct.PyTreeNode):
    """One seed's last episodes (a ring) and each context's best reward per step."""

    rate: jax.Array  # float32[N]: reward per step of the episode in each slot
    context: jax.Array  # int32[N]: its context, -1 for a slot not yet written
    next: jax.Array  # int32[]: the slot the next episode goes to
    best: jax.Array  # float32[C]: each context's best episode so far, -inf before its first

    @classmethod
    def empty(cls, size: int, num_contexts: int) -> RecentEpisodes:
        return cls(jnp.zeros(size, jnp.float32), jnp.full(size, -1, jnp.int32), jnp.int32(0),
                   jnp.full(num_contexts, -jnp.inf, jnp.float32))  # fmt: skip

    def record(self, done: jax.Array, context: jax.Array, rate: jax.Array) -> RecentEpisodes:
        """Add the episodes that just ended (``done``; any env axis), in env order."""
        done, context, rate = (jnp.ravel(x) for x in (done, context, rate))
        size = self.rate.shape[0]
        order = self.next + jnp.cumsum(done) - 1
        slot = jnp.where(done, order % size, size)  # size: dropped (not an ended episode)
        best = self.best.at[jnp.where(done, context, self.best.shape[0])].max(rate, mode="drop")
        return RecentEpisodes(
            rate=self.rate.at[slot].set(rate, mode="drop"),
            context=self.context.at[slot].set(context.astype(jnp.int32), mode="drop"),
            next=(self.next + jnp.sum(done)).astype(jnp.int32) % size,
            best=best,
        )


def recent_table(step: int, recent: RecentEpisodes) -> list[dict[str, Any]]:
    """Rows per (seed, context) at ``step``: how many of the seed's last episodes were in
    the context (``episodes``), their mean reward per step (``rate``; None without one) and
    the context's best episode so far (``best_rate``; None before its first)."""
    rate, context, best = (np.asarray(x, np.float64) for x in (recent.rate, recent.context,
                                                                recent.best))  # fmt: skip
    rows = []
    for seed in range(best.shape[0]):
        for c in range(best.shape[1]):
            mine = context[seed] == c
            count = int(mine.sum())
            rows.append({
                "step": step, "seed": seed, "context": c, "episodes": count,
                "rate": float(rate[seed][mine].mean()) if count else None,
                "best_rate": float(best[seed, c]) if np.isfinite(best[seed, c]) else None,
            })  # fmt: skip
    return rows
