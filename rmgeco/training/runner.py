"""The Python loop between jitted chunks: evaluation, progress, early stopping, checkpoints.

``train(config, context_set)`` is the whole job: it builds the setup, evaluates at step 0,
then alternates a chunk of ``eval_interval`` steps (every seed at once) with a greedy
evaluation on every context set (on the schedule ``TrainConfig.is_eval_step`` gives: after
every chunk, or densely early and every ``late_eval_interval`` steps later), and returns :class:`Results`: the evaluation table (one row
per step, seed, context set and context), the per-chunk training metrics, the final state,
each seed's best parameters (by mean source return: what transfer loads) and timings.

Early stopping follows the original (SB3's ``StopTrainingOnNoModelImprovement``): a seed
stops after ``patience`` evaluations in a row without a better mean source return, counted
from ``min_steps`` on. All seeds share one program, so the run ends when every seed has
stopped; each seed's ``stop_step`` says where the original would have ended it.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from rmgeco.algorithms.inputs import Params
from rmgeco.core.contexts import ContextSet
from rmgeco.training import checkpoint
from rmgeco.training.evaluate import EvalResult, Evaluator, eval_table
from rmgeco.training.recent import recent_table
from rmgeco.training.results import EarlyStopping, Results, real_seeds, train_table
from rmgeco.training.setup import ContextArrays, Setup, make_setup
from rmgeco.training.start import StartFrom
from rmgeco.training.train import Trainer, TrainState, pad_seeds, run_seeds, seed_keys
from rmgeco.training.train_config import TrainConfig

EVAL_STREAM = 0x5EED
"""Evaluation keys are ``fold_in(run key, EVAL_STREAM)``, apart from the training stream."""
_compile_seconds = [0.0]


def _on_duration(event: str, duration_secs: float, **_: str | int) -> None:
    # JAX reports tracing, lowering and XLA compilation times under /jax/core/compile/.
    if event.startswith("/jax/core/compile/"):
        _compile_seconds[0] += duration_secs


jax.monitoring.register_event_duration_secs_listener(_on_duration)


def _mean_source_return(results: dict[str, EvalResult]) -> np.ndarray:
    return np.asarray(results["source"].episode_return, np.float64).mean(axis=(1, 2))


@jax.jit
def _keep_best(best: Any, params: Any, improved: jax.Array) -> Any:
    def pick(old: jax.Array, new: jax.Array) -> jax.Array:
        return jnp.where(improved.reshape((-1,) + (1,) * (new.ndim - 1)), new, old)

    return jax.tree.map(pick, best, params)


@dataclass
class _Run:
    """The loop's mutable state: the train state, best params, early stopping, tables."""

    state: TrainState
    best: Params
    early: EarlyStopping
    eval_rows: list[dict[str, Any]]
    train_rows: list[dict[str, Any]]
    episode_rows: list[dict[str, Any]]

    def saved(self) -> dict[str, Any]:
        early = {k: getattr(self.early, k) for k in ("best_return", "best_step", "since_best",
                                                     "stop_step")}  # fmt: skip
        return {"train": self.state, "best": self.best, "early": early}


def _save(folder: Path, run: _Run) -> None:
    checkpoint.save_run(folder, run.saved(), {"eval_rows": run.eval_rows,
                                               "train_rows": run.train_rows,
                                               "episode_rows": run.episode_rows})  # fmt: skip


def _resume(folder: Path, fresh: _Run) -> _Run:
    saved, history = checkpoint.restore_run(folder, fresh.saved())
    early = EarlyStopping(**{k: np.asarray(v) for k, v in saved["early"].items()})
    return _Run(saved["train"], saved["best"], early, history["eval_rows"],
                history["train_rows"], history.get("episode_rows", []))  # fmt: skip


def _progress(config: TrainConfig) -> Progress:
    return Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("{task.fields[rate]} steps/s"), TimeRemainingColumn(),
        TextColumn("{task.fields[status]}"), disable=not config.progress,
    )  # fmt: skip


LOOP_FIELDS = (
    "total_steps", "early_stopping_patience", "early_stopping_min_steps", "checkpoint_dir",
    "checkpoint_interval", "resume", "progress", "dense_eval_steps", "late_eval_interval",
)  # fmt: skip
"""TrainConfig fields only the Python loop reads: runs differing only there share programs."""


class Runner:
    """The compiled programs of a setup (train chunk, evaluation) and the loop around them.

    ``Runner(setup, contexts, eval_sets).run(config)`` may be called several times with
    configs that differ from ``setup.config`` only in :data:`LOOP_FIELDS` (longer runs,
    resumes, early stopping), without compiling again."""

    def __init__(
        self, setup: Setup, contexts: ContextArrays, eval_sets: dict[str, ContextArrays],
        trainer: Trainer | None = None, evaluator: Evaluator | None = None,
    ) -> None:  # fmt: skip
        self.setup = setup
        # Or programs already compiled, moved onto these arrays (rmgeco.experiments.programs).
        self.trainer = trainer or Trainer(setup, contexts)
        self.evaluator = evaluator or Evaluator(setup, eval_sets, setup.config.eval_episodes)

    def run(
        self, config: TrainConfig | None = None, embed_params: Any = None,
        start: StartFrom | None = None,
    ) -> Results:  # fmt: skip
        """Train from step 0 (or the checkpoint, with ``resume``); see the module docstring.
        ``start``: begin from trained agents instead of fresh ones (transfer)."""
        config = self._check(config or self.setup.config)
        start_compile = _compile_seconds[0]
        keys = pad_seeds(seed_keys(config), run_seeds(config.num_seeds))
        state = self.trainer.init(keys, embed_params)
        if start is not None:
            state = start.apply(state, self.trainer)
        best = jax.tree.map(jnp.copy, self.setup.algorithm.params(state.agent))
        run = _Run(state, best, EarlyStopping.start(len(keys)), [], [], [])
        folder = Path(config.checkpoint_dir) if config.checkpoint_dir else None
        if folder is not None and config.resume and (folder / checkpoint.CHECKPOINT).exists():
            run = _resume(folder, run)
        loop = _Loop(self, config, run, jax.vmap(jax.random.fold_in, (0, None))(keys, EVAL_STREAM))
        loop.train(folder)
        timings = loop.timings
        timings.update(_rate(timings.pop("steps"), timings.pop("steady_seconds"),
                             timings["trained_steps"], timings["train_seconds"]))  # fmt: skip
        timings["compile_seconds"] = _compile_seconds[0] - start_compile
        timings["devices"] = float(self.trainer.devices if self.trainer.sharded else 1)
        return real_seeds(Results(config, run.eval_rows, run.train_rows, run.state, run.best,
                                   run.early, timings, run.episode_rows))  # fmt: skip

    def _check(self, config: TrainConfig) -> TrainConfig:
        program = dataclasses.replace(
            config, **{name: getattr(self.setup.config, name) for name in LOOP_FIELDS}
        )
        if program != self.setup.config:
            raise ValueError("config differs from the runner's beyond LOOP_FIELDS")
        return config


def _rate(steps: float, steady: float, trained: float, seconds: float) -> dict[str, float]:
    """Env steps per second over the chunks after the process's first (which compiles);
    a run of one chunk (or resumed with one to go) has only that one, compile included,
    which says more than no rate at all (``rate_includes_compile`` 1)."""
    if steady:
        return {"steps_per_second": steps / steady, "rate_includes_compile": 0.0}
    return {"steps_per_second": trained / seconds if seconds else 0.0,
            "rate_includes_compile": 1.0}  # fmt: skip


class _Loop:
    """One call of :meth:`Runner.run`: chunks, evaluations, progress, checkpoints."""

    def __init__(self, runner: Runner, config: TrainConfig, run: _Run, eval_keys: jax.Array):
        self.runner, self.config, self.run, self.eval_keys = runner, config, run, eval_keys
        self.timings = dict.fromkeys(
            ("train_seconds", "eval_seconds", "steps", "steady_seconds", "trained_steps"), 0.0
        )

    def evaluate(self, step: int) -> str:
        """Evaluate every seed, record the rows, best params and early stopping."""
        began, run = time.perf_counter(), self.run
        params = self.runner.setup.algorithm.params(run.state.agent)
        results = self.runner.evaluator(params, self.eval_keys)
        run.eval_rows += eval_table(step, results)
        returns = _mean_source_return(results)
        improved = run.early.update(self.config, step, returns)
        run.best = _keep_best(run.best, params, jnp.asarray(improved))
        self.timings["eval_seconds"] += time.perf_counter() - began
        success = float(np.asarray(results["source"].success).mean())
        return f"source return {returns.mean():.1f} success {success:.2f}"

    def chunk(self, first: bool) -> int:
        """One chunk of every seed; returns the new step."""
        config, run = self.config, self.run
        began = time.perf_counter()
        run.state, stats = self.runner.trainer.chunk(run.state)
        step = int(run.state.step)  # waits for the chunk
        seconds = time.perf_counter() - began
        self.timings["train_seconds"] += seconds
        self.timings["trained_steps"] += config.eval_interval * config.num_seeds
        if not first:  # the first chunk of a process includes compiling it
            self.timings["steps"] += config.eval_interval * config.num_seeds
            self.timings["steady_seconds"] += seconds
        epsilon = float(self.runner.setup.algorithm.epsilon(step))
        self.rate = config.eval_interval * config.num_seeds / seconds
        run.train_rows += train_table(step, stats, epsilon, round(self.rate, 1))
        if run.state.recent is not None:
            run.episode_rows += recent_table(step, run.state.recent)
        return step

    def train(self, folder: Path | None) -> None:
        config, run = self.config, self.run
        step = int(run.state.step)
        status = self.evaluate(0) if step == 0 else "resumed"
        first = True
        with _progress(config) as bar:
            task = bar.add_task("train", total=config.total_steps, completed=step, rate="-",
                                status=status)  # fmt: skip
            while step < config.total_steps and not run.early.all_stopped():
                step, first = self.chunk(first), False
                if config.is_eval_step(step):
                    status = self.evaluate(step)
                bar.update(task, completed=step, rate=f"{self.rate:,.0f}", status=status)
                interval = config.checkpoint_interval
                if folder is not None and interval is not None and step % interval == 0:
                    _save(folder, run)
        if folder is not None:
            _save(folder, run)


def run(
    setup: Setup, contexts: ContextArrays, eval_sets: dict[str, ContextArrays],
    embed_params: Any = None, start: StartFrom | None = None,
) -> Results:  # fmt: skip
    """Train ``setup`` on ``contexts``, evaluating on ``eval_sets`` (with ``"source"``)."""
    return Runner(setup, contexts, eval_sets).run(embed_params=embed_params, start=start)


def train(
    config: TrainConfig, contexts: ContextSet, eval_sets: Sequence[str] = ("source", "target"),
    embed_params: Any = None, start: StartFrom | None = None,
) -> Results:  # fmt: skip
    """Train on ``contexts``'s source set, evaluating on the named sets (see :func:`run`);
    ``embed_params`` seeds the GNN (e.g. pretrained ones, with ``geco_frozen``); ``start``
    begins from trained agents (transfer)."""
    setup, source, sets = make_setup(config, contexts, ("source", *eval_sets))
    return run(setup, source, sets, embed_params, start)
