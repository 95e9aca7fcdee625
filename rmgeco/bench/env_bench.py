"""Throughput of the Multi-Taxi environment: batched, single and through the Gymnasium adapter.

All three use the Grid Navigation options of the paper (the 4x4 map, pickup only, one
passenger, max_steps 100), random actions and automatic resets.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import jax
import numpy as np

from rmgeco.env import AutoReset, EnvParams, MultiTaxi, make_env

GRID_NAVIGATION: dict[str, Any] = {
    "domain_map": "SMALL_4X4_RMGECO",
    "pickup_only": True,
    "max_steps": 100,
}
ORIGINAL_STEPS_PER_S = 25_000
"""The original environment (one env, Python), as measured on this machine before rmgeco."""


@dataclass(frozen=True)
class EnvBenchConfig:
    """Sizes of the environment benchmark."""

    batch_size: int = 4096
    """Environments stepped together in the batched measurement."""
    batched_steps: int = 500
    """Scan length of the batched measurement (steps per environment)."""
    single_steps: int = 200_000
    """Scan length of the single-environment measurement."""
    gymnasium_steps: int = 20_000
    """Python-loop steps through the Gymnasium adapter."""
    repeats: int = 3
    """Timed repetitions of each measurement; the best is reported."""
    seed: int = 0
    """PRNG seed."""


def _rollout(env: AutoReset, params: EnvParams, num_envs: int, num_steps: int):
    """A jittable function of a key: ``num_steps`` random-action steps of ``num_envs`` envs."""
    step = jax.vmap(env.step, in_axes=(0, 0, 0, None))
    reset = jax.vmap(env.reset, in_axes=(0, None))

    def run(key: jax.Array) -> jax.Array:
        _, state = reset(jax.random.split(key, num_envs), params)

        def body(state, step_key):
            action_key, env_key = jax.random.split(step_key)
            actions = jax.random.randint(action_key, (num_envs, 1), 0, env.num_actions)
            _, state, reward, *_ = step(jax.random.split(env_key, num_envs), state, actions, params)
            return state, reward.sum()

        _, rewards = jax.lax.scan(body, state, jax.random.split(key, num_steps))
        return rewards.sum()

    return run


def _best_time(fn, args_for_repeat, repeats: int) -> float:
    jax.block_until_ready(fn(args_for_repeat(0)))  # compile and warm up
    times = []
    for r in range(repeats):
        args = args_for_repeat(r + 1)
        start = time.perf_counter()
        jax.block_until_ready(fn(args))
        times.append(time.perf_counter() - start)
    return min(times)


def batched_steps_per_s(env: MultiTaxi, params: EnvParams, config: EnvBenchConfig) -> float:
    """Steps/s of a batch split over every host device (``pmap``), one jitted scan each."""
    devices = jax.local_device_count()
    per_device = config.batch_size // devices
    run = jax.pmap(_rollout(AutoReset(env), params, per_device, config.batched_steps))

    def keys(r: int) -> jax.Array:
        return jax.random.split(jax.random.key(config.seed + r), devices)

    seconds = _best_time(run, keys, config.repeats)
    return per_device * devices * config.batched_steps / seconds


def single_steps_per_s(env: MultiTaxi, params: EnvParams, config: EnvBenchConfig) -> float:
    """Steps/s of one environment in a jitted scan."""
    run = jax.jit(_rollout(AutoReset(env), params, 1, config.single_steps))
    seconds = _best_time(run, lambda r: jax.random.key(config.seed + r), config.repeats)
    return config.single_steps / seconds


def gymnasium_steps_per_s(config: EnvBenchConfig) -> float:
    """Steps/s of the Gymnasium adapter in a plain Python loop (reset when an episode ends)."""
    import gymnasium

    env = gymnasium.make("rmgeco/MultiTaxi-v0", disable_env_checker=True, **GRID_NAVIGATION)
    env.reset(seed=config.seed)
    env.action_space.seed(config.seed)
    actions = [env.action_space.sample() for _ in range(config.gymnasium_steps)]
    for action in actions[:200]:  # warm up the jitted step
        env.step(action)
    best = np.inf
    for _ in range(config.repeats):
        env.reset(seed=config.seed)
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        best = min(best, time.perf_counter() - start)
    return config.gymnasium_steps / best


def run_env_bench(config: EnvBenchConfig) -> dict[str, Any]:
    """Every measurement, as one JSON-ready dict."""
    env, params = make_env(**GRID_NAVIGATION)
    return {
        "batched_steps_per_s": round(batched_steps_per_s(env, params, config)),
        "single_steps_per_s": round(single_steps_per_s(env, params, config)),
        "gymnasium_steps_per_s": round(gymnasium_steps_per_s(config)),
        "original_reference_steps_per_s": ORIGINAL_STEPS_PER_S,
        "devices": jax.local_device_count(),
        "backend": jax.default_backend(),
        "jax_version": jax.__version__,
        "config": asdict(config),
        "options": GRID_NAVIGATION,
    }


def check_sizes(config: EnvBenchConfig) -> None:
    for name in ("batch_size", "batched_steps", "single_steps", "gymnasium_steps", "repeats"):
        value = getattr(config, name)
        if value < 1:
            raise ValueError(f"{name}: {value}; give a positive number")
    if config.batch_size % jax.local_device_count():
        raise ValueError(
            f"batch_size: {config.batch_size} does not split over {jax.local_device_count()} devices"
        )
