"""Where a study's units run: in this process (``local``, the default) or as Ray tasks
(``ray``, :mod:`rmgeco.experiments.ray_executor`).

An executor gets the units still to do, runs each with :func:`~rmgeco.experiments.units.
run_unit` (which saves it to the store: the store stays the one source of truth) and reports
one line per finished unit with the study's ETA (:class:`StudyProgress`). Every unit is a pure
function of its seeds, so the executor changes when and where units run, never their results.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol

from rmgeco.experiments.programs import Programs
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.units import Unit, run_unit
from rmgeco.training.setup import Shapes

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

        if self.share and self.programs is None:
            self.programs = Programs()
        for unit in units:
            progress.starting(unit.name)
            seconds = run_unit(config, store, unit, events, shapes[unit.resolution],
                               self.programs if self.share else None)  # fmt: skip
            progress.done(unit.name, seconds["wall"])
