"""Pure functions shared by the Q-network algorithms (DQN, PQN): Q-values, the optimizer,
the epsilon schedule and epsilon-greedy acting. Jittable and ``vmap``-able over seeds.

Context embeddings (GECO) and joint training. The agent's parameters are one tree,
``Params(q=..., embed=...)`` (:mod:`rmgeco.algorithms.inputs`): ``q`` is the Q-network's,
``embed`` is whatever parametrises the context embedding (the GNN's parameters; ``None``
without GECO). Because ``embed`` sits inside the differentiated tree, one ``jax.grad`` trains
the GNN with the Q-net (GECO). With ``freeze_embedding`` (GECO-frozen) the embedding
parameters get ``optax.set_to_zero`` updates through ``optax.multi_transform``, so they never
change and do not count towards the clipped gradient norm.
"""

from __future__ import annotations

from typing import Any, Protocol, cast

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax

from rmgeco.algorithms.inputs import Inputs, Params


class OptimizerSettings(Protocol):
    """The hyperparameters :func:`optimizer` reads (DQN's and PQN's configs have them)."""

    @property
    def learning_rate(self) -> float: ...

    @property
    def max_grad_norm(self) -> float: ...


class EpsilonSchedule(Protocol):
    """The hyperparameters :func:`epsilon` reads (DQN's and PQN's configs have them)."""

    @property
    def epsilon_start(self) -> float: ...

    @property
    def epsilon_end(self) -> float: ...

    @property
    def epsilon_decay_steps(self) -> int: ...


def q_values(network: nn.Module, q_params: Any, inputs: Inputs) -> jax.Array:
    """Q-values ``[..., A]`` for ``inputs`` with any leading batch axes."""
    q = network.apply(q_params, inputs.obs, inputs.abstract_state, inputs.embedding)
    return cast(jax.Array, q)


def _embedding_labels(params: Params) -> Params:
    return Params(
        q=jax.tree.map(lambda _: "train", params.q),
        embed=jax.tree.map(lambda _: "frozen", params.embed),
    )


def optimizer(
    config: OptimizerSettings, freeze_embedding: bool = False,
    learning_rate: float | optax.Schedule | None = None,
) -> optax.GradientTransformation:  # fmt: skip
    """Gradient clipping to ``max_grad_norm`` then Adam (at ``learning_rate``, a number or a
    schedule over Adam steps; default ``config.learning_rate``); the embedding's parameters
    get no updates with ``freeze_embedding``."""
    rate = config.learning_rate if learning_rate is None else learning_rate
    train = optax.chain(optax.clip_by_global_norm(config.max_grad_norm), optax.adam(rate))
    if not freeze_embedding:
        return train
    transforms = {"train": train, "frozen": optax.set_to_zero()}
    return optax.multi_transform(transforms, _embedding_labels)  # type: ignore[arg-type]


def epsilon(config: EpsilonSchedule, step: jax.Array | int) -> jax.Array:
    """Exploration rate after ``step`` env steps: linear from start to end, then constant."""
    schedule = optax.linear_schedule(
        config.epsilon_start, config.epsilon_end, config.epsilon_decay_steps
    )
    return jnp.asarray(schedule(step))


def act(
    key: jax.Array,
    params: Params,
    network: nn.Module,
    inputs: Inputs,
    step: jax.Array | int,
    config: EpsilonSchedule,
    greedy: bool = False,
) -> jax.Array:
    """Epsilon-greedy int32 action(s) ``[...]``; ``greedy=True`` always takes the argmax."""
    q = q_values(network, params.q, inputs)
    rate = 0.0 if greedy else epsilon(config, step)
    explore_key, action_key = jax.random.split(key)
    random_action = jax.random.randint(action_key, q.shape[:-1], 0, q.shape[-1])
    explore = jax.random.uniform(explore_key, q.shape[:-1]) < rate
    return jnp.where(explore, random_action, jnp.argmax(q, axis=-1)).astype(jnp.int32)
