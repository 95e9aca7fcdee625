"""The algorithm interface: what a learning algorithm gives the shared training loop.

The loop (:mod:`rmgeco.training.train`) owns everything that is the same for every algorithm:
episodes and contexts, the env step, labels, RM stepping and shaping, counterfactual
experiences (CRM), GECO's node embeddings, evaluation, seeds over devices, chunks,
checkpoints, :class:`~rmgeco.training.start.StartFrom` and results. An :class:`Algorithm` owns
what differs: its state (parameters, optimizer, replay buffer or rollout), exploration, the
update schedule and the update. Every method works on **one seed** (the loop ``vmap``s them)
and is pure and jittable; the algorithm object itself holds only static configuration.

Size of the interface, in the spirit of Jumanji's ``training/agents/base.py``: ``init``,
``act``, ``observe``, ``is_update_step``, ``update`` and ``greedy`` do the work; ``params``,
``load`` and ``target_params`` let the loop evaluate, transfer and cache embeddings.

Adding an algorithm: one module with a frozen config dataclass (a ``name`` class variable),
a class implementing this protocol and an :class:`AlgorithmSpec` called ``ALGORITHM`` that
says what it supports, plus one line in :data:`rmgeco.algorithms.ALGORITHMS` (or
:func:`rmgeco.algorithms.register_algorithm` at run time; see ``docs/algorithms.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import flax.linen as nn
import jax

from rmgeco.algorithms.inputs import Inputs, Params
from rmgeco.algorithms.replay_buffer import Transition

__all__ = [
    "UPDATE_METRICS", "Algorithm", "AlgorithmConfig", "AlgorithmSpec", "Featurize", "NetworkSpec",
    "Supports",
]  # fmt: skip

UPDATE_METRICS = ("loss", "q_mean", "td_abs_mean", "grad_norm")
"""The scalars every ``update`` reports (``train.csv``'s loss, q_mean, td_abs, grad_norm)."""


@dataclass(frozen=True)
class NetworkSpec:
    """What an algorithm may need to build its network (static)."""

    num_actions: int
    """Actions are ``int32`` in ``[0, num_actions)``."""
    num_contexts: int
    """Contexts over every set of the run (RM ids ``[0, num_contexts)`` on evaluation)."""
    num_rm_states: int
    """RM states after padding."""
    observation_sizes: tuple[int, ...] | None
    """Per observation entry, the number of values it takes (``env.observation_sizes``), or
    None when the environment does not declare its observations discrete."""
    observation: Any = None
    """One step's observation as shapes and dtypes (:func:`rmgeco.core.observation_spec`),
    for a network to check that it reads it; None where unknown."""
    num_rm_edges: int = 1
    """Edge slots per RM state after padding (:attr:`Inputs.rm_edges`' width)."""
    num_state_networks: int | None = None
    """QRM: one Q-network per (machine, state) slot, this many (the 'machine_state' abstract
    state's width); None: one network for all."""


Featurize = Callable[..., tuple[Inputs, Inputs]]
"""``featurize(embed_params, batch, dropout_key=None, nodes=None) -> (inputs at s, at s')``:
the loop's view of stored experience as network inputs. It runs the GNN over the RM bank
with ``embed_params`` (with dropout when ``dropout_key`` is given) unless ``nodes`` (node
embeddings ``[C, N, D]`` computed before) are passed, and gathers each transition's rows by
``(rm id, u)`` and ``(rm id, u')``. Its attribute ``target_nodes`` holds the cached node
embeddings of :meth:`Algorithm.target_params` (None when there are none)."""


class Algorithm(Protocol):
    """A learning algorithm over the shared loop; every method is for one seed."""

    config: Any
    """Its hyperparameters: a frozen dataclass with a ``name`` class variable."""

    @property
    def num_envs(self) -> int | None:
        """Environments each seed runs side by side; None: one, without an env axis."""
        ...

    def make_network(self, spec: NetworkSpec) -> nn.Module:
        """The value network (a Q-network, or a table)."""
        ...

    def init(
        self, key: jax.Array, network: nn.Module, inputs: Inputs, example: Transition,
        embed_params: Any,
    ) -> Any:  # fmt: skip
        """A fresh agent state. ``inputs``: example network inputs (batched over the envs
        with ``num_envs``); ``example``: an experience as :meth:`observe` will get them for
        one env (shapes for storage: a transition, or CRM's batch); ``embed_params``: the
        GNN's parameters (None without GECO)."""
        ...

    def act(
        self, key: jax.Array, agent: Any, network: nn.Module, inputs: Inputs, step: jax.Array
    ) -> tuple[jax.Array, Any]:
        """Exploring int32 action(s) for ``inputs`` after ``step`` env steps of the seed, and
        the agent: one that remembers what it chose (HRM's running option) returns it
        updated, the others unchanged; :meth:`observe` follows with the step's experience."""
        ...

    def observe(self, agent: Any, experience: Transition) -> Any:
        """Take in one step's experience: a transition (``[num_envs]`` leading with envs),
        or with CRM a ``[K]`` batch of counterfactual ones whose ``extras["valid"]`` says
        which rows are real (:mod:`rmgeco.training.counterfactual`)."""
        ...

    def is_update_step(self, step: jax.Array) -> jax.Array:
        """Whether to update after ``step`` env steps (shared by the seeds: a real branch)."""
        ...

    def update(
        self, keys: tuple[jax.Array, jax.Array], agent: Any, network: nn.Module,
        featurize: Featurize,
    ) -> tuple[Any, dict[str, jax.Array]]:  # fmt: skip
        """One update; ``keys``: (sampling, dropout). Returns the agent and
        :data:`UPDATE_METRICS`."""
        ...

    def greedy(self, network: nn.Module, params: Params, inputs: Inputs) -> jax.Array:
        """The greedy int32 action(s) of ``params`` (evaluation)."""
        ...

    def params(self, agent: Any) -> Params:
        """The parameters that act greedily, are evaluated, kept as best and transferred."""
        ...

    def load(self, agent: Any, params: Params, buffer: Any = None) -> Any:
        """``agent`` restarted from ``params`` (transfer); ``buffer``: a replay buffer to
        carry over, for algorithms that have one."""
        ...

    def target_params(self, agent: Any) -> Params | None:
        """Parameters the update bootstraps from that change less often than the online
        ones (DQN's target network), whose node embeddings the loop caches; else None."""
        ...

    def target_changed(self, agent: Any) -> jax.Array:
        """After an update: whether :meth:`target_params` changed (the cache is refreshed)."""
        ...

    def epsilon(self, step: jax.Array | int) -> jax.Array:
        """The exploration rate after ``step`` env steps (reported in ``train.csv``)."""
        ...


class AlgorithmConfig(Protocol):
    """An algorithm's hyperparameters: a frozen dataclass whose ``name`` is its registered
    name, with a one-line docstring per field (``--algo.FIELD`` and its ``--help``)."""

    name: ClassVar[str]

    @property
    def reward_scale(self) -> float:
        """The env's rewards are multiplied by this for learning only (the loop stores them
        scaled; with RS, ``TrainConfig.rm_reward_scale`` scales the RM's rewards instead)."""
        ...


@dataclass(frozen=True)
class Supports:
    """What an algorithm can do. The configuration and the loop ask this, never the
    config's type; a refusal names the algorithm and those that can."""

    geco: bool
    """It has a network that reads GECO's embedding (a table has none)."""
    counterfactual: bool
    """It learns from CRM's counterfactual batch (an off-policy learner)."""
    abstract_state: bool = True
    """It reads AS's vector; False: it already indexes the RM state (a table)."""
    discrete_observations_only: bool = False
    """It needs an environment that declares ``observation_sizes`` (a table)."""
    options: bool = False
    """It learns options over the RM's edges (HRM): it needs the counterfactual batch every
    step (with or without CRM) and reads :attr:`Inputs.rm_edges`."""
    state_networks: bool = False
    """It can learn one network per (machine, state) slot (QRM,
    :attr:`NetworkSpec.num_state_networks`)."""
    decaying_epsilon: bool = True
    """Its config has ``epsilon_start`` / ``epsilon_end``, so a transfer can go on exploring
    at the end value (``ExperimentConfig.restart_epsilon=False``)."""


def _one_update_per_step(config: Any) -> int:
    del config
    return 1


@dataclass(frozen=True)
class AlgorithmSpec:
    """An algorithm's registration: its name, config class, builder and what it supports.
    Every algorithm module defines one as ``ALGORITHM``; ``--algo NAME``, ``--algo.FIELD``
    and ``--algo NAME --help`` are built from it."""

    name: str
    """The registered name (the config's ``name``; ``--algo NAME``)."""
    summary: str
    """One line for ``--help`` and listings."""
    config: type
    """The frozen config dataclass (its fields become ``--algo.FIELD``)."""
    build: Callable[[Any, bool], Any]
    """``build(config, freeze_embedding) -> Algorithm`` (GECO-frozen keeps the GNN fixed)."""
    supports: Supports
    """What it can do."""
    presets: Mapping[str, Any] = field(default_factory=dict)
    """Named starting points besides ``name`` itself (``config()``), e.g. ``dqn-paper``."""
    env_steps_per_update: Callable[[Any], int] = _one_update_per_step
    """Env steps of one seed that one update needs (PQN: a rollout); a run's
    ``eval_interval`` must be a multiple."""

    def starting_points(self) -> dict[str, Any]:
        """``--algo`` names this registration gives, each with its config."""
        return {self.name: self.config(), **self.presets}
