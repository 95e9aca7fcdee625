"""Executors: the progress lines, the options' checks, and the Ray executor against the local
one (a killed worker retried, a killed driver resumed, to the local store byte for byte)."""

from __future__ import annotations

import dataclasses
import os
import random
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rmgeco.commands.experiment_cmd import run_study
from rmgeco.experiments.executor_options import ExecutorOptions
from rmgeco.experiments.executors import LocalExecutor, StudyProgress, duration
from rmgeco.experiments.programs import Programs
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.transfer_protocol import make_executor
from rmgeco.experiments.units import plan
from tests.compile_flags import QUICK_COMPILE_ENV, two_device_xla_flags
from tests.tiny_study import TINY, TINY_FLAGS

XLA_FLAGS = "--xla_force_host_platform_device_count=2"


def test_progress_reports_each_finished_unit_with_the_eta_of_the_rest() -> None:
    lines: list[str] = []
    now = [100.0]
    progress = StudyProgress(4, lines.append, clock=lambda: now[0])
    progress.starting("source/plain/whole/n=1")
    now[0] = 130.0
    progress.done("source/plain/whole/n=1", 29.6)
    now[0] = 160.0
    progress.done("scratch/plain/whole/n=0", 12.0)
    assert progress.eta() == 60.0  # 60 s for 2 units, 2 to go
    now[0] = 400.0
    progress.done("a", 1.0)
    progress.done("b", 1.0)
    assert lines == [
        "[1/4] source/plain/whole/n=1",
        "[1/4] done source/plain/whole/n=1 in 30 s; 3 to go, ETA 1 min 30 s",
        "[2/4] done scratch/plain/whole/n=0 in 12 s; 2 to go, ETA 1 min 00 s",
        "[3/4] done a in 1 s; 1 to go, ETA 1 min 40 s",
        "[4/4] done b in 1 s; study done",
    ]
    assert (duration(59.4), duration(3725), duration(-2)) == ("59 s", "1 h 02 min", "0 s")


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"executor": "dask"}, "--executor 'dask': choose local or ray"),
        ({"ray_address": "auto"}, "--ray-address: for --executor ray"),
        ({"unit_cpus": 2.0, "unit_retries": 0}, "--unit-cpus, --unit-retries: for --executor"),
        ({"executor": "ray", "unit_cpus": 0.0}, "--unit-cpus 0.0: must be above 0"),
        ({"executor": "ray", "unit_gpus": -1.0}, "--unit-gpus -1.0: must be 0 or more"),
        ({"executor": "ray", "ray_cpus": 0}, "--ray-cpus 0: must be at least 1"),
        ({"executor": "ray", "unit_retries": -1}, "--unit-retries -1: must be 0 or more"),
    ],
)
def test_bad_executor_options_are_refused_by_name(fields: dict, message: str) -> None:
    with pytest.raises(ValueError, match="^" + message.replace("(", r"\(")):
        ExecutorOptions(**fields)


def test_workers_get_the_drivers_xla_settings_and_no_preallocation_on_gpus() -> None:
    from rmgeco.experiments.ray_executor import worker_env

    environ = {"XLA_FLAGS": XLA_FLAGS, "RMGECO_XLA_CACHE": "/c", "HOME": "/root"}
    assert worker_env(ExecutorOptions("ray"), environ) == {"XLA_FLAGS": XLA_FLAGS,
                                                           "RMGECO_XLA_CACHE": "/c"}  # fmt: skip
    gpu = worker_env(ExecutorOptions("ray", unit_gpus=0.5), environ)
    assert gpu["XLA_PYTHON_CLIENT_PREALLOCATE"] == "false"


def test_without_the_extra_the_ray_executor_says_how_to_install_it(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ValueError, match=r"needs the ray extra: pip install -e '\.\[ray\]'"):
        make_executor(ExecutorOptions("ray"))


class _FakeRay:
    """Ray's calls the executor makes, with tasks run at once in this process: the order
    they were submitted in, what each waited for, and what was cancelled."""

    def __init__(self) -> None:
        self.options: dict = {}
        self.submitted: list[tuple[str, tuple]] = []
        self.cancelled: list[str] = []

    def cluster_resources(self) -> dict[str, float]:
        return {"CPU": 2.0}

    def remote(self, fn):
        fake = self

        class Task:
            def options(self, **options):
                fake.options = options
                return self

            def remote(self, config, folder, unit, shapes, events, *after):
                fake.submitted.append((unit.name, after))
                try:
                    return _FakeRef(unit.name, fn(config, folder, unit, shapes, events, *after))
                except Exception as error:  # Ray raises it from get
                    return _FakeRef(unit.name, error=error)

        return Task()

    def wait(self, refs: list, num_returns: int):
        return refs[:num_returns], refs[num_returns:]

    def get(self, ref: _FakeRef):
        if ref.error is not None:
            raise ref.error
        return ref.value

    def cancel(self, ref: _FakeRef, force: bool) -> None:
        assert force
        self.cancelled.append(ref.name)


@dataclasses.dataclass(eq=False)  # hashed by identity, as Ray's object refs
class _FakeRef:
    name: str
    value: dict | None = None
    error: Exception | None = None


def test_ray_executor_submits_transfers_after_their_sources_and_cancels_the_rest_on_error(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from rmgeco.experiments import ray_executor

    fake = _FakeRay()
    monkeypatch.setattr(ray_executor, "_ray", lambda: fake)
    failing: set[str] = set()

    def run_unit_task(config, folder, unit, shapes, events, *after):
        if unit.name in failing:
            raise RuntimeError(f"{unit.name} failed")
        return {"wall": 2.0}

    monkeypatch.setattr(ray_executor, "run_unit_task", run_unit_task)
    units = plan(TINY)
    scratch, source, transfer = (next(u for u in units if u.phase == p)
                                 for p in ("scratch", "source", "transfer"))  # fmt: skip
    store = ResultsStore.open(tmp_path / "study", TINY.to_dict())
    executor = ray_executor.RayExecutor(ExecutorOptions("ray", unit_retries=2),
                                        started_here=False)  # fmt: skip
    lines: list[str] = []
    shapes = {u.resolution: None for u in units}
    executor.run(TINY, store, units, shapes, None, StudyProgress(len(units), lines.append))
    assert fake.options == {"num_cpus": 1.0, "num_gpus": 0.0, "max_retries": 2,
                            "retry_exceptions": False}  # fmt: skip
    after = dict(fake.submitted)
    assert list(after) == [u.name for u in units]
    assert after[scratch.name] == after[source.name] == ()
    assert [ref.name for ref in after[transfer.name]] == [source.name]  # waits on its source
    assert [line.split()[:3] for line in lines] == [
        [f"[{k}/3]", "done", u.name] for k, u in enumerate(units, 1)]  # fmt: skip
    assert lines[-1].endswith("in 2 s; study done") and not fake.cancelled
    # A unit that fails fails the study; the units not yet waited for are cancelled.
    failing.add(units[0].name)
    fake.submitted.clear()
    with pytest.raises(RuntimeError, match=re.escape(f"{units[0].name} failed")):
        executor.run(TINY, store, units, shapes, None, StudyProgress(len(units), lines.append))
    assert fake.cancelled == [u.name for u in units[1:]]


def test_ray_is_refused_where_it_cannot_serve(
    capsys: pytest.CaptureFixture, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rmgeco.cli import main
    from rmgeco.experiments import ray_executor

    out = ["--out", str(tmp_path / "study")]
    assert main(["reproduce", "office-crm", "--executor", "ray", *out]) == 2
    assert "--executor ray: for transfer studies; office-crm is a learning study" in (
        capsys.readouterr().err
    )
    # Refused whether or not Ray is already running in this process (a script's, or another
    # test's cluster): it would otherwise run the study on that one and ignore the flags.
    for running in (False, True):
        fake = type("Ray", (), {"is_initialized": staticmethod(lambda running=running: running)})
        monkeypatch.setattr(ray_executor, "_ray", lambda fake=fake: fake)
        assert main(["reproduce", "smoke", "--executor", "ray", "--ray-address", "ray://h:1",
                     "--ray-cpus", "2", *out]) == 2  # fmt: skip
        assert "--ray-cpus 2: sizes a local cluster; the cluster at ray://h:1 has its own" in (
            capsys.readouterr().err
        )
    assert not (tmp_path / "study").exists()


def _ray_processes(title: bytes) -> list[int]:
    """PIDs whose command line starts with ``title`` (Ray names a busy worker
    ``ray::<function>``)."""
    pids = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and (entry / "cmdline").read_bytes().startswith(title):
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


@pytest.fixture(scope="module")
def local_cluster():
    """A local Ray cluster of 2 CPUs; its workers share the suite's compile cache (a unit
    still lasts seconds, its programs' tracing alone, time enough to be killed inside)."""
    ray = pytest.importorskip("ray", reason="the ray extra is not installed")
    env = {key: os.environ.get(key, "off") for key in ("RMGECO_XLA_CACHE", QUICK_COMPILE_ENV)}
    env["XLA_FLAGS"] = two_device_xla_flags()  # workers compile as the test process does
    # Ray runs its workers at niceness 15: beside the other test process they would get
    # almost no CPU and wait for it to finish; at 0 they share the cores fairly.
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("RAY_worker_niceness", "0")
        ray.init(num_cpus=2, include_dashboard=False, runtime_env={"env_vars": env},
                 logging_level="warning")  # fmt: skip
    yield ray
    ray.shutdown()


def _same(a: Path, b: Path) -> None:
    for name in ("evals.csv", "metrics.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.mark.slow
@pytest.mark.xdist_group("tiny_study")
def test_a_ray_study_with_a_worker_and_then_its_driver_killed_resumes_to_the_local_store(
    local_cluster, tiny_run: tuple[Path, Programs], tmp_path: Path
) -> None:
    # One study, two kills (one run of the study on Ray costs half a minute of compiling):
    # a worker killed inside a unit is retried by Ray while the driver goes on; the driver,
    # killed after a number of finished units drawn at random and a random fraction of a
    # second more (named when it fails), is resumed. The driver joins the running cluster,
    # which outlives it (as a cluster started with `ray start` does); Ray ends the tasks of
    # a driver that died.
    tiny_store, programs = tiny_run
    seed = random.randrange(2**32)
    draw = random.Random(seed)
    kill_after, delay = draw.randint(1, len(plan(TINY)) - 1), draw.uniform(0.0, 0.5)
    moment = f"seed {seed}: the driver killed {delay:.2f} s after its unit {kill_after}"
    address = local_cluster.get_runtime_context().gcs_address
    env = {**os.environ, "XLA_FLAGS": two_device_xla_flags()}
    out = tmp_path / "study"
    command = [sys.executable, "-m", "rmgeco.cli", "reproduce", "smoke", *TINY_FLAGS,
               "--executor", "ray", "--ray-address", address, "--out", str(out)]  # fmt: skip
    driver = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 300
    while not (busy := _ray_processes(b"ray::run_unit_task")) and time.monotonic() < deadline:
        assert driver.poll() is None, "the study ended before a worker could be killed"
        time.sleep(0.05)
    assert busy, "no Ray worker ran a unit"
    time.sleep(0.5)  # into the unit: tracing its programs takes seconds
    assert not list((out / "units").glob("*.done"))  # the kill lands inside the first units
    os.kill(busy[0], signal.SIGKILL)
    # Units are still done after the worker's death: the driver went on (a failed task, not
    # retried, would have ended it with an error).
    while len(list((out / "units").glob("*.done"))) < kill_after:
        assert driver.poll() is None, f"the driver ended when its worker was killed; {moment}"
        assert time.monotonic() < deadline, moment
        time.sleep(0.05)
    time.sleep(delay)
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    done = len(list((out / "units").glob("*.done")))
    assert kill_after <= done < len(plan(TINY)) and not (out / "evals.csv").exists(), moment
    # Resumed here by the local executor, on the programs the reference's runs compiled (a
    # store is the executor's to fill, not its to own; a Ray driver of its own would spend
    # half a minute starting workers and tracing again).
    lines: list[str] = []
    run_study(TINY, out, resume=True, report=lines.append, executor=LocalExecutor(programs))
    # A worker busy when its driver died may still have saved its unit before Ray ended it.
    resumed_from = re.fullmatch(r"resuming: (\d+) of (\d+) runs already done", lines[0])
    assert resumed_from is not None, (lines, moment)
    assert done <= int(resumed_from[1]) < int(resumed_from[2]) == len(plan(TINY)), moment
    _same(tiny_store, out)
    # One "done" line per unit it ran, the last with the study's end; every unit's seconds
    # in its done marker.
    todo = len(plan(TINY)) - int(resumed_from[1])
    progress = [line for line in lines if line.startswith("[") and " done " in line]
    assert [line.split()[:2] for line in progress] == [
        [f"[{k}/{todo}]", "done"] for k in range(1, todo + 1)]  # fmt: skip
    assert progress[-1].endswith("; study done")
    seconds = ResultsStore.load(out).unit_seconds()  # Ray's units and the local ones
    assert set(seconds) == {u.name for u in plan(TINY)}
    assert all(s["wall"] > 0 for s in seconds.values())


def test_requests_no_cluster_could_grant_are_refused_before_anything_runs() -> None:
    pytest.importorskip("ray", reason="the ray extra is not installed")
    from rmgeco.experiments.ray_executor import check_reachable, check_resources

    two_cpus = {"CPU": 2.0, "memory": 1e9}
    check_resources(ExecutorOptions("ray", unit_cpus=2.0), two_cpus)  # fits
    with pytest.raises(ValueError, match=r"^--unit-cpus 4: each run asks for 4 CPUs, and the "
                                         "cluster has 2; no run could ever start"):  # fmt: skip
        check_resources(ExecutorOptions("ray", unit_cpus=4.0), two_cpus)
    with pytest.raises(ValueError, match=r"^--unit-gpus 1: each run asks for 1 GPUs, and the "
                                         "cluster has 0"):  # fmt: skip
        check_resources(ExecutorOptions("ray", unit_gpus=1.0), two_cpus)
    with socket.socket() as closed:  # a port nothing listens on: bound, never listening
        closed.bind(("127.0.0.1", 0))
        port = closed.getsockname()[1]
        for address in (f"127.0.0.1:{port}", f"ray://127.0.0.1:{port}"):
            with pytest.raises(ValueError, match=f"^--ray-address {re.escape(address)}: nothing "
                                                 "answers there"):  # fmt: skip
                check_reachable(address, timeout=2.0)
    check_reachable("auto")  # Ray's to resolve


@pytest.mark.slow
@pytest.mark.xdist_group("tiny_study")
def test_a_ray_study_asking_for_more_than_the_cluster_has_is_refused(
    local_cluster, tmp_path: Path
) -> None:
    executor = make_executor(ExecutorOptions("ray", unit_cpus=3.0))  # the cluster has 2
    started = time.monotonic()
    with pytest.raises(ValueError, match=r"^--unit-cpus 3: .* the cluster has 2"):
        run_study(TINY, tmp_path / "study", report=lambda _: None, executor=executor)
    assert time.monotonic() - started < 30 and not list(tmp_path.glob("study/units/*"))
