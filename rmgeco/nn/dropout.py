"""Dropout whose mask comes from a counter hash instead of threefry.

``nn.Dropout`` draws one threefry number per element. On this project's CPU that costs about
60-70 us per call for a GNN bank's 5,760 activations, and under ``vmap`` over seeds it grows
with the seeds: the paper's two between-layer dropouts were the largest single part of a
GECO update. :class:`HashDropout` takes two 32-bit seeds from the ``"dropout"`` rng's raw key
bits (no threefry round at all) and hashes the element index with MurmurHash3's 32-bit
finaliser (a bijection with full avalanche) keyed by two seeds, so every element's keep bit is a
Bernoulli(1 - rate) draw. The distribution and the ``1 / (1 - rate)`` scaling are
``nn.Dropout``'s; the random stream is different.
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp

_GOLDEN = 0x9E3779B9  # odd: seed * golden spreads nearby seeds over the 32-bit range


def fmix32(x: jax.Array) -> jax.Array:
    """MurmurHash3's finaliser on uint32: a bijection whose output bits each depend on
    every input bit."""
    x = x ^ (x >> 16)
    x = x * jnp.uint32(0x85EBCA6B)
    x = x ^ (x >> 13)
    x = x * jnp.uint32(0xC2B2AE35)
    return x ^ (x >> 16)


def hash_bits(key: jax.Array, shape: tuple[int, ...]) -> jax.Array:
    """uint32 ``shape`` pseudo-random bits from ``key`` (a typed PRNG key)."""
    data = jax.random.key_data(key).reshape(-1).astype(jnp.uint32)
    # Two independent seeds, two rounds: with one XOR'd seed, the masks of two seeds that
    # differ in low bits would be permutations of each other.
    first, second = fmix32(data[0] ^ jnp.uint32(_GOLDEN)), fmix32(data[-1] + jnp.uint32(_GOLDEN))
    size = 1
    for n in shape:
        size *= n
    counter = jax.lax.iota(jnp.uint32, size).reshape(shape)
    return fmix32(fmix32(counter ^ first) ^ second)


class HashDropout(nn.Module):
    """``nn.Dropout``'s semantics (keep with probability ``1 - rate``, scale by
    ``1 / (1 - rate)``, identity when ``deterministic``) with a counter-hash mask."""

    rate: float
    rng_collection: str = "dropout"

    @nn.compact
    def __call__(self, x: jax.Array, deterministic: bool = True) -> jax.Array:
        if deterministic or self.rate == 0.0:
            return x
        if self.rate >= 1.0:
            return jnp.zeros_like(x)
        threshold = jnp.uint32(min(int(self.rate * 2**32), 2**32 - 1))
        keep = hash_bits(self.make_rng(self.rng_collection), x.shape) >= threshold
        return jnp.where(keep, x / (1.0 - self.rate), 0.0)
