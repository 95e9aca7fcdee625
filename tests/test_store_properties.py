"""The results-folder reader against random truncation (hypothesis): a folder with a file
cut at any byte either reads as it was written or is refused with a StoreError naming the
damage; it never loads half a run."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rmgeco.experiments.store import ResultsStore, StoreError
from tests.test_store import UNITS, open_store, rows


def everything(folder: Path) -> tuple[list[str], dict[str, list], list]:
    """What a reader takes from the folder: the done units, each one's rows, evals.csv."""
    store = ResultsStore.load(folder)
    units = store.done_units()
    return units, {unit: store.read_unit(unit) for unit in units}, store.read_evals()


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, tuple]:
    folder = tmp_path_factory.mktemp("store") / "s"
    store = open_store(folder)
    for unit in UNITS[:3]:
        store.save_unit(unit, rows(unit), seconds={"wall": 1.0})
    store.write_evals()
    return folder, everything(folder)


@settings(max_examples=150, deadline=None, database=None)
@given(which=st.integers(0, 99), cut=st.floats(0.0, 1.0, exclude_max=True))
def test_a_file_cut_anywhere_reads_whole_or_is_refused(
    written: tuple[Path, tuple], tmp_path_factory: pytest.TempPathFactory, which: int,
    cut: float,
) -> None:  # fmt: skip
    original, expected = written
    folder = tmp_path_factory.mktemp("cut") / "s"
    shutil.copytree(original, folder)
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    damaged = files[which % len(files)]
    data = damaged.read_bytes()
    damaged.write_bytes(data[: int(cut * len(data))])
    try:
        read = everything(folder)
    except StoreError as error:
        assert str(folder) in str(error)  # names the folder's file
        return
    assert read == expected, f"{damaged.name} cut at {int(cut * len(data))} of {len(data)}"
