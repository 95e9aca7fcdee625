"""Hierarchical RL for reward machines (HRM, Toro Icarte et al. 2022), tabular, behind the
algorithm interface.

**Options.** One per edge between two different states of a context's machine, ``u1 -> u2``:
slot ``e`` of ``u1``'s edges in the compiled machine (:attr:`Inputs.rm_edges` says where
each slot of the current state leads). Option ``(c, u1, e)`` has its own Q-function,
``options[s, c, u1, e, a]``. Every env step updates every option of every non-terminal
state of every machine of the world (the rows ``(c, u1)`` of the loop's counterfactual
batch, :mod:`rmgeco.training.counterfactual`, times their slots): its reward is the RM's
from ``u1`` (shaped with RS) plus ``r_max`` when the step takes ``u1`` to ``u2``, or
``r_min`` when it leaves ``u1`` another way; the option ends when the RM leaves ``u1`` or
the episode terminates, and bootstraps from its own values otherwise.

**Controller.** ``controller[s, c, u, e]`` over the options valid in ``(c, u)``, chosen
epsilon-greedily when none is running and kept until the RM state changes or the episode
ends (call and return). SMDP Q-learning: the target is the discounted sum of the RM's
(shaped) rewards while the option ran plus ``gamma^k`` times the best valid option's value
where it ended, without the bootstrap when the episode terminated there.

Where this differs from the reference (``reference/craft-water-hrm-facts.md``): an option
running at a time-out ends with its episode, where the reference carries it into the next
episode and task; exploration draws among valid options only (the reference's deep
controller draws from all of them). Greedy evaluation, which the reference does not run,
re-chooses the option at every step (the evaluator holds no memory between steps): the
best valid option of the current state, then that option's best action.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import flax.linen as nn
import jax
import jax.numpy as jnp
from flax import struct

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
from rmgeco.algorithms.qlearning import TableMethods, epsilon_greedy, observation_index
from rmgeco.algorithms.replay_buffer import Transition
from rmgeco.field_checks import check_fields


@dataclass(frozen=True)
class HRMConfig:
    """Tabular HRM: an option per RM edge and a controller over them (module docstring);
    the published Craft hyperparameters."""

    name: ClassVar[str] = "hrm"
    learning_rate: float = 0.5
    """Step size of both levels' updates (the reference's tabular rate)."""
    gamma: float = 0.9
    """Discount of both levels (the controller discounts by gamma^k over an option's k steps)."""
    epsilon: float = 0.1
    """Exploration rate of both levels (constant)."""
    q_init: float = 2.0
    """Initial value of every entry of both tables (optimistic)."""
    r_max: float = 1.0
    """An option's extra reward for the step that takes the RM to its target state."""
    r_min: float = 0.0
    """An option's extra reward for the step that takes the RM elsewhere."""
    reward_scale: float = 1.0
    """The env's rewards are multiplied by this for learning only."""
    bootstrap_on_truncation: bool = True
    """Bootstrap both levels through time-outs; False treats them as terminal."""

    def __post_init__(self) -> None:
        check_fields(self, "hrm", step_sizes=("learning_rate",), fractions=("gamma", "epsilon"),
                     finite=("q_init", "r_max", "r_min", "reward_scale"))  # fmt: skip


class OptionTables(nn.Module):
    """Both levels' tables, indexed by (observation row, RM id, RM state, edge slot[, action]);
    called, the controller's values of the given rows."""

    observation_sizes: tuple[int, ...]
    num_contexts: int
    num_rm_states: int
    num_slots: int
    num_actions: int
    q_init: float

    @nn.compact
    def __call__(self, row: jax.Array, rm_id: jax.Array, u: jax.Array) -> jax.Array:
        rows = 1
        for size in self.observation_sizes:
            rows *= size
        shape = (rows, self.num_contexts, self.num_rm_states, self.num_slots)
        fill = lambda _, s: jnp.full(s, self.q_init, jnp.float32)  # noqa: E731
        self.param("options", fill, (*shape, self.num_actions))
        return self.param("controller", fill, shape)[row, rm_id, u]


class HRMAgent(struct.PyTreeNode):
    """One seed's tables, its running option, and the latest step's experience."""

    params: Params
    latest: Transition  # the counterfactual batch [K]
    valid: jax.Array  # bool[K]: the rows of ``latest`` that are experiences
    running: Running
    ended: Ended


@dataclass(frozen=True)
class HRM(TableMethods):
    """Tabular HRM (no network, no GECO); see the module docstring."""

    config: HRMConfig
    freeze_embedding: bool = False
    what: ClassVar[str] = "tabular HRM"

    def make_network(self, spec: NetworkSpec) -> nn.Module:
        return OptionTables(self.discrete_sizes(spec), spec.num_contexts, spec.num_rm_states,
                            spec.num_rm_edges, spec.num_actions, self.config.q_init)  # fmt: skip

    def init(
        self, key: jax.Array, network: nn.Module, inputs: Inputs, example: Transition,
        embed_params: Any,
    ) -> HRMAgent:  # fmt: skip
        row = observation_index(network.observation_sizes, inputs.obs)
        params = Params(q=network.init(key, row, inputs.rm_id, inputs.rm_state))
        extras = dict(example.extras or {})
        valid = jnp.zeros_like(extras.pop("valid"))
        running, ended = none_running(jax.tree.map(lambda leaf: leaf[0], example.obs))
        return HRMAgent(params, example.replace(extras=extras), valid, running, ended)

    def act(
        self, key: jax.Array, agent: HRMAgent, network: nn.Module, inputs: Inputs,
        step: jax.Array,
    ) -> tuple[jax.Array, HRMAgent]:  # fmt: skip
        options, controller = _tables(agent.params)
        row, rm, u, edges = _where(network, inputs)
        option_key, action_key = jax.random.split(key)
        choice = epsilon_greedy(option_key, controller[row, rm, u], self.config.epsilon,
                                edges >= 0)  # fmt: skip
        running = keep_or_start(agent.running, choice, rm, u, inputs.obs)
        action = epsilon_greedy(action_key, options[row, rm, u, running.slot],
                                self.config.epsilon)  # fmt: skip
        return action, agent.replace(running=running)

    def observe(self, agent: HRMAgent, experience: Transition) -> HRMAgent:
        extras = dict(experience.extras or {})
        if "valid" not in extras:
            raise ValueError("HRM learns from the counterfactual batch (the loop builds it for "
                             "algorithms with Supports.options)")  # fmt: skip
        valid = extras.pop("valid")
        running, ended = advance(agent.running, experience, valid, extras, self.config.gamma)
        return agent.replace(latest=experience.replace(extras=extras), valid=valid,
                             running=running, ended=ended)  # fmt: skip

    def is_update_step(self, step: jax.Array) -> jax.Array:
        return jnp.asarray(step) > 0  # every step

    def update(
        self, keys: tuple[jax.Array, jax.Array], agent: HRMAgent, network: nn.Module,
        featurize: Featurize,
    ) -> tuple[HRMAgent, dict[str, jax.Array]]:  # fmt: skip
        del keys
        options, controller = _tables(agent.params)
        options, metrics = self._update_options(options, agent, network, featurize)
        controller = self._update_controller(controller, agent.ended, network, featurize)
        params = Params(q={"params": {"options": options, "controller": controller}})
        ended = agent.ended.replace(valid=jnp.bool_(False))
        return agent.replace(params=params, ended=ended), metrics

    def _update_options(
        self, options: jax.Array, agent: HRMAgent, network: nn.Module, featurize: Featurize
    ) -> tuple[jax.Array, dict[str, jax.Array]]:
        """Every option of every row of the latest batch, at once (distinct entries)."""
        config, batch = self.config, agent.latest
        now, after = featurize(None, batch)
        row, rm, u1, edges = _where(network, now)
        next_row, _, u_next, _ = _where(network, after)
        reward, stop = option_rewards(batch.reward, u1, u_next, edges, config.r_max,
                                      config.r_min)  # fmt: skip
        ends = batch.terminated.astype(bool)
        if not config.bootstrap_on_truncation:
            ends = ends | batch.truncated.astype(bool)
        stop = stop | ends[:, None]
        q_next = options[next_row, rm, u1].max(-1)  # [K, E]: each option at s', still in u1
        target = reward + config.gamma * jnp.where(stop, 0.0, q_next)
        action = batch.action.astype(jnp.int32)
        slots = jnp.arange(edges.shape[-1])
        index = (row[:, None], rm[:, None], u1[:, None], slots[None, :], action[:, None])
        is_option = agent.valid[:, None] & (edges >= 0)
        q_taken = options[index]  # read once: a second read may follow the in-place
        # scatter below in XLA's schedule, which then copies the whole table every step
        td = jnp.where(is_option, target - q_taken, 0.0)
        count = jnp.maximum(is_option.sum(), 1)
        metrics = {
            "loss": (0.5 * td**2).sum() / count,
            "q_mean": jnp.where(is_option, q_taken, 0.0).sum() / count,
            "td_abs_mean": jnp.abs(td).sum() / count,
            "grad_norm": jnp.sqrt((td**2).sum()),
        }
        return options.at[index].add(config.learning_rate * td), metrics

    def _update_controller(
        self, controller: jax.Array, ended: Ended, network: nn.Module, featurize: Featurize
    ) -> jax.Array:
        """SMDP Q-learning on the option that ended on the latest step, if one did."""
        config, sizes = self.config, network.observation_sizes
        one = lambda leaf: jnp.asarray(leaf)[None]  # noqa: E731
        finished = Transition(
            obs=jax.tree.map(one, ended.obs), action=one(ended.slot), reward=one(ended.ret),
            next_obs=jax.tree.map(one, ended.next_obs), terminated=one(ended.terminated),
            truncated=one(jnp.bool_(False)),
            extras={"rm": one(ended.rm), "u": one(ended.u), "next_u": one(ended.next_u)},
        )  # fmt: skip
        _, after = featurize(None, finished)
        assert after.rm_edges is not None
        next_row = observation_index(sizes, after.obs)[0]
        values = controller[next_row, ended.rm, ended.next_u]
        allowed = after.rm_edges[0] >= 0
        best = jnp.where(allowed.any(), jnp.where(allowed, values, -jnp.inf).max(), 0.0)
        target = ended.ret + ended.discount * jnp.where(ended.terminated, 0.0, best)
        index = (observation_index(sizes, ended.obs), ended.rm, ended.u, ended.slot)
        td = jnp.where(ended.valid, target - controller[index], 0.0)
        return controller.at[index].add(config.learning_rate * td)

    def greedy(self, network: nn.Module, params: Params, inputs: Inputs) -> jax.Array:
        options, controller = _tables(params)
        row, rm, u, edges = _where(network, inputs)
        values = jnp.where(edges >= 0, controller[row, rm, u], -jnp.inf)
        slot = jnp.argmax(values, -1)
        return jnp.argmax(options[row, rm, u, slot], -1).astype(jnp.int32)


def _where(network: nn.Module, inputs: Inputs) -> tuple[jax.Array, ...]:
    """``(observation row, RM id, RM state, edges)`` of ``inputs`` (any leading axes)."""
    rm, u, edges = inputs.rm_id, inputs.rm_state, inputs.rm_edges
    assert rm is not None and u is not None and edges is not None, "HRM reads the RM's edges"
    return observation_index(network.observation_sizes, inputs.obs), rm, u, edges


def _tables(params: Params) -> tuple[jax.Array, jax.Array]:
    tables = params.q["params"]
    return tables["options"], tables["controller"]


def build(config: HRMConfig, freeze_embedding: bool = False) -> HRM:
    """The tabular HRM of ``config``."""
    return HRM(config, freeze_embedding)


ALGORITHM = AlgorithmSpec(
    name="hrm", summary="tabular hierarchical RM learning (options over the RM's edges)",
    config=HRMConfig, build=build,
    supports=Supports(geco=False, counterfactual=False, abstract_state=False,
                      discrete_observations_only=True, decaying_epsilon=False, options=True),
)  # fmt: skip
"""HRM's registration (:data:`rmgeco.algorithms.ALGORITHMS`)."""
