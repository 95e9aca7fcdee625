"""Reward machines as graphs: dense padded arrays for the GNN, and a networkx export.

The graph is directed (``source -> target``) and has one node per machine state and one edge
per DNF term of each transition's formula, so ``a | b`` becomes two parallel edges, one per
way the transition can fire; a formula that can never hold gives no edge. Transitions are the
machine's edges and, for ``no_match="self_loop"`` machines, the implicit self-loops (see
:func:`rmgeco.rm.shaping.transitions`).

With ``P`` propositions (``rm.propositions``, or a shared alphabet passed as
``propositions`` so that a bank of machines has the same columns), the features are:

Node features, ``2 + P`` columns:
    0. ``is_initial``: 1 for ``rm.initial``, else 0.
    1. ``is_terminal``: 1 for a terminal state, else 0.
    2. ``2 + i``: proposition ``i`` in the state's formula (``rm.state_formulas``): +1 if it
       must hold in the first DNF term, -1 if it must not, 0 otherwise; all 0 when the
       machine has no state formulas or the state's formula is None or never holds.

Edge features, ``3 + P`` columns:
    0. ``reward``: the machine's (unshaped) reward.
    1. ``shaped_reward``: ``reward + gamma * phi(target) - phi(source)``
       (:mod:`rmgeco.rm.shaping`).
    2. ``2 + i``: proposition ``i`` in the edge's DNF term: +1 if it must hold, -1 if it must
       not, 0 if the term does not mention it.
    3. ``2 + P`` (last): ``is_self_loop``, 1 when source and target are the same state.

So two machines that differ only in which proposition triggers an edge differ as graphs.
Padding rows are all 0 and masked out; padded edges join node 0 to node 0.

With ``placed=True`` (machines with :attr:`RewardMachine.state_places`: where the policy
needs to know which way a state lies, not only how far), four node columns follow:
``has_place``, ``place_row``, ``place_col`` (0 without a place) and ``potential`` (phi, the
shaping potential: the discounted distance to the goal under the machine), and two edge
columns: ``move_row``, ``move_col`` (the target's place minus the source's; 0 where either
has none). :func:`alphabet_free` keeps, of a placed graph, the columns that name no
proposition and compute nothing from the machine (nodes: ``is_initial``, ``is_terminal``,
``has_place``, ``place_row``, ``place_col``; edges: ``reward``, ``is_self_loop``,
``move_row``, ``move_col``): machines of any alphabet then have the same columns, so one
pretrained encoder reads them all, and it must find each state's way to the goal by passing
messages. :func:`successor_weights` sorts each state's successors by the way they lie
(:data:`SUCCESSOR_SLOTS`), for the ``successors`` readout (:mod:`rmgeco.nn.readout`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import jax
import networkx as nx
import numpy as np

from rmgeco.rm.formula import Term, to_dnf
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.shaping import potentials, shaped_reward, transitions

NODE_IS_INITIAL, NODE_IS_TERMINAL, NODE_PROPOSITIONS = 0, 1, 2
EDGE_REWARD, EDGE_SHAPED_REWARD, EDGE_LITERALS = 0, 1, 2
PLACED_NODE_COLUMNS = ("has_place", "place_row", "place_col", "potential")
PLACED_EDGE_COLUMNS = ("move_row", "move_col")
SUCCESSOR_SLOTS = ("up", "down", "left", "right")
"""The ways a successor can lie from its state, by the larger of the row and column moves
(a tie counts as a row move): row decreasing is up, increasing down; column decreasing
left, increasing right."""


def node_feature_names(propositions: Sequence[str], placed: bool = False) -> list[str]:
    """One name per node-feature column."""
    extra = list(PLACED_NODE_COLUMNS) if placed else []
    return ["is_initial", "is_terminal", *(f"state:{p}" for p in propositions), *extra]


def edge_feature_names(propositions: Sequence[str], placed: bool = False) -> list[str]:
    """One name per edge-feature column."""
    extra = list(PLACED_EDGE_COLUMNS) if placed else []
    return ["reward", "shaped_reward", *(f"literal:{p}" for p in propositions), "is_self_loop",
            *extra]  # fmt: skip


@jax.tree_util.register_dataclass
@dataclass(frozen=True, eq=False)
class RMGraph:
    """A machine's graph as padded arrays (columns: see the module docstring).

    Shapes are for one graph; :func:`stack_graphs` adds a leading batch axis to every field.
    It is a JAX pytree, so it can be passed to jitted functions as it is.
    """

    node_features: np.ndarray
    """``[N, 2 + P]`` float32."""
    node_mask: np.ndarray
    """``[N]`` bool: True for the machine's states, False for padding."""
    senders: np.ndarray
    """``[M]`` int32: the source state of each edge."""
    receivers: np.ndarray
    """``[M]`` int32: the target state of each edge."""
    edge_features: np.ndarray
    """``[M, 3 + P]`` float32."""
    edge_mask: np.ndarray
    """``[M]`` bool: True for real edges, False for padding."""
    rm_edge: np.ndarray
    """``[M]`` int32: the index in ``rm.edges`` each edge comes from; -1 for an implicit
    no-match self-loop and for padding."""

    @property
    def num_nodes(self) -> int:
        """Padded node count ``N``."""
        return int(self.node_mask.shape[-1])

    @property
    def num_edges(self) -> int:
        """Padded edge count ``M``."""
        return int(self.edge_mask.shape[-1])

    def padded(self, num_nodes: int, num_edges: int) -> RMGraph:
        """The same (unbatched) graph padded to ``num_nodes`` nodes and ``num_edges`` edges."""
        if self.node_mask.ndim != 1:
            raise ValueError("padded() works on one graph, not a batch")
        real_nodes, real_edges = int(self.node_mask.sum()), int(self.edge_mask.sum())
        if num_nodes < real_nodes or num_edges < real_edges:
            raise ValueError(
                f"cannot pad a graph of {real_nodes} nodes and {real_edges} edges to "
                f"{num_nodes} nodes and {num_edges} edges"
            )
        by_nodes = ("node_features", "node_mask")
        arrays = {
            f.name: _pad(
                getattr(self, f.name)[: real_nodes if f.name in by_nodes else real_edges],
                num_nodes if f.name in by_nodes else num_edges,
                fill=-1 if f.name == "rm_edge" else 0,
            )
            for f in fields(self)
        }
        return replace(self, **arrays)


def _pad(array: np.ndarray, size: int, fill: int = 0) -> np.ndarray:
    widths = [(0, size - array.shape[0])] + [(0, 0)] * (array.ndim - 1)
    return np.pad(array, widths, constant_values=fill)


def _literals(term: Term, columns: dict[str, int], width: int) -> np.ndarray:
    row = np.zeros(width, dtype=np.float32)
    must, must_not = term
    for name in must:
        row[columns[name]] = 1.0
    for name in must_not:
        row[columns[name]] = -1.0
    return row


def _node_features(rm: RewardMachine, columns: dict[str, int]) -> np.ndarray:
    features = np.zeros((rm.num_states, 2 + len(columns)), dtype=np.float32)
    features[rm.initial, NODE_IS_INITIAL] = 1.0
    for state in rm.terminals:
        features[state, NODE_IS_TERMINAL] = 1.0
    for state, formula in enumerate(rm.state_formulas):
        terms = to_dnf(formula) if formula is not None else []
        if terms:
            features[state, NODE_PROPOSITIONS:] = _literals(terms[0], columns, len(columns))
    return features


def _graph_edges(rm: RewardMachine, gamma: float) -> list[tuple[int, int, int, Term, float, float]]:
    """``(rm edge index or -1, source, target, term, reward, shaped reward)`` per graph edge."""
    phi = potentials(rm, gamma)
    rows = []
    for index, (u, v, formula, reward) in enumerate(transitions(rm)):
        rm_index = index if index < len(rm.edges) else -1
        shaped = float(shaped_reward(phi, u, v, reward, gamma))
        rows += [(rm_index, u, v, term, reward, shaped) for term in to_dnf(formula)]
    return rows


def _alphabet(rm: RewardMachine, propositions: Sequence[str] | None) -> dict[str, int]:
    names = tuple(rm.propositions if propositions is None else propositions)
    missing = sorted(set(rm.propositions) - set(names))
    if missing:
        raise ValueError(f"propositions {missing} of the machine are not in {list(names)}")
    return {name: i for i, name in enumerate(names)}


def _places(rm: RewardMachine) -> np.ndarray:
    """float32[N, 3]: (has_place, row, col) per state; all 0 without a place."""
    out = np.zeros((rm.num_states, 3), dtype=np.float32)
    for state, place in enumerate(rm.state_places):
        if place is not None:
            out[state] = (1.0, *place)
    return out


def _move(places: np.ndarray, u: int, v: int) -> np.ndarray:
    """The target's place minus the source's, (0, 0) where either has none."""
    if places[u, 0] and places[v, 0]:
        return places[v, 1:] - places[u, 1:]
    return np.zeros(2, dtype=np.float32)


def alphabet_free(graph: RMGraph) -> RMGraph:
    """The columns of a placed graph (``to_graph(placed=True)``, batched or not) that do not
    depend on the alphabet or on the potentials (module docstring)."""
    nodes, edges = graph.node_features, graph.edge_features
    literals = nodes.shape[-1] - 2 - len(PLACED_NODE_COLUMNS)
    if literals < 0 or edges.shape[-1] != 3 + literals + len(PLACED_EDGE_COLUMNS):
        raise ValueError("alphabet_free needs a placed graph (to_graph(..., placed=True)); "
                         f"got {nodes.shape[-1]} node and {edges.shape[-1]} edge columns")  # fmt: skip
    node_cols = [NODE_IS_INITIAL, NODE_IS_TERMINAL, *range(2 + literals, 5 + literals)]
    edge_cols = [EDGE_REWARD, 2 + literals, 3 + literals, 4 + literals]
    return replace(graph, node_features=nodes[..., node_cols], edge_features=edges[..., edge_cols])


def has_places(rm: RewardMachine) -> bool:
    """Whether any state of the machine has a place (:attr:`RewardMachine.state_places`)."""
    return any(place is not None for place in rm.state_places)


def successor_weights(rm: RewardMachine, num_nodes: int | None = None) -> np.ndarray:
    """float32[N, 4, N]: row ``[u, k]`` averages the successors of ``u`` that lie in way
    ``k`` of :data:`SUCCESSOR_SLOTS` (edges to other states, both placed; each successor
    counted once); all 0 where none lies that way. Padded with zeros to ``num_nodes``."""
    size = rm.num_states if num_nodes is None else num_nodes
    places = _places(rm)
    out = np.zeros((size, len(SUCCESSOR_SLOTS), size), dtype=np.float32)
    for u, v, _, _ in transitions(rm):
        row, col = _move(places, u, v)
        if u == v or (row == 0 and col == 0):
            continue
        slot = (0 if row < 0 else 1) if abs(row) >= abs(col) else (2 if col < 0 else 3)
        out[u, slot, v] = 1.0
    totals = out.sum(axis=-1, keepdims=True)
    return np.divide(out, totals, out=np.zeros_like(out), where=totals > 0)


def to_graph(
    rm: RewardMachine,
    gamma: float = 0.9,
    num_nodes: int | None = None,
    num_edges: int | None = None,
    propositions: Sequence[str] | None = None,
    placed: bool = False,
) -> RMGraph:
    """The machine as an :class:`RMGraph`, padded to ``num_nodes`` and ``num_edges`` when
    given (default: no padding). ``gamma`` is the shaping discount of the shaped-reward
    column; ``propositions`` a superset of the machine's alphabet that fixes the literal
    columns (default ``rm.propositions``); ``placed`` adds the place and potential columns
    (module docstring)."""
    columns = _alphabet(rm, propositions)
    rows = _graph_edges(rm, gamma)
    width = len(columns)
    places = _places(rm)
    extra = len(PLACED_EDGE_COLUMNS) if placed else 0
    edge_features = np.zeros((len(rows), 3 + width + extra), dtype=np.float32)
    for i, (_, u, v, term, reward, shaped) in enumerate(rows):
        edge_features[i, EDGE_REWARD] = reward
        edge_features[i, EDGE_SHAPED_REWARD] = shaped
        edge_features[i, EDGE_LITERALS : EDGE_LITERALS + width] = _literals(term, columns, width)
        edge_features[i, 2 + width] = float(u == v)
        if placed:
            edge_features[i, 3 + width :] = _move(places, u, v)
    node_features = _node_features(rm, columns)
    if placed:
        phi = np.asarray(potentials(rm, gamma), dtype=np.float32)[:, None]
        node_features = np.concatenate([node_features, places, phi], axis=1)
    graph = RMGraph(
        node_features=node_features,
        node_mask=np.ones(rm.num_states, dtype=bool),
        senders=np.array([r[1] for r in rows], dtype=np.int32).reshape(-1),
        receivers=np.array([r[2] for r in rows], dtype=np.int32).reshape(-1),
        edge_features=edge_features,
        edge_mask=np.ones(len(rows), dtype=bool),
        rm_edge=np.array([r[0] for r in rows], dtype=np.int32).reshape(-1),
    )
    return graph.padded(
        rm.num_states if num_nodes is None else num_nodes,
        len(rows) if num_edges is None else num_edges,
    )


def stack_graphs(graphs: Sequence[RMGraph]) -> RMGraph:
    """Graphs padded to the largest node and edge counts and stacked on a new leading axis."""
    if not graphs:
        raise ValueError("stack_graphs needs at least one graph")
    widths = {(g.node_features.shape[-1], g.edge_features.shape[-1]) for g in graphs}
    if len(widths) > 1:
        raise ValueError(
            f"graphs have different feature widths {sorted(widths)}; build them with one "
            "shared `propositions` alphabet"
        )
    num_nodes = max(g.num_nodes for g in graphs)
    num_edges = max(g.num_edges for g in graphs)
    padded = [g.padded(num_nodes, num_edges) for g in graphs]
    return RMGraph(
        **{f.name: np.stack([getattr(g, f.name) for g in padded]) for f in fields(RMGraph)}
    )


def to_networkx(rm: RewardMachine, gamma: float = 0.9) -> nx.MultiDiGraph:
    """The machine as a ``networkx.MultiDiGraph``, one edge per transition (not per DNF term).

    Nodes are the states, with attributes ``name``, ``initial``, ``terminal``; edges are keyed
    by their position in :func:`rmgeco.rm.shaping.transitions` and carry ``formula`` (text),
    ``reward``, ``shaped_reward`` and ``implicit`` (True for a no-match self-loop)."""
    graph = nx.MultiDiGraph(propositions=rm.propositions, gamma=gamma)
    for state in range(rm.num_states):
        graph.add_node(
            state,
            name=rm.name(state),
            initial=state == rm.initial,
            terminal=rm.is_terminal(state),
        )
    phi = potentials(rm, gamma)
    for index, (u, v, formula, reward) in enumerate(transitions(rm)):
        implicit = index >= len(rm.edges)
        graph.add_edge(
            u,
            v,
            key=index,
            formula=str(formula),
            reward=reward,
            shaped_reward=float(shaped_reward(phi, u, v, reward, gamma)),
            implicit=implicit,
        )
    return graph
