"""Whether a run's training state fits in memory, checked before anything is allocated.

A replay buffer is allocated whole when a run starts (every seed's, at once). One that does
not fit made XLA's CPU allocator wait for ever instead of failing (Water's ``--quick`` DQN
with CRM's published batch scaling asked 77 x 1,000,000 rows a seed: about 35 GiB each), so
:func:`check_fits` refuses it first, naming the largest arrays and what to change.
"""

from __future__ import annotations

import math
import os
from typing import Any

import jax

FRACTION = 0.9
"""The share of the memory the training state may take (XLA needs some to work in)."""


def tree_bytes(tree: Any) -> int:
    """Bytes of every array (or shape) in ``tree``."""
    return sum(math.prod(leaf.shape) * leaf.dtype.itemsize for leaf in jax.tree.leaves(tree))


def memory_bytes() -> int | None:
    """What the local devices hold together: the accelerators' limits, or this machine's
    physical memory for the CPU; None where it cannot be read."""
    devices = jax.local_devices()
    if devices[0].platform == "cpu":
        try:
            return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        except (ValueError, OSError, AttributeError):
            return None
    limits = [int((device.memory_stats() or {}).get("bytes_limit", 0)) for device in devices]
    return sum(limits) if all(limits) else None


def _largest(tree: Any, count: int = 2) -> str:
    leaves = jax.tree_util.tree_leaves_with_path(tree)
    leaves.sort(key=lambda item: -math.prod(item[1].shape) * item[1].dtype.itemsize)
    return ", ".join(f"{jax.tree_util.keystr(path)} {tuple(leaf.shape)} {leaf.dtype}"
                     for path, leaf in leaves[:count])  # fmt: skip


def check_fits(one_seed: Any, seeds: int, available: int | None = None) -> None:
    """ValueError where ``seeds`` training states shaped like ``one_seed`` (a pytree of
    arrays or ``jax.ShapeDtypeStruct``) would take more than :data:`FRACTION` of
    ``available`` bytes (default :func:`memory_bytes`; nothing is checked when unknown)."""
    available = memory_bytes() if available is None else available
    if available is None:
        return
    needed = tree_bytes(one_seed) * seeds
    if needed <= FRACTION * available:
        return
    gib = 2**30
    raise ValueError(
        f"the training state needs {needed / gib:.1f} GiB for {seeds} seeds "
        f"({needed / seeds / gib:.2f} GiB each; largest: {_largest(one_seed)}), more than "
        f"{FRACTION:.0%} of the {available / gib:.1f} GiB this machine's devices hold; give a "
        "smaller --algo.buffer-size (with CRM and crm_scales_replay it counts env steps of "
        "every counterfactual row) or fewer --num-seeds"
    )
