"""Episodes of the training loop: a context drawn, the env reset, the RM started and stepped.

Pure functions of one seed (``vmap`` them over seeds) on a :class:`Setup` and a context set's
:class:`ContextArrays`: :func:`new_episode` starts one (Algorithm 1: the context is drawn
uniformly from the set), :func:`rm_transition` moves the RM after an env step and pays the
shaped reward, :func:`start_episodes` swaps finished episodes for fresh ones. The training
loop (``train.py``), evaluation and the benchmarks share them.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from rmgeco.rm.compiled import RMBank, bank_start_state, bank_step
from rmgeco.training.setup import ContextArrays, Setup

__all__ = ["new_episode", "rm_transition", "start_episodes", "take", "task_reward_of"]


def take(tree: Any, index: jax.Array | int) -> Any:
    """Row ``index`` of every leaf (one context's params out of a batch)."""
    return jax.tree.map(lambda leaf: leaf[index], tree)


def _bank(contexts: ContextArrays) -> RMBank:
    return RMBank(compiled=contexts.rm, machines=())


def new_episode(
    setup: Setup, contexts: ContextArrays, key: jax.Array, previous: jax.Array | None = None
) -> tuple[Any, ...]:
    """A context, a reset env in it and its RM's start state (Algorithm 1): the context is
    drawn uniformly, or, with ``context_order="round_robin"``, the one after ``previous``
    (the first without one).

    Returns ``(obs, env_state, context, rm_state, label)``."""
    context_key, reset_key = jax.random.split(key)
    if setup.config.context_order == "round_robin":
        after = jnp.int32(-1) if previous is None else jnp.asarray(previous, jnp.int32)
        context = (after + 1) % contexts.num_contexts
    else:
        context = jax.random.randint(context_key, (), 0, contexts.num_contexts)
    params = take(contexts.params, context)
    obs, env_state = setup.env.reset(reset_key, params)
    label = setup.task.labels(env_state, params)
    rm_state = bank_start_state(_bank(contexts), context, label)
    return obs, env_state, context, rm_state, label


def rm_transition(
    setup: Setup, contexts: ContextArrays, env_state: Any, context: jax.Array, u: jax.Array
) -> tuple[jax.Array, ...]:
    """``(label, u', RM reward, shaped RM reward, RM done)`` after an env step."""
    label = setup.task.labels(env_state, take(contexts.params, context))
    u_next, reward, done = bank_step(_bank(contexts), context, u, label)
    # Shaping from potentials: r + gamma phi(u') - phi(u) is what `shaped_machine` pays on
    # each edge, without stepping a second (shaped) bank.
    phi = contexts.potentials[context]
    shaped = reward + setup.config.shaping_gamma * phi[u_next] - phi[u]
    return label, u_next, reward, shaped, done


def task_reward_of(setup: Setup, env_reward: jax.Array, rm_reward: jax.Array) -> jax.Array:
    """The task's reward of a step (unshaped): the env's, or the RM's (``reward_source``)."""
    return rm_reward if setup.task.reward_source == "rm" else env_reward


def start_episodes(
    setup: Setup, contexts: ContextArrays, going: tuple[Any, ...], done: jax.Array,
    key: jax.Array,
) -> tuple[Any, ...]:  # fmt: skip
    """Where ``done``, a new episode (:func:`new_episode` with ``key``) replaces ``going``
    (the running episode's ``(obs, env_state, context, rm_state, label)``)."""
    fresh = new_episode(setup, contexts, key, previous=going[2])
    return jax.tree.map(lambda new, old: jnp.where(done, new, old), fresh, going)
