"""Tabular Q-learning behind the algorithm interface (the reward-machine literature's
baseline; with CRM its counterfactual variant).

The table is ``float32[O, C, U, A]``: the discrete observation (``env.observation_sizes``,
raveled), the context (its RM: one task per context), the RM state, the action. Every env
step updates it on the step's experience, ``Q <- Q + alpha (r + gamma max Q(s', u') - Q)``;
with CRM on every counterfactual row at once (their (context, u) entries are distinct, so
the simultaneous update equals one per row, except that every row bootstraps from the
table before the step). Exploration is epsilon-greedy with random tie-breaking (the
optimistic initial values make many actions tie early); evaluation takes the first
maximising action.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import flax.linen as nn
import jax
import jax.numpy as jnp
from flax import struct

from rmgeco.algorithms.inputs import Inputs, Params
from rmgeco.algorithms.protocol import AlgorithmSpec, Featurize, NetworkSpec, Supports
from rmgeco.algorithms.replay_buffer import Transition
from rmgeco.field_checks import check_fields


@dataclass(frozen=True)
class QLearningConfig:
    """Tabular Q-learning (the reward-machine literature's baseline): a table over the
    discrete observation x context (task) x RM state, learnt one transition at a time."""

    name: ClassVar[str] = "qlearning"
    learning_rate: float = 0.5
    """Step size alpha of the update Q <- Q + alpha (target - Q). 0.5 is what the published
    Office and Craft runs used (reward_machines' ``rl_agents/qlearning/defaults.py`` for grid
    environments overrides the 0.1 in ``learn``'s signature); at 0.1 the optimistic initial
    values take about five times as many visits to decay."""
    gamma: float = 0.9
    """Discount factor of the TD target."""
    epsilon: float = 0.1
    """Exploration rate (epsilon-greedy, constant)."""
    q_init: float = 2.0
    """Initial value of every table entry (optimistic: above any return of the tasks)."""
    reward_scale: float = 1.0
    """The env's rewards are multiplied by this for learning only (evaluation reports raw
    returns); with RS, ``TrainConfig.rm_reward_scale`` scales the RM's rewards instead."""
    bootstrap_on_truncation: bool = True
    """Bootstrap the TD target through truncation (timeouts); False treats them as terminal."""

    def __post_init__(self) -> None:
        check_fields(self, "qlearning", step_sizes=("learning_rate",),
                     fractions=("gamma", "epsilon"), finite=("q_init", "reward_scale"))  # fmt: skip


class QTable(nn.Module):
    """Q-values ``[..., A]`` read from a table indexed by (observation, RM id, RM state)."""

    observation_sizes: tuple[int, ...]
    num_contexts: int
    num_rm_states: int
    num_actions: int
    q_init: float

    @nn.compact
    def __call__(self, obs: jax.Array, rm_id: jax.Array, rm_state: jax.Array) -> jax.Array:
        shape = (_count(self.observation_sizes), self.num_contexts, self.num_rm_states,
                 self.num_actions)  # fmt: skip
        table = self.param("table", lambda _, s: jnp.full(s, self.q_init, jnp.float32), shape)
        return table[observation_index(self.observation_sizes, obs), rm_id, rm_state]


def _count(sizes: tuple[int, ...]) -> int:
    count = 1
    for size in sizes:
        count *= size
    return count


def observation_index(sizes: tuple[int, ...], obs: jax.Array) -> jax.Array:
    """The row of int observations ``[..., D]`` with entries in ``[0, sizes)`` (raveled)."""
    obs = jnp.asarray(obs, jnp.int32)
    index = jnp.zeros(obs.shape[:-1], jnp.int32)
    for d, size in enumerate(sizes):
        index = index * size + jnp.clip(obs[..., d], 0, size - 1)
    return index


def epsilon_greedy(
    key: jax.Array, q: jax.Array, epsilon: float | jax.Array, allowed: jax.Array | None = None
) -> jax.Array:
    """int32 choices ``[...]`` from values ``q [..., N]``: with probability ``epsilon`` a
    uniform one, else a maximising one, ties broken uniformly (the optimistic initial values
    make many tie early); ``allowed`` (bool, like ``q``) limits both to some entries."""
    explore_key, action_key, tie_key = jax.random.split(key, 3)
    if allowed is not None:
        q = jnp.where(allowed, q, -jnp.inf)
    noise = jax.random.uniform(tie_key, q.shape)
    best = jnp.argmax(jnp.where(q == q.max(-1, keepdims=True), noise, -1.0), -1)
    if allowed is None:
        random_choice = jax.random.randint(action_key, q.shape[:-1], 0, q.shape[-1])
    else:
        uniform = jax.random.uniform(action_key, q.shape)
        random_choice = jnp.argmax(jnp.where(allowed, uniform, -1.0), -1)
    explore = jax.random.uniform(explore_key, q.shape[:-1]) < epsilon
    return jnp.where(explore, random_choice, best).astype(jnp.int32)


class TableMethods:
    """What the tabular algorithms (Q-learning, HRM) do alike: the agent's ``params`` are
    its tables, no replay buffer, no target, a constant ``config.epsilon``."""

    config: Any
    what: ClassVar[str]
    """The algorithm in errors, e.g. "tabular Q-learning"."""

    @property
    def num_envs(self) -> None:
        return None

    def discrete_sizes(self, spec: NetworkSpec) -> tuple[int, ...]:
        """The observation's sizes the tables index; a ValueError when it has none."""
        if spec.observation_sizes is None:
            raise ValueError(f"{self.what} needs discrete observations: the environment "
                             "declares none (an `observation_sizes` attribute; the Office env "
                             "has one)")  # fmt: skip
        return tuple(spec.observation_sizes)

    def params(self, agent: Any) -> Params:
        return agent.params

    def load(self, agent: Any, params: Params, buffer: Any = None) -> Any:
        if buffer is not None:
            raise ValueError(f"{self.what} has no replay buffer to carry over")
        return agent.replace(params=params)

    def target_params(self, agent: Any) -> None:
        return None

    def target_changed(self, agent: Any) -> jax.Array:
        return jnp.bool_(False)

    def epsilon(self, step: jax.Array | int) -> jax.Array:
        return jnp.float32(self.config.epsilon)


class QLearningAgent(struct.PyTreeNode):
    """One seed's table and the latest step's experience (a ``[K]`` batch)."""

    params: Params
    latest: Transition
    valid: jax.Array  # bool[K]: the rows of ``latest`` that are experiences


@dataclass(frozen=True)
class QLearning(TableMethods):
    """Tabular Q-learning (no network, no GECO)."""

    config: QLearningConfig
    freeze_embedding: bool = False
    what: ClassVar[str] = "tabular Q-learning"

    def make_network(self, spec: NetworkSpec) -> nn.Module:
        return QTable(self.discrete_sizes(spec), spec.num_contexts, spec.num_rm_states,
                      spec.num_actions, self.config.q_init)  # fmt: skip

    def _q(self, network: nn.Module, params: Params, inputs: Inputs) -> jax.Array:
        return jnp.asarray(network.apply(params.q, inputs.obs, inputs.rm_id, inputs.rm_state))

    def init(
        self, key: jax.Array, network: nn.Module, inputs: Inputs, example: Transition,
        embed_params: Any,
    ) -> QLearningAgent:  # fmt: skip
        params = Params(q=network.init(key, inputs.obs, inputs.rm_id, inputs.rm_state))
        empty = self.observe(QLearningAgent(params, example, jnp.zeros(1, bool)), example)
        return empty.replace(valid=jnp.zeros_like(empty.valid))

    def act(
        self, key: jax.Array, agent: QLearningAgent, network: nn.Module, inputs: Inputs,
        step: jax.Array,
    ) -> tuple[jax.Array, QLearningAgent]:  # fmt: skip
        q = self._q(network, agent.params, inputs)
        return epsilon_greedy(key, q, self.config.epsilon), agent

    def observe(self, agent: QLearningAgent, experience: Transition) -> QLearningAgent:
        extras = dict(experience.extras or {})
        if "valid" in extras:  # CRM: the counterfactual batch
            valid = extras.pop("valid")
            return agent.replace(latest=experience.replace(extras=extras), valid=valid)
        batch = jax.tree.map(lambda leaf: jnp.asarray(leaf)[None], experience)
        return agent.replace(latest=batch, valid=jnp.ones(1, bool))

    def is_update_step(self, step: jax.Array) -> jax.Array:
        return jnp.asarray(step) > 0  # every step

    def update(
        self, keys: tuple[jax.Array, jax.Array], agent: QLearningAgent, network: nn.Module,
        featurize: Featurize,
    ) -> tuple[QLearningAgent, dict[str, jax.Array]]:  # fmt: skip
        del keys
        config, batch = self.config, agent.latest
        now, after = featurize(None, batch)
        q = self._q(network, agent.params, now)
        q_next = self._q(network, agent.params, after).max(-1)
        stop = batch.terminated.astype(bool)
        if not config.bootstrap_on_truncation:
            stop = stop | batch.truncated.astype(bool)
        target = batch.reward + config.gamma * jnp.where(stop, 0.0, q_next)
        action = batch.action.astype(jnp.int32)
        q_taken = jnp.take_along_axis(q, action[:, None], -1)[:, 0]
        td = jnp.where(agent.valid, target - q_taken, 0.0)
        table = agent.params.q["params"]["table"]
        index = (observation_index(network.observation_sizes, now.obs), now.rm_id, now.rm_state)
        table = table.at[(*index, action)].add(config.learning_rate * td)
        count = jnp.maximum(agent.valid.sum(), 1)
        metrics = {
            "loss": (0.5 * td**2).sum() / count,
            "q_mean": jnp.where(agent.valid[:, None], q, 0.0).sum() / (count * q.shape[-1]),
            "td_abs_mean": jnp.abs(td).sum() / count,
            "grad_norm": jnp.sqrt((td**2).sum()),
        }
        params = Params(q={"params": {"table": table}})
        return agent.replace(params=params), metrics

    def greedy(self, network: nn.Module, params: Params, inputs: Inputs) -> jax.Array:
        return jnp.argmax(self._q(network, params, inputs), -1).astype(jnp.int32)


def build(config: QLearningConfig, freeze_embedding: bool = False) -> QLearning:
    """The tabular Q-learning of ``config``."""
    return QLearning(config, freeze_embedding)


ALGORITHM = AlgorithmSpec(
    name="qlearning", summary="tabular Q-learning (the reward-machine literature's baseline)",
    config=QLearningConfig, build=build,
    supports=Supports(geco=False, counterfactual=True, abstract_state=False,
                      discrete_observations_only=True, decaying_epsilon=False),
)  # fmt: skip
"""Tabular Q-learning's registration (:data:`rmgeco.algorithms.ALGORITHMS`)."""
