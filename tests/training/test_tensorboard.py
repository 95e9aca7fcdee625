"""TensorBoard event files from hand-made rows, read back by TensorBoard's own reader."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from rmgeco.training import tensorboard as tb

TRAIN = [
    {"step": 500, "seed": 0, "return": -3.5, "length": 20.0, "success": 0.5, "episodes": 4,
     "updates": 10, "loss": 0.25, "q_mean": 1.5, "td_abs": 0.1, "grad_norm": 2.0,
     "epsilon": 0.9, "sps": 1234.5},
    {"step": 1000, "seed": 0, "return": None, "length": None, "success": None, "episodes": 0,
     "updates": 10, "loss": 0.125, "q_mean": 1.75, "td_abs": 0.1, "grad_norm": 2.0,
     "epsilon": 0.8, "sps": 2000.0},
    {"step": 500, "seed": 1, "return": 7.0, "length": 9.0, "success": 1.0, "episodes": 1,
     "updates": 10, "loss": 0.5, "q_mean": 1.0, "td_abs": 0.2, "grad_norm": 1.0,
     "epsilon": 0.9, "sps": 1234.5},
]  # fmt: skip
EVAL = [
    {"step": 0, "seed": 0, "set": "source", "context": 0, "return": 1.0, "success": 0.0},
    {"step": 0, "seed": 0, "set": "source", "context": 1, "return": 3.0, "success": 1.0},
    {"step": 0, "seed": 0, "set": "target", "context": 0, "return": -2.0, "success": 0.0},
]


def test_rows_become_cleanrl_tags_per_seed(tmp_path: Path) -> None:
    folders = tb.write_events(tmp_path, TRAIN, EVAL)
    assert folders == [tmp_path / "seed_0", tmp_path / "seed_1"]
    seed0 = tb.read_scalars(tmp_path / "seed_0")
    assert seed0["charts/episodic_return"] == [(500, -3.5)]  # no episode ended by step 1000
    assert seed0["losses/td_loss"] == [(500, 0.25), (1000, 0.125)]
    assert seed0["losses/q_values"] == [(500, 1.5), (1000, 1.75)]
    assert seed0["charts/SPS"] == [(500, 1234.5), (1000, 2000.0)]
    assert seed0["eval/source_return"] == [(0, 2.0)] and seed0["eval/source_success"] == [(0, 0.5)]
    assert seed0["eval/target_return"] == [(0, -2.0)]
    assert tb.read_scalars(tmp_path / "seed_1")["charts/episodic_length"] == [(500, 9.0)]
    assert set(tb.TRAIN_TAGS.values()) <= set(seed0)


def test_rewriting_replaces_the_earlier_files(tmp_path: Path) -> None:
    tb.write_events(tmp_path, TRAIN[:1], [])
    tb.write_events(tmp_path, TRAIN, EVAL)
    assert len(list((tmp_path / "seed_0").glob("events.out.tfevents.*"))) == 1
    assert tb.read_scalars(tmp_path / "seed_0")["losses/td_loss"] == [(500, 0.25), (1000, 0.125)]


def test_a_missing_extra_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "tensorboardX" else real(name, *a))  # fmt: skip
    with pytest.raises(ValueError, match=r"pip install -e '\.\[tensorboard\]'"):
        tb.check_tensorboard()
