"""DQN behind the algorithm interface: :mod:`rmgeco.agents.dqn`'s pure functions and a
replay buffer (:mod:`rmgeco.agents.buffer`), updated every ``train_interval`` env steps."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp
from flax import struct

from rmgeco.agents import buffer, dqn
from rmgeco.agents.algorithm import Featurize, NetworkSpec
from rmgeco.agents.buffer import Transition
from rmgeco.agents.config import DQNConfig
from rmgeco.agents.dqn import Inputs, Params


class DQNAgent(struct.PyTreeNode):
    """One seed's DQN: online and target parameters, optimizer state, replay buffer."""

    learner: dqn.DQNState
    buffer: buffer.ReplayBuffer


@dataclass(frozen=True)
class DQN:
    """DQN (SB3's schedule; optional double DQN and dueling head)."""

    config: DQNConfig
    freeze_embedding: bool = False

    @property
    def num_envs(self) -> None:
        return None

    def make_network(self, spec: NetworkSpec) -> nn.Module:
        return dqn.make_network(self.config, spec.num_actions)

    def init(
        self, key: jax.Array, network: nn.Module, inputs: Inputs, example: Transition,
        embed_params: Any,
    ) -> DQNAgent:  # fmt: skip
        learner = dqn.init(key, network, self.config, inputs, embed_params, self.freeze_embedding)
        extras = dict(example.extras or {})
        if "valid" in extras:  # CRM's batch: the buffer stores its rows
            extras.pop("valid")
            example = jax.tree.map(lambda leaf: leaf[0], example.replace(extras=extras))
        return DQNAgent(learner, buffer.init(example, self.config.buffer_size))

    def act(
        self, key: jax.Array, agent: DQNAgent, network: nn.Module, inputs: Inputs,
        step: jax.Array,
    ) -> jax.Array:  # fmt: skip
        return dqn.act(key, agent.learner.params, network, inputs, step, self.config)

    def observe(self, agent: DQNAgent, experience: Transition) -> DQNAgent:
        extras = dict(experience.extras or {})
        if "valid" in extras:  # CRM: every valid counterfactual goes into the buffer
            valid = extras.pop("valid")
            rows = experience.replace(extras=extras)
            return agent.replace(buffer=buffer.add_valid(agent.buffer, rows, valid))
        return agent.replace(buffer=buffer.add(agent.buffer, experience))

    def is_update_step(self, step: jax.Array) -> jax.Array:
        return dqn.is_update_step(self.config, step)

    def update(
        self, keys: tuple[jax.Array, jax.Array], agent: DQNAgent, network: nn.Module,
        featurize: Featurize,
    ) -> tuple[DQNAgent, dict[str, jax.Array]]:  # fmt: skip
        sample_key, dropout_key = keys
        batch = buffer.sample(agent.buffer, sample_key, self.config.batch_size)
        target = agent.learner.target_params.embed
        nodes = getattr(featurize, "target_nodes", None)

        def inputs_fn(embed: Any, batch: Transition) -> tuple[Inputs, Inputs]:
            # The online GNN runs with dropout; the target's is deterministic (SB3 keeps its
            # target in eval mode) and its cached node embeddings are reused.
            if embed is target:
                return featurize(embed, batch, nodes=nodes)
            return featurize(embed, batch, dropout_key=dropout_key)

        learner, metrics = dqn.update(agent.learner, batch, network, self.config, inputs_fn,
                                      self.freeze_embedding)  # fmt: skip
        return agent.replace(learner=learner), metrics

    def greedy(self, network: nn.Module, params: Params, inputs: Inputs) -> jax.Array:
        return jnp.argmax(dqn.q_values(network, params.q, inputs), -1).astype(jnp.int32)

    def params(self, agent: DQNAgent) -> Params:
        return agent.learner.params

    def load(self, agent: DQNAgent, params: Params, buffer: Any = None) -> DQNAgent:
        # Online and target get the parameters and Adam starts afresh, as a new SB3 model
        # that loads a saved policy's weights; the target gets its own copy (the train
        # chunk donates the state's buffers).
        opt_state = dqn.optimizer(self.config, self.freeze_embedding).init(params)
        target = jax.tree.map(jnp.copy, params)
        learner = agent.learner.replace(params=params, target_params=target, opt_state=opt_state)
        agent = agent.replace(learner=learner)
        return agent if buffer is None else agent.replace(buffer=buffer)

    def target_params(self, agent: DQNAgent) -> Params:
        return agent.learner.target_params

    def target_changed(self, agent: DQNAgent) -> jax.Array:
        return agent.learner.updates % dqn.target_period(self.config) == 0

    def epsilon(self, step: jax.Array | int) -> jax.Array:
        return dqn.epsilon(self.config, step)


def build(config: DQNConfig, freeze_embedding: bool = False) -> DQN:
    """The DQN of ``config``."""
    return DQN(config, freeze_embedding)
