"""Where a study's runs go: :class:`ExecutorOptions` (``--executor local|ray`` and the Ray
options); :func:`rmgeco.experiments.transfer_protocol.make_executor` makes the executor."""

from __future__ import annotations

from dataclasses import dataclass, fields

from rmgeco.experiments.executors import ExecutorName


@dataclass(frozen=True)
class ExecutorOptions:
    """Where the study's runs go (none of this changes results, so none of it is part of the
    study's config or its hash)."""

    executor: ExecutorName = "local"
    """local: one run after another in this process; ray: runs as Ray tasks, as many at once
    as the cluster holds (the ray extra)."""
    ray_address: str | None = None
    """An existing Ray cluster (e.g. ray://head:10001 or auto); default $RAY_ADDRESS, else a
    local cluster is started for the study and stopped after it."""
    ray_cpus: int | None = None
    """CPUs of the local cluster started (default: all of this machine's)."""
    unit_cpus: float = 1.0
    """CPUs each run reserves on the cluster."""
    unit_gpus: float = 0.0
    """GPUs each run reserves (fractions share a GPU; JAX then preallocates no memory)."""
    unit_retries: int = 3
    """How often a run whose worker died (killed, node lost) is started again."""

    def __post_init__(self) -> None:
        if self.executor not in ("local", "ray"):
            raise ValueError(f"--executor {self.executor!r}: choose local or ray")
        if self.executor == "local":
            given = [f"--{f.name.replace('_', '-')}" for f in fields(self)
                     if f.name != "executor" and getattr(self, f.name) != f.default]  # fmt: skip
            if given:
                raise ValueError(f"{', '.join(given)}: for --executor ray (the executor is local)")
        if self.ray_cpus is not None and self.ray_cpus < 1:
            raise ValueError(f"--ray-cpus {self.ray_cpus}: must be at least 1")
        if not self.unit_cpus > 0:
            raise ValueError(f"--unit-cpus {self.unit_cpus}: must be above 0")
        if not self.unit_gpus >= 0:
            raise ValueError(f"--unit-gpus {self.unit_gpus}: must be 0 or more")
        if self.unit_retries < 0:
            raise ValueError(f"--unit-retries {self.unit_retries}: must be 0 or more")
