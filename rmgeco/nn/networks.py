"""Q-network: observation encoder ++ [abstract state] ++ [context embedding] -> Q head.

The paper's network (``reference/original-facts.md``): an observation MLP in -> 32 -> 32 -> 32
(ReLU between layers), its output concatenated with the abstract state (AS: the current RM
state's one-hot or proposition vector) and the GNN embedding of the reward machine (GECO), then
a Q head 64 -> 64 -> actions. Every module here works on arrays with any leading batch axes.

Feature-extractor seam (as Stable-Baselines3's ``features_extractor_class``): ``QNetwork``
takes its encoder as an attribute. Any ``flax.linen`` module that maps one observation pytree
with leading batch axes ``[..., *obs]`` to features ``[..., F]`` can be plugged in::

    class MyEncoder(nn.Module):
        @nn.compact
        def __call__(self, obs):
            return nn.relu(nn.Dense(128)(obs.astype(jnp.float32)))

    network = QNetwork(num_actions=6, encoder=MyEncoder())

Its parameters live under ``"encoder"`` in the Q-network's parameter tree and are trained with
the head. ``make_encoder`` builds the three encoders shipped here from a kind name.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp


class MLPEncoder(nn.Module):
    """Symbolic observations ``[..., D]`` (any numeric dtype) -> features ``[..., hidden[-1]]``."""

    hidden: Sequence[int] = (32, 32, 32)
    activate_final: bool = False  # the paper's encoder has ReLU only between its layers
    layer_norm: bool = False
    """LayerNorm before each ReLU (PQN)."""

    @nn.compact
    def __call__(self, obs: jax.Array) -> jax.Array:
        x = obs.astype(jnp.float32)
        for index, width in enumerate(self.hidden):
            x = nn.Dense(width)(x)
            if index < len(self.hidden) - 1 or self.activate_final:
                x = nn.relu(nn.LayerNorm()(x) if self.layer_norm else x)
        return x


class OneHotEncoder(nn.Module):
    """Discrete observations ``int[..., D]`` (entry i in ``[0, sizes[i])``) -> each entry's
    one-hot, joined, through an MLP ``[..., hidden[-1]]``: a grid cell (row, col) as one-hots
    of its row and its column, so that the network need not learn a table from the cell's
    two numbers (Craft's 41 x 41 cells read as raw integers left DQN at 0 in 100,000 steps)."""

    sizes: Sequence[int]
    hidden: Sequence[int] = (32, 32, 32)

    @nn.compact
    def __call__(self, obs: jax.Array) -> jax.Array:
        parts = [jax.nn.one_hot(obs[..., i], size, dtype=jnp.float32)
                 for i, size in enumerate(self.sizes)]  # fmt: skip
        return MLPEncoder(hidden=self.hidden)(jnp.concatenate(parts, axis=-1))


class CNNEncoder(nn.Module):
    """uint8 images ``[..., H, W, C]`` -> features ``[..., features]`` (pixels scaled to [0, 1])."""

    channels: Sequence[int] = (16, 32)
    kernel_size: int = 3
    stride: int = 2  # each taxi cell is several pixels wide, so striding loses nothing
    features: int = 32

    @nn.compact
    def __call__(self, image: jax.Array) -> jax.Array:
        x = image.astype(jnp.float32) / 255.0
        for width in self.channels:
            kernel = (self.kernel_size, self.kernel_size)
            x = nn.relu(nn.Conv(width, kernel, strides=self.stride)(x))
        x = x.reshape(*x.shape[:-3], -1)
        return nn.Dense(self.features)(x)


class MixedEncoder(nn.Module):
    """``{"symbolic": [..., D], "image": [..., H, W, C]}`` -> both encoders' features, joined."""

    symbolic: nn.Module
    image: nn.Module

    @nn.compact
    def __call__(self, obs: dict[str, jax.Array]) -> jax.Array:
        return jnp.concatenate([self.symbolic(obs["symbolic"]), self.image(obs["image"])], -1)


def make_encoder(
    kind: str, hidden: Sequence[int] = (32, 32, 32), sizes: Sequence[int] | None = None
) -> nn.Module:
    """The encoder named ``kind`` ('mlp', 'onehot', 'cnn' or 'mixed'); ``hidden`` sizes the
    MLP (for 'mlp', ``()`` passes the observation on as it is, as float32); ``sizes``: the
    values each observation entry takes (``env.observation_sizes``), which 'onehot' needs."""
    if kind == "mlp":
        return MLPEncoder(hidden=tuple(hidden))
    if not hidden:
        raise ValueError(f"encoder {kind!r}: its feature size is the last obs_hidden width; "
                         "give at least one")  # fmt: skip
    if kind == "onehot":
        if sizes is None:
            raise ValueError("encoder 'onehot' reads discrete observations, and this task's "
                             "environment declares none (no `observation_sizes`); encoders "
                             "for it: mlp, cnn, mixed")  # fmt: skip
        return OneHotEncoder(sizes=tuple(sizes), hidden=tuple(hidden))
    features = hidden[-1]
    if kind == "cnn":
        return CNNEncoder(features=features)
    if kind == "mixed":
        return MixedEncoder(MLPEncoder(hidden=tuple(hidden)), CNNEncoder(features=features))
    raise ValueError(f"unknown encoder kind {kind!r}; allowed: {', '.join(sorted(ENCODER_READS))}")


class IndexedEncoder(nn.Module):
    """``(observation [..., D], index [...])`` -> ``relu(Dense(obs) + row[index])``
    ``[..., features]``: a ReLU layer over the observation with the index's one-hot appended,
    without multiplying the one-hot's zeros (deep HRM's option and machine state, whose
    one-hots are a thousand wide in Water)."""

    features: int
    num_indices: int

    @nn.compact
    def __call__(self, inputs: tuple[jax.Array, jax.Array]) -> jax.Array:
        obs, index = inputs
        x = nn.Dense(self.features)(obs.astype(jnp.float32))
        rows = nn.Embed(self.num_indices, self.features,
                        embedding_init=nn.initializers.lecun_normal())  # fmt: skip
        return nn.relu(x + rows(index))


class PerStateQNetwork(nn.Module):
    """QRM's Q-functions (Toro Icarte et al. 2018): one MLP per slot, a (machine, state) pair,
    each with its own parameters. The slot is the argmax of ``abstract_state``, a one-hot over
    the slots (AS ``machine_state``); for each sample only its slot's network runs (its
    weights gathered), so a step costs one MLP whatever the number of slots. ``embedding``
    is not read (a per-state network is already the state's own)."""

    num_actions: int
    num_slots: int
    hidden: Sequence[int] = (64, 64)

    @nn.compact
    def __call__(
        self,
        obs: jax.Array,
        abstract_state: jax.Array | None = None,
        embedding: jax.Array | None = None,
    ) -> jax.Array:
        if abstract_state is None:
            raise ValueError("QRM's per-state networks read their slot from the abstract state: "
                             "use AS with abstract_state_kind 'machine_state'")  # fmt: skip
        slot = jnp.argmax(abstract_state, axis=-1)
        x = obs.astype(jnp.float32)
        widths = (x.shape[-1], *self.hidden, self.num_actions)
        init = nn.initializers.lecun_normal(batch_axis=(0,))  # each slot as nn.Dense would
        for index, (fan_in, fan_out) in enumerate(itertools.pairwise(widths)):
            kernel = self.param(f"kernel_{index}", init, (self.num_slots, fan_in, fan_out))
            bias = self.param(f"bias_{index}", nn.initializers.zeros, (self.num_slots, fan_out))
            x = jnp.einsum("...i,...io->...o", x, kernel[slot]) + bias[slot]
            if index < len(widths) - 2:
                x = nn.relu(x)
        return x


ENCODER_READS = {
    "mlp": "a vector [D]",
    "onehot": "a vector [D] of discrete entries (the environment's observation_sizes)",
    "cnn": "a uint8 image [H, W, C]",
    "mixed": "{'symbolic': a vector [D], 'image': a uint8 image [H, W, C]}",
}
"""What each of :func:`make_encoder`'s kinds reads, per step."""


def _fits(kind: str, observation: Any) -> bool:
    def vector(x: Any) -> bool:
        return not isinstance(x, dict) and len(x.shape) == 1

    def image(x: Any) -> bool:
        return not isinstance(x, dict) and len(x.shape) == 3 and x.dtype == jnp.uint8

    if kind == "mixed":
        return (isinstance(observation, dict) and set(observation) == {"symbolic", "image"}
                and vector(observation["symbolic"]) and image(observation["image"]))  # fmt: skip
    return (vector if kind in ("mlp", "onehot") else image)(observation)


def describe_observation(observation: Any) -> str:
    """An observation's shapes and dtypes (a pytree of arrays or ``ShapeDtypeStruct``s),
    e.g. ``int32[6]`` or ``{'image': uint8[20, 20, 3], 'symbolic': int32[6]}``."""
    if isinstance(observation, dict):
        return "{" + ", ".join(f"{k!r}: {describe_observation(v)}"
                               for k, v in sorted(observation.items())) + "}"  # fmt: skip
    return f"{observation.dtype}[{', '.join(str(n) for n in observation.shape)}]"


def check_encoder_fits(kind: str, observation: Any, who: str) -> None:
    """ValueError unless encoder ``kind`` reads ``observation`` (one step's shapes and
    dtypes, :func:`rmgeco.core.observation_spec`), naming it as ``who`` (the option that
    chose it) and the kinds that fit: checked before a run starts, where a misfit would
    surface as a broadcasting error inside its first step."""
    if not _fits(kind, observation):
        fitting = [k for k in ENCODER_READS if _fits(k, observation)]
        raise ValueError(f"{who} reads {ENCODER_READS[kind]}, and this task's "
                         f"observation is {describe_observation(observation)}; encoders that "
                         f"read it: {', '.join(fitting) or 'none of ' + ', '.join(ENCODER_READS)}")  # fmt: skip


PENULTIMATE = "penultimate"
"""Name of the Q-network's last hidden activations in its ``intermediates`` collection."""


class QNetwork(nn.Module):
    """Q-values ``[..., num_actions]`` from an observation and optional context features.

    ``abstract_state`` (AS) and ``embedding`` (GECO) are ``[..., K]`` arrays with the same
    leading axes as the observation; leave them ``None`` when the modification is off (the
    network's parameter shapes then depend on which inputs were given at ``init``).
    """

    num_actions: int
    encoder: nn.Module
    hidden: Sequence[int] = (64, 64)
    dueling: bool = False
    stream_hidden: Sequence[int] = ()
    """With ``dueling``: ReLU layers of each stream's own (value and advantage) before its
    output (the reward-machine literature's Water network: one of 256)."""
    layer_norm: bool = False
    """LayerNorm before each hidden layer's ReLU (PQN)."""

    @nn.compact
    def __call__(
        self, obs: Any, abstract_state: jax.Array | None = None, embedding: jax.Array | None = None
    ) -> jax.Array:
        parts = [self.encoder(obs)]
        parts += [
            extra.astype(jnp.float32) for extra in (abstract_state, embedding) if extra is not None
        ]
        x = jnp.concatenate(parts, axis=-1)
        for width in self.hidden:
            x = nn.Dense(width)(x)
            x = nn.relu(nn.LayerNorm()(x) if self.layer_norm else x)
        # The penultimate layer, for `rmgeco latent`: kept only when apply() is given
        # mutable=["intermediates"], a no-op (no cost) otherwise.
        self.sow("intermediates", PENULTIMATE, x)
        if not self.dueling:
            return nn.Dense(self.num_actions)(x)
        # Dueling (Wang et al. 2016): the mean-subtracted advantage makes V identifiable.
        value = nn.Dense(1, name="value")(self._stream(x, "value"))
        advantage = nn.Dense(self.num_actions, name="advantage")(self._stream(x, "advantage"))
        return value + advantage - advantage.mean(axis=-1, keepdims=True)

    def _stream(self, x: jax.Array, name: str) -> jax.Array:
        for index, width in enumerate(self.stream_hidden):
            x = nn.relu(nn.Dense(width, name=f"{name}_hidden_{index}")(x))
        return x
