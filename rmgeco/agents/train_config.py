"""Configuration of a training run, and the :class:`Setup` resolved from it.

:class:`TrainConfig`: the DQN preset, the modifications, the GNN, the loop. Every field has a
one-line docstring, which ``tyro`` turns into ``--help``. It is frozen (hashable): the jitted
training program is built from it once. :func:`make_setup` resolves a config and a context
set into a :class:`Setup` (env, labelling function, networks: static) and
:class:`ContextArrays` (params, compiled RMs, potentials, graphs: arrays), padded alike for
every context set of the run.

Abstract state (AS). The paper appends "the current abstract state in the RM"; its code
appended the proposition vector (the label ``L(s)`` of the current env state), which is the
default here (``abstract_state_kind="labels"``). ``"rm_state"`` appends the one-hot of the
current RM state instead (padded to the largest machine of the run), the reading of the
paper's text; for the sector RMs of Grid Navigation both carry the taxi's sector.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from rmgeco.agents import dqn
from rmgeco.agents.config import DEFAULT, DQNConfig
from rmgeco.env.config import EnvParams
from rmgeco.env.multi_taxi import MultiTaxi
from rmgeco.nn.dense_edges import DenseGraph, to_dense
from rmgeco.nn.gnn import RMEncoder
from rmgeco.nn.readout import gather_readout
from rmgeco.rm.compiled import CompiledRM, machine_sizes, make_bank
from rmgeco.rm.graph import EDGE_SHAPED_REWARD, NODE_PROPOSITIONS, RMGraph, stack_graphs, to_graph
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials
from rmgeco.tasks.contexts import ContextSet
from rmgeco.tasks.labels import LabelFn
from rmgeco.tasks.settings import get_setting

AbstractStateKind = Literal["labels", "rm_state"]
GraphFeatures = Literal["all", "paper"]
Readout = Literal["current", "mean", "both"]
GNNLayer = Literal["gat", "gatv2", "gine"]
GNNBackend = Literal["dense", "segment", "incidence"]
DropoutImpl = Literal["hash", "threefry"]


@dataclass(frozen=True)
class TrainConfig:
    """One training configuration: agent, modifications, GNN, schedule, checkpoints."""

    dqn: DQNConfig = field(default_factory=lambda: DEFAULT)
    """DQN hyperparameters (a preset: `rmgeco.agents.config.PAPER` or `DEFAULT`)."""
    abstract_state: bool = False
    """AS: append the current abstract state (see abstract_state_kind) to the Q-net input."""
    abstract_state_kind: AbstractStateKind = "labels"
    """AS vector: 'labels' (the current proposition vector, as the original) or 'rm_state'."""
    reward_shaping: bool = False
    """RS: learn from the shaped RM reward instead of the environment's reward."""
    rm_reward_scale: float = 1.0
    """With RS, the learning reward's scale instead of dqn.reward_scale (the env's)."""
    geco: bool = False
    """GECO: append the GNN embedding of the context's RM; the GNN trains with the Q-net."""
    geco_frozen: bool = False
    """GECO-frozen: GECO with the GNN weights kept fixed (initial or pretrained ones)."""
    gnn_layer: GNNLayer = "gat"
    """GNN message-passing layer: 'gat' (PyG GATConv, the paper's), 'gatv2' or 'gine'."""
    gnn_depth: int = 3
    """Number of GNN layers."""
    gnn_hidden: int = 32
    """Width of every GNN layer (the embedding size with the 'current' readout)."""
    gnn_heads: int = 1
    """Attention heads of the GAT layers."""
    gnn_readout: Readout = "current"
    """GNN readout: the current RM state's node, the mean of all nodes, or both."""
    gnn_dropout: float = 0.5
    """Dropout between GNN layers during updates (acting and evaluation are deterministic)."""
    gnn_backend: GNNBackend = "dense"
    """GNN edge operations: 'dense' (a receiver x sender grid: fastest for many seeds on CPU),
    'segment' or 'incidence' (see docs/gnn.md)."""
    gnn_dropout_impl: DropoutImpl = "hash"
    """GNN dropout masks: 'hash' (a counter hash: cheap on CPU) or 'threefry' (nn.Dropout)."""
    gnn_features: GraphFeatures = "all"
    """Graph features: 'all' (rmgeco.rm.graph's columns) or 'paper' (labels; shaped reward)."""
    shaping_gamma: float = 0.9
    """Discount of the RM potentials for RS and the graphs' shaped rewards (paper: 0.9)."""
    total_steps: int = 100_000
    """Environment steps per seed; a multiple of eval_interval."""
    eval_interval: int = 1_000
    """Environment steps per jitted chunk; the agent is evaluated after each one."""
    eval_episodes: int = 10
    """Greedy evaluation episodes per context and context set."""
    num_seeds: int = 1
    """Independent runs trained together (vmap; split over host devices when they divide)."""
    seed: int = 0
    """Root seed; run i uses jax.random.fold_in(jax.random.key(seed), i)."""
    early_stopping_patience: int | None = None
    """Stop after this many evaluations without a better mean source return (original: 10)."""
    early_stopping_min_steps: int = 50_000
    """Early stopping only from this many environment steps on (the original's 50,000)."""
    checkpoint_dir: str | None = None
    """Folder for checkpoints; None saves none."""
    checkpoint_interval: int | None = None
    """Environment steps between checkpoints (a multiple of eval_interval); None: at the end."""
    resume: bool = False
    """Resume from the checkpoint in checkpoint_dir when there is one."""
    progress: bool = True
    """Show a rich progress bar with steps/s and ETA."""

    def __post_init__(self) -> None:
        if self.eval_interval < 1 or self.total_steps % self.eval_interval:
            raise ValueError(
                f"total_steps={self.total_steps} must be a positive multiple of "
                f"eval_interval={self.eval_interval} (every chunk has the same length, so "
                "the training program compiles once)"
            )
        interval = self.checkpoint_interval
        if interval is not None and (interval < 1 or interval % self.eval_interval):
            raise ValueError(f"checkpoint_interval={interval}: a multiple of eval_interval")
        for name in ("num_seeds", "eval_episodes", "gnn_depth", "gnn_hidden", "gnn_heads"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}={getattr(self, name)}: must be at least 1")
        if self.geco_frozen and not self.geco:
            raise ValueError("geco_frozen needs geco=True (it freezes the GECO embedding)")

    @property
    def agent(self) -> DQNConfig:
        """The DQN config as used: ``freeze_embedding`` follows ``geco_frozen``; with RS the
        reward scale is ``rm_reward_scale`` (``dqn.reward_scale`` is sized for the env's
        -1 / +100 rewards, while RM rewards are already of order 1)."""
        scale = self.rm_reward_scale if self.reward_shaping else self.dqn.reward_scale
        return dataclasses.replace(self.dqn, freeze_embedding=self.geco_frozen, reward_scale=scale)

    @property
    def num_chunks(self) -> int:
        """Jitted chunks per run."""
        return self.total_steps // self.eval_interval

    @property
    def modifications(self) -> tuple[str, ...]:
        """The modifications in use, by the paper's names (AS, RS, GECO, GECOUPT)."""
        names = [("AS", self.abstract_state), ("RS", self.reward_shaping)]
        names.append(("GECOUPT" if self.geco_frozen else "GECO", self.geco))
        return tuple(name for name, used in names if used)


class ContextArrays(struct.PyTreeNode):
    """A context set as arrays: context i runs in ``params[i]`` under reward machine i.

    Every set of a run is padded to the same RM sizes, so one network reads them all."""

    params: EnvParams
    """Batched env params, leading axis the contexts."""
    rm: CompiledRM
    """The contexts' reward machines, compiled and stacked (``[C, U, ...]``)."""
    potentials: jax.Array
    """float32[C, U]: shaping potentials phi (value iteration at ``shaping_gamma``)."""
    graphs: RMGraph | DenseGraph | None
    """The machines' graphs stacked (``[C, N = U, ...]``) for the GNN (a DenseGraph for the
    dense backend); None without GECO."""

    @property
    def num_contexts(self) -> int:
        return int(self.potentials.shape[0])


@dataclass(frozen=True, eq=False)
class Setup:
    """The static parts of a run: config, env, labelling function and networks."""

    config: TrainConfig
    env: MultiTaxi
    labels: LabelFn
    network: nn.Module
    encoder: RMEncoder | None
    num_rm_states: int
    """U: RM states after padding (the width of the 'rm_state' abstract state)."""


MachineSet = tuple[Sequence[RewardMachine], EnvParams]


def _graph(config: TrainConfig, machine: RewardMachine, alphabet: tuple[str, ...]) -> RMGraph:
    graph = to_graph(machine, config.shaping_gamma, propositions=alphabet)
    if config.gnn_features == "all":
        return graph
    # The paper's graph: node features = the state's propositions, edge feature = the
    # shaped RM reward alone.
    return dataclasses.replace(
        graph,
        node_features=graph.node_features[:, NODE_PROPOSITIONS:],
        edge_features=graph.edge_features[:, EDGE_SHAPED_REWARD : EDGE_SHAPED_REWARD + 1],
    )


def context_arrays(config: TrainConfig, sets: Mapping[str, MachineSet]) -> dict[str, ContextArrays]:
    """Each named (machines, batched params) set as :class:`ContextArrays`, padded alike."""
    machines = [m for ms, _ in sets.values() for m in ms]
    alphabet = machines[0].propositions
    if any(m.propositions != alphabet for m in machines):
        raise ValueError("every reward machine of a run needs the same propositions")
    states, edges, terms = (max(s) for s in zip(*map(machine_sizes, machines), strict=True))
    graphs = {name: [_graph(config, m, alphabet) for m in ms] for name, (ms, _) in sets.items()}
    num_edges = max(g.num_edges for gs in graphs.values() for g in gs)
    stacked = {
        name: stack_graphs([g.padded(states, num_edges) for g in gs]) for name, gs in graphs.items()
    }
    banks: dict[str, RMGraph | DenseGraph] = dict(stacked)
    if config.gnn_backend == "dense":  # one slot count for every set: one GNN program
        slots = max(to_dense(bank).slots for bank in stacked.values())
        banks = {name: to_dense(bank, slots) for name, bank in stacked.items()}
    out = {}
    for name, (ms, params) in sets.items():
        phi = np.zeros((len(ms), states), np.float32)
        for i, machine in enumerate(ms):
            phi[i, : machine.num_states] = potentials(machine, config.shaping_gamma)
        bank = banks[name]
        out[name] = ContextArrays(
            params=params,
            rm=make_bank(ms, states, edges, terms).compiled,
            potentials=jnp.asarray(phi),
            graphs=jax.tree.map(jnp.asarray, bank) if config.geco else None,
        )
    return out


def make_encoder(config: TrainConfig) -> RMEncoder | None:
    """The GNN of a GECO config; None without GECO."""
    if not config.geco:
        return None
    return RMEncoder(
        layer=config.gnn_layer, depth=config.gnn_depth, hidden=config.gnn_hidden,
        heads=config.gnn_heads, dropout=config.gnn_dropout, readout=config.gnn_readout,
        backend=config.gnn_backend, dropout_impl=config.gnn_dropout_impl,
    )  # fmt: skip


def make_setup(
    config: TrainConfig, contexts: ContextSet, eval_sets: Sequence[str] = ("source", "target")
) -> tuple[Setup, ContextArrays, dict[str, ContextArrays]]:
    """The setup of a run on ``contexts``'s source set, with the named sets (those that
    have contexts) to evaluate on: ``(setup, training arrays, evaluation arrays by name)``."""
    names = [n for n in eval_sets if contexts.contexts(n)]  # type: ignore[arg-type]
    sets = {n: (contexts.machines(n), contexts.params(n)) for n in {"source", *names}}  # type: ignore[arg-type]
    arrays = context_arrays(config, sets)
    env = contexts.env()
    setting = get_setting(contexts.setting)
    setup = Setup(
        config=config,
        env=env,
        labels=setting.labels(env.config, contexts.sector_size),
        network=dqn.make_network(config.agent, env.num_actions),
        encoder=make_encoder(config),
        num_rm_states=int(arrays["source"].potentials.shape[1]),
    )
    return setup, arrays["source"], {n: arrays[n] for n in names}


def encode_bank(
    setup: Setup,
    graphs: RMGraph | DenseGraph | None,
    embed_params: Any,
    dropout_key: jax.Array | None = None,
) -> jax.Array:
    """Node embeddings ``[C, N, D]`` of a set's RM graphs: one GNN pass over the whole bank.
    Deterministic unless a ``dropout_key`` is given (updates)."""
    assert setup.encoder is not None and graphs is not None
    rngs = {} if dropout_key is None else {"dropout": dropout_key}
    nodes = setup.encoder.apply(embed_params, graphs, dropout_key is None,
                                method=RMEncoder.encode_nodes, rngs=rngs)  # fmt: skip
    return jnp.asarray(nodes)


def agent_inputs(
    setup: Setup, contexts: ContextArrays, obs: Any, rm_id: jax.Array, u: jax.Array,
    label: jax.Array | None, nodes: jax.Array | None,
) -> dqn.Inputs:  # fmt: skip
    """What the Q-network reads (any leading batch axes): obs, [AS], [GECO embedding rows
    ``(rm_id, u)`` gathered from the bank's node embeddings ``nodes``]."""
    config, abstract, embedding = setup.config, None, None
    if config.abstract_state:
        if config.abstract_state_kind == "labels":
            abstract = jnp.asarray(label, jnp.float32)
        else:
            abstract = jax.nn.one_hot(u, setup.num_rm_states, dtype=jnp.float32)
    if nodes is not None and contexts.graphs is not None:
        mask = contexts.graphs.node_mask
        embedding = gather_readout(nodes, mask, rm_id, u, config.gnn_readout)
    return dqn.Inputs(obs=obs, abstract_state=abstract, embedding=embedding)
