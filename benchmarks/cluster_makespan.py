"""What a study would take on a Ray cluster of N slots, from its measured unit times.

Reads a finished study's folder (``rmgeco reproduce`` / ``transfer`` ``--out``): its plan
from the manifest's config and every unit's wall seconds from its done marker. Then it
replays the Ray executor's schedule (:func:`rmgeco.experiments.schedule.makespan`) on each
slot count and prints a markdown table: simulated wall time, speed-up over one slot, and the
two bounds (work over slots, longest source + transfer chain).

    .venv/bin/python benchmarks/cluster_makespan.py runs/fig3 --slots 1 2 4 8 16 32 64
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rmgeco.experiments.schedule import makespan
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.units import plan


def table(folder: Path, slots: list[int]) -> str:
    """The markdown table for the study in ``folder``."""
    store = ResultsStore.load(folder)
    units = plan(ExperimentConfig.from_dict(store.manifest["config"]))
    seconds = {name: times["wall"] for name, times in store.unit_seconds().items()}
    one = makespan(units, seconds, 1).seconds
    lines = [f"{len(units)} units, {one / 60:.1f} min of unit time in all (from {folder})", "",
             "| slots | wall (min) | speed-up | work bound (min) | chain bound (min) |",
             "| ---: | ---: | ---: | ---: | ---: |"]  # fmt: skip
    for n in slots:
        s = makespan(units, seconds, n)
        lines.append(f"| {n} | {s.seconds / 60:.2f} | {one / s.seconds:.1f}x | "
                     f"{s.work_bound / 60:.2f} | {s.chain_bound / 60:.2f} |")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a finished study's results folder")
    parser.add_argument("--slots", type=int, nargs="+", default=[1, 2, 4, 8, 16, 32, 64])
    args = parser.parse_args(argv)
    print(table(args.folder, args.slots))
    return 0


if __name__ == "__main__":
    sys.exit(main())
