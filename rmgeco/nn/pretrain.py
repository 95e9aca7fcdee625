"""Pretraining an RM encoder, self-supervised, on many machines' graphs.

The encoder learns, for every node, what a policy needs of its state
(:mod:`rmgeco.rm.ways`): its potential (squared error, one linear head) and which ways
out of it are best (a sigmoid per way, binary cross-entropy, another linear head). Its
weights then seed a GECO run's GNN (``--gnn-encoder``). The heads are dropped.

Dropout between layers is on, as in a GECO run's updates, so the embedding it learns is
the one those updates see. Each step draws ``batch_size`` graphs (with replacement) from
the training graphs; ``held_out`` of the graphs are kept apart and scored at the end.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax

from rmgeco.nn.gnn import RMEncoder
from rmgeco.nn.readout import SUCCESSOR_WAYS
from rmgeco.rm.graph import RMGraph, stack_graphs
from rmgeco.rm.ways import WayTargets

Array = jax.Array
Progress = Callable[[int, dict[str, float]], None]


@dataclass(frozen=True)
class PretrainOptions:
    """How long and how fast the encoder is pretrained."""

    steps: int = 3_000
    """Gradient steps."""
    batch_size: int = 64
    """Graphs per step."""
    learning_rate: float = 1e-3
    """Adam's step size."""
    ways_weight: float = 1.0
    """The ways loss's weight against the potential's."""
    held_out: float = 0.1
    """Fraction of the graphs kept apart for the final scores."""
    seed: int = 0
    """Seed of the split, the initialisation, the batches and the dropout."""
    log_every: int = 250
    """Steps between progress reports (one compiled chunk each)."""

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size", "log_every"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"pretrain {name}={value!r}: a positive whole number")
        if not self.learning_rate > 0:
            raise ValueError(f"pretrain learning_rate={self.learning_rate!r}: positive")
        if not 0.0 <= self.held_out < 1.0:
            raise ValueError(f"pretrain held_out={self.held_out!r}: a fraction in [0, 1)")


class WayHeads(nn.Module):
    """The encoder with its two pretraining heads: ``(potential [..., N], way logits
    [..., N, 4])``."""

    encoder: RMEncoder

    @nn.compact
    def __call__(self, graph: RMGraph, deterministic: bool = True) -> tuple[Array, Array]:
        nodes = self.encoder.encode_nodes(graph, deterministic)
        potential = nn.Dense(1, name="potential")(nodes)[..., 0]
        return potential, nn.Dense(SUCCESSOR_WAYS, name="ways")(nodes)


@dataclass(frozen=True)
class Bank:
    """Graphs and their targets, stacked ``[G, ...]``."""

    graph: RMGraph
    potential: Array
    ways: Array
    has_way: Array

    @classmethod
    def of(cls, graphs: Sequence[RMGraph], targets: Sequence[WayTargets]) -> Bank:
        stacked = stack_graphs(list(graphs))
        size = stacked.num_nodes

        def pad(rows: np.ndarray) -> np.ndarray:
            return np.pad(rows, [(0, size - len(rows))] + [(0, 0)] * (rows.ndim - 1))

        return cls(
            graph=jax.tree.map(jnp.asarray, stacked),
            potential=jnp.asarray(np.stack([pad(t.potential) for t in targets])),
            ways=jnp.asarray(np.stack([pad(t.ways) for t in targets])),
            has_way=jnp.asarray(np.stack([pad(t.has_way) for t in targets])),
        )

    def take(self, index: Array) -> Bank:
        return jax.tree.map(lambda leaf: leaf[index], self)  # type: ignore[no-any-return]

    @property
    def size(self) -> int:
        return int(self.potential.shape[0])


jax.tree_util.register_dataclass(
    Bank, data_fields=["graph", "potential", "ways", "has_way"], meta_fields=[]
)


def losses(model: WayHeads, variables: Any, bank: Bank, rng: Array | None) -> dict[str, Array]:
    """The losses and the best-way accuracy of ``bank`` (dropout when ``rng`` is given)."""
    rngs = {} if rng is None else {"dropout": rng}
    potential, logits = cast(tuple[Array, Array], model.apply(variables, bank.graph, rng is None,
                                                              rngs=rngs))  # fmt: skip
    real = bank.graph.node_mask.astype(jnp.float32)
    way = bank.has_way.astype(jnp.float32)
    potential_loss = jnp.sum(real * (potential - bank.potential) ** 2) / jnp.sum(real)
    per_way = optax.sigmoid_binary_cross_entropy(logits, bank.ways).mean(axis=-1)
    ways_loss = jnp.sum(way * per_way) / jnp.maximum(jnp.sum(way), 1.0)
    picked = jnp.take_along_axis(bank.ways, jnp.argmax(logits, -1)[..., None], -1)[..., 0]
    accuracy = jnp.sum(way * picked) / jnp.maximum(jnp.sum(way), 1.0)
    return {"potential_loss": potential_loss, "ways_loss": ways_loss,
            "way_accuracy": accuracy}  # fmt: skip


def split(count: int, held_out: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the training and the held-out graphs (at least one trains)."""
    order = np.random.default_rng(seed).permutation(count)
    apart = min(round(held_out * count), count - 1)
    return np.sort(order[apart:]), np.sort(order[:apart])


def pretrain(
    encoder: RMEncoder, graphs: Sequence[RMGraph], targets: Sequence[WayTargets],
    options: PretrainOptions = PretrainOptions(), progress: Progress | None = None,
) -> tuple[Any, dict[str, float]]:  # fmt: skip
    """Pretrain ``encoder`` on the graphs: ``(the encoder's variables, scores)``; the scores
    are the held-out losses and way accuracy (the training ones when nothing is held out)
    and ``held_out_machines``, how many were held out."""
    if len(graphs) != len(targets) or not graphs:
        raise ValueError(f"pretrain needs one target per graph; got {len(graphs)} graphs and "
                         f"{len(targets)} targets")  # fmt: skip
    model = WayHeads(dataclasses.replace(encoder, backend="segment"))
    bank = Bank.of(graphs, targets)
    train_ids, held_ids = split(bank.size, options.held_out, options.seed)
    train, held = bank.take(jnp.asarray(train_ids)), bank.take(jnp.asarray(held_ids))
    init_key, key = jax.random.split(jax.random.key(options.seed))
    variables = model.init(init_key, train.take(jnp.arange(1)).graph)
    optimiser = optax.adam(options.learning_rate)
    opt_state = optimiser.init(variables)

    def loss_fn(variables: Any, batch: Bank, rng: Array) -> tuple[Array, dict[str, Array]]:
        parts = losses(model, variables, batch, rng)
        return parts["potential_loss"] + options.ways_weight * parts["ways_loss"], parts

    def step(carry: Any, key: Array) -> tuple[Any, dict[str, Array]]:
        variables, opt_state = carry
        batch_key, dropout_key = jax.random.split(key)
        index = jax.random.randint(batch_key, (options.batch_size,), 0, train.size)
        grads, parts = jax.grad(loss_fn, has_aux=True)(variables, train.take(index), dropout_key)
        updates, opt_state = optimiser.update(grads, opt_state, variables)
        return (optax.apply_updates(variables, updates), opt_state), parts

    @jax.jit
    def chunk(carry: Any, keys: Array) -> tuple[Any, dict[str, Array]]:
        carry, parts = jax.lax.scan(step, carry, keys)
        return carry, jax.tree.map(jnp.mean, parts)

    carry, done = (variables, opt_state), 0
    while done < options.steps:
        length = min(options.log_every, options.steps - done)
        key, chunk_key = jax.random.split(key)
        carry, parts = chunk(carry, jax.random.split(chunk_key, length))
        done += length
        if progress is not None:
            progress(done, {k: float(v) for k, v in parts.items()})
    variables = carry[0]
    scored = held if held.size else train
    scores = {k: float(v) for k, v in jax.jit(losses, static_argnums=0)(model, variables,
                                                                        scored, None).items()}  # fmt: skip
    return {"params": variables["params"]["encoder"]}, scores | {"held_out_machines": held.size}
