"""Pretrained encoder files: an :class:`~rmgeco.nn.gnn.RMEncoder`'s weights with the
architecture and graph columns they were trained for, in one msgpack file.

A file holds ``{"format": "rmgeco-encoder", "version": 1, "architecture": JSON,
"report": JSON, "params": ...}``: ``architecture`` names what must match a run that loads
it (layer, depth, hidden, heads, skip, features, and the node and edge column counts),
``report`` how it was made (the command's options, the held-out scores). Files shipped in
the package live in ``rmgeco/nn/encoders/`` and are found by name (:func:`shipped`); any
other is a path. Nothing is downloaded.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import numpy as np
from flax import serialization

from rmgeco.atomic import write_bytes_atomic

FORMAT, VERSION = "rmgeco-encoder", 1
SHIPPED = Path(__file__).parent / "encoders"
SUFFIX = ".msgpack"
ARCHITECTURE_KEYS = ("layer", "depth", "hidden", "heads", "skip", "features", "node_columns",
                     "edge_columns")  # fmt: skip


@dataclass(frozen=True)
class EncoderFile:
    """A loaded encoder file."""

    architecture: dict[str, Any]
    params: Any
    """The encoder's variables, as ``RMEncoder.init`` gives them (``{"params": ...}``)."""
    report: dict[str, Any]
    path: Path


def shipped() -> dict[str, Path]:
    """The encoders shipped in the package, by name (file name without ``.msgpack``)."""
    return {p.name.removesuffix(SUFFIX): p for p in sorted(SHIPPED.glob(f"*{SUFFIX}"))}


def resolve(name_or_path: str) -> Path:
    """A shipped encoder's file by name, else the path; FileNotFoundError naming both."""
    found = shipped()
    if name_or_path in found:
        return found[name_or_path]
    path = Path(name_or_path)
    if path.is_file():
        return path
    names = ", ".join(found) or "none"
    raise FileNotFoundError(f"encoder {name_or_path!r}: no such file, and no shipped encoder "
                            f"of that name (shipped: {names})")  # fmt: skip


def save(path: Path, architecture: dict[str, Any], params: Any, report: dict[str, Any]) -> None:
    """Write an encoder file (atomically: an interrupted save leaves the old file)."""
    missing = [k for k in ARCHITECTURE_KEYS if k not in architecture]
    if missing:
        raise ValueError(f"encoder architecture lacks {missing}")
    payload = {
        "format": FORMAT, "version": VERSION, "architecture": json.dumps(architecture),
        "report": json.dumps(report), "params": jax.tree.map(np.asarray, params),
    }  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(path, serialization.msgpack_serialize(payload))


def load(name_or_path: str) -> EncoderFile:
    """Read an encoder file (a shipped name or a path); ValueError if it is not one."""
    path = resolve(name_or_path)
    try:
        payload = serialization.msgpack_restore(path.read_bytes())
    except Exception as error:  # msgpack raises several kinds for a file that is not one
        raise ValueError(f"{path}: not an rmgeco encoder file ({error})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(f"{path}: not an rmgeco encoder file (no format {FORMAT!r})")
    if payload.get("version") != VERSION:
        raise ValueError(f"{path}: encoder file version {payload.get('version')!r}; this "
                         f"rmgeco reads version {VERSION}")  # fmt: skip
    architecture, report = json.loads(payload["architecture"]), json.loads(payload["report"])
    return EncoderFile(architecture, payload["params"], report, path)


def matched_params(file: EncoderFile, architecture: dict[str, Any], template: Any) -> Any:
    """The file's weights for a run of ``architecture`` whose freshly initialised encoder
    variables are ``template``; ValueError naming every difference otherwise."""
    differ = [f"{k}={file.architecture.get(k)!r} (this run: {architecture[k]!r})"
              for k in ARCHITECTURE_KEYS if file.architecture.get(k) != architecture[k]]  # fmt: skip
    if differ:
        raise ValueError(f"encoder {file.path} was pretrained for another GNN: "
                         + "; ".join(differ))  # fmt: skip
    want = jax.tree_util.tree_flatten_with_path(template)[0]
    got = dict(jax.tree_util.tree_flatten_with_path(file.params)[0])
    for key, leaf in want:
        have = got.get(key)
        if have is None or np.shape(have) != np.shape(leaf):
            where = jax.tree_util.keystr(key)
            raise ValueError(f"encoder {file.path}: weights {where} "
                             f"{'missing' if have is None else np.shape(have)}; the run's GNN "
                             f"has {np.shape(leaf)}")  # fmt: skip
    if len(got) != len(want):
        raise ValueError(f"encoder {file.path}: {len(got)} weight arrays, the run's GNN has "
                         f"{len(want)}")  # fmt: skip
    return jax.tree.unflatten(jax.tree.structure(template),
                              [np.asarray(got[key], np.float32) for key, _ in want])  # fmt: skip
