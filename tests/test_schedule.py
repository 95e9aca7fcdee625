"""The cluster simulation: Ray's order (ready units first, in plan order) on N slots."""

from __future__ import annotations

import dataclasses

import pytest

from rmgeco.experiments.presets import PRESETS
from rmgeco.experiments.schedule import makespan
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.units import Unit, plan
from tests.scripts import load_script

UNITS = [Unit("scratch", "AS", "whole", 0), Unit("source", "AS", "whole", 1),
         Unit("transfer", "AS", "whole", 1), Unit("source", "AS", "whole", 2),
         Unit("transfer", "AS", "whole", 2)]  # fmt: skip
SECONDS = dict(zip([u.name for u in UNITS], [5.0, 10.0, 1.0, 2.0, 2.0], strict=True))


def test_ready_units_start_in_plan_order_and_transfers_wait_for_their_sources() -> None:
    # Slot 1: scratch 0-5, source n=2 5-7, transfer n=2 7-9; slot 2: source n=1 0-10,
    # then its transfer 10-11 (it was not ready at 9).
    two = makespan(UNITS, SECONDS, 2)
    assert (two.seconds, two.work_bound, two.chain_bound) == (11.0, 10.0, 11.0)
    assert makespan(UNITS, SECONDS, 1).seconds == 20.0  # one after another
    assert makespan(UNITS, SECONDS, 8).seconds == 11.0  # the chain bound
    assert makespan([], {}, 4).seconds == 0.0


def test_a_transfer_whose_source_is_not_in_the_list_is_ready_at_once() -> None:
    # Resuming: the source was done before, only its transfer is left.
    assert makespan(UNITS[2:3], SECONDS, 1).seconds == 1.0


def test_bad_input_is_named() -> None:
    with pytest.raises(ValueError, match="slots=0: need at least 1"):
        makespan(UNITS, SECONDS, 0)
    with pytest.raises(ValueError, match=r"no time for 1 unit\(s\), e.g. 'scratch/AS/whole/n=0'"):
        makespan(UNITS, {k: v for k, v in SECONDS.items() if "scratch" not in k}, 1)


def test_the_benchmark_reads_a_studys_unit_times(tmp_path) -> None:
    config = dataclasses.replace(PRESETS["smoke"], variants=("plain",))
    store = ResultsStore.open(tmp_path, config.to_dict())
    for unit in plan(config):
        store.save_unit(unit.name, [], seconds={"wall": 60.0, "compile": 1.0})
    text = load_script("benchmarks/cluster_makespan.py").table(tmp_path, [1, 2])
    # 5 units of a minute: 5 min on one slot; on two, sources first, then the transfers.
    assert "5 units, 5.0 min of unit time" in text
    assert "| 1 | 5.00 | 1.0x | 5.00 | 2.00 |" in text
    assert "| 2 | 3.00 | 1.7x | 2.50 | 2.00 |" in text
