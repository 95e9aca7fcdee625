"""A study's units as Ray tasks (``--executor ray``; the ``ray`` extra).

Each unit is one task reserving ``unit_cpus`` / ``unit_gpus``; a transfer takes its source's
task as an argument, so Ray starts it once the source has saved its weights; scratch and
source runs are independent. A task runs :func:`~rmgeco.experiments.units.run_unit` in a
worker and writes the unit into the store itself (atomically, marker last), so the store
must be on a path every worker sees (this machine's disk for a local cluster; a shared file
system on a cluster). Weights go through the store's blobs, not Ray's object store.

JAX under Ray:

- The driver starts (or joins) Ray before its own JAX computes anything (:meth:`RayExecutor.
  start`, called by the command first), and nothing forks after JAX started: Ray's workers
  are new processes, not forks.
- Workers get the driver's ``XLA_FLAGS`` (its host-device count: results depend on how
  seeds are split over devices, so runs equal the local executor's only with the same
  flags) and ``RMGECO_XLA_CACHE`` through the job's ``runtime_env``, set before they import
  JAX; runs reserving GPUs also get ``XLA_PYTHON_CLIENT_PREALLOCATE=false``, so that runs
  sharing a GPU do not each take 75 % of its memory.
- A worker keeps its compiled programs between the units it runs (:class:`~rmgeco.
  experiments.programs.Programs`), as the local executor does.

Requests that could never be met are refused before anything is submitted (Ray would wait
for them forever, without a word): a unit asking for more CPUs or GPUs than the cluster has,
and an address (``host:port``, ``ray://host:port``) where nothing answers within
:data:`CONNECT_SECONDS`.

A local cluster (no address) is started under a reaper (:mod:`~rmgeco.experiments.
ray_reaper`): a driver killed with SIGKILL leaves none of its cluster's processes running.

Faults: a unit whose worker dies (killed, out of memory, node lost) is started again, up to
``unit_retries`` times; a retry redoes the unit from its seeds, so the study ends the same.
A unit that fails with an error fails the study (the other tasks are cancelled); the units
saved so far stay, and ``--resume`` continues.
"""

from __future__ import annotations

import dataclasses
import os
import socket
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from rmgeco.experiments import ray_reaper
from rmgeco.experiments.executor_options import ExecutorOptions
from rmgeco.experiments.executors import StudyProgress
from rmgeco.experiments.programs import Programs
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.units import Unit, run_unit
from rmgeco.training.setup import Shapes

CONNECT_SECONDS = 10.0
"""How long :meth:`RayExecutor.start` waits for a cluster's address to answer."""

_WORKER_PROGRAMS = Programs()
"""In a worker process: the programs its units built, reused by its next units."""


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ValueError("--executor ray needs the ray extra: pip install -e '.[ray]' "
                         "(or -c constraints.txt 'rmgeco[ray]')") from None  # fmt: skip
    return ray


def worker_env(options: ExecutorOptions, environ: dict[str, str] | None = None) -> dict[str, str]:
    """The environment variables every worker gets before it imports JAX."""
    environ = dict(os.environ if environ is None else environ)
    env: dict[str, str] = {k: environ[k] for k in ("XLA_FLAGS", "RMGECO_XLA_CACHE", "JAX_PLATFORMS")
           if k in environ}  # fmt: skip
    if options.unit_gpus > 0:
        env["XLA_PYTHON_CLIENT_PREALLOCATE"] = "false"
    return env


def run_unit_task(
    config: ExperimentConfig, folder: str, unit: Unit, shapes: Shapes, events: str | None,
    *after: Any,
) -> dict[str, float]:  # fmt: skip
    """One unit in a Ray worker (``after``: the tasks it waits for, unused); returns its
    seconds. A unit already done (a retry of a task killed after saving) is not redone."""
    from rmgeco.compile_cache import enable_compile_cache

    enable_compile_cache()
    store = ResultsStore.load(folder)
    if store.is_done(unit.name):
        return store.unit_seconds().get(unit.name, {"wall": 0.0})
    # Progress bars of many workers would garble the driver's terminal; it prints lines.
    quiet = dataclasses.replace(config, train=dataclasses.replace(config.train, progress=False))
    return run_unit(quiet, store, unit, Path(events) if events else None, shapes,
                    _WORKER_PROGRAMS)  # fmt: skip


@dataclasses.dataclass
class RayExecutor:
    """Units as Ray tasks on a cluster joined or started by :meth:`start`."""

    options: ExecutorOptions
    started_here: bool
    reaper: IO[bytes] | None = None
    """The pipe to the reaper of the local cluster started here (none where joined)."""

    @classmethod
    def start(cls, options: ExecutorOptions) -> RayExecutor:
        """Join ``options.ray_address`` (or ``$RAY_ADDRESS``), or start a local cluster;
        a Ray already initialised in this process (e.g. by a script) is used as it is."""
        ray = _ray()
        address = options.ray_address or os.environ.get("RAY_ADDRESS") or None
        if address is not None and options.ray_cpus is not None:
            raise ValueError(f"--ray-cpus {options.ray_cpus}: sizes a local cluster; the "
                             f"cluster at {address} has its own")  # fmt: skip
        if ray.is_initialized():
            return cls(options, started_here=False)
        if address is not None:
            check_reachable(address)
        # Before the cluster starts, so that a start that fails half-way is reaped too.
        reaper = ray_reaper.guard() if address is None else None
        ray.init(address=address, num_cpus=options.ray_cpus, include_dashboard=False,
                 runtime_env={"env_vars": worker_env(options)}, logging_level="warning")  # fmt: skip
        return cls(options, started_here=True, reaper=reaper)

    def run(
        self, config: ExperimentConfig, store: ResultsStore, units: Sequence[Unit],
        shapes: dict[str, Shapes], events: Path | None, progress: StudyProgress,
    ) -> None:  # fmt: skip
        ray = _ray()
        check_resources(self.options, ray.cluster_resources())
        task = ray.remote(run_unit_task).options(
            num_cpus=self.options.unit_cpus, num_gpus=self.options.unit_gpus,
            max_retries=self.options.unit_retries, retry_exceptions=False,
        )  # fmt: skip
        folder = str(store.folder.resolve())
        where = None if events is None else str(events.resolve())
        refs: dict[str, Any] = {}
        for unit in units:
            source = refs.get(unit.source().name) if unit.phase == "transfer" else None
            after = () if source is None else (source,)
            refs[unit.name] = task.remote(config, folder, unit, shapes[unit.resolution], where,
                                          *after)  # fmt: skip
        pending = {ref: name for name, ref in refs.items()}
        try:
            while pending:
                (ready,), _ = ray.wait(list(pending), num_returns=1)
                name = pending.pop(ready)
                progress.done(name, ray.get(ready)["wall"])
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        finally:
            if self.started_here:
                ray.shutdown()
                ray_reaper.release(self.reaper)


def check_reachable(address: str, timeout: float = CONNECT_SECONDS) -> None:
    """Refuse a ``host:port`` (or ``ray://host:port``) address where nothing answers; other
    forms (``auto``, ``local``) are Ray's to resolve."""
    where = address.removeprefix("ray://")
    host, _, port = where.rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as error:
        reason = "no answer" if isinstance(error, TimeoutError) else error.strerror or str(error)
        raise ValueError(f"--ray-address {address}: nothing answers there ({reason} within "
                         f"{timeout:g} s); is the cluster up (`ray start --head`)?") from None  # fmt: skip


def check_resources(options: ExecutorOptions, cluster: dict[str, float]) -> None:
    """Refuse a unit request the cluster could never grant (Ray would queue it forever)."""
    for flag, asked, name in (("--unit-cpus", options.unit_cpus, "CPU"),
                              ("--unit-gpus", options.unit_gpus, "GPU")):  # fmt: skip
        has = cluster.get(name, 0.0)
        if asked > has:
            raise ValueError(f"{flag} {asked:g}: each run asks for {asked:g} {name}s, and the "
                             f"cluster has {has:g}; no run could ever start")  # fmt: skip
