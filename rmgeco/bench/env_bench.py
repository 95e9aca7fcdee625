"""Throughput of an environment: batched, single and through the Gymnasium adapter.

``env="taxi"`` (the default) measures Multi-Taxi with the Grid Navigation options of the paper
(the 4x4 map, pickup only, one passenger, max_steps 100); ``env="office"`` the Office world
of the published map (max_steps 1000); ``env="craft"`` the Craft world on map 1 (41 x 41,
max_steps 1000); ``env="water"`` the Water world from start state 1 (max_steps 600). All
three measurements use random actions and automatic resets, the same way for every world.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any, Literal

import jax
import numpy as np

from rmgeco.bench.record import significant
from rmgeco.envs.craft import Craft, make_craft
from rmgeco.envs.office import Office, make_office
from rmgeco.envs.taxi import AutoReset, MultiTaxi, make_env
from rmgeco.envs.water import Water, make_water

GRID_NAVIGATION: dict[str, Any] = {
    "domain_map": "SMALL_4X4_RMGECO",
    "pickup_only": True,
    "max_steps": 100,
}
OFFICE: dict[str, Any] = {"max_steps": 1000}
CRAFT: dict[str, Any] = {"map": 1, "max_steps": 1000}
WATER: dict[str, Any] = {"map": 1, "max_steps": 600}
OPTIONS = {"taxi": GRID_NAVIGATION, "office": OFFICE, "craft": CRAFT, "water": WATER}
"""Each world's options, as its Gymnasium adapter takes them."""
WORLDS = {"taxi": "Multi-Taxi, Grid Navigation on the 4x4 map (pickup only, 100 steps)",
          "office": "Office, the published map (1000 steps)",
          "craft": "Craft, map 1 (41 x 41, 1000 steps)",
          "water": "Water, start state 1 (12 balls, 600 steps)"}  # fmt: skip
ORIGINAL_QUOTED: dict[str, Any] = {
    "steps_per_s_low": 3_300,
    "steps_per_s_high": 24_600,
    "what": "the original Multi-Taxi 0.5.0 environment, one env stepped in a Python loop",
    "where": "this project's 2-core development CPU, on two days before rmgeco (its speed "
    "moves several-fold between days)",
    "measured_in_this_run": False,
}
"""A quoted figure, not a measurement of this run (none exists for Office): a ratio to it
compares two days, and can be several-fold off."""
GYMNASIUM_IDS = {"taxi": "rmgeco/MultiTaxi-v0", "office": "rmgeco/Office-v0",
                 "craft": "rmgeco/Craft-v0", "water": "rmgeco/Water-v0"}  # fmt: skip
BenchedEnv = MultiTaxi | Office | Craft | Water


@dataclass(frozen=True)
class EnvBenchConfig:
    """Sizes of the environment benchmark."""

    env: Literal["taxi", "office", "craft", "water"] = "taxi"
    """World to measure: Multi-Taxi (Grid Navigation options), Office (published map), Craft
    (map 1) or Water (start state 1)."""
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


@dataclass(frozen=True)
class ResetOnDone:
    """Same-step automatic reset of any :class:`Environment` whose steps draw no randomness
    (the reset reuses the step's key), as :class:`rmgeco.envs.taxi.AutoReset` does for Multi-Taxi."""

    env: Any

    @property
    def num_actions(self) -> int:
        return self.env.num_actions

    def reset(self, key: jax.Array, params: Any) -> tuple[Any, Any]:
        return self.env.reset(key, params)

    def step(self, key: jax.Array, state: Any, action: jax.Array, params: Any):
        obs, state, reward, terminated, truncated, info = self.env.step(key, state, action, params)
        new_obs, new_state = self.env.reset(key, params)
        done = terminated | truncated
        pick = lambda fresh, old: jax.lax.select(done, fresh, old)  # noqa: E731
        obs, state = jax.tree.map(pick, new_obs, obs), jax.tree.map(pick, new_state, state)
        return obs, state, reward, terminated, truncated, info


def _auto_reset(env: BenchedEnv) -> Any:
    """The env with automatic resets, and the shape of one env's action (Multi-Taxi takes
    one action per taxi)."""
    return (AutoReset(env), (1,)) if isinstance(env, MultiTaxi) else (ResetOnDone(env), ())


def _rollout(env: BenchedEnv, params: Any, num_envs: int, num_steps: int):
    """A jittable function of a key: ``num_steps`` random-action steps of ``num_envs`` envs."""
    env, action_shape = _auto_reset(env)
    step = jax.vmap(env.step, in_axes=(0, 0, 0, None))
    reset = jax.vmap(env.reset, in_axes=(0, None))

    def run(key: jax.Array) -> tuple[jax.Array, Any]:
        _, state = reset(jax.random.split(key, num_envs), params)

        def body(state, step_key):
            action_key, env_key = jax.random.split(step_key)
            shape = (num_envs, *action_shape)
            actions = jax.random.randint(action_key, shape, 0, env.num_actions)
            _, state, reward, *_ = step(jax.random.split(env_key, num_envs), state, actions, params)
            return state, reward.sum()

        state, rewards = jax.lax.scan(body, state, jax.random.split(key, num_steps))
        # The final state too: Office's reward is a constant, and XLA drops the steps of a
        # scan whose results nothing reads.
        return rewards.sum(), state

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


def batched_steps_per_s(env: BenchedEnv, params: Any, config: EnvBenchConfig) -> float:
    """Steps/s of a batch split over every host device (``pmap``), one jitted scan each."""
    devices = jax.local_device_count()
    per_device = config.batch_size // devices
    run = jax.pmap(_rollout(env, params, per_device, config.batched_steps))

    def keys(r: int) -> jax.Array:
        return jax.random.split(jax.random.key(config.seed + r), devices)

    seconds = _best_time(run, keys, config.repeats)
    return per_device * devices * config.batched_steps / seconds


def single_steps_per_s(env: BenchedEnv, params: Any, config: EnvBenchConfig) -> float:
    """Steps/s of one environment in a jitted scan."""
    run = jax.jit(_rollout(env, params, 1, config.single_steps))
    seconds = _best_time(run, lambda r: jax.random.key(config.seed + r), config.repeats)
    return config.single_steps / seconds


def gymnasium_steps_per_s(config: EnvBenchConfig) -> float:
    """Steps/s of the Gymnasium adapter in a plain Python loop (reset when an episode ends)."""
    import gymnasium

    options = OPTIONS[config.env]
    env = gymnasium.make(GYMNASIUM_IDS[config.env], disable_env_checker=True, **options)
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
    """Every measurement of this run, their same-run ratios, and (Multi-Taxi) the original's
    quoted figure, marked as not measured here (:data:`ORIGINAL_QUOTED`; None for the others),
    as one JSON-ready dict."""
    env: BenchedEnv
    params: Any
    if config.env == "taxi":
        env, params = make_env(**GRID_NAVIGATION)
    elif config.env == "office":
        env, params = make_office(**OFFICE)
    elif config.env == "craft":
        env, params = make_craft(CRAFT["map"], CRAFT["max_steps"])
    else:
        env, params = make_water(WATER["map"], WATER["max_steps"])
    batched = round(batched_steps_per_s(env, params, config))
    single = round(single_steps_per_s(env, params, config))
    gymnasium = round(gymnasium_steps_per_s(config))
    return {
        "batched_steps_per_s": batched,
        "single_steps_per_s": single,
        "gymnasium_steps_per_s": gymnasium,
        "batched_over_single": round(batched / single, 1),
        "single_over_gymnasium": round(single / gymnasium, 1),
        "original_quoted": ORIGINAL_QUOTED if config.env == "taxi" else None,
        "devices": jax.local_device_count(),
        "backend": jax.default_backend(),
        "jax_version": jax.__version__,
        "config": asdict(config),
        "options": OPTIONS[config.env],
    }


def format_env_table(result: dict[str, Any]) -> str:
    """The result as a Markdown table (what ``rmgeco bench env`` prints and records), its
    same-run ratios, and the original's quoted figure as a quote."""
    config, devices = result["config"], result["devices"]
    gymnasium_id = GYMNASIUM_IDS[config.get("env", "taxi")]
    rows = [
        ("batched", result["batched_steps_per_s"],
         f"{config['batch_size']:,} envs, one jitted `lax.scan`, split over {devices} XLA host "
         "devices"),
        ("one env", result["single_steps_per_s"], "one env, a jitted `lax.scan`"),
        ("Gymnasium adapter", result["gymnasium_steps_per_s"],
         f'`gymnasium.make("{gymnasium_id}")`, one step per Python call'),
    ]  # fmt: skip
    world = WORLDS[config.get("env", "taxi")]
    lines = [f"{world}: random actions, automatic resets; the best of {config['repeats']} runs.",
             "", "| measurement | steps/s | what |", "|---|---:|---|"]  # fmt: skip
    lines += [f"| {name} | {significant(value)} | {what} |" for name, value, what in rows]
    lines += ["", f"Same run: batched {result['batched_over_single']:,}x one env; one env "
              f"{result['single_over_gymnasium']:,}x the Gymnasium adapter."]  # fmt: skip
    quoted = result["original_quoted"]
    if quoted is not None:
        lines += ["", f"Quoted, not measured in this run: {quoted['what']}, "
                  f"{quoted['steps_per_s_low']:,}-{quoted['steps_per_s_high']:,} steps/s on "
                  f"{quoted['where']}; a ratio to it compares two days."]  # fmt: skip
    return "\n".join(lines)


def check_sizes(config: EnvBenchConfig) -> None:
    for name in ("batch_size", "batched_steps", "single_steps", "gymnasium_steps", "repeats"):
        value = getattr(config, name)
        if value < 1:
            raise ValueError(f"{name}: {value}; give a positive number")
    if config.batch_size % jax.local_device_count():
        raise ValueError(
            f"batch_size: {config.batch_size} does not split over {jax.local_device_count()} devices"
        )
