"""One context of a contextual MDP: env params, a reward machine, and the JSON-able
description a task rebuilds both from."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp

from rmgeco.rm.machine import RewardMachine

Description = dict[str, Any]


@dataclass(frozen=True, eq=False)
class Context:
    """One context: its env params, its reward machine, and the ``description`` (JSON-able)
    that the task rebuilds both from."""

    params: Any
    machine: RewardMachine
    description: Description


def stack_params(params: Sequence[Any]) -> Any:
    """One batched params pytree (leading axis: contexts) from several of one static config."""
    return jax.tree.map(lambda *leaves: jnp.stack(leaves), *params)
