"""What a policy needs to know of each machine state: how near the goal it is and which way
leads there. The targets an encoder is pretrained on (:mod:`rmgeco.nn.pretrain`).

For a machine whose states have places (:attr:`RewardMachine.state_places`):

- ``potential[u]``: the shaping potential of ``u`` (:func:`rmgeco.rm.shaping.potentials`),
  the discounted value of reaching the goal from ``u`` under the machine;
- ``ways[u, k]``: 1 where a successor of ``u`` that lies in way ``k`` of
  :data:`rmgeco.rm.graph.SUCCESSOR_SLOTS` (up, down, left, right) has the highest potential
  of ``u``'s successors, else 0 (several ways can be best);
- ``has_way[u]``: whether ``u`` has a placed successor at all (terminals and states with
  only self-loops have none, and no ``ways`` target).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rmgeco.rm.graph import successor_weights
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials


@dataclass(frozen=True)
class WayTargets:
    """Per-node targets, padded to ``N`` rows (padding: 0 and ``has_way`` False)."""

    potential: np.ndarray
    """float32[N]."""
    ways: np.ndarray
    """float32[N, 4]: 1 for each best way out."""
    has_way: np.ndarray
    """bool[N]."""


def way_targets(rm: RewardMachine, gamma: float = 0.9, num_nodes: int | None = None) -> WayTargets:
    """The targets of ``rm``'s states, padded to ``num_nodes`` (module docstring)."""
    size = rm.num_states if num_nodes is None else num_nodes
    phi = np.zeros(size, dtype=np.float32)
    phi[: rm.num_states] = potentials(rm, gamma)
    lies = successor_weights(rm, size) > 0  # [N, 4, N]: v lies in way k of u
    per_way = np.where(lies, phi[None, None, :], -np.inf).max(axis=-1)  # [N, 4]
    best = per_way.max(axis=-1, keepdims=True)
    has_way = np.isfinite(best[:, 0])
    ways = (np.isfinite(per_way) & (per_way == best)).astype(np.float32)
    return WayTargets(potential=phi, ways=ways, has_way=has_way)
