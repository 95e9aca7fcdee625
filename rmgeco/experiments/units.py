"""A transfer study's work units: the plan (every phase, variant, resolution and source
size of an :class:`ExperimentConfig`), the context set of each, and running one unit into
the results store (:func:`run_unit`). :mod:`rmgeco.experiments.transfer_protocol` runs the plan with
an executor."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp

from rmgeco.core.contexts import ContextSet
from rmgeco.core.registry import get_context_space
from rmgeco.core.task import parse_resolution
from rmgeco.experiments.programs import Programs
from rmgeco.experiments.store import ResultsStore
from rmgeco.experiments.study_config import ExperimentConfig, resolution_label
from rmgeco.training import checkpoint
from rmgeco.training.runner import Results, Runner
from rmgeco.training.setup import Shapes, make_setup, run_shapes
from rmgeco.training.start import StartFrom
from rmgeco.training.tensorboard import write_events
from rmgeco.training.train import pad_seeds, run_seeds, seed_keys

PHASES = ("source", "transfer", "scratch")
_SWAP = {"source": "target", "target": "source"}


@dataclass(frozen=True)
class Unit:
    """One training run of the experiment."""

    phase: str
    variant: str
    resolution: str
    source_size: int
    """Source contexts the run (or its transfer's source) used; 0 for scratch."""

    @property
    def name(self) -> str:
        """The store's unit name, e.g. ``source/AS+RS+GECO/1x1/n=5``."""
        return (
            f"{self.phase}/{self.variant}/{resolution_label(self.resolution)}/n={self.source_size}"
        )

    def source(self) -> Unit:
        """The source run a transfer starts from."""
        return dataclasses.replace(self, phase="source")


def plan(config: ExperimentConfig) -> list[Unit]:
    """Every unit in running order (a transfer right after its source)."""
    units = []
    for resolution in config.resolution_names:
        for variant in config.all_variants():
            units.append(Unit("scratch", variant, resolution, 0))
            for n in config.source_sizes:
                units += [
                    Unit("source", variant, resolution, n),
                    Unit("transfer", variant, resolution, n),
                ]
    return units


def context_set(config: ExperimentConfig, resolution: str, num_source: int) -> ContextSet:
    """The contexts of one source size; the targets are the same for every size and
    resolution (drawn first from the same seed)."""
    return get_context_space(config.space_name, config.setting).sample(
        config.setting, num_source, config.num_target, config.context_seed,
        parse_resolution(resolution), **config.space_options,
    )  # fmt: skip


def on_target(contexts: ContextSet) -> ContextSet:
    """The same set with source and target swapped: training on it trains on the target."""
    return dataclasses.replace(contexts, source=contexts.target, target=contexts.source)


def store_rows(unit: Unit, results: Results, swapped: bool) -> list[dict[str, Any]]:
    """A run's evaluation rows in the store's columns."""
    rows = []
    for row in results.eval_rows:
        which = _SWAP[row["set"]] if swapped else row["set"]
        rows.append({
            "phase": unit.phase, "variant": unit.variant, "source_size": unit.source_size,
            "sector_size": resolution_label(unit.resolution), "seed": row["seed"],
            "step": row["step"], "context_set": which, "context": row["context"],
            "return": row["return"], "success": row["success"], "length": row["length"],
        })  # fmt: skip
    return rows


def unit_contexts(config: ExperimentConfig, unit: Unit) -> ContextSet:
    """The context set a unit trains on (its source set, or the target for the target
    phases) and is evaluated on (both sets)."""
    contexts = context_set(config, unit.resolution, max(unit.source_size, 1))
    return contexts if unit.phase == "source" else on_target(contexts)


def _eval_sets(contexts: ContextSet) -> tuple[str, ...]:
    return ("source", "target") if contexts.target else ("source",)


def _eval_limits(config: ExperimentConfig, unit: Unit) -> dict[str, int]:
    """How many of the study's source contexts a unit evaluates (``eval_sources``): its
    "source" set in the source phase, its "target" set (the sources, swapped) after it."""
    if config.eval_sources is None:
        return {}
    return {"source" if unit.phase == "source" else "target": config.eval_sources}


def check_units(config: ExperimentConfig, units: Sequence[Unit]) -> None:
    """Set up the first unit of each variant and phase (nothing runs or compiles): what
    does not fit (an encoder and the task's observation, an algorithm and a modification)
    is refused before the study writes its first file, not in its first unit."""
    seen: set[tuple[str, str]] = set()
    for unit in units:
        if (unit.variant, unit.phase) not in seen:
            seen.add((unit.variant, unit.phase))
            contexts = unit_contexts(config, unit)
            make_setup(config.train_config(unit.variant, unit.phase), contexts,
                       _eval_sets(contexts), eval_limits=_eval_limits(config, unit))  # fmt: skip


def study_shapes(config: ExperimentConfig, units: Sequence[Unit]) -> dict[str, Shapes]:
    """Per resolution, the largest :class:`Shapes` of its units' reward machines: every
    unit of one resolution is padded to them (exactly: results do not change), so units
    with as many contexts have arrays of the same shapes and share programs
    (:mod:`rmgeco.experiments.programs`)."""
    shapes: dict[str, Shapes] = {}
    for unit in units:
        contexts = unit_contexts(config, unit)
        train_config = config.train_config(unit.variant, unit.phase)
        names = [n for n in _eval_sets(contexts) if contexts.contexts(n)]  # type: ignore[arg-type]
        own = run_shapes(train_config, {n: contexts.machines(n) for n in {"source", *names}})  # type: ignore[arg-type]
        known = shapes.get(unit.resolution)
        shapes[unit.resolution] = own if known is None else known.union(own)
    return shapes


def _runner(
    config: ExperimentConfig, unit: Unit, contexts: ContextSet, shapes: Shapes | None,
    programs: Programs | None,
) -> tuple[Runner, Any]:  # fmt: skip
    """The unit's runner, with programs of earlier units where they fit (``programs``)."""
    train_config = config.train_config(unit.variant, unit.phase)
    setup, arrays, eval_sets = make_setup(train_config, contexts, _eval_sets(contexts), shapes,
                                          _eval_limits(config, unit))  # fmt: skip
    if programs is None:
        return Runner(setup, arrays, eval_sets), train_config
    return programs.runner(setup, arrays, eval_sets, unit.resolution), train_config


def _like(runner: Runner, seeds: int, part: Callable[[Any], Any]) -> Any:
    """Zeros shaped like ``part`` of ``seeds`` runs' state (the template to load into)."""
    keys = pad_seeds(seed_keys(runner.setup.config), run_seeds(seeds))
    shapes = part(jax.eval_shape(runner.trainer.init, keys))
    return jax.tree.map(lambda s: jnp.zeros((seeds, *s.shape[1:]), s.dtype), shapes)


def run_unit(
    config: ExperimentConfig, store: ResultsStore, unit: Unit, events: Path | None = None,
    shapes: Shapes | None = None, programs: Programs | None = None,
) -> dict[str, float]:  # fmt: skip
    """Train one unit and save its rows (and a source's weights) to the store; with
    ``events``, also its TensorBoard event files in ``events/<unit>/seed_<i>``; padded to
    ``shapes`` (:func:`study_shapes`) where given, with the compiled ``programs`` of
    earlier units where they fit. Returns the seconds saved with it (wall, compile)."""
    began = time.perf_counter()
    contexts = unit_contexts(config, unit)
    if unit.phase == "source":
        runner, train_config = _runner(config, unit, contexts, shapes, programs)
        results = runner.run(train_config)
        _events(events, unit, results, swapped=False)
        params_of = runner.setup.algorithm.params
        weights = (results.best_params if config.transfer_from == "best"
                   else _final(results, params_of))  # fmt: skip
        blobs = {"params": checkpoint.to_bytes(weights)}
        if config.carry_buffer:
            buffer = jax.tree.map(
                lambda leaf: leaf[: config.train.num_seeds], _buffer(results.state)
            )
            blobs["buffer"] = checkpoint.to_bytes(buffer)
        seconds = _seconds(began, results)
        store.save_unit(unit.name, store_rows(unit, results, False), extra_files=blobs,
                        seconds=seconds)  # fmt: skip
        return seconds
    runner, train_config = _runner(config, unit, contexts, shapes, programs)
    start = None
    if unit.phase == "transfer":
        source = unit.source().name
        params_of = runner.setup.algorithm.params
        like = _like(runner, config.train.num_seeds, lambda state: params_of(state.agent))
        params = store.decode_blob(source, "params", lambda data: checkpoint.from_bytes(like, data))
        buffer = None
        if config.carry_buffer:
            like = _like(runner, config.train.num_seeds, _buffer)
            buffer = store.decode_blob(source, "buffer",
                                       lambda data: checkpoint.from_bytes(like, data))  # fmt: skip
        start = StartFrom(params, buffer)
    results = runner.run(train_config, start=start)
    _events(events, unit, results, swapped=True)
    seconds = _seconds(began, results)
    store.save_unit(unit.name, store_rows(unit, results, True), seconds=seconds)
    return seconds


def _seconds(began: float, results: Results) -> dict[str, float]:
    """A unit's wall time and the part of it spent compiling (tracing, lowering, XLA
    compilation or reading the compile cache)."""
    return {"wall": time.perf_counter() - began, "compile": results.timings["compile_seconds"]}


def _events(events: Path | None, unit: Unit, results: Results, swapped: bool) -> None:
    """A unit's TensorBoard files, its context sets named as in the store."""
    if events is None:
        return
    names = {"source": "target", "target": "source"} if swapped else {}
    rows = [{**r, "set": names.get(r["set"], r["set"])} for r in results.eval_rows]
    write_events(events / unit.name.replace("/", "__"), results.train_rows, rows)


def _buffer(state: Any) -> Any:
    buffer = getattr(state.agent, "buffer", None)
    if buffer is None:
        raise ValueError("carry_buffer needs an algorithm with a replay buffer (dqn)")
    return buffer


def _final(results: Results, params_of: Callable[[Any], Any]) -> Any:
    n = results.config.num_seeds
    return jax.tree.map(lambda leaf: leaf[:n], params_of(results.state.agent))
