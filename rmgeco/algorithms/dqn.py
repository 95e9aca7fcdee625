"""DQN: its hyperparameters (:class:`DQNConfig`, the presets ``DEFAULT``, ``PAPER``,
``OFFICE``, ``WATER``), its update as pure functions (``init``, ``loss``, ``update``) and the
algorithm over the shared loop (:class:`DQN`, a replay buffer updated every
``train_interval`` env steps), registered as ``dqn``, ``dqn-paper``, ``dqn-office`` and
``dqn-water``.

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


``PAPER`` holds the original experiment code's values exactly (Stable-Baselines3 1.6 DQN, as
listed in ``reference/original-facts.md``). ``DEFAULT`` is the preset meant to learn. It
differs from ``PAPER`` in four fields, chosen from issue 4's search on another stack (16
seeds, 300,000 steps, one change at a time), where the paper's values did not learn plain
Grid Navigation on the 4x4 map and these did:

- ``reward_scale`` 0.01 instead of 1.0: under the Huber loss the rare +99 TD error of the
  environment's -1 / +100 rewards gets the gradient of an ordinary step.
- ``bootstrap_on_truncation`` True instead of False: timeouts bootstrapped (Gymnasium
  semantics; the original reported them as termination).
- ``learning_rate`` 5e-4 instead of 1e-4.
- ``buffer_size`` 50,000 instead of 1,000,000: the buffer lives in device memory once per
  seed, and 50,000 transitions exceed a 4x4 run's useful history.

Measured in this code (``docs/agent.md``, "Learning curves"; 8 seeds, 100,000 steps), that
search's finding does not hold: ``PAPER`` learns plain GN on one context too (1.00 greedy
success at 100k), the reward scale and the bootstrapping alone made it slower, and
``DEFAULT`` (1.00 at 90k) learns only thanks to the higher learning rate. Both presets learn
as fast with AS+RS. ``DEFAULT`` is kept as it is until a wider search says otherwise.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
import rlax
from flax import struct

from rmgeco.algorithms import q_functions
from rmgeco.algorithms import replay_buffer as buffer
from rmgeco.algorithms.inputs import Inputs, Params
from rmgeco.algorithms.protocol import AlgorithmSpec, Featurize, NetworkSpec, Supports
from rmgeco.algorithms.q_functions import optimizer, q_values
from rmgeco.algorithms.replay_buffer import Transition
from rmgeco.field_checks import check_decay, check_fields
from rmgeco.nn.networks import PerStateQNetwork, QNetwork, check_encoder_fits, make_encoder

EncoderKind = Literal["mlp", "onehot", "cnn", "mixed"]
LossKind = Literal["huber", "l2"]


@dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters of the DQN agent and its Q-network (static: hashable, jit-safe)."""

    name: ClassVar[str] = "dqn"

    learning_rate: float = 5e-4
    """Adam step size."""
    batch_size: int = 32
    """Transitions sampled from the replay buffer per gradient step."""
    gamma: float = 0.99
    """Discount factor of the TD target."""
    epsilon_start: float = 1.0
    """Exploration rate at step 0 (epsilon-greedy)."""
    epsilon_end: float = 0.05
    """Exploration rate after the decay, kept until the end."""
    epsilon_decay_steps: int = 50_000
    """Environment steps over which epsilon falls linearly from start to end."""
    target_update_interval: int = 500
    """Environment steps between copies of the online parameters to the target (as SB3)."""
    train_interval: int = 4
    """Environment steps between gradient steps (one gradient step each time)."""
    learning_starts: int = 0
    """Environment steps collected before the first gradient step."""
    buffer_size: int = 50_000
    """Replay buffer capacity in transitions (per seed)."""
    loss: LossKind = "huber"
    """TD loss: 'huber' (delta 1, SB3's smooth L1) or 'l2' (half squared error)."""
    max_grad_norm: float = 10.0
    """Gradients are clipped to this global norm before Adam."""
    double_dqn: bool = False
    """Double DQN: the online network picks the next action, the target network values it."""
    dueling: bool = False
    """Dueling head: Q = V + A - mean(A)."""
    dueling_hidden: tuple[int, ...] = ()
    """With ``dueling``: each stream's own ReLU layers after ``q_hidden`` (``()``: V and A
    are linear in the last hidden layer)."""
    reward_scale: float = 0.01
    """The env's rewards are multiplied by this for learning only (evaluation reports raw
    returns); with RS, ``TrainConfig.rm_reward_scale`` scales the RM's rewards instead."""
    bootstrap_on_truncation: bool = True
    """Bootstrap the TD target through truncation (timeouts); False treats them as terminal."""
    crm_scales_replay: bool = False
    """With CRM, ``buffer_size`` and ``batch_size`` count env steps of K counterfactual rows
    each: the buffer holds buffer_size x K rows and a batch is batch_size x K (the reference's
    deep CRM; K is 77 in Water's multi-task protocol, 3 in its single task)."""
    obs_hidden: tuple[int, ...] = (32, 32, 32)
    """Layer widths of the observation encoder's MLP (the last is the feature size)."""
    q_hidden: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the Q head."""
    encoder: EncoderKind = "mlp"
    """Observation encoder: 'mlp' (symbolic), 'onehot' (discrete entries as one-hots, then
    the MLP: grid cells), 'cnn' (uint8 images) or 'mixed' (both)."""

    def __post_init__(self) -> None:
        check_fields(
            self, "dqn", counts=("batch_size", "target_update_interval", "train_interval",
                                 "buffer_size"),
            nonnegative_counts=("epsilon_decay_steps", "learning_starts"),
            fractions=("gamma", "epsilon_start", "epsilon_end"),
            positive=("learning_rate", "max_grad_norm"), finite=("reward_scale",),
            widths=("obs_hidden", "q_hidden", "dueling_hidden"),
        )  # fmt: skip
        check_decay("dqn", self.epsilon_start, self.epsilon_end)
        if self.dueling_hidden and not self.dueling:
            raise ValueError(f"dqn dueling_hidden={self.dueling_hidden!r} without dueling: the "
                             "layers are the dueling streams'; set dueling=True or leave it "
                             "empty")  # fmt: skip
        if not self.obs_hidden and self.encoder != "mlp":
            raise ValueError(f"dqn obs_hidden=() with encoder {self.encoder!r}: only the mlp "
                             "encoder passes the observation on as it is; give its widths")  # fmt: skip
        if self.batch_size > self.buffer_size:
            raise ValueError(f"dqn batch_size={self.batch_size} above buffer_size="
                             f"{self.buffer_size}: a batch is drawn from the buffer; give a "
                             "buffer at least as large as a batch")  # fmt: skip


DEFAULT = DQNConfig()
PAPER = dataclasses.replace(
    DEFAULT,
    learning_rate=1e-4,
    buffer_size=1_000_000,
    reward_scale=1.0,
    bootstrap_on_truncation=False,
)
OFFICE = dataclasses.replace(DEFAULT, gamma=0.9)
"""``DEFAULT`` with the Office protocol's discount, 0.9 (``reference/office-world-facts.md``)."""
GRID = dataclasses.replace(OFFICE, encoder="onehot")
"""``OFFICE`` reading a grid cell (row, col) as the one-hots of its row and its column (the
'onehot' encoder): on Craft's 41 x 41 maps the raw pair left DQN at 0 in 100,000 steps, the
one-hots learnt t1 on one map (``docs/craft.md``)."""
WATER = DQNConfig(
    learning_rate=1e-5, batch_size=32, gamma=0.9, epsilon_start=1.0, epsilon_end=0.01,
    epsilon_decay_steps=200_000, target_update_interval=100, train_interval=1,
    learning_starts=1000, buffer_size=50_000, loss="huber", max_grad_norm=10.0,
    double_dqn=True, dueling=True, dueling_hidden=(256,), reward_scale=1.0,
    obs_hidden=(), q_hidden=(1024, 1024, 1024), crm_scales_replay=True,
)  # fmt: skip
"""The reward-machine literature's Water DQN (baselines' deepq as ``reward_machines`` runs
it): double DQN, a dueling head with one 256 ReLU layer per stream on 3 x 1024 ReLU layers
that read the observation with AS (and GECO) appended, Adam 1e-5, Huber, clip 10, replay
50,000, batch 32, learning from step 1000, a gradient step every env step, the target copied
every 100, epsilon 1.0 -> 0.01 over the first 10 % of its 2,000,000 steps, gamma 0.9; with
CRM, buffer and batch times the counterfactual rows per step (``crm_scales_replay``, as the
reference multiplies them by the machines' states: 77 multi-task, 3 single). Time-outs are
bootstrapped here (``bootstrap_on_truncation``), where the reference's plain runs end them."""


class DQNState(struct.PyTreeNode):
    """Online and target parameters, optimizer state, and gradient steps taken so far."""

    params: Params
    target_params: Params
    opt_state: Any
    updates: jax.Array


InputsFn = Callable[[Any, Transition], tuple[Inputs, Inputs]]


def make_network(
    config: DQNConfig, num_actions: int, encoder: nn.Module | None = None,
    observation_sizes: tuple[int, ...] | None = None,
) -> QNetwork:  # fmt: skip
    """The Q-network ``config`` describes; pass ``encoder`` to plug in your own extractor
    (``observation_sizes``: the env's, for the 'onehot' encoder)."""
    if encoder is None:
        encoder = make_encoder(config.encoder, config.obs_hidden, observation_sizes)
    return QNetwork(num_actions, encoder, hidden=config.q_hidden, dueling=config.dueling,
                    stream_hidden=config.dueling_hidden)  # fmt: skip


def make_state_networks(config: DQNConfig, num_actions: int, slots: int) -> PerStateQNetwork:
    """QRM's networks: per slot, an MLP of ``obs_hidden`` then ``q_hidden`` ReLU layers over
    the observation (symbolic: the mlp encoder; no dueling head)."""
    if config.encoder != "mlp" or config.dueling:
        raise ValueError(f"QRM's per-state networks are MLPs on a vector with a plain head: "
                         f"encoder {config.encoder!r}, dueling {config.dueling}; give "
                         "--algo.encoder mlp --algo.no-dueling")  # fmt: skip
    return PerStateQNetwork(num_actions, slots, hidden=(*config.obs_hidden, *config.q_hidden))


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


class DQNAgent(struct.PyTreeNode):
    """One seed's DQN: online and target parameters, optimizer state, replay buffer."""

    learner: DQNState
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
        if spec.observation is not None:
            encoder = self.config.encoder
            check_encoder_fits(encoder, spec.observation, f"--algo.encoder {encoder}")
        if spec.num_state_networks is not None:  # QRM
            return make_state_networks(self.config, spec.num_actions, spec.num_state_networks)
        return make_network(self.config, spec.num_actions,
                            observation_sizes=spec.observation_sizes)  # fmt: skip

    def init(
        self, key: jax.Array, network: nn.Module, inputs: Inputs, example: Transition,
        embed_params: Any,
    ) -> DQNAgent:  # fmt: skip
        learner = init(key, network, self.config, inputs, embed_params, self.freeze_embedding)
        extras, rows = dict(example.extras or {}), 1
        if "valid" in extras:  # CRM's batch: the buffer stores its rows
            rows = int(extras.pop("valid").shape[0])
            example = jax.tree.map(lambda leaf: leaf[0], example.replace(extras=extras))
        scale = rows if self.config.crm_scales_replay else 1
        return DQNAgent(learner, buffer.init(example, self.config.buffer_size * scale))

    def act(
        self, key: jax.Array, agent: DQNAgent, network: nn.Module, inputs: Inputs,
        step: jax.Array,
    ) -> tuple[jax.Array, DQNAgent]:  # fmt: skip
        return q_functions.act(key, agent.learner.params, network, inputs, step,
                               self.config), agent  # fmt: skip

    def observe(self, agent: DQNAgent, experience: Transition) -> DQNAgent:
        extras = dict(experience.extras or {})
        if "valid" in extras:  # CRM: every valid counterfactual goes into the buffer
            valid = extras.pop("valid")
            rows = experience.replace(extras=extras)
            return agent.replace(buffer=buffer.add_valid(agent.buffer, rows, valid))
        return agent.replace(buffer=buffer.add(agent.buffer, experience))

    def is_update_step(self, step: jax.Array) -> jax.Array:
        return is_update_step(self.config, step)

    def update(
        self, keys: tuple[jax.Array, jax.Array], agent: DQNAgent, network: nn.Module,
        featurize: Featurize,
    ) -> tuple[DQNAgent, dict[str, jax.Array]]:  # fmt: skip
        sample_key, dropout_key = keys
        # A buffer scaled for CRM (crm_scales_replay) scales the batch alike: static shapes.
        scale = agent.buffer.capacity // self.config.buffer_size
        batch = buffer.sample(agent.buffer, sample_key, self.config.batch_size * scale)
        target = agent.learner.target_params.embed
        nodes = getattr(featurize, "target_nodes", None)

        def inputs_fn(embed: Any, batch: Transition) -> tuple[Inputs, Inputs]:
            # The online GNN runs with dropout; the target's is deterministic (SB3 keeps its
            # target in eval mode) and its cached node embeddings are reused.
            if embed is target:
                return featurize(embed, batch, nodes=nodes)
            return featurize(embed, batch, dropout_key=dropout_key)

        learner, metrics = update(agent.learner, batch, network, self.config, inputs_fn,
                                      self.freeze_embedding)  # fmt: skip
        return agent.replace(learner=learner), metrics

    def greedy(self, network: nn.Module, params: Params, inputs: Inputs) -> jax.Array:
        return jnp.argmax(q_functions.q_values(network, params.q, inputs), -1).astype(jnp.int32)

    def params(self, agent: DQNAgent) -> Params:
        return agent.learner.params

    def load(self, agent: DQNAgent, params: Params, buffer: Any = None) -> DQNAgent:
        # Online and target get the parameters and Adam starts afresh, as a new SB3 model
        # that loads a saved policy's weights; the target gets its own copy (the train
        # chunk donates the state's buffers).
        opt_state = optimizer(self.config, self.freeze_embedding).init(params)
        target = jax.tree.map(jnp.copy, params)
        learner = agent.learner.replace(params=params, target_params=target, opt_state=opt_state)
        agent = agent.replace(learner=learner)
        return agent if buffer is None else agent.replace(buffer=buffer)

    def target_params(self, agent: DQNAgent) -> Params:
        return agent.learner.target_params

    def target_changed(self, agent: DQNAgent) -> jax.Array:
        return agent.learner.updates % target_period(self.config) == 0

    def epsilon(self, step: jax.Array | int) -> jax.Array:
        return q_functions.epsilon(self.config, step)


def build(config: DQNConfig, freeze_embedding: bool = False) -> DQN:
    """The DQN of ``config``."""
    return DQN(config, freeze_embedding)


ALGORITHM = AlgorithmSpec(
    name="dqn", summary="DQN (SB3's schedule; double DQN and a dueling head optional)",
    config=DQNConfig, build=build,
    supports=Supports(geco=True, counterfactual=True, state_networks=True),
    presets={"dqn": DEFAULT, "dqn-paper": PAPER, "dqn-office": OFFICE, "dqn-grid": GRID,
             "dqn-water": WATER},
)  # fmt: skip
"""DQN's registration (:data:`rmgeco.algorithms.ALGORITHMS`)."""
