"""Nothing of a local Ray cluster outlives its driver.

``ray.init()`` without an address starts a cluster (GCS, raylet, agents, workers) as the
driver's descendants; ``ray.shutdown()`` stops them. A driver killed with SIGKILL runs no
shutdown, and Ray's own fate sharing does not reach the agents that its raylet starts: with
Ray 2.60 on Linux, ``ray::DashboardAgent`` and ``ray::RuntimeEnvAgent`` ran on, orphaned,
after every one of three such kills (``tests/test_ray_reaper.py`` kills one).

:func:`guard` starts a reaper beside the driver: a small process of its own session (a
terminal's Ctrl-C does not reach it) that records the driver's descendants that are Ray's
every :data:`POLL_SECONDS` and, once the driver is gone without having said ``stop``, kills every
recorded process still running (each known by its PID and start time, so a PID taken by a
new process is left alone). Linux only (it reads ``/proc``); elsewhere :func:`guard`
starts nothing, and a driver killed with SIGKILL may leave its cluster running (``ray stop``
ends it).
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import IO

POLL_SECONDS = 0.5
"""How often the reaper records the driver's descendants."""
STOP = b"stop\n"
"""What the driver writes to the reaper when its cluster was shut down as it should be."""
PROC = Path("/proc")


def start_time(pid: int) -> int | None:
    """When ``pid`` started (clock ticks since boot, ``/proc/<pid>/stat``'s 22nd field), or
    None for a process that is gone."""
    try:
        stat = (PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    # The command name (2nd field) is in parentheses and may hold spaces: split after it.
    return int(stat.rpartition(")")[2].split()[19])


def is_ray(pid: int) -> bool:
    """Whether ``pid``'s command line names Ray (its binaries and scripts live under a
    ``ray`` folder; its workers and agents are titled ``ray::...``)."""
    try:
        return b"ray" in (PROC / str(pid) / "cmdline").read_bytes()
    except OSError:
        return False


def parents() -> dict[int, int]:
    """Every running process's parent, ``{pid: ppid}``."""
    found = {}
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            found[int(entry.name)] = int(stat.rpartition(")")[2].split()[1])
    return found


def descendants(pid: int, tree: dict[int, int]) -> set[int]:
    """The processes below ``pid`` in ``tree`` (:func:`parents`)."""
    children: dict[int, list[int]] = {}
    for child, parent in tree.items():
        children.setdefault(parent, []).append(child)
    found: set[int] = set()
    todo = [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def kill_recorded(recorded: dict[int, int | None]) -> list[int]:
    """SIGKILL each recorded ``{pid: start time}`` process that still runs as the one
    recorded; returns the PIDs killed."""
    killed = []
    for pid, started in recorded.items():
        if started is not None and start_time(pid) == started:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                continue
            killed.append(pid)
    return killed


def reap(driver: int, stdin: IO[bytes], poll: float = POLL_SECONDS) -> list[int]:
    """The reaper's loop: record ``driver``'s descendants while it is this process's parent
    and ``stdin`` is open; once either ends, without :data:`STOP` first, kill them. Returns
    the PIDs killed; nothing at all unless started by ``driver`` (a reaper run by hand on
    another PID, or on PID 1, would record and kill processes that are not a cluster's)."""
    if driver <= 1 or os.getppid() != driver:
        return []
    os.set_blocking(stdin.fileno(), False)
    recorded: dict[int, int | None] = {}
    said = b""
    while os.getppid() == driver:  # a driver gone hands its children to another parent
        tree = parents()
        if os.getppid() != driver:
            break  # the tree may already show the driver's children under their new parent
        for pid in descendants(driver, tree) - {os.getpid(), 1} - set(recorded):
            if is_ray(pid):  # the driver's other children are not the cluster's
                recorded[pid] = start_time(pid)
        try:
            chunk = stdin.read()
        except OSError:
            chunk = None
        if chunk == b"":  # end of file: the driver closed the pipe, or died
            break
        said += chunk or b""
        time.sleep(poll)
    with contextlib.suppress(OSError, TypeError):  # what a driver said just before it went
        said += stdin.read() or b""
    return [] if said.endswith(STOP) else kill_recorded(recorded)


def guard() -> IO[bytes] | None:
    """Start a reaper for this process's descendants; returns the pipe to it (write
    :data:`STOP` and close it once the cluster is shut down: :func:`release`), or None
    where there is no ``/proc``."""
    if not (PROC / str(os.getpid()) / "stat").exists():
        return None
    # This file as a script, isolated (-I): the standard library only, so it records from
    # its first 50 ms, where importing rmgeco (JAX) would take seconds.
    reaper = subprocess.Popen(
        [sys.executable, "-I", __file__, str(os.getpid())],
        stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True, close_fds=True,
    )  # fmt: skip
    assert reaper.stdin is not None
    return reaper.stdin


def release(pipe: IO[bytes] | None) -> None:
    """Tell the reaper the cluster was shut down (it then exits, killing nothing)."""
    if pipe is not None:
        try:
            pipe.write(STOP)
            pipe.close()
        except OSError:
            pass


def main(argv: Iterable[str] | None = None) -> int:
    """``python -I ray_reaper.py DRIVER_PID``, stdin the driver's pipe."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 1 or not args[0].isdigit():
        print("usage: python -I ray_reaper.py DRIVER_PID (started by the driver)", file=sys.stderr)
        return 2
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    reap(int(args[0]), sys.stdin.buffer)
    return 0


if __name__ == "__main__":
    sys.exit(main())
