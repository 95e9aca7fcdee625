"""Deep hierarchical RL for reward machines (DHRM, Toro Icarte et al. 2022), behind the
algorithm interface: the options of :mod:`.hrm` learnt by one shared Q-network, the
controller by another.

**Options.** One per edge slot ``e`` between two different states of a context's machine
(:attr:`Inputs.rm_edges`), as in tabular HRM. They share one double DQN (a dueling head on an
MLP) that reads the observation with a one-hot of the option ``(c, u, e)`` appended. Its
replay buffer holds the loop's counterfactual rows (every machine state of every context,
:mod:`rmgeco.training.counterfactual`), ``buffer_size`` env steps of them; a batch is
``batch_size`` env steps' worth of rows, each row expanded into every option of its state
(:func:`~rmgeco.algorithms.options.option_rewards`: the machine's reward, shaped with RS,
plus ``r_max`` / ``r_min``; an option ends when the machine leaves its state). That is the
reference's "buffer and batch times the number of options", drawn by rows.

**Controller.** A double DQN (dueling) over the observation with a one-hot of the current
``(c, u)`` appended, one output per edge slot. It picks an option epsilon-greedily among the
valid ones when none runs (call and return, :mod:`.options`) and learns by SMDP Q-learning
from the options that ended: the discounted sum of the machine's (shaped) rewards while the
option ran, plus ``gamma^k`` times the next state's best valid option (the online network
picks it, the target values it), none where the episode terminated. It keeps its own replay
buffer of ended options and takes one gradient step per option that ends, once
``controller_learning_starts`` have ended, on the options' update steps (every env step in
the published setting).

Where this differs from the reference (``reference/craft-water-hrm-facts.md``): an option
running at a time-out ends with its episode, where the reference carries it into the next
episode and task; the controller explores among the valid options only, where the
reference's draws among all of them (an invalid option never ends until the machine moves
for another reason). Greedy evaluation re-chooses at every step: the best valid option of
the current state, then that option's best action.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal, cast

import jax
import jax.numpy as jnp
import optax
import rlax
from flax import struct

from rmgeco.algorithms import q_functions
from rmgeco.algorithms import replay_buffer as buffer
from rmgeco.algorithms.inputs import Inputs, Params
from rmgeco.algorithms.options import (
    Ended,
    Running,
    advance,
    keep_or_start,
    none_running,
    option_rewards,
)
from rmgeco.algorithms.protocol import AlgorithmSpec, Featurize, NetworkSpec, Supports
from rmgeco.algorithms.qlearning import epsilon_greedy
from rmgeco.algorithms.replay_buffer import Transition
from rmgeco.field_checks import check_decay, check_fields
from rmgeco.nn.networks import IndexedEncoder, QNetwork


@dataclass(frozen=True)
class DHRMConfig:
    """Deep HRM's two networks (module docstring); the defaults are the published Water
    values (``reference/craft-water-hrm-facts.md``, section 4)."""

    name: ClassVar[str] = "dhrm"
    learning_rate: float = 1e-5
    """The options' network: Adam step size."""
    batch_size: int = 32
    """Counterfactual rows per options' batch, in env steps of rows with ``scales_replay``
    (each row gives every option of its machine state)."""
    gamma: float = 0.9
    """Discount of both levels (the controller discounts by gamma^k over an option's k steps)."""
    epsilon_start: float = 1.0
    """The options' exploration rate at step 0."""
    epsilon_end: float = 0.02
    """The options' exploration rate after the decay."""
    epsilon_decay_steps: int = 200_000
    """Env steps over which the options' epsilon falls linearly."""
    target_update_interval: int = 100
    """Env steps between copies of the options' network to its target."""
    train_interval: int = 1
    """Env steps between the options' gradient steps."""
    learning_starts: int = 1000
    """Env steps before the options' first gradient step."""
    buffer_size: int = 50_000
    """Counterfactual rows the options' replay buffer holds, in env steps of rows with
    ``scales_replay``."""
    scales_replay: bool = True
    """``buffer_size`` and ``batch_size`` count env steps of K counterfactual rows each (the
    reference's "times the number of options"); False: rows."""
    max_grad_norm: float = 10.0
    """Both networks' gradients are clipped to this global norm."""
    loss: Literal["huber", "l2"] = "huber"
    """TD loss of both levels."""
    dueling_hidden: tuple[int, ...] = (256,)
    """The options' network: ReLU layers of each dueling stream."""
    q_hidden: tuple[int, ...] = (1024, 1024, 1024)
    """The options' network: ReLU layers on the observation and the option's one-hot."""
    r_max: float = 1.0
    """An option's extra reward for the step that takes the RM to its target state."""
    r_min: float = 0.0
    """An option's extra reward for the step that takes the RM elsewhere."""
    reward_scale: float = 1.0
    """The env's rewards are multiplied by this for learning only."""
    bootstrap_on_truncation: bool = True
    """Bootstrap both levels through time-outs; False treats them as terminal."""
    controller_learning_rate: float = 1e-3
    """The controller's Adam step size."""
    controller_epsilon: float = 0.05
    """The controller's exploration rate (constant)."""
    controller_buffer_size: int = 50_000
    """Ended options the controller's replay buffer holds."""
    controller_batch_size: int = 32
    """Ended options per controller batch."""
    controller_learning_starts: int = 100
    """Options that must have ended before the controller's first gradient step."""
    controller_target_update_interval: int = 100
    """Controller gradient steps between copies to its target."""
    controller_hidden: tuple[int, ...] = (256, 256)
    """The controller's ReLU layers on the observation and the (machine, state) one-hot."""
    controller_dueling_hidden: tuple[int, ...] = (256,)
    """The controller's ReLU layers of each dueling stream."""

    def __post_init__(self) -> None:
        check_fields(
            self, "dhrm",
            counts=("batch_size", "target_update_interval", "train_interval", "buffer_size",
                    "controller_buffer_size", "controller_batch_size",
                    "controller_target_update_interval"),
            nonnegative_counts=("epsilon_decay_steps", "learning_starts",
                                "controller_learning_starts"),
            fractions=("gamma", "epsilon_start", "epsilon_end", "controller_epsilon"),
            positive=("learning_rate", "max_grad_norm", "controller_learning_rate"),
            finite=("r_max", "r_min", "reward_scale"),
            widths=("dueling_hidden", "q_hidden", "controller_hidden",
                    "controller_dueling_hidden"),
        )  # fmt: skip
        check_decay("dhrm", self.epsilon_start, self.epsilon_end)
        for name in ("q_hidden", "controller_hidden"):
            if not getattr(self, name):
                raise ValueError(f"dhrm {name}=(): each network needs at least one layer (its "
                                 "first reads the observation and the option or state)")  # fmt: skip
        if self.target_update_interval < self.train_interval:
            raise ValueError(f"dhrm target_update_interval={self.target_update_interval} below "
                             f"train_interval={self.train_interval}: the target is copied "
                             "every few gradient steps")  # fmt: skip
        for batch, size in (("batch_size", "buffer_size"),
                            ("controller_batch_size", "controller_buffer_size")):  # fmt: skip
            if getattr(self, batch) > getattr(self, size):
                raise ValueError(f"dhrm {batch}={getattr(self, batch)} above {size}="
                                 f"{getattr(self, size)}: a batch is drawn from the buffer")  # fmt: skip


SHARED_WITH_DQN = (
    "learning_rate", "batch_size", "gamma", "epsilon_start", "epsilon_decay_steps",
    "target_update_interval", "train_interval", "learning_starts", "buffer_size",
    "max_grad_norm", "loss", "dueling_hidden", "q_hidden", "reward_scale",
    "bootstrap_on_truncation",
)  # fmt: skip
"""The options' fields that mean what a :class:`~rmgeco.algorithms.dqn.DQNConfig`'s do."""


def options_like(dqn: Any) -> DHRMConfig:
    """Deep HRM whose options' network is ``dqn``'s (its :data:`SHARED_WITH_DQN` fields, its
    replay scaled as its CRM's is), the controller and the final epsilon as published:
    what the HRM modification makes of a DQN (the reference's DHRM shares its DQN's
    settings)."""
    if dqn.encoder != "mlp" or not dqn.dueling or dqn.obs_hidden:
        raise ValueError(f"deep HRM's option network is a dueling MLP on the raw observation: "
                         f"dqn encoder {dqn.encoder!r}, dueling {dqn.dueling}, obs_hidden "
                         f"{dqn.obs_hidden!r}; give --algo.encoder mlp --algo.dueling "
                         "--algo.obs-hidden (nothing), or --algo dhrm")  # fmt: skip
    shared = {name: getattr(dqn, name) for name in SHARED_WITH_DQN}
    return DHRMConfig(**shared, scales_replay=dqn.crm_scales_replay)


@dataclass(frozen=True)
class DHRMNetworks:
    """The options' and the controller's Q-networks, and the sizes of what they index: each
    reads the observation and an index, the option ``(c, u, e)`` or the pair ``(c, u)``,
    as if its one-hot were appended (:class:`~rmgeco.nn.networks.IndexedEncoder`)."""

    options: QNetwork
    controller: QNetwork
    num_rm_states: int
    num_slots: int
    num_contexts: int

    def state_index(self, rm: jax.Array, u: jax.Array) -> jax.Array:
        """The (machine, state) pair's index in ``[0, C x U)``: the controller's input."""
        return rm * self.num_rm_states + u

    def option_index(self, rm: jax.Array, u: jax.Array, slot: jax.Array) -> jax.Array:
        """The option ``(c, u, e)``'s index in ``[0, C x U x E)``: the options' input."""
        return self.state_index(rm, u) * self.num_slots + slot

    def option_values(self, params: Any, obs: Any, option: jax.Array) -> jax.Array:
        return cast(jax.Array, self.options.apply(params, (obs, option)))

    def controller_values(self, params: Any, obs: Any, state: jax.Array) -> jax.Array:
        return cast(jax.Array, self.controller.apply(params, (obs, state)))


class Learner(struct.PyTreeNode):
    """One network's online and target parameters, optimizer state and gradient steps."""

    params: Any
    target: Any
    opt_state: Any
    updates: jax.Array


class DHRMAgent(struct.PyTreeNode):
    """One seed's two learners, their buffers, the running option and the latest one ended."""

    options: Learner
    controller: Learner
    rows: buffer.ReplayBuffer  # counterfactual rows, for the options
    ended_options: buffer.ReplayBuffer  # SMDP experiences, for the controller
    running: Running
    ended: Ended
    ended_count: jax.Array  # int32: options ended so far


@dataclass(frozen=True)
class DHRM:
    """Deep HRM (no GECO, no AS: it reads the machine state itself); module docstring."""

    config: DHRMConfig
    freeze_embedding: bool = False

    @property
    def num_envs(self) -> None:
        return None

    def make_network(self, spec: NetworkSpec) -> DHRMNetworks:
        config = self.config
        states = spec.num_contexts * spec.num_rm_states
        first, *rest = config.q_hidden
        options = QNetwork(spec.num_actions, IndexedEncoder(first, states * spec.num_rm_edges),
                           hidden=rest, dueling=True, stream_hidden=config.dueling_hidden)  # fmt: skip
        first, *rest = config.controller_hidden
        controller = QNetwork(spec.num_rm_edges, IndexedEncoder(first, states), hidden=rest,
                              dueling=True, stream_hidden=config.controller_dueling_hidden)  # fmt: skip
        return DHRMNetworks(options, controller, spec.num_rm_states, spec.num_rm_edges,
                            spec.num_contexts)  # fmt: skip

    def _optimizer(self, rate: float) -> optax.GradientTransformation:
        return optax.chain(optax.clip_by_global_norm(self.config.max_grad_norm), optax.adam(rate))

    def init(
        self, key: jax.Array, network: DHRMNetworks, inputs: Inputs, example: Transition,
        embed_params: Any,
    ) -> DHRMAgent:  # fmt: skip
        del embed_params
        rm, u, _ = _where(inputs)
        option_key, controller_key = jax.random.split(key)
        slot = jnp.zeros_like(u)
        options = network.options.init(option_key, (inputs.obs, network.option_index(rm, u, slot)))
        controller = network.controller.init(controller_key,
                                             (inputs.obs, network.state_index(rm, u)))  # fmt: skip
        extras = dict(example.extras or {})
        rows_per_step = int(extras.pop("valid").shape[0])
        row = jax.tree.map(lambda leaf: leaf[0], example.replace(extras=extras))
        running, ended = none_running(row.obs)
        return DHRMAgent(
            options=self._learner(options, self.config.learning_rate),
            controller=self._learner(controller, self.config.controller_learning_rate),
            rows=buffer.init(row, self.config.buffer_size * (rows_per_step if
                                                             self.config.scales_replay else 1)),
            ended_options=buffer.init(_smdp(ended), self.config.controller_buffer_size),
            running=running, ended=ended, ended_count=jnp.int32(0),
        )  # fmt: skip

    def _learner(self, params: Any, rate: float) -> Learner:
        return Learner(params, params, self._optimizer(rate).init(params), jnp.int32(0))

    def act(
        self, key: jax.Array, agent: DHRMAgent, network: DHRMNetworks, inputs: Inputs,
        step: jax.Array,
    ) -> tuple[jax.Array, DHRMAgent]:  # fmt: skip
        rm, u, edges = _where(inputs)
        option_key, action_key = jax.random.split(key)
        values = network.controller_values(agent.controller.params, inputs.obs,
                                           network.state_index(rm, u))  # fmt: skip
        choice = epsilon_greedy(option_key, values, self.config.controller_epsilon, edges >= 0)
        running = keep_or_start(agent.running, choice, rm, u, inputs.obs)
        q = network.option_values(agent.options.params, inputs.obs,
                                  network.option_index(rm, u, running.slot))  # fmt: skip
        action = epsilon_greedy(action_key, q, self.epsilon(step))
        return action, agent.replace(running=running)

    def observe(self, agent: DHRMAgent, experience: Transition) -> DHRMAgent:
        extras = dict(experience.extras or {})
        if "valid" not in extras:
            raise ValueError("DHRM learns from the counterfactual batch (the loop builds it for "
                             "algorithms with Supports.options)")  # fmt: skip
        valid = extras.pop("valid")
        running, ended = advance(agent.running, experience, valid, extras, self.config.gamma)
        rows = buffer.add_valid(agent.rows, experience.replace(extras=extras), valid)
        ended_options = buffer.add_if(agent.ended_options, _smdp(ended), ended.valid)
        return agent.replace(rows=rows, ended_options=ended_options, running=running,
                             ended=ended, ended_count=agent.ended_count + ended.valid)  # fmt: skip

    def is_update_step(self, step: jax.Array) -> jax.Array:
        steps = jnp.asarray(step)
        return (steps % self.config.train_interval == 0) & (steps > self.config.learning_starts)

    def update(
        self, keys: tuple[jax.Array, jax.Array], agent: DHRMAgent, network: DHRMNetworks,
        featurize: Featurize,
    ) -> tuple[DHRMAgent, dict[str, jax.Array]]:  # fmt: skip
        option_key, controller_key = jax.random.split(keys[0])
        options, metrics = self._update_options(option_key, agent, network, featurize)
        controller = self._update_controller(controller_key, agent, network, featurize)
        go = agent.ended.valid & (agent.ended_count > self.config.controller_learning_starts)
        controller = jax.tree.map(lambda new, old: jnp.where(go, new, old), controller,
                                  agent.controller)  # fmt: skip
        ended = agent.ended.replace(valid=jnp.bool_(False))
        return agent.replace(options=options, controller=controller, ended=ended), metrics

    def _update_options(
        self, key: jax.Array, agent: DHRMAgent, network: DHRMNetworks, featurize: Featurize
    ) -> tuple[Learner, dict[str, jax.Array]]:
        """One gradient step on every option of ``batch_size`` env steps' sampled rows."""
        config = self.config
        scale = agent.rows.capacity // config.buffer_size  # rows per step, or 1
        rows = buffer.sample(agent.rows, key, config.batch_size * scale)
        now, after = featurize(None, rows)
        rm, u, edges = _where(now)  # [B], [B], [B, E]
        reward, discount = option_targets(config, rows, now, after)
        slots = jnp.broadcast_to(jnp.arange(edges.shape[-1]), edges.shape)
        option = network.option_index(rm[:, None], u[:, None], slots)

        def per_slot(obs: Any) -> Any:  # each row's observation once per edge slot
            shape = edges.shape
            return jax.tree.map(
                lambda leaf: jnp.broadcast_to(leaf[:, None], (*shape, *leaf.shape[1:])), obs
            )

        action = jnp.broadcast_to(rows.action.astype(jnp.int32)[:, None], edges.shape)

        def values(params: Any, obs: Any) -> jax.Array:
            return network.option_values(params, per_slot(obs), option)

        return self._step(agent.options, values, now.obs, after.obs, action, reward, discount,
                          edges >= 0, None, config.learning_rate,
                          config.target_update_interval // config.train_interval)  # fmt: skip

    def _update_controller(
        self, key: jax.Array, agent: DHRMAgent, network: DHRMNetworks, featurize: Featurize
    ) -> Learner:
        """One SMDP gradient step on a batch of ended options (applied only when one ended)."""
        config = self.config
        batch = buffer.sample(agent.ended_options, key, config.controller_batch_size)
        now, after = featurize(None, batch)
        assert after.rm_edges is not None
        allowed = after.rm_edges >= 0
        going = ~batch.terminated.astype(bool) & allowed.any(-1)
        discount = batch.extras["discount"] * going

        def values(params: Any, obs: Any) -> jax.Array:
            return network.controller_values(params, obs, network.state_index(*_where(now)[:2]))

        def next_values(params: Any, obs: Any) -> jax.Array:
            return network.controller_values(params, obs, network.state_index(*_where(after)[:2]))

        learner, _ = self._step(agent.controller, values, now.obs, after.obs,
                                batch.action.astype(jnp.int32), batch.reward, discount,
                                jnp.ones_like(going), allowed, config.controller_learning_rate,
                                config.controller_target_update_interval, next_values)  # fmt: skip
        return learner

    def _step(self, learner: Learner, values: Any, obs: Any, next_obs: Any, action: jax.Array,
              reward: jax.Array, discount: jax.Array, mask: jax.Array,
              next_allowed: jax.Array | None, rate: float, target_period: int,
              next_values: Any = None) -> tuple[Learner, dict[str, jax.Array]]:  # fmt: skip
        """A double-Q gradient step of ``learner`` on the TD errors where ``mask``; the
        next action is the online network's best among ``next_allowed`` (all: None)."""
        next_values = next_values or values
        loss_kind = self.config.loss

        def loss(params: Any) -> tuple[jax.Array, tuple[jax.Array, jax.Array]]:
            q = values(params, obs)
            q_taken = jnp.take_along_axis(q, action[..., None], -1)[..., 0]
            select = jax.lax.stop_gradient(next_values(params, next_obs))
            if next_allowed is not None:
                select = jnp.where(next_allowed, select, -jnp.inf)
            best = jnp.argmax(select, -1)
            q_next = jnp.take_along_axis(next_values(learner.target, next_obs), best[..., None],
                                         -1)[..., 0]  # fmt: skip
            td = jax.lax.stop_gradient(reward + discount * q_next) - q_taken
            per = rlax.huber_loss(td, 1.0) if loss_kind == "huber" else rlax.l2_loss(td)
            count = jnp.maximum(mask.sum(), 1)
            return jnp.where(mask, per, 0.0).sum() / count, (td, q_taken)

        (value, (td, q_taken)), grads = jax.value_and_grad(loss, has_aux=True)(learner.params)
        changes, opt_state = self._optimizer(rate).update(grads, learner.opt_state,
                                                          learner.params)  # fmt: skip
        params = optax.apply_updates(learner.params, changes)
        updates = learner.updates + 1
        target = optax.periodic_update(params, learner.target, updates, max(target_period, 1))
        count = jnp.maximum(mask.sum(), 1)
        metrics = {
            "loss": value,
            "q_mean": jnp.where(mask, q_taken, 0.0).sum() / count,
            "td_abs_mean": jnp.where(mask, jnp.abs(td), 0.0).sum() / count,
            "grad_norm": optax.tree.norm(grads),
        }
        return Learner(params, target, opt_state, updates), metrics

    def greedy(self, network: DHRMNetworks, params: Params, inputs: Inputs) -> jax.Array:
        rm, u, edges = _where(inputs)
        values = network.controller_values(params.q["controller"], inputs.obs,
                                           network.state_index(rm, u))  # fmt: skip
        slot = jnp.argmax(jnp.where(edges >= 0, values, -jnp.inf), -1)
        q = network.option_values(
            params.q["options"], inputs.obs, network.option_index(rm, u, slot)
        )
        return jnp.argmax(q, -1).astype(jnp.int32)

    def params(self, agent: DHRMAgent) -> Params:
        return Params(q={"options": agent.options.params, "controller": agent.controller.params})

    def load(self, agent: DHRMAgent, params: Params, buffer: Any = None) -> DHRMAgent:
        if buffer is not None:
            raise ValueError("dhrm keeps two replay buffers; carrying one over is not supported")
        # Both networks restart from the parameters with fresh Adam states and own targets.
        options = self._learner(jax.tree.map(jnp.copy, params.q["options"]),
                                self.config.learning_rate)  # fmt: skip
        controller = self._learner(jax.tree.map(jnp.copy, params.q["controller"]),
                                   self.config.controller_learning_rate)  # fmt: skip
        return agent.replace(options=options, controller=controller)

    def target_params(self, agent: DHRMAgent) -> None:
        return None  # no GECO: no node embeddings to cache

    def target_changed(self, agent: DHRMAgent) -> jax.Array:
        return jnp.bool_(False)

    def epsilon(self, step: jax.Array | int) -> jax.Array:
        """The options' exploration rate (the controller's is constant)."""
        return q_functions.epsilon(self.config, step)


def option_targets(
    config: DHRMConfig, rows: Transition, now: Inputs, after: Inputs
) -> tuple[jax.Array, jax.Array]:
    """Per counterfactual row and edge slot ``[B, E]``: the option's reward and its TD
    discount (0 where the step ends it or the episode; ``gamma`` otherwise). Slots without
    an edge (``now.rm_edges`` -1) are no options; the loss masks them."""
    _, u, edges = _where(now)
    assert after.rm_state is not None
    reward, stop = option_rewards(rows.reward, u, after.rm_state, edges, config.r_max,
                                  config.r_min)  # fmt: skip
    ends = rows.terminated.astype(bool)
    if not config.bootstrap_on_truncation:
        ends = ends | rows.truncated.astype(bool)
    return reward, config.gamma * (1.0 - (stop | ends[:, None]))


def _where(inputs: Inputs) -> tuple[jax.Array, jax.Array, jax.Array]:
    rm, u, edges = inputs.rm_id, inputs.rm_state, inputs.rm_edges
    assert rm is not None and u is not None and edges is not None, "DHRM reads the RM's edges"
    return rm, u, edges


def _smdp(ended: Ended) -> Transition:
    """An ended option as the controller's experience (its ``featurize`` reads the extras)."""
    return Transition(
        obs=ended.obs, action=ended.slot, reward=ended.ret, next_obs=ended.next_obs,
        terminated=ended.terminated, truncated=jnp.bool_(False),
        extras={"rm": ended.rm, "u": ended.u, "next_u": ended.next_u,
                "discount": ended.discount},
    )  # fmt: skip


def build(config: DHRMConfig, freeze_embedding: bool = False) -> DHRM:
    """The deep HRM of ``config``."""
    return DHRM(config, freeze_embedding)


ALGORITHM = AlgorithmSpec(
    name="dhrm", summary="deep hierarchical RM learning (option and controller DQNs)",
    config=DHRMConfig, build=build,
    supports=Supports(geco=False, counterfactual=False, abstract_state=False, options=True),
)  # fmt: skip
"""Deep HRM's registration (:data:`rmgeco.algorithms.ALGORITHMS`)."""
