"""How long a study would take on more machines: its units' measured times, scheduled.

:func:`makespan` replays the Ray executor's order on ``slots`` parallel slots (e.g. 8
machines running 2 units each: 16): whenever a slot is free it takes the first unit in plan
order whose source is done (a transfer waits for its source), as Ray starts ready tasks in
the order they were submitted. Unit times are taken as given: on a cluster every worker
compiles the programs it has not built yet, so times measured with one worker per program
family (a local or small Ray run) are a lower bound on what fresh workers need.
"""

from __future__ import annotations

import heapq
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from rmgeco.experiments.units import Unit


@dataclass(frozen=True)
class Schedule:
    """The simulated wall time of a study and the two bounds no schedule beats."""

    slots: int
    seconds: float
    """When the last unit ends."""
    work_bound: float
    """All unit seconds over the slots."""
    chain_bound: float
    """The longest source + transfer (or single unit) chain."""


def makespan(units: Sequence[Unit], seconds: Mapping[str, float], slots: int) -> Schedule:
    """The wall time of ``units`` (in plan order) taking ``seconds[unit.name]`` each on
    ``slots`` parallel slots, started as described in the module docstring."""
    if slots < 1:
        raise ValueError(f"slots={slots}: need at least 1")
    missing = [u.name for u in units if u.name not in seconds]
    if missing:
        raise ValueError(f"no time for {len(missing)} unit(s), e.g. {missing[0]!r} (stores "
                         "written before units recorded their seconds have none)")  # fmt: skip
    if not units:
        return Schedule(slots, 0.0, 0.0, 0.0)
    names = {u.name for u in units}
    waiting = list(units)
    running: list[tuple[float, str]] = []
    done: set[str] = set()
    now = 0.0
    while waiting or running:
        ready = [u for u in waiting if u.phase != "transfer" or u.source().name in done
                 or u.source().name not in names]  # fmt: skip
        for unit in ready[: slots - len(running)]:
            waiting.remove(unit)
            heapq.heappush(running, (now + seconds[unit.name], unit.name))
        now, name = heapq.heappop(running)
        done.add(name)
    chain = max(seconds[u.name] + (seconds.get(u.source().name, 0.0) if u.phase == "transfer"
                                   else 0.0) for u in units)  # fmt: skip
    work = sum(seconds[u.name] for u in units) / slots
    return Schedule(slots, now, work, chain)
