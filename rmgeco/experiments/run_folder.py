"""The identity of an ``rmgeco train`` folder: ``run.json`` says which command made it and
with which configuration, so ``--resume`` continues only the run it was given.

A fresh run takes an absent or empty folder. ``--resume`` takes a folder this command made:
its ``run.json`` must hold the same training configuration (``total_steps`` aside: a resumed
run may go further; and the run options ``progress``, ``resume``, ``checkpoint_dir``) and its
``contexts.json`` the same contexts; a
mismatch is refused naming the differing keys. A folder that another command made (a study's
``manifest.json``) or that holds other files is never written into. Folders of runs made
before ``run.json`` existed resume on their ``contexts.json`` alone.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rmgeco.atomic import check_can_write, write_text_atomic
from rmgeco.core.context_sets import load_context_set
from rmgeco.core.contexts import ContextSet
from rmgeco.experiments.store import MANIFEST, differences
from rmgeco.training.checkpoint import CHECKPOINT, HISTORY
from rmgeco.training.train_config import TrainConfig

RUN_FILE, CONTEXTS_FILE = "run.json", "contexts.json"
WRITTEN_FILES = (RUN_FILE, CONTEXTS_FILE, "eval.csv", "train.csv", "summary.json")
"""The files a run writes into its folder (beside ``checkpoint/`` and ``tensorboard/``)."""
MAY_CHANGE = ("total_steps", "progress", "resume", "checkpoint_dir")
"""TrainConfig fields a resume may change: how far the run goes and how it is driven."""


def identity(config: TrainConfig) -> dict[str, Any]:
    """What ``run.json`` records: the command and its training configuration."""
    data = config.to_dict()
    for name in MAY_CHANGE:
        data.pop(name)
    return {"command": "rmgeco train", "config": data}


def check_folder(out: Path, config: TrainConfig, contexts: ContextSet, resume: bool) -> None:
    """Refuse ``out`` unless a run of ``config`` on ``contexts`` may be written there (see
    the module docstring); writes nothing."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    if (out / MANIFEST).exists():
        raise ValueError(f"--out {out} is a study folder (it has {MANIFEST}: made by "
                         "rmgeco reproduce or transfer); give rmgeco train another --out")  # fmt: skip
    present = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    if not resume:
        if present:
            raise ValueError(f"--out {out} is not empty ({', '.join(present[:4])}"
                             f"{', ...' if len(present) > 4 else ''}): pass --resume to "
                             "continue the run in it, or give another --out")  # fmt: skip
        return
    if not present:
        return  # nothing to continue: the run starts from scratch
    run_file = out / RUN_FILE
    if run_file.exists():
        stored = _read_json(run_file)
        if not isinstance(stored, dict) or stored.get("command") != "rmgeco train":
            raise ValueError(f"{run_file} was not written by rmgeco train")
        changed = differences(stored.get("config", {}), identity(config)["config"])
        if changed:
            raise ValueError(f"--resume: {out} holds a run with another configuration; "
                             f"these differ: {', '.join(changed)}")  # fmt: skip
    elif not (out / CONTEXTS_FILE).exists():
        raise ValueError(f"--resume: {out} holds no rmgeco train run (no {RUN_FILE} or "
                         f"{CONTEXTS_FILE}): give the folder of a run")  # fmt: skip
    saved = out / CONTEXTS_FILE
    if saved.exists() and load_context_set(saved).to_json() != contexts.to_json():
        raise ValueError(f"--resume: {saved} holds other contexts than these options give")


def check_outputs(out: Path, tensorboard: bool) -> None:
    """Refuse ``out`` unless everything a run writes there can be written (its files, its
    checkpoint folder and, with ``tensorboard``, the event folders): checked before training,
    so that a run never trains, moves its checkpoint on, and then fails to write its logs."""
    check_can_write(out, "the run's files", WRITTEN_FILES)
    check_can_write(out / "checkpoint", "the run's checkpoints", (CHECKPOINT, HISTORY))
    if tensorboard:
        check_can_write(out / "tensorboard", "the TensorBoard event files (--log tensorboard)")


def start_folder(out: Path, config: TrainConfig, contexts: ContextSet) -> None:
    """Create ``out`` (after :func:`check_folder`) with ``run.json`` and ``contexts.json``."""
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / RUN_FILE, json.dumps(identity(config), indent=2) + "\n")
    contexts.save(out / CONTEXTS_FILE)


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as error:
        raise ValueError(f"{path} is not valid JSON: {error}") from None
