"""The reaper of a local Ray cluster: a driver killed with SIGKILL leaves none of its
descendants running, a driver that shut its cluster down leaves them alone."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rmgeco.experiments.ray_reaper import descendants, kill_recorded, parents, reap, start_time

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
ROOT = Path(__file__).resolve().parents[1]
REAPER = ROOT / "rmgeco" / "experiments" / "ray_reaper.py"


def alive(pid: int, started: int | None) -> bool:
    return started is not None and start_time(pid) == started


def gone_within(pids: dict[int, int | None], seconds: float) -> list[int]:
    """Those of ``pids`` still running after up to ``seconds``."""
    deadline = time.monotonic() + seconds
    while (left := [p for p, t in pids.items() if alive(p, t)]) and time.monotonic() < deadline:
        time.sleep(0.1)
    return left


def driver(then: str) -> tuple[subprocess.Popen[bytes], int, int]:
    """A process that starts the reaper, a child of its own session titled as Ray's agents
    are (out of reach of Ray's fate sharing, as they are) and one that is not Ray's, runs
    ``then``, and sleeps; returns it and its children's PIDs."""
    # The reaper's module loaded from its file: importing rmgeco (JAX) would take seconds.
    code = ("import importlib.util, subprocess, sys, time\n"
            f"spec = importlib.util.spec_from_file_location('ray_reaper', {str(REAPER)!r})\n"
            "ray_reaper = importlib.util.module_from_spec(spec)\n"
            "spec.loader.exec_module(ray_reaper)\n"
            "pipe = ray_reaper.guard()\n"
            "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(300)',\n"
            "                          'ray::FakeAgent'], start_new_session=True)\n"
            "other = subprocess.Popen(['sleep', '300'], start_new_session=True)\n"
            f"{then}\n"
            "print(child.pid, other.pid, flush=True)\n"
            "time.sleep(300)\n")  # fmt: skip
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, cwd=ROOT)
    assert process.stdout is not None
    child, other = map(int, process.stdout.readline().split())
    return process, child, other


def test_a_killed_driver_leaves_none_of_its_ray_processes_running() -> None:
    process, child, other = driver(then="time.sleep(1.5)")  # the reaper has recorded them
    started, other_started = start_time(child), start_time(other)
    process.kill()
    process.wait()
    try:
        assert gone_within({child: started}, 10) == []
        assert alive(other, other_started)  # not Ray's: not the reaper's to end
    finally:
        os.kill(other, signal.SIGKILL)


def test_a_driver_that_shut_its_cluster_down_leaves_its_processes_alone() -> None:
    process, child, other = driver(then="time.sleep(1.5); ray_reaper.release(pipe)")
    started = start_time(child)
    process.kill()
    process.wait()
    try:
        time.sleep(1.5)  # three polls of the reaper, had it gone on
        assert alive(child, started)
    finally:
        os.kill(child, signal.SIGKILL)
        os.kill(other, signal.SIGKILL)


def test_a_reaper_not_started_by_the_driver_it_names_does_nothing() -> None:
    # Run by hand on PID 1 (or any process but its parent), it would record and kill every
    # process below that one; it returns at once instead.
    with open(os.devnull, "rb") as closed:  # at its end: "the driver is gone"
        assert reap(1, closed) == [] and reap(os.getpid(), closed) == []
    done = subprocess.run([sys.executable, "-I", str(REAPER),
                           "1"], stdin=subprocess.DEVNULL, timeout=30)  # fmt: skip
    assert done.returncode == 0


def test_a_pid_taken_by_another_process_is_not_killed() -> None:
    child = subprocess.Popen(["sleep", "300"])
    started = start_time(child.pid)
    assert started is not None and child.pid in descendants(os.getpid(), parents())
    try:
        assert kill_recorded({child.pid: started + 1}) == []  # another start time
        assert child.poll() is None
        assert kill_recorded({child.pid: started}) == [child.pid]
        assert child.wait(5) == -signal.SIGKILL
    finally:
        child.kill()


@pytest.mark.slow
def test_a_driver_killed_with_its_local_ray_cluster_leaves_none_of_it_running() -> None:
    # Without the reaper, Ray 2.60's dashboard and runtime-env agents outlive the driver.
    pytest.importorskip("ray", reason="the ray extra is not installed")
    code = ("import time\n"
            "from rmgeco.experiments.executor_options import ExecutorOptions\n"
            "from rmgeco.experiments.ray_executor import RayExecutor\n"
            "RayExecutor.start(ExecutorOptions('ray', ray_cpus=1))\n"
            "print('up', flush=True)\n"
            "time.sleep(300)\n")  # fmt: skip
    env = {**os.environ, "RAY_ADDRESS": ""}  # a cluster of its own, whatever the caller's
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, env=env,
                               cwd=ROOT)  # fmt: skip
    assert process.stdout is not None and process.stdout.readline() == b"up\n"
    time.sleep(2)  # the raylet has started its agents; the reaper has recorded them
    cluster = {pid: start_time(pid) for pid in descendants(process.pid, parents())}
    assert len(cluster) >= 4  # the reaper, the GCS, the raylet, its agents
    process.kill()
    process.wait()
    left = gone_within(cluster, 15)
    names = [(Path("/proc") / str(p) / "cmdline").read_bytes()[:40] for p in left]
    kill_recorded({pid: cluster[pid] for pid in left})
    assert left == [], names
