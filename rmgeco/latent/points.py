"""The latent vectors of a trained agent, each with what it is (a table row):

- ``gnn``: the GNN's embedding of every node (RM state) of every context's reward machine,
  source and target (GECO runs only);
- ``q``: the Q-network's penultimate layer (its last hidden activations) at every state the
  greedy policy visits in ``episodes`` episodes per context, from the start states the run's
  own evaluations use (with the run's episode count, they are the episodes of its
  evaluation at the best step).

Rows name the context set and context, the RM state (index, name, and its shaping potential
``phi(u)``, :func:`rmgeco.rm.shaping.potentials`: the discounted value of reaching the
machine's reward from ``u``; 0 in a terminal state) and, for visited
states, the episode, the step, the true propositions (``label``) and the agent's ``region``
(the true propositions among the task's ``region_propositions``, those that say where the
agent is: Multi-Taxi's sectors ``s<k>``; ``-`` where the task declares none, e.g. Office).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import jax
import numpy as np

from rmgeco.algorithms.inputs import Inputs
from rmgeco.latent.trained import TrainedRun
from rmgeco.nn.networks import PENULTIMATE, QNetwork
from rmgeco.rm.shaping import potentials
from rmgeco.training.evaluate import concatenate, horizon, visit_set
from rmgeco.training.runner import EVAL_STREAM
from rmgeco.training.seeds import seed_keys
from rmgeco.training.setup import encode_bank

NONE = "-"
"""A label with no true proposition, a visited state in no declared region."""


@dataclass(frozen=True)
class Points:
    """Latent vectors ``float32[N, D]`` and one row per vector saying what it is."""

    vectors: np.ndarray
    rows: list[dict[str, Any]]


def gnn_points(run: TrainedRun) -> Points | None:
    """The node embeddings of every context's RM; None when the run has no GNN (no GECO)."""
    if run.setup.encoder is None:
        return None
    vectors, rows = [], []
    for name, arrays in run.sets.items():
        nodes = np.asarray(encode_bank(run.setup, arrays.graphs, run.params.embed))
        for context, machine in enumerate(run.contexts.machines(name)):  # type: ignore[arg-type]
            phi = potentials(machine, run.setup.config.shaping_gamma)
            for u in range(machine.num_states):  # the padding nodes are left out
                vectors.append(nodes[context, u])
                rows.append({"set": name, "context": context, "rm_state": u,
                             "rm_state_name": machine.name(u), "potential": float(phi[u])})  # fmt: skip
    return Points(np.asarray(vectors, np.float32), rows)


def penultimate(network: QNetwork, q_params: Any, inputs: Inputs) -> jax.Array:
    """The Q-network's last hidden activations ``[..., H]`` for ``inputs``."""
    _, state = network.apply(q_params, inputs.obs, inputs.abstract_state, inputs.embedding,
                             mutable=["intermediates"])  # fmt: skip
    return state["intermediates"][PENULTIMATE][0]


def q_points(run: TrainedRun, episodes: int | None = None, max_points: int | None = 4000) -> Points:
    """The penultimate layer at the states ``episodes`` greedy episodes per context visit
    (default: the run's ``eval_episodes``, so they are the episodes of its evaluation at
    ``run.best_step``); at most ``max_points`` of them (a random subset, seeded, when there
    are more)."""
    setup = run.setup
    episodes = setup.config.eval_episodes if episodes is None else episodes
    network = setup.network
    if not isinstance(network, QNetwork):
        raise ValueError(f"rmgeco latent reads a Q-network's layers; the run's algorithm "
                         f"({setup.config.algo.name}) has none (use a dqn or pqn run)")  # fmt: skip
    if episodes < 1:
        raise ValueError(f"--episodes {episodes}: at least 1")
    merged, slices = concatenate(run.sets)
    max_steps = horizon(setup, run.sets)
    key = jax.random.fold_in(seed_keys(setup.config)[run.seed], EVAL_STREAM)
    program = jax.jit(lambda c, p, k: visit_set(setup, c, p, k, episodes, max_steps))
    visits = program(merged, run.params, key)
    alive = np.asarray(visits.alive)
    where = np.argwhere(alive)  # (t, context, episode), in step order
    if max_points is not None and len(where) > max_points:
        keep = np.sort(np.random.default_rng(0).choice(len(where), max_points, replace=False))
        where = where[keep]
    at = tuple(where.T)
    inputs = jax.tree.map(lambda leaf: np.asarray(leaf)[at], visits.inputs)
    vectors = np.asarray(jax.jit(lambda i: penultimate(network, run.params.q, i))(inputs))
    labels = np.asarray(visits.label)[at]
    names = setup.task.propositions
    set_of = np.empty(merged.num_contexts, object)
    local = np.zeros(merged.num_contexts, int)
    for name, where_set in slices.items():
        set_of[where_set] = name
        local[where_set] = np.arange(where_set.stop - where_set.start)
    machines = {n: run.contexts.machines(n) for n in slices}  # type: ignore[arg-type]
    gamma = setup.config.shaping_gamma
    phis = {n: [potentials(m, gamma) for m in ms] for n, ms in machines.items()}
    regions = set(getattr(setup.task, "region_propositions", ()))
    rows = []
    for (t, context, episode), u, label in zip(where, inputs.rm_state, labels, strict=True):
        name, c = set_of[context], int(local[context])
        true = [p for p, on in zip(names, label, strict=True) if on]
        where_now = [p for p in true if p in regions]
        rows.append({
            "set": name, "context": c, "episode": int(episode), "t": int(t),
            "rm_state": int(u), "rm_state_name": machines[name][c].name(int(u)),
            "potential": float(phis[name][c][int(u)]),
            "label": "&".join(true) or NONE, "region": "&".join(where_now) or NONE,
        })  # fmt: skip
    return Points(vectors.astype(np.float32), rows)
