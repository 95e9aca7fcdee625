"""Studies stored before the configuration layer nested the training config (rmgeco 0.1's
flat ``ExperimentConfig``: ``seeds``, ``source_steps``, ``preset``, ...).

Such a study's manifest holds the flat form. :func:`study_identity` gives the identity a
study is opened with: the nested ``to_dict`` for new folders and new-style manifests; for an
old folder the flat form these options would have had then, when they can be written in it
(a DQN preset, the GNN and schedule fields the old form had) and equal it, so the old study
resumes; otherwise a :class:`StoreError` that says what differs. A new-style manifest made
before a field was added lacks it: the identity leaves out such fields while they are at
their defaults (:func:`without_new_defaults`), so that study resumes too; one made before a
field was renamed (``sector_sizes``, now ``resolutions``) is opened under the old name.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from rmgeco.algorithms.dqn import DEFAULT, OFFICE, PAPER
from rmgeco.experiments.store import MANIFEST, StoreError, canonical_json
from rmgeco.experiments.study_config import RENAMED, ExperimentConfig
from rmgeco.training.train_config import TrainConfig

_OLD_PRESETS = {"default": DEFAULT, "paper": PAPER, "office": OFFICE}


def flat_form(config: ExperimentConfig) -> dict[str, Any] | None:
    """``config`` as the old flat config, or None where that form cannot hold it."""
    train = config.train
    preset = next((name for name, dqn in _OLD_PRESETS.items() if dqn == train.algo), None)
    old_train = TrainConfig(
        algo=train.algo, num_seeds=train.num_seeds, seed=train.seed,
        total_steps=train.total_steps, eval_interval=train.eval_interval,
        eval_episodes=train.eval_episodes, gnn_readout=train.gnn_readout,
        abstract_state_kind=train.abstract_state_kind,
    )  # fmt: skip
    if preset is None or train != old_train:
        return None
    if config.task_options or config.context_draws != 1 or config.eval_sources is not None:
        return None  # the old form had none of them
    data = {f.name: getattr(config, f.name) for f in dataclasses.fields(config)}
    del data["train"], data["task_options"], data["resolutions"], data["context_draws"]
    del data["eval_sources"]
    data |= {"context_space": config.space_name, "sector_sizes": config.resolution_names}
    data |= {
        "seeds": train.num_seeds, "seed": train.seed, "source_steps": train.total_steps,
        "eval_interval": train.eval_interval, "eval_episodes": train.eval_episodes,
        "preset": preset, "gnn_readout": train.gnn_readout,
    }  # fmt: skip
    if train.abstract_state_kind != "labels":  # the old form left it out at its default
        data["abstract_state_kind"] = train.abstract_state_kind
    return data


def study_identity(config: ExperimentConfig, folder: Path) -> dict[str, Any]:
    """The config dict to open ``folder``'s store with (see the module docstring)."""
    try:
        stored = json.loads((folder / MANIFEST).read_text())["config"]
    except (FileNotFoundError, NotADirectoryError, KeyError, ValueError, TypeError):
        return config.to_dict()  # no (readable) manifest: the store decides
    if not isinstance(stored, dict):
        return config.to_dict()
    if "train" in stored:
        new = config.to_dict()
        for old, name in RENAMED.items():  # a manifest written before the field was renamed
            if old in stored and name not in stored:
                new[old] = new.pop(name)
        return without_new_defaults(new, stored, defaults_like(config))
    flat = flat_form(config)
    same = flat is not None and canonical_json(flat) == canonical_json(stored)
    if not same:
        why = ("these options cannot be written in its form (only a DQN preset and the "
               "fields the old form had)" if flat is None else "these options differ from it in "
               + ", ".join(k for k in sorted({*flat, *stored})
                           if canonical_json(flat.get(k)) != canonical_json(stored.get(k))))  # fmt: skip
        raise StoreError(f"{folder} holds a study made before the training config was nested "
                         f"(flat config: seeds, source_steps, preset); {why}; pass the options "
                         "it was made with to resume it, or choose another --out")  # fmt: skip
    return flat  # type: ignore[return-value]


def defaults_like(config: ExperimentConfig) -> dict[str, Any]:
    """The dict of a default study with ``config``'s algorithm at its class's defaults."""
    algo = type(config.train.algo)()
    train = dataclasses.replace(TrainConfig(), algo=algo)
    return dataclasses.replace(ExperimentConfig(), train=train).to_dict()


def without_new_defaults(
    new: dict[str, Any], stored: dict[str, Any], defaults: dict[str, Any]
) -> dict[str, Any]:
    """``new`` without the keys a stored manifest lacks and ``new`` holds at their default:
    fields added since the study was made, whose default is the behaviour it was made with,
    so that it still resumes (any other difference stays, and the store names it)."""
    out = {}
    for key, value in new.items():
        default = defaults.get(key) if isinstance(defaults, dict) else None
        if key not in stored:
            if canonical_json(value) == canonical_json(default):
                continue
        elif isinstance(value, dict) and isinstance(stored[key], dict):
            value = without_new_defaults(value, stored[key], default or {})
        out[key] = value
    return out
