"""Shared helpers of the Office tests: jitted step, states at chosen cells, walks."""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp

from rmgeco.envs.office import Office, OfficeParams, OfficeState, office_params

UP, RIGHT, DOWN, LEFT = range(4)
ENV = Office()
KEY = jax.random.key(0)
STEP = jax.jit(ENV.step)
LABELS = jax.jit(ENV.labels)
DEFAULT = office_params()


def at(x: int, y: int, time: int = 0) -> OfficeState:
    """A state with the agent on (x, y)."""
    return OfficeState(
        position=jnp.asarray([x, y], dtype=jnp.int32), time=jnp.asarray(time, dtype=jnp.int32)
    )


def cell(state: OfficeState) -> tuple[int, int]:
    x, y = state.position.tolist()
    return int(x), int(y)


def move(x: int, y: int, action: int, params: OfficeParams = DEFAULT) -> tuple[int, int]:
    """The cell one action leads to from (x, y)."""
    _, state, *_ = STEP(KEY, at(x, y), action, params)
    return cell(state)


def walk(actions: Sequence[int], params: OfficeParams = DEFAULT) -> list[tuple[int, int]]:
    """The cells visited from the start, one per action."""
    _, state = ENV.reset(KEY, params)
    cells = []
    for action in actions:
        _, state, *_ = STEP(KEY, state, action, params)
        cells.append(cell(state))
    return cells


def letters(state: OfficeState, params: OfficeParams = DEFAULT) -> list[str]:
    """The true propositions on the agent's cell."""
    flags = LABELS(state, params).tolist()
    return [letter for letter, flag in zip("abcdefgn", flags, strict=True) if flag]
