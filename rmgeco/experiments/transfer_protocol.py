"""The transfer protocol (the paper's Appendix B): source training, transfer, scratch baseline.

For every resolution and variant of an :class:`ExperimentConfig`:

- ``scratch``: a fresh agent trained on the target contexts (the baseline);
- for every source-set size ``n``: ``source``, a fresh agent trained on ``n`` source
  contexts (evaluated on the sources and the target throughout), then ``transfer``, a new
  agent that starts from each source seed's best (or final) weights and trains on the target
  (evaluated on the target and the sources). Seed ``i`` of a transfer starts from seed ``i``
  of its source run. Epsilon restarts and the replay buffer starts empty unless configured.

Each run is a work unit (:mod:`rmgeco.experiments.units`) of the results store (``store.py``): its evaluation rows (phase-local
steps; ``context_set`` says which contexts an evaluation ran on) and, for source runs, the
weights the transfer loads, saved together and marked done last. :func:`run_experiment`
skips done units, so an interrupted experiment resumes where it stopped and ends with the
same results as an uninterrupted one (every run is a pure function of its seeds).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from rmgeco.experiments.executor_options import ExecutorOptions
from rmgeco.experiments.executors import Executor, LocalExecutor, StudyProgress
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.units import plan, study_shapes


def run_experiment(
    config: ExperimentConfig, store: ResultsStore, report: Callable[[str], None] = print,
    events: Path | None = None, executor: Executor | None = None,
) -> None:  # fmt: skip
    """Every unit not done yet, run by ``executor`` (default: :class:`LocalExecutor`, in
    this process, units sharing compiled programs), one line reported per finished unit with
    the ETA; then the combined evaluation table (``events``: TensorBoard files too, see
    :func:`run_unit`)."""
    units = plan(config)
    todo = [unit for unit in units if not store.is_done(unit.name)]
    if len(todo) < len(units):
        report(f"resuming: {len(units) - len(todo)} of {len(units)} runs already done")
    shapes = study_shapes(config, units)
    executor = LocalExecutor() if executor is None else executor
    executor.run(config, store, todo, shapes, events, StudyProgress(len(todo), report))
    store.write_evals()


def make_executor(options: ExecutorOptions) -> Executor:
    """The executor ``options`` name (ray: connected or started now, see
    :class:`~rmgeco.experiments.ray_executor.RayExecutor`)."""
    if options.executor == "local":
        return LocalExecutor()
    from rmgeco.experiments.ray_executor import RayExecutor  # the ray extra, imported on use

    return RayExecutor.start(options)
