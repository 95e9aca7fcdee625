"""The arithmetic size of a learning study (``rmgeco bench study``): XLA's floating-point count
of one env step of each variant (acting and its share of the updates, one seed, as
:func:`rmgeco.bench.roofline.step_flops` counts it), times the seeds and steps; and the wall
times that count projects at this machine's matmul peak and at a stated GPU rate.

A projection is a lower bound: it assumes every operation runs at the rate given and that
nothing else costs (memory traffic, small arrays, the environment). It sizes a protocol
before running it (the published Water one is GPU-sized), it does not time one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import jax

from rmgeco.bench.record import significant
from rmgeco.bench.roofline import matmul_peak_gflops, step_flops
from rmgeco.experiments.learning import LearningStudy
from rmgeco.experiments.presets import get_preset
from rmgeco.training.setup import make_setup


@dataclass(frozen=True)
class StudyFlopsConfig:
    """What to size."""

    preset: str = "water"
    """A learning-study preset (``rmgeco reproduce --help`` lists them)."""
    quick: bool = False
    """Its ``--quick`` form instead."""
    gpu_tflops: float = 50.0
    """The float32 rate assumed for one GPU, TFLOP/s (an H100's dense float32 peak is 67;
    a sustained rate is lower)."""


def study_of(config: StudyFlopsConfig) -> LearningStudy:
    """The named preset, which must be a learning study."""
    study = get_preset(config.preset, config.quick)
    if not isinstance(study, LearningStudy):
        raise ValueError(f"preset {config.preset!r} is a transfer experiment; bench study "
                         "sizes learning studies (office-crm, office, office-single, craft, "
                         "craft-single, water, water-single)")  # fmt: skip
    return study


def run_study_flops(config: StudyFlopsConfig) -> dict[str, Any]:
    """Per variant, in the study's order: FLOPs per env step of one seed and in all; the
    projections in seconds."""
    if config.gpu_tflops <= 0:
        raise ValueError(f"gpu_tflops={config.gpu_tflops}: a positive rate in TFLOP/s")
    study = study_of(config)
    contexts = study.context_groups()[0]  # every group pads alike: one stands for all
    cpu_peak = matmul_peak_gflops()
    variants = []  # a list: a record's JSON sorts the keys of a dict, not a list's order
    for variant in study.variants:
        train = study.train_config(variant)
        setup, arrays, _ = make_setup(train, contexts, ("source",))
        per_step = step_flops(setup, arrays)["flops_per_step"]
        total = per_step * train.num_seeds * train.total_steps
        variants.append({"variant": variant, "flops_per_step": per_step, "total_flops": total,
                         "cpu_seconds": total / (cpu_peak * 1e9),
                         "gpu_seconds": total / (config.gpu_tflops * 1e12)})  # fmt: skip
    return {"config": asdict(config), "variants": variants, "cpu_peak_gflops": cpu_peak,
            "seeds": study.train.num_seeds, "total_steps": study.train.total_steps,
            "devices": jax.local_device_count(), "backend": jax.default_backend()}  # fmt: skip


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h" if seconds < 172_800 else f"{seconds / 86_400:.1f} days"


def format_study_table(result: dict[str, Any]) -> str:
    """The result as a Markdown table (what ``rmgeco bench study`` prints and records)."""
    config = result["config"]
    name = config["preset"] + (" --quick" if config["quick"] else "")
    lines = [f"`{name}`: {result['seeds']} seeds x {result['total_steps']:,} steps per variant; "
             f"FLOPs counted by XLA for one seed's env step (acting and its share of the "
             f"updates). Projections: the count at this machine's float32 matmul peak "
             f"({result['cpu_peak_gflops']:.0f} GFLOP/s over {result['devices']} devices) and "
             f"at {config['gpu_tflops']:g} TFLOP/s for one GPU: lower bounds, not timings.",
             "", "| variant | FLOPs per env step | FLOPs in all | this CPU, at peak | one GPU |",
             "|---|---:|---:|---:|---:|"]  # fmt: skip
    for row in result["variants"]:
        lines.append(f"| {row['variant']} | {significant(row['flops_per_step'])} | "
                     f"{row['total_flops']:.2e} | {_duration(row['cpu_seconds'])} | "
                     f"{_duration(row['gpu_seconds'])} |")  # fmt: skip
    cpu = sum(r["cpu_seconds"] for r in result["variants"])
    gpu = sum(r["gpu_seconds"] for r in result["variants"])
    lines += ["", f"All variants: {_duration(cpu)} on this CPU at peak, {_duration(gpu)} on "
              "one GPU at the rate assumed."]  # fmt: skip
    return "\n".join(lines)
