"""The setup of a run, resolved from a :class:`TrainConfig` and a context set.

:func:`make_setup` turns a config and a :class:`rmgeco.core.contexts.ContextSet` into a
:class:`Setup` (the task: env, labels, success; the networks: static) and
:class:`ContextArrays` (params, compiled RMs, potentials, graphs: arrays), padded alike for
every context set of the run. :func:`agent_inputs` builds what the Q-network reads;
:func:`encode_bank` runs the GNN over a set's RM bank. Nothing here knows an environment:
the task (`rmgeco.core.task.Task`) does.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from rmgeco.algorithms import make_algorithm, spec_of
from rmgeco.algorithms.inputs import Inputs
from rmgeco.algorithms.protocol import Algorithm, NetworkSpec
from rmgeco.core.checks import check_contexts
from rmgeco.core.contexts import ContextSet
from rmgeco.core.environment import Environment, observation_spec
from rmgeco.core.task import Task
from rmgeco.nn.dense_edges import DenseGraph, to_dense
from rmgeco.nn.gnn import RMEncoder
from rmgeco.nn.readout import gather_readout
from rmgeco.rm.compiled import CompiledRM, machine_sizes, make_bank
from rmgeco.rm.graph import (
    EDGE_SHAPED_REWARD,
    NODE_PROPOSITIONS,
    RMGraph,
    alphabet_free,
    has_places,
    stack_graphs,
    successor_weights,
    to_graph,
)
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials
from rmgeco.training.seeds import run_seeds
from rmgeco.training.train_config import GraphFeatures, TrainConfig


class ContextArrays(struct.PyTreeNode):
    """A context set as arrays: context i runs in ``params[i]`` under reward machine i.

    Every set of a run is padded to the same RM sizes, so one network reads them all."""

    params: Any
    """Batched env params, leading axis the contexts."""
    rm: CompiledRM
    """The contexts' reward machines, compiled and stacked (``[C, U, ...]``)."""
    potentials: jax.Array
    """float32[C, U]: shaping potentials phi (value iteration at ``shaping_gamma``)."""
    graphs: RMGraph | DenseGraph | None
    """The machines' graphs stacked (``[C, N = U, ...]``) for the GNN (a DenseGraph for the
    dense backend); None without GECO."""
    crm_rows: jax.Array | None = None
    """int32[C, K, 2]: each context's counterfactual experiences, as (context, RM state)
    pairs: every non-terminal state of every context sharing its env params (CRM's tasks of
    one world, :func:`counterfactual_rows`), (-1, -1) as padding; None without CRM."""
    successors: jax.Array | None = None
    """float32[C, U, 4, U]: each machine's :func:`rmgeco.rm.graph.successor_weights`, for
    the 'successors' readout; None for other readouts."""
    state_index: jax.Array | None = None
    """int32[C, U]: where each (context, RM state) sits in the 'machine_state' abstract
    state's one-hot (:func:`machine_state_index`), -1 for none; None for other kinds."""
    per_seed: bool = struct.field(pytree_node=False, default=False)
    """Every leaf has a leading seed axis before the context axis: each seed runs its own
    contexts (:func:`per_seed_contexts`), e.g. the reference's runs, one map each."""

    @property
    def num_contexts(self) -> int:
        """Contexts of the set (of each seed's, with ``per_seed``)."""
        return int(self.potentials.shape[-2])


def per_seed_contexts(groups: Sequence[ContextArrays], seeds: Sequence[int]) -> ContextArrays:
    """Each seed's own contexts: seed ``i`` runs ``groups[seeds[i]]`` (padded alike)."""
    if any(g.per_seed for g in groups) or not all(same_shapes(g, groups[0]) for g in groups):
        raise ValueError("per_seed_contexts: groups of shared contexts, padded alike")
    stacked = jax.tree.map(lambda *leaves: jnp.stack(leaves), *groups)
    index = jnp.asarray(seeds, jnp.int32)
    return jax.tree.map(lambda leaf: leaf[index], stacked).replace(per_seed=True)


@dataclass(frozen=True, eq=False)
class Setup:
    """The static parts of a run: config, task (env, labels, success), algorithm, networks."""

    config: TrainConfig
    task: Task
    algorithm: Algorithm
    network: nn.Module
    encoder: RMEncoder | None
    num_rm_states: int
    """U: RM states after padding (the width of the 'rm_state' abstract state)."""
    num_machine_states: int = 0
    """The width of the 'machine_state' abstract state and QRM's number of networks: the
    non-terminal states of the source set's distinct machines (:func:`machine_state_index`)."""

    @property
    def env(self) -> Environment:
        """The task's environment."""
        return self.task.env


MachineSet = tuple[Sequence[RewardMachine], Any]


def machine_graph(
    machine: RewardMachine, features: GraphFeatures = "all", gamma: float = 0.9,
    alphabet: tuple[str, ...] | None = None,
) -> RMGraph:  # fmt: skip
    """The graph the GNN reads of ``machine``, with the columns ``features`` names
    (``TrainConfig.gnn_features``); ``alphabet`` fixes the literal columns (default: the
    machine's own propositions) and ``gamma`` is the shaping discount."""
    placed = features in ("placed", "places")
    graph = to_graph(machine, gamma, propositions=alphabet, placed=placed)
    if features == "places":
        return alphabet_free(graph)
    if features in ("all", "placed"):
        return graph
    # The paper's graph: node features = the state's propositions, edge feature = the
    # shaped RM reward alone.
    return dataclasses.replace(
        graph,
        node_features=graph.node_features[:, NODE_PROPOSITIONS:],
        edge_features=graph.edge_features[:, EDGE_SHAPED_REWARD : EDGE_SHAPED_REWARD + 1],
    )


@dataclass(frozen=True)
class Shapes:
    """The sizes a run's reward machines and graphs are padded to. A study raises every
    run of one resolution to its largest edge, term and graph-edge counts
    (:func:`rmgeco.experiments.units.study_shapes`, :meth:`within`), so runs with as many
    contexts trace the same programs and share them."""

    states: int
    edges: int
    terms: int
    graph_edges: int
    slots: int
    """Parallel-edge slots of the dense GNN backend (1 for the others)."""

    def union(self, other: Shapes) -> Shapes:
        """The larger of each size."""
        return Shapes(*(max(a, b) for a, b in zip(dataclasses.astuple(self),
                                                    dataclasses.astuple(other), strict=True)))  # fmt: skip

    def within(self, study: Shapes) -> Shapes:
        """These sizes with the edges, terms and graph edges raised to ``study``'s: the
        padding that changes no result. Padded edges and terms never hold (boolean
        ops) and the dense GNN's grid is built from the real edges on the host. States and
        slots stay: more of them would change the GNN's sums in the last bits."""
        return dataclasses.replace(
            self, edges=max(self.edges, study.edges), terms=max(self.terms, study.terms),
            graph_edges=max(self.graph_edges, study.graph_edges),
        )  # fmt: skip


def _graphs(
    config: TrainConfig, sets: Mapping[str, Sequence[RewardMachine]]
) -> dict[str, list[RMGraph]]:
    machines = [m for ms in sets.values() for m in ms]
    alphabet = machines[0].propositions
    if any(m.propositions != alphabet for m in machines):
        raise ValueError("every reward machine of a run needs the same propositions")
    check_places(config, machines)
    return {name: [machine_graph(m, config.gnn_features, config.shaping_gamma, alphabet)
                   for m in ms] for name, ms in sets.items()}  # fmt: skip


def check_places(config: TrainConfig, machines: Sequence[RewardMachine]) -> None:
    """ValueError where a GECO option reads states' places and a machine has none."""
    wanted = [f"--gnn-features {config.gnn_features}"] * (
        config.gnn_features in ("placed", "places")
    )
    wanted += [f"--gnn-readout {config.gnn_readout}"] * (config.gnn_readout == "successors")
    if config.geco and wanted and not all(has_places(m) for m in machines):
        raise ValueError(f"{' and '.join(wanted)} read where machine states lie on the map "
                         "(RewardMachine.state_places); these machines place none of their "
                         "states (Multi-Taxi's do)")  # fmt: skip


def run_shapes(config: TrainConfig, sets: Mapping[str, Sequence[RewardMachine]]) -> Shapes:
    """The smallest :class:`Shapes` of a run on these machine sets."""
    graphs = _graphs(config, sets)
    machines = [m for ms in sets.values() for m in ms]
    states, edges, terms = (max(s) for s in zip(*map(machine_sizes, machines), strict=True))
    num_edges = max(g.num_edges for gs in graphs.values() for g in gs)
    slots = 1
    if config.gnn_backend == "dense":
        stacked = [
            stack_graphs([g.padded(states, num_edges) for g in gs]) for gs in graphs.values()
        ]
        slots = max(to_dense(bank).slots for bank in stacked)
    return Shapes(states, edges, terms, num_edges, slots)


def siblings(params: Any, num_contexts: int) -> np.ndarray:
    """int32[C, M]: for each context, the contexts with the same env params (itself first,
    then the others in order), padded with -1 to the largest such group."""
    leaves = [np.asarray(leaf).reshape(num_contexts, -1) for leaf in jax.tree.leaves(params)]
    rows = np.concatenate(leaves, axis=1) if leaves else np.zeros((num_contexts, 0))
    groups = [
        [c] + [o for o in range(num_contexts) if o != c and np.array_equal(rows[c], rows[o])]
        for c in range(num_contexts)
    ]
    width = max(len(group) for group in groups)
    table = np.full((num_contexts, width), -1, np.int32)
    for c, group in enumerate(groups):
        table[c, : len(group)] = group
    return table


def counterfactual_rows(groups: np.ndarray, machines: Sequence[RewardMachine]) -> np.ndarray:
    """int32[C, K, 2]: per context, the (context, state) pairs of its CRM experiences: the
    non-terminal states of each context of its group (``groups``: :func:`siblings`), the
    context itself first, then the others in order; padded with (-1, -1) to the largest."""
    rows = [[(int(m), u) for m in group if m >= 0 for u in range(machines[m].num_states)
             if not machines[m].is_terminal(u)] for group in groups]  # fmt: skip
    table = np.full((len(rows), max(len(r) for r in rows), 2), -1, np.int32)
    for c, pairs in enumerate(rows):
        table[c, : len(pairs)] = pairs
    return table


def machine_state_index(
    machines: Sequence[RewardMachine], known: Sequence[RewardMachine], states: int
) -> tuple[np.ndarray, int]:
    """``(int32[C, states], K)``: each (context, RM state)'s slot in a one-hot over every
    non-terminal state of the distinct machines of ``known`` (in order of first appearance,
    states in order), the reference's RM one-hot over all its tasks' states; -1 (all zeros)
    for a terminal state or a machine not in ``known``."""
    distinct: list[RewardMachine] = []
    for machine in known:
        if machine not in distinct:
            distinct.append(machine)
    offsets, width = [], 0
    for machine in distinct:
        offsets.append(width)
        width += sum(not machine.is_terminal(u) for u in range(machine.num_states))
    table = np.full((len(machines), states), -1, np.int32)
    for i, machine in enumerate(machines):
        if machine in distinct:
            live = [u for u in range(machine.num_states) if not machine.is_terminal(u)]
            table[i, live] = offsets[distinct.index(machine)] + np.arange(len(live))
    return table, width


def context_arrays(
    config: TrainConfig, sets: Mapping[str, MachineSet], shapes: Shapes | None = None
) -> dict[str, ContextArrays]:
    """Each named (machines, batched params) set as :class:`ContextArrays`, padded alike:
    to the machines' own largest sizes, or to ``shapes`` (which must hold them)."""
    machines = {name: ms for name, (ms, _) in sets.items()}
    if shapes is None:
        shapes = run_shapes(config, machines)
    states, edges, terms = shapes.states, shapes.edges, shapes.terms
    graphs = _graphs(config, machines)
    stacked = {name: stack_graphs([g.padded(states, shapes.graph_edges) for g in gs])
               for name, gs in graphs.items()}  # fmt: skip
    banks: dict[str, RMGraph | DenseGraph] = dict(stacked)
    if config.gnn_backend == "dense":  # one slot count for every set: one GNN program
        banks = {name: to_dense(bank, shapes.slots) for name, bank in stacked.items()}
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
            successors=jnp.asarray(np.stack([successor_weights(m, states) for m in ms]))
            if config.geco and config.gnn_readout == "successors"
            else None,
            crm_rows=jnp.asarray(counterfactual_rows(siblings(params, len(ms)), ms))
            if config.counterfactual_batch
            else None,
            state_index=jnp.asarray(machine_state_index(ms, machines["source"], states)[0])
            if config.abstract_state and config.abstract_state_kind == "machine_state"
            else None,
        )
    return out


def same_shapes(a: Any, b: Any) -> bool:
    """Whether two pytrees have one structure and the same shapes and dtypes (so a program
    traced for one runs the other without tracing again)."""
    structure: Any = jax.tree.structure(a)  # PyTreeDef compares with ==; its stub does not say
    if structure != jax.tree.structure(b):
        return False
    shape = lambda leaf: (jnp.shape(leaf), jnp.result_type(leaf))  # noqa: E731
    return all(shape(x) == shape(y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b),
                                                    strict=True))  # fmt: skip


def make_encoder(config: TrainConfig) -> RMEncoder | None:
    """The GNN of a GECO config; None without GECO."""
    if not config.geco:
        return None
    return RMEncoder(
        layer=config.gnn_layer, depth=config.gnn_depth, hidden=config.gnn_hidden,
        heads=config.gnn_heads, dropout=config.gnn_dropout, readout=config.gnn_readout,
        backend=config.gnn_backend, dropout_impl=config.gnn_dropout_impl, skip=config.gnn_skip,
    )  # fmt: skip


def _first(machine_set: MachineSet, count: int) -> MachineSet:
    """The first ``count`` contexts of a (machines, batched params) set."""
    machines, params = machine_set
    return machines[:count], jax.tree.map(lambda leaf: leaf[:count], params)


def make_setup(
    config: TrainConfig,
    contexts: ContextSet,
    eval_sets: Sequence[str] = ("source", "target"),
    shapes: Shapes | None = None,
    eval_limits: Mapping[str, int] | None = None,
) -> tuple[Setup, ContextArrays, dict[str, ContextArrays]]:
    """The setup of a run on ``contexts``'s source set, with the named sets (those that
    have contexts) to evaluate on: ``(setup, training arrays, evaluation arrays by name)``;
    padded towards ``shapes`` (a study's, :meth:`Shapes.within`) where given.
    ``eval_limits`` evaluates a named set on its first so many contexts only."""
    names = [n for n in eval_sets if contexts.contexts(n)]  # type: ignore[arg-type]
    sets: dict[str, MachineSet] = {n: (contexts.machines(n), contexts.params(n))  # type: ignore[arg-type]
                                   for n in {"source", *names}}  # fmt: skip
    evaluated = {n: n for n in names}
    for n, limit in (eval_limits or {}).items():
        if n in names and limit < len(sets[n][0]):
            evaluated[n] = f"{n} (first {limit})"
            sets[evaluated[n]] = _first(sets[n], limit)
    task = contexts.task
    check_contexts(task, [*contexts.source, *contexts.target])
    check_observations(config, task)
    own = run_shapes(config, {n: ms for n, (ms, _) in sets.items()})
    shapes = own if shapes is None else own.within(shapes)
    if config.gnn_backend != "dense":  # their edge lists reach the device: keep them exact
        shapes = dataclasses.replace(shapes, graph_edges=own.graph_edges)
    arrays = context_arrays(config, sets, shapes)
    algorithm = make_algorithm(config.algo, config.geco_frozen)
    num_rm_states = int(arrays["source"].potentials.shape[1])
    source_machines = sets["source"][0]
    num_machine_states = machine_state_index(source_machines, source_machines, num_rm_states)[1]
    spec = NetworkSpec(
        num_actions=task.env.num_actions,
        num_contexts=sum(a.num_contexts for n, a in arrays.items() if n in ("source", *names)),
        num_rm_states=num_rm_states,
        num_rm_edges=int(arrays["source"].rm.target.shape[-1]),
        observation_sizes=getattr(task.env, "observation_sizes", None),
        observation=observation_spec(task.env, contexts.source[0].params),
        num_state_networks=num_machine_states if config.state_networks else None,
    )
    setup = Setup(
        config=config, task=task, algorithm=algorithm, network=algorithm.make_network(spec),
        encoder=make_encoder(config), num_rm_states=num_rm_states,
        num_machine_states=num_machine_states,
    )  # fmt: skip
    return setup, arrays["source"], {n: arrays[evaluated[n]] for n in names}


def make_grouped_setup(
    config: TrainConfig, groups: Sequence[ContextSet]
) -> tuple[Setup, ContextArrays, dict[str, ContextArrays]]:
    """:func:`make_setup` for seeds split evenly over context sets of one task and shapes:
    seed ``i`` trains and is evaluated on ``groups[i // (num_seeds / len(groups))]``'s
    source contexts (:attr:`ContextArrays.per_seed`), e.g. the reference's runs, each on one
    map. The padding seeds of a device split (`rmgeco.training.seeds`) run the last group."""
    per_group, left = divmod(config.num_seeds, max(len(groups), 1))
    if not groups or left or per_group < 1:
        raise ValueError(f"num_seeds={config.num_seeds}: a multiple of the {len(groups)} "
                         "context groups")  # fmt: skip
    machines = [{"source": g.machines("source")} for g in groups]  # type: ignore[arg-type]
    shapes = functools.reduce(Shapes.union, (run_shapes(config, m) for m in machines))
    built = [make_setup(config, g, ("source",), shapes) for g in groups]
    setup, first, _ = built[0]
    if any(b[0].task.name != setup.task.name or not same_shapes(b[1], first) for b in built):
        raise ValueError("context groups of one task whose sets pad alike (as many contexts, "
                         "machines of as many states)")  # fmt: skip
    owner = [min(i // per_group, len(groups) - 1) for i in range(run_seeds(config.num_seeds))]
    contexts = per_seed_contexts([b[1] for b in built], owner)
    return setup, contexts, {"source": contexts}


def check_observations(config: TrainConfig, task: Task) -> None:
    """ValueError when the algorithm needs discrete observations and the task's environment
    declares none (an ``observation_sizes`` attribute, ``docs/new-environment.md``)."""
    spec = spec_of(config.algo)
    if spec.supports.discrete_observations_only and getattr(task.env, "observation_sizes",
                                                             None) is None:  # fmt: skip
        raise ValueError(f"{spec.name} ({spec.summary}) needs discrete observations: task "
                         f"{task.name!r}'s environment declares none (an `observation_sizes` "
                         "attribute; Office has one)")  # fmt: skip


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


def encode_rows(
    setup: Setup,
    graphs: RMGraph | DenseGraph | None,
    embed_params: Any,
    rm_id: jax.Array,
    dropout_key: jax.Array | None = None,
) -> jax.Array:
    """Node embeddings ``[C, N, D]`` with only the machines ``rm_id`` (int, any shape)
    encoded, the other rows 0: the bank's rows at those machines, for a GNN pass over as many
    graphs as ``rm_id`` holds (``gnn_encode="rows"``)."""
    assert graphs is not None
    count = int(graphs.node_mask.shape[0])
    ids = jnp.ravel(jnp.asarray(rm_id, jnp.int32))
    nodes = encode_bank(setup, jax.tree.map(lambda leaf: leaf[ids], graphs), embed_params,
                        dropout_key)  # fmt: skip
    return jnp.zeros((count, *nodes.shape[1:]), nodes.dtype).at[ids].set(nodes)


def agent_inputs(
    setup: Setup, contexts: ContextArrays, obs: Any, rm_id: jax.Array, u: jax.Array,
    label: jax.Array | None, nodes: jax.Array | None,
) -> Inputs:  # fmt: skip
    """What the Q-network reads (any leading batch axes): obs, [AS], [GECO embedding rows
    ``(rm_id, u)`` gathered from the bank's node embeddings ``nodes``]."""
    config, abstract, embedding = setup.config, None, None
    if config.abstract_state:
        if config.abstract_state_kind == "labels":
            abstract = jnp.asarray(label, jnp.float32)
        elif config.abstract_state_kind == "machine_state":
            assert contexts.state_index is not None  # built for this kind (context_arrays)
            slot = contexts.state_index[jnp.asarray(rm_id, jnp.int32), jnp.asarray(u, jnp.int32)]
            abstract = jax.nn.one_hot(slot, setup.num_machine_states, dtype=jnp.float32)
        else:
            abstract = jax.nn.one_hot(u, setup.num_rm_states, dtype=jnp.float32)
    if nodes is not None and contexts.graphs is not None:
        mask = contexts.graphs.node_mask
        embedding = gather_readout(nodes, mask, rm_id, u, config.gnn_readout,
                                   contexts.successors)  # fmt: skip
    rm_id, u = jnp.asarray(rm_id, jnp.int32), jnp.asarray(u, jnp.int32)
    edges = None
    if spec_of(config.algo).supports.options:  # where the current state's edges lead
        targets = contexts.rm.target[rm_id, u]
        leaves = contexts.rm.edge_valid[rm_id, u] & (targets != u[..., None])
        edges = jnp.where(leaves, targets, -1)
    return Inputs(obs, abstract, embedding, rm_id, u, edges)
