"""DQN as pure functions: ``init``, ``epsilon``, ``act``, ``loss``, ``update``.

Every function is jittable and ``vmap``-able over seeds; the network and config are static.
Targets and losses come from rlax (``q_learning``, ``double_q_learning``, ``huber_loss``),
the optimizer and schedules from optax.

Context embeddings (GECO) and joint training. The agent's parameters are one tree,
``Params(q=..., embed=...)``: ``q`` is the Q-network's, ``embed`` is whatever parametrises
the context embedding (the GNN's parameters; ``None`` without GECO). The network reads
:class:`Inputs` (observation, abstract state, embedding). An ``InputsFn``,
``inputs_fn(embed_params, batch) -> (inputs at s, inputs at s')``, supplied by the train loop,
builds them from a sampled batch: it runs the GNN once over the RM bank with
``embed_params`` and gathers rows by (rm id, RM state) stored in ``batch.extras``. Because
``embed`` sits inside the differentiated tree, one ``jax.grad`` trains the GNN with the Q-net
(GECO); the target network holds its own copy of both, as SB3's target holds a copy of its
features extractor. With ``freeze_embedding`` (GECO-frozen) the embedding parameters
are wrapped in ``stop_gradient`` (no GNN backward pass is computed) and given
``optax.set_to_zero`` updates through ``optax.multi_transform``, so they never change and do
not count towards the clipped gradient norm. Without an ``inputs_fn`` the batch's
``obs``/``next_obs`` are used as the inputs (wrapped in ``Inputs`` unless they already are).
Acting takes ready ``Inputs``: the train loop computes the bank's embeddings once per update
and reuses them while acting.

Clocks. ``epsilon`` reads environment steps. ``target_update_interval`` is given in
environment steps, as in SB3 (which copies the target every 500 env steps, whatever the
training schedule); ``update`` counts gradient steps and copies the target every
``target_update_interval // train_interval`` of them (at least 1). With one gradient step
every ``train_interval`` env steps (``is_update_step``) that is the same schedule, exactly
when ``train_interval`` divides the interval (the paper: 500 / 4 = 125 updates), except that
the first copy comes ``learning_starts`` env steps later when learning starts late.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
import rlax
from flax import struct

from rmgeco.agents.buffer import Transition
from rmgeco.agents.config import DQNConfig, PQNConfig
from rmgeco.nn.networks import QNetwork, make_encoder


class Inputs(struct.PyTreeNode):
    """What the Q-network reads: observation, [abstract state (AS)], [embedding (GECO)];
    and the RM id and state as integers (for tables; a Q-network ignores them)."""

    obs: Any
    abstract_state: jax.Array | None = None
    embedding: jax.Array | None = None
    rm_id: jax.Array | None = None
    rm_state: jax.Array | None = None


class Params(struct.PyTreeNode):
    """The agent's trainable parameters: the Q-network's and the context embedding's."""

    q: Any
    embed: Any = None


class DQNState(struct.PyTreeNode):
    """Online and target parameters, optimizer state, and gradient steps taken so far."""

    params: Params
    target_params: Params
    opt_state: Any
    updates: jax.Array


InputsFn = Callable[[Any, Transition], tuple[Inputs, Inputs]]


def make_network(config: DQNConfig, num_actions: int, encoder: nn.Module | None = None) -> QNetwork:
    """The Q-network ``config`` describes; pass ``encoder`` to plug in your own extractor."""
    encoder = encoder if encoder is not None else make_encoder(config.encoder, config.obs_hidden)
    return QNetwork(num_actions, encoder, hidden=config.q_hidden, dueling=config.dueling)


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
    config: DQNConfig | PQNConfig, freeze_embedding: bool = False,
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


def init(
    key: jax.Array,
    network: nn.Module,
    config: DQNConfig,
    example_inputs: Inputs,
    embed_params: Any = None,
    freeze_embedding: bool = False,
) -> DQNState:
    """Fresh agent: Q-network initialised on ``example_inputs``; target = online copy."""
    params = Params(q=network.init(key, *_as_args(example_inputs)), embed=embed_params)
    return DQNState(
        params=params,
        target_params=params,
        opt_state=optimizer(config, freeze_embedding).init(params),
        updates=jnp.int32(0),
    )


def _as_args(inputs: Inputs) -> tuple[Any, Any, Any]:
    return inputs.obs, inputs.abstract_state, inputs.embedding


def epsilon(config: DQNConfig | PQNConfig, step: jax.Array | int) -> jax.Array:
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
    config: DQNConfig | PQNConfig,
    greedy: bool = False,
) -> jax.Array:
    """Epsilon-greedy int32 action(s) ``[...]``; ``greedy=True`` always takes the argmax."""
    q = q_values(network, params.q, inputs)
    rate = 0.0 if greedy else epsilon(config, step)
    explore_key, action_key = jax.random.split(key)
    random_action = jax.random.randint(action_key, q.shape[:-1], 0, q.shape[-1])
    explore = jax.random.uniform(explore_key, q.shape[:-1]) < rate
    return jnp.where(explore, random_action, jnp.argmax(q, axis=-1)).astype(jnp.int32)


def is_update_step(config: DQNConfig, steps_taken: jax.Array | int) -> jax.Array:
    """Whether to take a gradient step after ``steps_taken`` env steps (SB3's schedule)."""
    steps = jnp.asarray(steps_taken)
    return (steps % config.train_interval == 0) & (steps > config.learning_starts)


def target_period(config: DQNConfig) -> int:
    """Gradient steps between target copies: the env-step interval over ``train_interval``."""
    return max(config.target_update_interval // config.train_interval, 1)


def reward_and_discount(batch: Transition, config: DQNConfig) -> tuple[jax.Array, jax.Array]:
    """Rewards and TD discounts ``[B]`` of a batch (the loop stores rewards already
    multiplied by the learning scale: ``TrainConfig.learning_reward_scale``).

    A terminated transition never bootstraps; a truncated one (timeout) does when
    ``bootstrap_on_truncation`` (Gymnasium semantics), and is treated as terminal otherwise
    (what the original did, its environment reporting timeouts as termination).
    """
    reward = batch.reward.astype(jnp.float32)
    stop = batch.terminated.astype(bool)
    if not config.bootstrap_on_truncation:
        stop = stop | batch.truncated.astype(bool)
    return reward, config.gamma * (1.0 - stop.astype(jnp.float32))


def _default_inputs(embed_params: Any, batch: Transition) -> tuple[Inputs, Inputs]:
    del embed_params

    def wrap(obs: Any) -> Inputs:
        return obs if isinstance(obs, Inputs) else Inputs(obs=obs)

    return wrap(batch.obs), wrap(batch.next_obs)


def td_errors(
    params: Params,
    target_params: Params,
    batch: Transition,
    network: nn.Module,
    config: DQNConfig,
    inputs_fn: InputsFn | None = None,
    freeze_embedding: bool = False,
) -> tuple[jax.Array, jax.Array]:
    """TD errors ``[B]`` (target - Q(s, a)) and the online Q-values ``[B, A]`` at s."""
    inputs_fn = inputs_fn or _default_inputs
    embed = jax.lax.stop_gradient(params.embed) if freeze_embedding else params.embed
    inputs, next_inputs = inputs_fn(embed, batch)
    _, target_next_inputs = inputs_fn(target_params.embed, batch)
    q_tm1 = q_values(network, params.q, inputs)
    q_t = q_values(network, target_params.q, target_next_inputs)
    reward, discount = reward_and_discount(batch, config)
    action = batch.action.astype(jnp.int32)
    if config.double_dqn:
        # The online network picks the next action, the target network values it.
        selector = q_values(network, params.q, next_inputs)
        td = jax.vmap(rlax.double_q_learning)(q_tm1, action, reward, discount, q_t, selector)
    else:
        td = jax.vmap(rlax.q_learning)(q_tm1, action, reward, discount, q_t)
    return td, q_tm1


def loss(
    params: Params,
    target_params: Params,
    batch: Transition,
    network: nn.Module,
    config: DQNConfig,
    inputs_fn: InputsFn | None = None,
    freeze_embedding: bool = False,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Mean TD loss of a batch (Huber with delta 1, or half squared error) and diagnostics."""
    td, q_tm1 = td_errors(params, target_params, batch, network, config, inputs_fn,
                          freeze_embedding)  # fmt: skip
    per_sample = rlax.huber_loss(td, 1.0) if config.loss == "huber" else rlax.l2_loss(td)
    return per_sample.mean(), {"q_mean": q_tm1.mean(), "td_abs_mean": jnp.abs(td).mean()}


def update(
    state: DQNState,
    batch: Transition,
    network: nn.Module,
    config: DQNConfig,
    inputs_fn: InputsFn | None = None,
    freeze_embedding: bool = False,
) -> tuple[DQNState, dict[str, jax.Array]]:
    """One gradient step on ``batch``; the target is copied every ``target_period`` steps."""
    grad_fn = jax.value_and_grad(loss, has_aux=True)
    (value, aux), grads = grad_fn(
        state.params, state.target_params, batch, network, config, inputs_fn, freeze_embedding
    )
    transform = optimizer(config, freeze_embedding)
    changes, opt_state = transform.update(grads, state.opt_state, state.params)
    params = optax.apply_updates(state.params, changes)
    updates = state.updates + 1
    target_params = optax.periodic_update(
        params, state.target_params, updates, target_period(config)
    )
    metrics = {"loss": value, "grad_norm": optax.tree.norm(grads), **aux}
    new_state = DQNState(params, target_params, opt_state, updates)
    return new_state, metrics
