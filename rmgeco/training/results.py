"""What a training run returns (:class:`Results`) and the per-seed bookkeeping it needs:
early stopping (the original's rule) and the tables of evaluations and training metrics."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jax
import numpy as np

from rmgeco.algorithms.inputs import Params
from rmgeco.atomic import write_text_atomic
from rmgeco.training.train import ChunkStats, TrainState
from rmgeco.training.train_config import TrainConfig


@dataclass
class EarlyStopping:
    """Per-seed best mean source return and evaluations since it improved."""

    best_return: np.ndarray
    best_step: np.ndarray
    since_best: np.ndarray
    stop_step: np.ndarray  # -1 while the seed runs

    @classmethod
    def start(cls, num_seeds: int) -> EarlyStopping:
        full = lambda value, dtype: np.full(num_seeds, value, dtype)  # noqa: E731
        return cls(full(-np.inf, np.float64), full(-1, np.int64), full(0, np.int64),
                   full(-1, np.int64))  # fmt: skip

    def update(self, config: TrainConfig, step: int, returns: np.ndarray) -> np.ndarray:
        """Record one evaluation; the seeds whose return improved (strictly, as SB3)."""
        improved = returns > self.best_return
        self.best_return = np.where(improved, returns, self.best_return)
        self.best_step = np.where(improved, step, self.best_step)
        counted = ~improved & (step >= config.early_stopping_min_steps)
        self.since_best = np.where(improved, 0, self.since_best + counted)
        patience = config.early_stopping_patience
        if patience is not None:
            stop = (self.since_best >= patience) & (self.stop_step < 0)
            self.stop_step = np.where(stop, step, self.stop_step)
        return improved

    def all_stopped(self) -> bool:
        return bool(np.all(self.stop_step >= 0))


@dataclass
class Results:
    """What a run returns; the tables are lists of flat dicts (``pandas.DataFrame(rows)``)."""

    config: TrainConfig
    eval_rows: list[dict[str, Any]]
    """One row per (step, seed, context set, context): return, success, length (means)."""
    train_rows: list[dict[str, Any]]
    """One row per (chunk end step, seed): training episodes and update diagnostics."""
    state: TrainState
    """The final train state (with any padding seeds: see ``train.run_seeds``)."""
    best_params: Params
    """Each seed's parameters at its best mean source return (seed-batched)."""
    early: EarlyStopping
    timings: dict[str, float] = field(default_factory=dict)
    """steps_per_second (aggregate env steps, learning included), trained_steps (the env
    steps of all seeds trained by this call: 0 for a resumed run that was done),
    compile_seconds, ..."""
    episode_rows: list[dict[str, Any]] = field(default_factory=list)
    """With ``recent_episodes``: one row per (chunk end step, seed, context) of the seed's
    last training episodes (:func:`rmgeco.training.recent.recent_table`); else empty."""

    def save(self, folder: str | Path) -> None:
        """``eval.csv``, ``train.csv`` (and ``episodes.csv`` with ``recent_episodes``) and
        ``summary.json`` in ``folder``, written atomically."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        write_text_atomic(folder / "eval.csv", _csv(self.eval_rows))
        write_text_atomic(folder / "train.csv", _csv(self.train_rows))
        if self.episode_rows:
            write_text_atomic(folder / "episodes.csv", _csv(self.episode_rows))
        summary = {
            "config": self.config.to_dict(),
            "timings": self.timings,
            "best_step": self.early.best_step.tolist(),
            "best_source_return": self.early.best_return.tolist(),
            "stop_step": [None if s < 0 else int(s) for s in self.early.stop_step],
        }
        write_text_atomic(folder / "summary.json", json.dumps(summary, indent=2) + "\n")


def _csv(rows: list[dict[str, Any]]) -> str:
    text = io.StringIO()
    if rows:
        writer = csv.DictWriter(text, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return text.getvalue()


def train_table(
    step: int, stats: ChunkStats, epsilon: float, steps_per_second: float
) -> list[dict[str, Any]]:
    """Rows of one chunk's training metrics, per seed (None where nothing was counted, e.g.
    the return of a chunk in which no episode ended: JSON and CSV have no NaN);
    ``epsilon``: the exploration rate at ``step``; ``steps_per_second``: the chunk's env
    steps of all seeds over its wall time (``sps``, the one column that is not a function of
    the seeds)."""
    host = jax.tree.map(lambda x: np.asarray(x, np.float64), stats)
    per_episode = lambda total: total / np.where(host.episodes > 0, host.episodes, np.nan)  # noqa: E731
    per_update = lambda total: total / np.where(host.updates > 0, host.updates, np.nan)  # noqa: E731
    columns = {
        "episodes": host.episodes, "return": per_episode(host.return_sum),
        "success": per_episode(host.successes), "length": per_episode(host.length_sum),
        "updates": host.updates, "loss": per_update(host.loss_sum),
        "q_mean": per_update(host.q_sum), "td_abs": per_update(host.td_abs_sum),
        "grad_norm": per_update(host.grad_norm_sum),
    }  # fmt: skip
    return [
        {"step": step, "seed": seed, **{k: _number(v[seed]) for k, v in columns.items()},
         "epsilon": epsilon, "sps": steps_per_second}
        for seed in range(len(host.episodes))
    ]  # fmt: skip


def _number(value: float) -> float | None:
    return None if np.isnan(value) else float(value)


def real_seeds(results: Results) -> Results:
    """Results without the padding seeds (copies of the last seed; ``state`` keeps them)."""
    n = results.config.num_seeds
    early = EarlyStopping(**{k: v[:n] for k, v in dataclasses.asdict(results.early).items()})
    return dataclasses.replace(
        results,
        eval_rows=[row for row in results.eval_rows if row["seed"] < n],
        train_rows=[row for row in results.train_rows if row["seed"] < n],
        episode_rows=[row for row in results.episode_rows if row["seed"] < n],
        best_params=jax.tree.map(lambda leaf: leaf[:n], results.best_params),
        early=early,
    )
