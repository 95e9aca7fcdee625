"""PQN (Gallici et al. 2024, "Simplifying Deep Temporal Difference Learning") behind the
algorithm interface.

Each seed runs ``num_envs`` envs side by side. Every ``num_envs x rollout_length`` env steps
the rollout is complete and one update runs: Q(lambda) returns computed backwards over the
rollout from the current network's values (no target network), then ``num_epochs`` passes of
``num_minibatches`` shuffled minibatches, each one Adam step on the squared error
``0.5 (Q(s, a) - G)^2``. There is no replay buffer; LayerNorm in the Q-network (encoder and
head) keeps the bootstrapping stable. With GECO the GNN runs with dropout on every
minibatch and deterministically for the returns.

The returns, per env, with ``m_t = max_a Q(s'_t, a)`` and ``stop_t`` (terminated, or
truncated when timeouts are not bootstrapped)::

    G_t = r_t + gamma (1 - stop_t) (lambda G_{t+1} + (1 - lambda) m_t)
    G_t = r_t + gamma (1 - stop_t) m_t     at the rollout's last step and at episode ends
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
from flax import struct

from rmgeco.algorithms import q_functions
from rmgeco.algorithms.inputs import Inputs, Params
from rmgeco.algorithms.protocol import AlgorithmSpec, Featurize, NetworkSpec, Supports
from rmgeco.algorithms.replay_buffer import Transition
from rmgeco.field_checks import check_decay, check_fields
from rmgeco.nn.networks import MLPEncoder, QNetwork, check_encoder_fits


@dataclass(frozen=True)
class PQNConfig:
    """PQN (Gallici et al. 2024): many envs per seed, no replay buffer, no target network,
    LayerNorm in the Q-network, Q(lambda) returns over each rollout, several epochs of
    minibatches per rollout."""

    name: ClassVar[str] = "pqn"
    learning_rate: float = 5e-4
    """Adam step size (at the start, with ``learning_rate_decay_steps``)."""
    learning_rate_decay_steps: int = 0
    """Env steps of the seed (all its envs) over which the step size falls linearly to 0,
    as in the PQN paper (it then stays 0); 0 keeps it constant."""
    num_envs: int = 50
    """Environments per seed, stepped side by side."""
    rollout_length: int = 4
    """Steps of every env between updates (the rollout holds num_envs x rollout_length)."""
    num_epochs: int = 2
    """Passes over each rollout."""
    num_minibatches: int = 2
    """Minibatches per epoch (they divide the rollout)."""
    gamma: float = 0.99
    """Discount factor."""
    lambda_: float = 0.65
    """Lambda of the Q(lambda) returns (0: one-step targets, 1: Monte Carlo)."""
    epsilon_start: float = 1.0
    """Exploration rate at step 0 (epsilon-greedy)."""
    epsilon_end: float = 0.05
    """Exploration rate after the decay."""
    epsilon_decay_steps: int = 50_000
    """Environment steps of the seed (all its envs) over which epsilon falls linearly."""
    max_grad_norm: float = 10.0
    """Gradients are clipped to this global norm before Adam."""
    reward_scale: float = 0.01
    """The env's rewards are multiplied by this for learning only (evaluation reports raw
    returns); with RS, ``TrainConfig.rm_reward_scale`` scales the RM's rewards instead."""
    bootstrap_on_truncation: bool = True
    """Bootstrap through truncation (timeouts); False treats them as terminal."""
    obs_hidden: tuple[int, ...] = (32, 32, 32)
    """Layer widths of the observation encoder's MLP."""
    q_hidden: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the Q head."""
    layer_norm: bool = True
    """LayerNorm after every hidden layer (PQN's stabiliser in place of a target network)."""

    def __post_init__(self) -> None:
        check_fields(
            self, "pqn", counts=("num_envs", "rollout_length", "num_epochs", "num_minibatches"),
            nonnegative_counts=("learning_rate_decay_steps", "epsilon_decay_steps"),
            fractions=("gamma", "lambda_", "epsilon_start", "epsilon_end"),
            positive=("learning_rate", "max_grad_norm"), finite=("reward_scale",),
            widths=("obs_hidden", "q_hidden"),
        )  # fmt: skip
        check_decay("pqn", self.epsilon_start, self.epsilon_end)
        if (self.num_envs * self.rollout_length) % self.num_minibatches:
            raise ValueError(
                f"pqn num_minibatches={self.num_minibatches} must divide the rollout's "
                f"num_envs x rollout_length = {self.num_envs * self.rollout_length} samples"
            )


class PQNAgent(struct.PyTreeNode):
    """One seed's PQN: parameters, Adam state, the rollout being filled, update count."""

    params: Params
    opt_state: Any
    rollout: Transition  # leaves [rollout_length, num_envs, ...]
    index: jax.Array  # int32: the rollout's next slot
    updates: jax.Array  # int32


def lambda_returns(
    reward: jax.Array, stop: jax.Array, done: jax.Array, next_max_q: jax.Array,
    gamma: float, lambda_: float,
) -> jax.Array:  # fmt: skip
    """Q(lambda) returns ``[T, ...]`` of a rollout (time first; see the module docstring).
    ``stop``: no bootstrapping; ``done``: the episode ended (the next row is another)."""

    def back(following: jax.Array, row: tuple[jax.Array, ...]) -> tuple[jax.Array, jax.Array]:
        r, s, d, m = row
        mix = jnp.where(d, m, lambda_ * following + (1.0 - lambda_) * m)
        value = r + gamma * (1.0 - s) * mix
        return value, value

    rows = (reward, stop.astype(jnp.float32), done, next_max_q)
    _, returns = jax.lax.scan(back, next_max_q[-1], rows, reverse=True)
    return returns


def learning_rate_schedule(config: PQNConfig) -> float | optax.Schedule:
    """The step size per Adam step: constant, or falling linearly to 0 over
    ``learning_rate_decay_steps`` env steps (each rollout of ``num_envs x rollout_length``
    env steps makes ``num_epochs x num_minibatches`` Adam steps)."""
    if config.learning_rate_decay_steps == 0:
        return config.learning_rate
    per_rollout = config.num_epochs * config.num_minibatches
    rollouts = -(-config.learning_rate_decay_steps // (config.num_envs * config.rollout_length))
    return optax.linear_schedule(config.learning_rate, 0.0, rollouts * per_rollout)


@dataclass(frozen=True)
class PQN:
    """PQN: parallel envs, Q(lambda), LayerNorm, no replay buffer, no target network."""

    config: PQNConfig
    freeze_embedding: bool = False

    @property
    def num_envs(self) -> int:
        return self.config.num_envs

    def make_network(self, spec: NetworkSpec) -> nn.Module:
        config = self.config
        if spec.observation is not None:
            check_encoder_fits("mlp", spec.observation, "pqn's encoder (an MLP: mlp)")
        encoder = MLPEncoder(hidden=config.obs_hidden, layer_norm=config.layer_norm)
        return QNetwork(spec.num_actions, encoder, hidden=config.q_hidden,
                        layer_norm=config.layer_norm)  # fmt: skip

    def _optimizer(self) -> optax.GradientTransformation:
        rate = learning_rate_schedule(self.config)
        return q_functions.optimizer(self.config, self.freeze_embedding, rate)

    def init(
        self, key: jax.Array, network: nn.Module, inputs: Inputs, example: Transition,
        embed_params: Any,
    ) -> PQNAgent:  # fmt: skip
        q = network.init(key, inputs.obs, inputs.abstract_state, inputs.embedding)
        params = Params(q=q, embed=embed_params)
        shape = (self.config.rollout_length, self.config.num_envs)
        rollout = jax.tree.map(lambda leaf: jnp.zeros((*shape, *jnp.shape(leaf)),
                                                      jnp.asarray(leaf).dtype), example)  # fmt: skip
        return PQNAgent(params, self._optimizer().init(params), rollout, jnp.int32(0),
                        jnp.int32(0))  # fmt: skip

    def epsilon(self, step: jax.Array | int) -> jax.Array:
        return q_functions.epsilon(self.config, step)

    def act(
        self, key: jax.Array, agent: PQNAgent, network: nn.Module, inputs: Inputs,
        step: jax.Array,
    ) -> tuple[jax.Array, PQNAgent]:  # fmt: skip
        return q_functions.act(key, agent.params, network, inputs, step, self.config), agent

    def observe(self, agent: PQNAgent, experience: Transition) -> PQNAgent:
        rollout = jax.tree.map(
            lambda store, leaf: store.at[agent.index].set(jnp.asarray(leaf, store.dtype)),
            agent.rollout, experience,
        )  # fmt: skip
        index = (agent.index + 1) % self.config.rollout_length
        return agent.replace(rollout=rollout, index=index)

    def is_update_step(self, step: jax.Array) -> jax.Array:
        steps = jnp.asarray(step)
        return (steps % (self.config.num_envs * self.config.rollout_length) == 0) & (steps > 0)

    def returns(self, agent: PQNAgent, network: nn.Module, featurize: Featurize) -> jax.Array:
        """The rollout's Q(lambda) returns ``[T, E]`` from the current parameters."""
        config, rollout = self.config, agent.rollout
        params = jax.lax.stop_gradient(agent.params)
        _, after = featurize(params.embed, rollout)
        next_max_q = q_functions.q_values(network, params.q, after).max(-1)
        stop = rollout.terminated.astype(bool)
        if not config.bootstrap_on_truncation:
            stop = stop | rollout.truncated.astype(bool)
        done = rollout.terminated.astype(bool) | rollout.truncated.astype(bool)
        return lambda_returns(rollout.reward.astype(jnp.float32), stop, done, next_max_q,
                              config.gamma, config.lambda_)  # fmt: skip

    def update(
        self, keys: tuple[jax.Array, jax.Array], agent: PQNAgent, network: nn.Module,
        featurize: Featurize,
    ) -> tuple[PQNAgent, dict[str, jax.Array]]:  # fmt: skip
        config, optimizer = self.config, self._optimizer()
        shuffle_key, dropout_key = keys
        returns = self.returns(agent, network, featurize)
        flat = lambda leaf: leaf.reshape((-1, *leaf.shape[2:]))  # noqa: E731
        samples = jax.tree.map(flat, (agent.rollout, returns))
        count = returns.size
        size = count // config.num_minibatches

        def loss(params: Params, batch: Transition, target: jax.Array, key: jax.Array):
            embed = jax.lax.stop_gradient(params.embed) if self.freeze_embedding else params.embed
            now, _ = featurize(embed, batch, dropout_key=key)
            q = q_functions.q_values(network, params.q, now)
            taken = jnp.take_along_axis(q, batch.action.astype(jnp.int32)[:, None], -1)[:, 0]
            td = target - taken
            return 0.5 * jnp.mean(td**2), (q.mean(), jnp.abs(td).mean())

        def minibatch(carry: tuple[Params, Any], part: tuple[Any, jax.Array]):
            params, opt_state = carry
            (batch, target), key = part
            (value, (q_mean, td_abs)), grads = jax.value_and_grad(loss, has_aux=True)(
                params, batch, target, key
            )
            changes, opt_state = optimizer.update(grads, opt_state, params)
            params = optax.apply_updates(params, changes)
            metrics = jnp.stack([value, q_mean, td_abs, optax.tree.norm(grads)])
            return (params, opt_state), metrics

        def epoch(carry: tuple[Params, Any], keys: tuple[jax.Array, jax.Array]):
            order_key, drop_key = keys
            order = jax.random.permutation(order_key, count)
            split = lambda leaf: leaf[order].reshape((config.num_minibatches, size,  # noqa: E731
                                                      *leaf.shape[1:]))  # fmt: skip
            parts = (
                jax.tree.map(split, samples),
                jax.random.split(drop_key, config.num_minibatches),
            )
            return jax.lax.scan(minibatch, carry, parts)

        epoch_keys = (jax.random.split(shuffle_key, config.num_epochs),
                      jax.random.split(dropout_key, config.num_epochs))  # fmt: skip
        (params, opt_state), metrics = jax.lax.scan(
            epoch, (agent.params, agent.opt_state), epoch_keys
        )
        mean = metrics.reshape(-1, 4).mean(0)
        agent = agent.replace(params=params, opt_state=opt_state, updates=agent.updates + 1)
        names = ("loss", "q_mean", "td_abs_mean", "grad_norm")
        return agent, {name: mean[i] for i, name in enumerate(names)}

    def greedy(self, network: nn.Module, params: Params, inputs: Inputs) -> jax.Array:
        return jnp.argmax(q_functions.q_values(network, params.q, inputs), -1).astype(jnp.int32)

    def params(self, agent: PQNAgent) -> Params:
        return agent.params

    def load(self, agent: PQNAgent, params: Params, buffer: Any = None) -> PQNAgent:
        if buffer is not None:
            raise ValueError("PQN has no replay buffer to carry over")
        return agent.replace(params=params, opt_state=self._optimizer().init(params))

    def target_params(self, agent: PQNAgent) -> None:
        return None

    def target_changed(self, agent: PQNAgent) -> jax.Array:
        return jnp.bool_(False)


def build(config: PQNConfig, freeze_embedding: bool = False) -> PQN:
    """The PQN of ``config``."""
    return PQN(config, freeze_embedding)


def env_steps_per_update(config: PQNConfig) -> int:
    """One update per rollout: ``num_envs x rollout_length`` env steps."""
    return config.num_envs * config.rollout_length


ALGORITHM = AlgorithmSpec(
    name="pqn", summary="PQN (parallel envs, Q(lambda), LayerNorm, no replay buffer)",
    config=PQNConfig, build=build, supports=Supports(geco=True, counterfactual=False),
    env_steps_per_update=env_steps_per_update,
)  # fmt: skip
"""PQN's registration (:data:`rmgeco.algorithms.ALGORITHMS`)."""
