"""Where a study's units run: in this process (``local``, the default) or as Ray tasks
(``ray``, :mod:`rmgeco.experiments.ray_executor`).

An executor gets the units still to do, runs each with :func:`~rmgeco.experiments.protocol.
run_unit` (which saves it to the store: the store stays the one source of truth) and reports
one line per finished unit with the study's ETA (:class:`StudyProgress`). Every unit is a pure
function of its seeds, so the executor changes when and where units run, never their results.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Literal, Protocol

from rmgeco.agents.setup import Shapes
from rmgeco.experiments.config import ExperimentConfig
from rmgeco.experiments.programs import Programs
from rmgeco.experiments.store import ResultsStore

if TYPE_CHECKING:
    from rmgeco.experiments.protocol import Unit

ExecutorName = Literal["local", "ray"]


def duration(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``1 h 02 min``."""
    seconds = max(0, round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


@dataclass
class StudyProgress:
    """Counts the study's finished units and reports each with the ETA of the rest.

    The ETA is the time so far divided by the units finished, times the units left: it holds
    for units running one after another and for many at once alike."""

    total: int
    report: Callable[[str], None] = print
    clock: Callable[[], float] = time.perf_counter
    finished: int = 0
    began: float = field(init=False)

    def __post_init__(self) -> None:
        self.began = self.clock()

    def eta(self) -> float:
        """Seconds until every unit is done, at the pace so far (0 once all are)."""
        if not self.finished:
            return float("nan")
        return (self.clock() - self.began) / self.finished * (self.total - self.finished)

    def starting(self, unit: str) -> None:
        """A unit begins here (the local executor: its training progress bar follows)."""
        self.report(f"[{self.finished + 1}/{self.total}] {unit}")

    def done(self, unit: str, wall: float) -> None:
        """A unit was saved to the store after ``wall`` seconds of running."""
        self.finished += 1
        left = self.total - self.finished
        rest = f"{left} to go, ETA {duration(self.eta())}" if left else "study done"
        self.report(f"[{self.finished}/{self.total}] done {unit} in {duration(wall)}; {rest}")


class Executor(Protocol):
    """Runs a study's units (transfers after their sources) and reports each when done."""

    def run(
        self, config: ExperimentConfig, store: ResultsStore, units: Sequence[Unit],
        shapes: dict[str, Shapes], events: Path | None, progress: StudyProgress,
    ) -> None: ...  # fmt: skip


@dataclass
class LocalExecutor:
    """Every unit in this process, one after another, in plan order (a transfer right after
    its source); units share compiled programs through ``programs`` unless ``share`` is off."""

    programs: Programs | None = None
    share: bool = True

    def run(
        self, config: ExperimentConfig, store: ResultsStore, units: Sequence[Unit],
        shapes: dict[str, Shapes], events: Path | None, progress: StudyProgress,
    ) -> None:  # fmt: skip
        from rmgeco.experiments.protocol import run_unit  # protocol imports this module

        if self.share and self.programs is None:
            self.programs = Programs()
        for unit in units:
            progress.starting(unit.name)
            seconds = run_unit(config, store, unit, events, shapes[unit.sector_size],
                               self.programs if self.share else None)  # fmt: skip
            progress.done(unit.name, seconds["wall"])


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

    def make(self) -> Executor:
        """The executor these options name (ray: connected or started now, see
        :class:`~rmgeco.experiments.ray_executor.RayExecutor`)."""
        if self.executor == "local":
            return LocalExecutor()
        from rmgeco.experiments.ray_executor import RayExecutor

        return RayExecutor.start(self)
