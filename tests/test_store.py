"""The results store: manifest, refusals, resume, atomic units (a real SIGKILL), evals.csv."""

from __future__ import annotations

import hashlib
import json
import math
import re
import signal
import subprocess
import sys
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rmgeco.experiments import store as store_module
from rmgeco.experiments.store import (
    EVAL_COLUMNS,
    PACKAGES,
    ResultsStore,
    StoreError,
    config_hash,
    unit_file_name,
)

CONFIG = {"setting": "gn", "space": "obstacles", "steps": 1000, "sizes": (1, 5, 10)}
UNITS = [f"{phase}/{variant}/size={size}" for phase in ("source", "scratch")
         for variant in ("AS+RS+GECO", "AS+RS") for size in (10, 1)]  # fmt: skip
"""Loop order; sorted order differs, so evals.csv's order is not the order of saving."""


def rows(unit: str) -> list[dict[str, Any]]:
    """Deterministic evaluation rows of a unit, some with an extra column."""
    phase, variant, size = unit.split("/")
    number = int(size.split("=")[1])
    out = []
    for seed in range(2):
        for step in (0, 500):
            row = {"phase": phase, "variant": variant, "source_size": number,
                   "sector_size": None, "seed": seed, "step": step, "context_set": "source",
                   "context": 0, "return": (seed + step) / 3 - number, "success": seed / 7,
                   "length": 12.5}  # fmt: skip
            if variant == "AS+RS":
                row["episodes"] = step // 100
            out.append(row)
    return out


def open_store(folder: Path, resume: bool = False, **config: Any) -> ResultsStore:
    return ResultsStore.open(folder, {**CONFIG, **config}, seeds=[0, 1],
                             context_sets={"source": [[1, 2]], "target": [[3]]}, resume=resume)  # fmt: skip


def test_manifest_contents(tmp_path: Path) -> None:
    open_store(tmp_path / "run")
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["config"] == {**CONFIG, "sizes": [1, 5, 10]}
    canonical = json.dumps(manifest["config"], sort_keys=True, separators=(",", ":"))
    assert manifest["config_hash"] == hashlib.sha256(canonical.encode()).hexdigest()
    assert manifest["config_hash"] == config_hash(dict(reversed(CONFIG.items())))
    assert manifest["config_hash"] != config_hash({**CONFIG, "steps": 1001})
    assert manifest["seeds"] == [0, 1]
    assert manifest["context_sets"] == {"source": [[1, 2]], "target": [[3]]}
    assert set(manifest["versions"]) == set(PACKAGES)
    assert manifest["versions"]["numpy"] == np.__version__
    commit = manifest["git_commit"]
    assert commit is None or re.fullmatch("[0-9a-f]{40}", commit)
    assert manifest["git_dirty"] in (None, True, False)
    assert datetime.fromisoformat(manifest["created"]).tzinfo is not None


def test_config_that_is_not_json_is_refused(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match="JSON"):
        ResultsStore.open(tmp_path / "run", {"a": object()})
    assert not (tmp_path / "run").exists()


def test_another_config_is_refused_naming_the_keys(tmp_path: Path) -> None:
    open_store(tmp_path / "run")
    before = (tmp_path / "run" / "manifest.json").read_bytes()
    for resume in (False, True):
        with pytest.raises(StoreError) as error:
            open_store(tmp_path / "run", resume=resume, steps=2000, extra=1)
        message = str(error.value)
        assert str(tmp_path / "run") in message and "--out" in message
        assert "steps, extra" in message or "extra, steps" in message
        assert "setting" not in message and "space" not in message
    with pytest.raises(StoreError, match="steps"):  # 1000 and 1000.0 are not the same config
        open_store(tmp_path / "run", resume=True, steps=1000.0)
    with pytest.raises(StoreError, match="seeds"):
        ResultsStore.open(tmp_path / "run", CONFIG, seeds=[0, 2], resume=True)
    assert (tmp_path / "run" / "manifest.json").read_bytes() == before


def test_the_same_config_needs_resume(tmp_path: Path) -> None:
    open_store(tmp_path / "run").save_unit(UNITS[0], rows(UNITS[0]))
    before = (tmp_path / "run" / "manifest.json").read_bytes()
    with pytest.raises(StoreError, match="--resume") as error:
        open_store(tmp_path / "run")
    assert str(tmp_path / "run") in str(error.value) and "--out" in str(error.value)
    store = open_store(tmp_path / "run", resume=True)
    assert store.is_done(UNITS[0]) and not store.is_done(UNITS[1])
    assert (tmp_path / "run" / "manifest.json").read_bytes() == before


def test_a_folder_that_is_not_a_store_is_refused(tmp_path: Path) -> None:
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(StoreError, match="not a results folder"):
        open_store(tmp_path / "other", resume=True)
    assert sorted(p.name for p in (tmp_path / "other").iterdir()) == ["notes.txt"]
    (tmp_path / "killed").mkdir()  # killed while writing its manifest: only a temporary file
    (tmp_path / "killed" / ".manifest.json.abc.tmp").write_text("{")
    open_store(tmp_path / "killed")
    with pytest.raises(StoreError, match="not a results folder"):
        ResultsStore.load(tmp_path / "other")


def test_resume_skips_done_units(tmp_path: Path) -> None:
    store = open_store(tmp_path / "run")
    for unit in UNITS[:3]:
        store.save_unit(unit, rows(unit))
    store = open_store(tmp_path / "run", resume=True)
    redone = [unit for unit in UNITS if not store.is_done(unit)]
    assert redone == UNITS[3:]
    with pytest.raises(StoreError, match="already done"):
        store.save_unit(UNITS[0], rows(UNITS[0]))
    assert store.done_units() == sorted(UNITS[:3])


def test_rows_written_without_their_marker_are_not_done(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    store = open_store(tmp_path / "run")
    original = store_module.write_text_atomic

    def die_before_marker(path: Path, text: str) -> None:
        if str(path).endswith(".done"):
            raise KeyboardInterrupt  # as if killed between the rows and the marker
        original(path, text)

    monkeypatch.setattr(store_module, "write_text_atomic", die_before_marker)
    with pytest.raises(KeyboardInterrupt):
        store.save_unit(UNITS[0], rows(UNITS[0]))
    monkeypatch.undo()
    csv_path = tmp_path / "run" / "units" / f"{unit_file_name(UNITS[0])}.csv"
    assert csv_path.exists()
    store = open_store(tmp_path / "run", resume=True)
    assert not store.is_done(UNITS[0]) and store.done_units() == []
    store.save_unit(UNITS[0], rows(UNITS[0]))
    assert store.is_done(UNITS[0])


SCRIPT = """
import os, signal, sys
from rmgeco.experiments import store as s
from tests.test_store import UNITS, open_store, rows
folder, kill = sys.argv[1], sys.argv[2] == "kill"
original, marked = s.write_text_atomic, []
def write(path, text):
    if kill and str(path).endswith(".done") and len(marked) == 3:
        os.kill(os.getpid(), signal.SIGKILL)  # the 4th unit's rows are written, not its marker
    original(path, text)
    if str(path).endswith(".done"):
        marked.append(path)
s.write_text_atomic = write
store = open_store(folder, resume=True)
for unit in UNITS:
    if not store.is_done(unit):
        print(unit, flush=True)
        store.save_unit(unit, rows(unit), {"params": unit.encode()})
store.write_evals()
"""


def run_script(folder: Path, mode: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", SCRIPT, str(folder), mode],
                          cwd=Path(__file__).parents[1], capture_output=True, text=True,
                          timeout=300, check=False)  # fmt: skip


def test_sigkill_mid_run_then_resume_equals_an_uninterrupted_run(tmp_path: Path) -> None:
    killed = run_script(tmp_path / "killed", "kill")
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    assert killed.stdout.split() == UNITS[:4]
    store = ResultsStore.load(tmp_path / "killed")
    assert store.done_units() == sorted(UNITS[:3])
    assert (tmp_path / "killed" / "units" / f"{unit_file_name(UNITS[3])}.csv").exists()
    resumed = run_script(tmp_path / "killed", "resume")
    assert resumed.returncode == 0, resumed.stderr
    assert resumed.stdout.split() == UNITS[3:]  # only the unfinished units, the 4th again
    whole = open_store(tmp_path / "whole")  # the same work, uninterrupted, in this process
    for unit in UNITS:
        whole.save_unit(unit, rows(unit), {"params": unit.encode()})
    whole.write_evals()
    evals = (tmp_path / "killed" / "evals.csv").read_bytes()
    assert evals == (tmp_path / "whole" / "evals.csv").read_bytes()
    assert len(evals.splitlines()) == 1 + 4 * len(UNITS)
    assert store.load_blob(UNITS[3], "params") == UNITS[3].encode()


def test_evals_csv_order_is_deterministic(tmp_path: Path) -> None:
    for name, order in (("a", UNITS), ("b", UNITS[::-1])):
        store = open_store(tmp_path / name)
        for unit in order:
            store.save_unit(unit, rows(unit))
        store.write_evals()
    evals = (tmp_path / "a" / "evals.csv").read_text()
    assert evals == (tmp_path / "b" / "evals.csv").read_text()
    lines = evals.splitlines()
    assert lines[0] == ",".join((*EVAL_COLUMNS, "episodes"))
    expected = [row for unit in sorted(UNITS) for row in rows(unit)]
    typed = store.read_evals()
    assert [(r["phase"], r["variant"], r["source_size"]) for r in typed] == [
        (r["phase"], r["variant"], r["source_size"]) for r in expected
    ]
    assert [r["return"] for r in typed] == [r["return"] for r in expected]  # exact floats
    assert typed[0]["episodes"] is None and typed[0]["sector_size"] is None
    assert [r["episodes"] for r in typed if r["variant"] == "AS+RS"][:2] == [0, 5]


def test_read_types_and_metrics_and_summary(tmp_path: Path) -> None:
    store = open_store(tmp_path / "run")
    row = {**rows(UNITS[0])[0], "variant": "1", "context": np.int64(3), "return": np.nan,
           "success": np.float32(0.5), "length": float("inf"), "flag": True, "note": "a,b"}  # fmt: skip
    store.save_unit(UNITS[0], [row])
    store.write_evals()
    [read] = store.read_evals()
    assert read["variant"] == "1" and read["context"] == 3 and math.isnan(read["return"])
    assert read["success"] == 0.5 and read["length"] == math.inf
    assert read["flag"] is True and read["note"] == "a,b"
    with pytest.raises(StoreError, match="lacks"):
        store.save_unit(UNITS[1], [{"set": "source"}])
    with pytest.raises(StoreError, match="cell"):
        store.save_unit(UNITS[1], [{**row, "note": [1]}])
    assert not store.is_done(UNITS[1])
    metrics = [{"variant": "GECO", "metric": "jumpstart", "statistic": "mean", "value": 0.25},
               {"variant": "GECO", "metric": "jumpstart", "statistic": "ci_low", "value": 0.1,
                "seeds": 15}]  # fmt: skip
    store.write_metrics(metrics)
    assert store.read_metrics() == [{**metrics[0], "seeds": None}, metrics[1]]
    store.write_summary("# fig3\n")
    assert (tmp_path / "run" / "summary.md").read_text() == "# fig3\n"
    assert not list((tmp_path / "run").rglob("*.tmp"))


def test_blobs_round_trip(tmp_path: Path) -> None:
    store = open_store(tmp_path / "run")
    data = bytes(range(256)) * 10
    store.save_blob(UNITS[0], "best_params.msgpack", data)
    store.save_unit(UNITS[0], rows(UNITS[0]))
    store.save_unit(UNITS[1], rows(UNITS[1]), extra_files={"final.msgpack": b"\x00\x01"})
    store = open_store(tmp_path / "run", resume=True)
    assert store.load_blob(UNITS[0], "best_params.msgpack") == data
    assert store.load_blob(UNITS[1], "final.msgpack") == b"\x00\x01"
    with pytest.raises(StoreError, match="no blob"):
        store.load_blob(UNITS[2], "best_params.msgpack")
    with pytest.raises(StoreError, match="already done"):
        store.save_blob(UNITS[0], "best_params.msgpack", b"")
    for name in ("../x", ".hidden", "a/b", ""):
        with pytest.raises(StoreError, match="blob name"):
            store.save_blob(UNITS[2], name, b"")


def test_unit_names_map_to_file_names_and_collisions_are_refused(tmp_path: Path) -> None:
    assert unit_file_name("source/AS+RS+GECO/size=10") == "source__AS+RS+GECO__size=10"
    assert unit_file_name("../a b:c") == "_.__a_b_c"
    with pytest.raises(StoreError):
        unit_file_name("")
    store = open_store(tmp_path / "run")
    store.save_unit("a/b", [])
    with pytest.raises(StoreError, match="same file name"):
        store.is_done("a__b")
    store = open_store(tmp_path / "run", resume=True)  # names known from the markers
    with pytest.raises(StoreError, match="same file name"):
        store.save_unit("A/B", [])
    assert store.done_units() == ["a/b"]


def _cut(path: Path, keep: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def test_a_damaged_file_is_named_with_what_to_do(tmp_path: Path) -> None:
    store = open_store(tmp_path / "s")
    unit = UNITS[0]
    store.save_unit(unit, rows(unit), extra_files={"params": b"\x82\xa1a\x01\xa1b\x02"})
    store.write_evals()
    store.write_metrics([{"variant": "AS+RS", "metric": "jumpstart", "statistic": "mean",
                          "value": 0.5}])  # fmt: skip
    folder, name = tmp_path / "s", unit_file_name(unit)
    escaped = re.escape(name)
    _cut(folder / "evals.csv")
    with pytest.raises(StoreError, match=r"evals\.csv is damaged: line \d+ has \d+ of 11 fields "
                                         r"\(cut short\?\); rebuild it from the units"):  # fmt: skip
        store.read_evals()
    _cut(folder / "metrics.csv", 0.9)
    with pytest.raises(StoreError, match=r"metrics\.csv is damaged: line 2 has"):
        store.read_metrics()
    (folder / "units" / f"{name}.csv").write_bytes(b"\xff\xfe")
    with pytest.raises(StoreError, match=rf"{escaped}\.csv is damaged \(not UTF-8 text.*remove it "
                                         rf"and {escaped}\.done to redo the unit"):  # fmt: skip
        store.read_unit(unit)
    decode = json.loads  # any codec: its own words go in the message
    with pytest.raises(StoreError, match=rf"blobs/{escaped}/params is damaged \(.*\); remove "
                                         rf"{escaped}\.csv, {escaped}\.done and the blob's folder"):  # fmt: skip
        store.decode_blob(unit, "params", decode)
    _cut(folder / "units" / f"{name}.done")
    with pytest.raises(StoreError, match=rf"{escaped}\.done is damaged .*; remove it and "
                                         rf"{escaped}\.csv to redo the unit"):  # fmt: skip
        ResultsStore.load(folder)
    _cut(folder / "manifest.json")
    with pytest.raises(StoreError, match=r"manifest\.json is damaged .*cannot be rebuilt"):
        ResultsStore.load(folder)


def test_a_manifest_edited_by_hand_is_refused_naming_the_field(tmp_path: Path) -> None:
    open_store(tmp_path / "run")
    path = tmp_path / "run" / "manifest.json"
    written = json.loads(path.read_text())
    for edit, named in ((lambda m: m["config"].update(steps=10), "config.steps"),
                        (lambda m: m.update(seeds=[0, 1, 2]), "seeds"),
                        (lambda m: m["config"].pop("space"), "config.space")):  # fmt: skip
        manifest = json.loads(json.dumps(written))
        edit(manifest)
        path.write_text(json.dumps(manifest))
        with pytest.raises(StoreError, match=rf"manifest\.json: {re.escape(named)} changed after "
                                             "the study wrote it"):  # fmt: skip
            ResultsStore.load(tmp_path / "run")
    del written["digests"]  # a folder written before the digests: trusted as before
    path.write_text(json.dumps(written))
    assert ResultsStore.load(tmp_path / "run").manifest["seeds"] == [0, 1]
