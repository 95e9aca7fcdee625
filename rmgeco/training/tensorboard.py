"""A run's scalars as TensorBoard event files (``--log tensorboard``; the ``tensorboard``
extra, tensorboardX), one folder per seed, with CleanRL's tag names where CleanRL has one.

Per seed ``i``, in ``<folder>/seed_<i>/``, at each chunk's last step (``train.csv``'s rows):

====================== ==================================================================
tag                    value (``train.csv`` column)
====================== ==================================================================
charts/episodic_return mean return of the training episodes that ended in the chunk (return)
charts/episodic_length their mean length (length)
charts/success         their success rate (success)
charts/epsilon         the exploration rate (epsilon)
charts/SPS             env steps per second of the chunk, all seeds together (sps)
losses/td_loss         mean loss of the chunk's updates (loss)
losses/q_values        mean Q-value of the taken actions (q_mean)
losses/td_abs          mean absolute TD error (td_abs)
losses/grad_norm       mean gradient norm (grad_norm)
====================== ==================================================================

and at every evaluation step (``eval.csv``): ``eval/<set>_return`` and
``eval/<set>_success``, the greedy means over the set's contexts (``set``: source, target).
A chunk without a finished episode or an update has no value for those tags.
"""

from __future__ import annotations

import importlib.util
from collections import defaultdict
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Literal

TRAIN_TAGS = {
    "return": "charts/episodic_return", "length": "charts/episodic_length",
    "success": "charts/success", "epsilon": "charts/epsilon", "sps": "charts/SPS",
    "loss": "losses/td_loss", "q_mean": "losses/q_values", "td_abs": "losses/td_abs",
    "grad_norm": "losses/grad_norm",
}  # fmt: skip
"""``train.csv`` column -> TensorBoard tag."""
LogFormat = Literal["csv", "tensorboard"]


def check_tensorboard() -> None:
    """ValueError with the install line when tensorboardX (the extra) is missing."""
    if importlib.util.find_spec("tensorboardX") is None:
        raise ValueError("--log tensorboard needs the tensorboard extra: "
                         "pip install -e '.[tensorboard]'")  # fmt: skip


def summary_writer(folder: Path) -> Any:
    """A tensorboardX ``SummaryWriter`` on ``folder`` (see :func:`check_tensorboard`)."""
    check_tensorboard()
    from tensorboardX import SummaryWriter

    return SummaryWriter(str(folder))


def write_events(
    folder: str | Path,
    train_rows: Iterable[Mapping[str, Any]],
    eval_rows: Iterable[Mapping[str, Any]],
) -> list[Path]:
    """Event files of one run in ``folder/seed_<i>/``, written from the run's rows (a resumed
    run's rows include the earlier part: earlier event files there are replaced); returns
    the seed folders."""
    folder = Path(folder)
    scalars: dict[int, list[tuple[str, int, float]]] = defaultdict(list)
    for row in train_rows:
        for column, tag in TRAIN_TAGS.items():
            if row.get(column) is not None:
                scalars[int(row["seed"])].append((tag, int(row["step"]), float(row[column])))
    groups: dict[tuple[int, int, str], list[Mapping[str, Any]]] = defaultdict(list)
    for row in eval_rows:
        groups[(int(row["seed"]), int(row["step"]), str(row["set"]))].append(row)
    for (seed, step, name), rows in sorted(groups.items()):
        for column in ("return", "success"):
            mean = sum(float(r[column]) for r in rows) / len(rows)
            scalars[seed].append((f"eval/{name}_{column}", step, mean))
    written = []
    for seed, values in sorted(scalars.items()):
        path = folder / f"seed_{seed}"
        for old in path.glob("events.out.tfevents.*"):
            old.unlink()
        writer = summary_writer(path)
        for tag, step, value in values:
            writer.add_scalar(tag, value, step)
        writer.close()
        written.append(path)
    return written


def read_scalars(folder: str | Path) -> dict[str, list[tuple[int, float]]]:
    """Every scalar of the event files in ``folder``, ``{tag: [(step, value), ...]}``, read by
    TensorBoard's own event reader (the ``tensorboard`` package; ValueError without it)."""
    try:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    except ImportError:
        raise ValueError("reading event files needs the tensorboard package: "
                         "pip install -e '.[tensorboard]'") from None  # fmt: skip
    events = EventAccumulator(str(folder), size_guidance={"scalars": 0})  # 0: keep them all
    events.Reload()
    return {tag: [(e.step, e.value) for e in events.Scalars(tag)]
            for tag in events.Tags()["scalars"]}  # fmt: skip
