"""The option being executed and the one that just ended: what both HRMs (tabular
:mod:`.hrm`, deep :mod:`.dhrm`) keep between steps, with the call-and-return rule that moves
one to the other.

An option is a slot of a machine state's edges (:attr:`Inputs.rm_edges`). The controller
picks one when none is running; it runs until the machine leaves the state it started in or
the episode ends (terminated or timed out: here an option never carries into the next
episode, where the reference's does). Its discounted return and ``gamma^k`` go to the
controller's SMDP update as an :class:`Ended` record.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from rmgeco.algorithms.replay_buffer import Transition


class Running(struct.PyTreeNode):
    """The option being executed (``slot`` -1: none) and what the controller needs of it."""

    slot: jax.Array  # int32: the edge slot of (rm, u) it follows
    rm: jax.Array  # int32: the context whose machine it belongs to
    u: jax.Array  # int32: the RM state it started in (and runs in)
    obs: Any  # the observation it started from
    ret: jax.Array  # float32: the discounted sum of its rewards so far
    discount: jax.Array  # float32: gamma^k after its k steps


class Ended(Running):
    """An option that ended on the latest step: the controller's SMDP experience."""

    next_obs: Any
    next_u: jax.Array  # int32: the RM state it ended in
    terminated: jax.Array  # bool: the episode terminated there (no bootstrap)
    valid: jax.Array  # bool: an option ended on the latest step


def none_running(obs: Any) -> tuple[Running, Ended]:
    """No option running and none ended, shaped for observations like ``obs`` (one step's)."""
    zero, none = jnp.float32(0), jnp.int32(-1)
    running = Running(none, none, none, obs, zero, jnp.float32(1))
    ended = Ended(none, none, none, obs, zero, zero, obs, none, jnp.bool_(False), jnp.bool_(False))
    return running, ended


def keep_or_start(running: Running, choice: jax.Array, rm: jax.Array, u: jax.Array,
                  obs: Any) -> Running:  # fmt: skip
    """The running option, or ``choice`` started from ``(rm, u, obs)`` when none runs."""
    keep = running.slot >= 0
    fresh = Running(choice, rm, u, obs, jnp.float32(0), jnp.float32(1))
    return jax.tree.map(lambda old, new: jnp.where(keep, old, new), running, fresh)


def advance(running: Running, batch: Transition, valid: jax.Array, extras: dict[str, Any],
            gamma: float) -> tuple[Running, Ended]:  # fmt: skip
    """After one env step: the running option's return grows by the step's reward (the row
    of the counterfactual ``batch`` for its machine and state is the real step); it ends when
    the machine leaves its state or the episode ends, and the :class:`Ended` record says so."""
    real = jnp.argmax(valid & (extras["rm"] == running.rm) & (extras["u"] == running.u))
    next_u = extras["next_u"][real]
    terminated = batch.terminated[real].astype(bool)
    ret = running.ret + running.discount * batch.reward[real]
    discount = running.discount * gamma
    over = (next_u != running.u) | terminated | batch.truncated[real].astype(bool)
    next_obs = jax.tree.map(lambda leaf: leaf[real], batch.next_obs)
    ended = Ended(running.slot, running.rm, running.u, running.obs, ret, discount, next_obs,
                  next_u, terminated, over)  # fmt: skip
    none = running.replace(slot=jnp.int32(-1))
    going = running.replace(ret=ret, discount=discount)
    return jax.tree.map(lambda a, b: jnp.where(over, a, b), none, going), ended


def option_rewards(reward: jax.Array, u: jax.Array, next_u: jax.Array, edges: jax.Array,
                   r_max: float, r_min: float) -> tuple[jax.Array, jax.Array]:  # fmt: skip
    """Per row and edge slot ``[K, E]``: each option's reward (the machine's, plus ``r_max``
    for the step that takes it to the slot's target, ``r_min`` for one that leaves ``u``
    another way) and whether the step ends it (the machine left ``u``)."""
    left = next_u != u
    bonus = jnp.where(next_u[:, None] == edges, r_max, jnp.where(left[:, None], r_min, 0.0))
    return reward[:, None] + bonus, jnp.broadcast_to(left[:, None], edges.shape)
