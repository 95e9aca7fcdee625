"""The algorithm interface: what a learning algorithm gives the shared training loop.

The loop (:mod:`rmgeco.agents.train`) owns everything that is the same for every algorithm:
episodes and contexts, the env step, labels, RM stepping and shaping, counterfactual
experiences (CRM), GECO's node embeddings, evaluation, seeds over devices, chunks,
checkpoints, :class:`~rmgeco.agents.start.StartFrom` and results. An :class:`Algorithm` owns
what differs: its state (parameters, optimizer, replay buffer or rollout), exploration, the
update schedule and the update. Every method works on **one seed** (the loop ``vmap``s them)
and is pure and jittable; the algorithm object itself holds only static configuration.

Size of the interface, in the spirit of Jumanji's ``training/agents/base.py``: ``init``,
``act``, ``observe``, ``is_update_step``, ``update`` and ``greedy`` do the work; ``params``,
``load`` and ``target_params`` let the loop evaluate, transfer and cache embeddings.

Adding an algorithm: one module with a frozen config dataclass (a ``name`` class variable)
and a class implementing this protocol, plus one line in
:data:`rmgeco.agents.algorithms.ALGORITHMS` (see ``docs/algorithms.md``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import flax.linen as nn
import jax

from rmgeco.agents.buffer import Transition
from rmgeco.agents.dqn import Inputs, Params

__all__ = ["UPDATE_METRICS", "Algorithm", "Featurize", "NetworkSpec"]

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
    ) -> jax.Array:
        """Exploring int32 action(s) for ``inputs`` after ``step`` env steps of the seed."""
        ...

    def observe(self, agent: Any, experience: Transition) -> Any:
        """Take in one step's experience: a transition (``[num_envs]`` leading with envs),
        or with CRM a ``[K]`` batch of counterfactual ones whose ``extras["valid"]`` says
        which rows are real (:mod:`rmgeco.agents.counterfactual`)."""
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
