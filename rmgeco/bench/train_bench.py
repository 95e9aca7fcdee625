"""Training throughput: plain, AS+RS and AS+RS+GECO with DQN and with PQN, the paper's SB3
stack beside them, and deep RL on the Water world in the same run.

The task is the one of the issue and of the paper's Fig. 3: Grid Navigation on the 4x4 map,
10 source contexts of the ``obstacles`` space, 1x1 sectors, the ``paper`` hyperparameters,
15 seeds trained at once (padded to a multiple of the host devices: see
``rmgeco.training.train.run_seeds``; only the real seeds are counted). Each variant is timed
as the jitted training chunks alone (acting, RM, replay and learning included, no
evaluation): compile seconds are the first chunk's lowering and compilation, steps/s the
steady chunks after it. ``benchmarks/sb3_baseline.py`` (the ``sb3-pyg`` extra) runs the same task
with Stable-Baselines3's DQN and a PyG GAT feature extractor, as one process per core that
rmgeco trains on (its host devices), side by side with other seeds, and the ratio is taken in
the same run on that equal hardware (and per core: every row has ``steps_per_s_per_core``).

Water (``water``): the variants of ``rmgeco reproduce water --quick`` at its network widths
(DQN with AS and with AS+CRM, deep HRM), on start state 1's ten tasks in turn, timed the
same way with ``water_seeds`` seeds, so that Water's deep training is read beside Multi-Taxi's
DQN (``ratio_to_dqn``: over the paper DQN's plain GN speed of the same run).

Each variant also gets its arithmetic roof (:mod:`rmgeco.bench.roofline`): XLA's count of
its floating-point operations per env step, the GFLOP/s that its speed means, and the steps/s
it would reach if every operation ran at this machine's dense-matmul peak (measured in the same
run) with nothing else costing anything.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import jax

from rmgeco.algorithms.dqn import PAPER
from rmgeco.algorithms.pqn import PQNConfig
from rmgeco.bench.record import significant
from rmgeco.bench.roofline import matmul_peak_gflops, step_flops
from rmgeco.core.contexts import ContextSet
from rmgeco.core.registry import get_context_space
from rmgeco.experiments.learning import LearningStudy
from rmgeco.experiments.presets import get_preset
from rmgeco.training.setup import make_setup
from rmgeco.training.train import Trainer, seed_keys
from rmgeco.training.train_config import TrainConfig

VARIANTS: dict[str, dict[str, Any]] = {
    "plain": {},
    "AS+RS": {"abstract_state": True, "reward_shaping": True},
    "AS+RS+GECO": {"abstract_state": True, "reward_shaping": True, "geco": True},
}
ALGOS: dict[str, Any] = {"dqn": PAPER, "pqn": PQNConfig()}
WATER_VARIANTS = ("AS", "AS+CRM", "HRM")
"""Water's variants timed: DQN with the RM one-hot, with CRM, and deep HRM."""
"""The algorithms timed: DQN with the paper's hyperparameters, PQN with its defaults."""
SB3_SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "sb3_baseline.py"


@dataclass(frozen=True)
class TrainBenchConfig:
    """Sizes of the training benchmark."""

    steps: int = 20_000
    """Environment steps per seed and variant, after the first (compiling) chunk."""
    chunk: int = 5_000
    """Environment steps per jitted chunk."""
    seeds: int = 15
    """Seeds trained together (the paper's 15)."""
    num_source: int = 10
    """Source contexts of the obstacles space."""
    variants: tuple[str, ...] = tuple(VARIANTS)
    """Which of plain, AS+RS, AS+RS+GECO to time."""
    algos: tuple[str, ...] = tuple(ALGOS)
    """Which algorithms to time: dqn (the paper's DQN; the SB3 ratio is its) and pqn."""
    sb3_steps: int = 3_000
    """Steps of the SB3 baseline (0 skips it; it also needs the sb3-pyg extra)."""
    sb3_threads: int = 1
    """torch threads of the SB3 baseline (1 was its fastest on this 2-core machine)."""
    seed: int = 0
    """Root seed of the contexts and the runs."""
    roofline: bool = True
    """Count each variant's FLOPs per env step and measure the matmul peak (the roof)."""
    water: tuple[str, ...] = WATER_VARIANTS
    """Water variants of ``water --quick`` to time beside (() skips Water)."""
    water_seeds: int = 4
    """Seeds of each Water variant (``water --quick`` trains 4)."""

    def __post_init__(self) -> None:
        for name in ("steps", "chunk", "seeds", "num_source", "water_seeds"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: {getattr(self, name)}; give a positive number")
        if self.steps % self.chunk:
            raise ValueError(f"steps {self.steps} must be a multiple of chunk {self.chunk}")
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown:
            raise ValueError(f"unknown variants {unknown}; allowed: {', '.join(VARIANTS)}")
        unknown = [v for v in self.water if v not in WATER_VARIANTS]
        if unknown:
            raise ValueError(f"unknown water variants {unknown}; allowed: "
                             f"{', '.join(WATER_VARIANTS)}")  # fmt: skip
        unknown = [a for a in self.algos if a not in ALGOS]
        if unknown or not self.algos:
            raise ValueError(f"algos {self.algos}; allowed: one or more of {', '.join(ALGOS)}")


def time_variant(config: TrainBenchConfig, name: str, algo: str = "dqn") -> dict[str, float]:
    """Compile seconds and aggregate env steps/s of one variant's training chunks."""
    contexts = get_context_space("obstacles", "gn").sample(
        "gn", config.num_source, 1, seed=config.seed, resolution=1
    )
    train_config = TrainConfig(
        algo=ALGOS[algo], num_seeds=config.seeds, eval_interval=config.chunk,
        total_steps=config.steps + config.chunk, seed=config.seed, progress=False,
    )  # fmt: skip
    train_config = dataclasses.replace(train_config, **VARIANTS[name])
    return _time_chunks(config, train_config, contexts)


def time_water(config: TrainBenchConfig, name: str) -> dict[str, float]:
    """Like :func:`time_variant`, for one of ``water --quick``'s variants on start state 1."""
    study = get_preset("water", quick_run=True)
    assert isinstance(study, LearningStudy)
    train_config = dataclasses.replace(
        study.train_config(name), num_seeds=config.water_seeds, eval_interval=config.chunk,
        total_steps=config.steps + config.chunk, seed=config.seed, progress=False,
    )  # fmt: skip
    return _time_chunks(config, train_config, study.context_groups()[0])


def _time_chunks(config: TrainBenchConfig, train_config: TrainConfig,
                 contexts: ContextSet) -> dict[str, float]:  # fmt: skip
    setup, source, _ = make_setup(train_config, contexts, ("source",))
    trainer = Trainer(setup, source)
    state = trainer.init(seed_keys(train_config))
    began = time.perf_counter()
    compiled = trainer.compile_chunk(state)
    compile_seconds = time.perf_counter() - began
    state, stats = compiled(state)
    jax.block_until_ready(stats)
    began = time.perf_counter()
    for _ in range(config.steps // config.chunk):
        state, stats = compiled(state)
    jax.block_until_ready(stats)
    seconds = time.perf_counter() - began
    result = {
        "steps_per_s": config.steps * train_config.num_seeds / seconds,
        "compile_seconds": compile_seconds,
        "run_seeds": trainer.num_run_seeds,
    }
    if config.roofline:
        result |= step_flops(setup, source)
        result["gflops_per_s"] = result["flops_per_step"] * result["steps_per_s"] / 1e9
    return result


def sb3_baseline(config: TrainBenchConfig, processes: int) -> dict[str, Any]:
    """The SB3 + PyG baseline on the hardware rmgeco used: ``processes`` runs at once (one
    per host device, i.e. per core rmgeco trains on), seeds ``seed``, ``seed + 1``, ...; or
    why there is none. ``steps_per_s`` is their sum (they run side by side, each timing its
    own training), ``steps_per_s_per_core`` its share of one."""
    if config.sb3_steps == 0:
        return {"skipped": "sb3_steps=0"}
    if not SB3_SCRIPT.exists():
        return {"skipped": f"{SB3_SCRIPT} not found (it ships with the repository)"}
    runs = [subprocess.Popen([sys.executable, str(SB3_SCRIPT), "--steps", str(config.sb3_steps),
                              "--json", "--threads", str(config.sb3_threads), "--seed",
                              str(config.seed + k)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
            for k in range(processes)]  # fmt: skip
    results = []
    for run in runs:
        out, err = run.communicate()
        if run.returncode:
            last = (err.strip().splitlines() or ["no output"])[-1]
            return {"skipped": f"the SB3 baseline failed: {last}"}
        results.append(json.loads(out[out.find("{") :]))
    total = sum(r["steps_per_s"] for r in results)
    return {**results[0], "processes": processes, "steps_per_s": total,
            "steps_per_s_per_core": total / processes,
            "steps_per_s_per_process": [r["steps_per_s"] for r in results]}  # fmt: skip


def run_train_bench(config: TrainBenchConfig) -> dict[str, Any]:
    """Every algorithm's variants, then the SB3 baseline and the ratios, as one JSON-ready
    dict: ``variants`` (DQN's, as before PQN was timed beside it) and ``pqn`` (with
    ``ratio_to_dqn``, the same variant's DQN speed in this run)."""
    timed = {algo: {name: time_variant(config, name, algo) for name in config.variants}
             for algo in config.algos}  # fmt: skip
    water = {name: time_water(config, name) for name in config.water}
    peak = matmul_peak_gflops() if config.roofline else None
    if peak is not None:
        for result in (r for rows in (*timed.values(), water) for r in rows.values()):
            result["roof_steps_per_s"] = peak * 1e9 / result["flops_per_step"]
    cores = jax.local_device_count()  # rmgeco's seeds run over one host device per core
    sb3 = sb3_baseline(config, cores)
    for result in (r for rows in (*timed.values(), water) for r in rows.values()):
        result["steps_per_s_per_core"] = result["steps_per_s"] / cores
    if "steps_per_s" in sb3:  # equal hardware: SB3 on as many cores, one process each
        for result in timed.get("dqn", {}).values():
            result["ratio_to_sb3"] = result["steps_per_s"] / sb3["steps_per_s"]
    for name, result in timed.get("pqn", {}).items():
        if "dqn" in timed:
            result["ratio_to_dqn"] = result["steps_per_s"] / timed["dqn"][name]["steps_per_s"]
    plain = timed.get("dqn", {}).get("plain")
    for result in water.values():
        if plain is not None:
            result["ratio_to_dqn"] = result["steps_per_s"] / plain["steps_per_s"]
    return {
        "variants": timed.get("dqn", {}),
        "pqn": timed.get("pqn", {}),
        "water": water,
        "sb3": sb3,
        "matmul_peak_gflops": peak,
        "devices": jax.local_device_count(),
        "backend": jax.default_backend(),
        "jax_version": jax.__version__,
        "config": asdict(config),
        "dqn": dataclasses.asdict(PAPER),
        "pqn_config": dataclasses.asdict(ALGOS["pqn"]),
    }


def _ratio(value: float) -> str:
    """One decimal from 1 up, two significant digits below (Water's 0.082 of GN's speed)."""
    return f"{value:.1f}" if value >= 1 else f"{value:.2g}"


def format_table(result: dict[str, Any]) -> str:
    """The result as a Markdown table (what ``rmgeco bench train`` prints and records): each
    algorithm's variants, then the SB3 baseline, the matmul peak, and what the ratios compare."""
    config = result["config"]
    lines = [
        f"GN 4x4, {config['num_source']} obstacles contexts, 1x1 RM, {config['seeds']} seeds "
        f"over {result['devices']} host devices; DQN with the paper's hyperparameters, PQN "
        f"with its defaults; {config['steps']:,} steps per seed after a compiling chunk, "
        "the training chunks alone (acting, RM, replay, learning; no evaluation).",
        "",
    ]
    lines += ["| agent | env steps/s | per core | compile s | x SB3 + PyG | x DQN | MFLOP / step "
             "| GFLOP/s | roof steps/s |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    # In VARIANTS' order, whatever the order of the keys (a record's JSON sorts them).
    rows = [(f"{algo.upper()} {name}", result[key][name]) for algo, key in (("dqn", "variants"),
            ("pqn", "pqn")) for name in VARIANTS if name in result.get(key, {})]  # fmt: skip
    rows += [(f"Water {'deep HRM' if name == 'HRM' else f'DQN {name}'}", result["water"][name])
             for name in WATER_VARIANTS if name in result.get("water", {})]  # fmt: skip
    for name, row in rows:
        ratio = f"{row['ratio_to_sb3']:,.0f}" if "ratio_to_sb3" in row else "-"
        to_dqn = _ratio(row["ratio_to_dqn"]) if "ratio_to_dqn" in row else "-"
        roof = ["-", "-", "-"]
        if "roof_steps_per_s" in row:
            roof = [f"{row['flops_per_step'] / 1e6:.2f}", significant(row["gflops_per_s"]),
                    significant(row["roof_steps_per_s"])]  # fmt: skip
        lines.append(f"| {name} | {significant(row['steps_per_s'])} | "
                     f"{significant(row['steps_per_s_per_core'])} | "
                     f"{row['compile_seconds']:.1f} | {ratio} | {to_dqn} | {' | '.join(roof)} |")  # fmt: skip
    sb3 = result["sb3"]
    if "steps_per_s" in sb3:
        lines.append(f"| SB3 DQN + PyG GAT (AS+RS+GECO) | {significant(sb3['steps_per_s'])} | "
                     f"{significant(sb3['steps_per_s_per_core'])} | - | 1 | - | - | - | - |")  # fmt: skip
        lines += ["", f"x SB3 + PyG is on equal hardware: the baseline ran as {sb3['processes']} "
                  "processes side by side, one per core rmgeco used."]  # fmt: skip
    else:
        lines += ["", f"SB3 baseline: {sb3['skipped']}."]
    if result.get("water"):
        lines += ["", f"Water rows: `rmgeco reproduce water --quick`'s networks (DQN 2 x 128, "
                  f"streams of 32; HRM's controller 2 x 64), {config['water_seeds']} seeds on "
                  "start state 1's ten tasks in turn, timed the same way; x DQN: over the "
                  "paper DQN's plain GN speed above."]  # fmt: skip
    if result.get("matmul_peak_gflops"):
        lines += ["", "Roof: the steps/s at the dense-matmul peak (1024^2 float32 matmuls on "
                  f"every device at once) of {significant(result['matmul_peak_gflops'])} "
                  "GFLOP/s, measured in this run, with nothing else costing anything."]  # fmt: skip
    return "\n".join(lines)
