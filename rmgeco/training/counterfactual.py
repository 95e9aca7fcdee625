"""Counterfactual experiences (CRM, Toro Icarte et al. 2022) computed in the training program.

After a real step ``(s, a, s')`` with the label ``L(s')``, every reward machine state ``u``
of the context's machine (and of every context that shares the context's world, i.e. its
env params: the tasks of a multi-task set) gives the experience
``((s, u), a, (s', delta_u(u, L)), delta_r(u, L))``, terminal where ``delta_u(u, L)`` is.
The K rows (:attr:`ContextArrays.crm_rows`: the non-terminal states of the world's machines,
padded to the largest world) come as one fixed-shape batch; ``extras["valid"]`` marks the
rows that are experiences. The real step is always one of them.

With RS each row's reward is shaped with its own machine's potentials; with GECO each row
carries its own ``(rm id, u)``, so the update gathers its own node embedding.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from rmgeco.algorithms.replay_buffer import Transition
from rmgeco.rm.compiled import RMBank, bank_step
from rmgeco.training.setup import ContextArrays, Setup

__all__ = ["counterfactuals"]


def counterfactuals(
    setup: Setup, contexts: ContextArrays, real: Transition, context: jax.Array,
    label: jax.Array, env_reward: jax.Array, env_terminated: jax.Array,
) -> Transition:  # fmt: skip
    """The counterfactual batch ``[K]`` of one real step (one seed, one env).

    ``real``: the real transition (its extras give the label before the step when AS reads
    labels); ``label``: ``L(s')``; ``env_reward`` / ``env_terminated``: the env's."""
    assert contexts.crm_rows is not None, "CRM needs ContextArrays.crm_rows"
    config = setup.config
    rows = contexts.crm_rows[context]  # [K, 2]
    valid = rows[:, 0] >= 0
    rm_id, u = jnp.maximum(rows[:, 0], 0), jnp.maximum(rows[:, 1], 0)
    bank = RMBank(compiled=contexts.rm, machines=())
    u_next, rm_reward, rm_done = jax.vmap(lambda m, s: bank_step(bank, m, s, label))(rm_id, u)
    phi = contexts.potentials
    if config.reward_shaping:
        reward = rm_reward + config.shaping_gamma * phi[rm_id, u_next] - phi[rm_id, u]
    elif setup.task.reward_source == "rm":
        reward = rm_reward
    else:
        reward = jnp.broadcast_to(env_reward, u.shape)
    count = u.shape[0]
    extras = {"rm": rm_id, "u": u, "next_u": u_next, "valid": valid}
    for name in ("label", "next_label"):
        if name in (real.extras or {}):
            extras[name] = jnp.broadcast_to(real.extras[name], (count, *real.extras[name].shape))
    repeat = lambda leaf: jnp.broadcast_to(leaf, (count, *jnp.shape(leaf)))  # noqa: E731
    return Transition(
        obs=jax.tree.map(repeat, real.obs), action=repeat(real.action),
        reward=(reward * config.learning_reward_scale).astype(jnp.float32),
        next_obs=jax.tree.map(repeat, real.next_obs),
        terminated=env_terminated | rm_done, truncated=repeat(real.truncated), extras=extras,
    )  # fmt: skip
