"""The arithmetic roof of training throughput: floating-point work per env step, and the peak.

A training step's floating-point operations are counted by XLA (``cost_analysis`` of the
compiled acting step and DQN update of one seed); this machine's peak is a large dense
float32 matmul on every local device at once. ``peak / flops per step`` is then an upper
bound on env steps/s that no implementation of the same computation can pass on this
machine: it assumes every operation runs at the speed of a 1024 x 1024 matmul, and that
nothing else (memory traffic, control, small-array overheads) costs anything.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from rmgeco.prng_cpu import unroll_threefry_on_cpu
from rmgeco.training.setup import ContextArrays, Setup
from rmgeco.training.train import ChunkStats, env_step, init_state, learn


def compiled_flops(fn: Callable[..., Any], *args: Any) -> float:
    """XLA's floating-point operation count of ``jit(fn)`` compiled for ``args`` (arrays or
    ``jax.ShapeDtypeStruct``)."""
    cost: Any = jax.jit(fn).lower(*args).compile().cost_analysis()
    cost = cost[0] if isinstance(cost, list) else cost
    return float((cost or {}).get("flops", 0.0))


def step_flops(setup: Setup, contexts: ContextArrays) -> dict[str, float]:
    """FLOPs of one seed's acting step and update, and per env step (``acting / envs +
    update / update_period``: DQN updates every ``train_interval`` steps, PQN once per
    rollout of ``num_envs`` envs; episode starts are left out, they cost a few per cent)."""
    unroll_threefry_on_cpu()  # as the Trainer compiles them (XLA counts a loop body once)
    state = jax.eval_shape(lambda key: init_state(setup, contexts, key), jax.random.key(0))
    stats = jax.eval_shape(ChunkStats.zeros)
    acting = compiled_flops(lambda s, st: env_step(setup, contexts, s, st), state, stats)
    update = compiled_flops(lambda s, st: learn(setup, contexts, s, st), state, stats)
    per_iteration = setup.algorithm.num_envs or 1  # env steps of one acting step
    period = update_period(setup)
    per_step = acting / per_iteration + update / period
    return {"acting_flops": acting, "update_flops": update, "flops_per_step": per_step}


def update_period(setup: Setup, limit: int = 1_000_000) -> int:
    """Env steps between updates once updates have begun: the gap between the first two
    update steps (multiples of the env steps per acting step; DQN: train_interval, whatever
    its learning_starts; PQN: its rollout's size)."""
    per_iteration = setup.algorithm.num_envs or 1
    found: list[int] = []
    for step in range(per_iteration, limit, per_iteration):
        if bool(setup.algorithm.is_update_step(jnp.int32(step))):
            found.append(step)
            if len(found) == 2:
                return found[1] - found[0]
    raise ValueError(f"the algorithm does not update twice within {limit:,} steps")


def matmul_peak_gflops(size: int = 1024, repeats: int = 10) -> float:
    """GFLOP/s of ``size x size`` float32 matmuls, one per local device, all at once (the
    best of ``repeats``)."""
    devices = jax.local_devices()
    sharding = NamedSharding(Mesh(np.array(devices), ("d",)), PartitionSpec("d"))
    x = jax.device_put(jnp.full((len(devices), size, size), 1.0 / size, jnp.float32), sharding)
    square = jax.jit(lambda a: a @ a, out_shardings=sharding)
    jax.block_until_ready(square(x))
    best = float("inf")
    for _ in range(repeats):
        began = time.perf_counter()
        jax.block_until_ready(square(x))
        best = min(best, time.perf_counter() - began)
    return 2.0 * size**3 * len(devices) / best / 1e9
