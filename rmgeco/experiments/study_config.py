"""One transfer experiment's configuration: :class:`ExperimentConfig` (read by ``tyro``).

An experiment is a grid: every resolution x every variant x every source-set size gets a
source training run and a transfer run; every resolution x variant gets one from-scratch
baseline on the target (shared by the source sizes, whose target contexts are the same:
``ContextSpace.sample`` draws the targets first). Each run trains ``train.num_seeds`` seeds at
once. The runs' training configuration is one nested :class:`TrainConfig` (``train``), whose
flags have no prefix on the command line (``--num-seeds``, ``--algo.learning-rate``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import tyro

from rmgeco.algorithms import spec_of
from rmgeco.config_json import config_fields
from rmgeco.core.registry import domain_of, get_context_space, task_defaults
from rmgeco.core.task import parse_resolution, parse_task_options
from rmgeco.experiments.variants import canonical, parse_variant
from rmgeco.training.train_config import TrainConfig

TransferFrom = Literal["best", "final"]
RENAMED = {"sector_sizes": "resolutions"}
"""Fields of studies stored before 2026-12-21, by their old names."""
STUDY_TRAINING = TrainConfig(num_seeds=15, total_steps=100_000, eval_interval=2_500)
"""A study's training defaults: the paper's 15 seeds and 100,000 source steps."""


def resolution_label(size: str) -> str:
    """``"1"`` -> ``"1x1"``, ``"whole"`` -> ``"whole"``: how results name a resolution."""
    parsed = parse_resolution(size)
    return "whole" if parsed in (None, "whole") else f"{parsed}x{parsed}"


@dataclass(frozen=True)
class ExperimentConfig:
    """A transfer study: what to train, on which contexts, how long, how many seeds."""

    name: str = "custom"
    """Experiment name (the preset's, or your own)."""
    setting: str = "gn"
    """Task: a registered task's name (the list is under the usage line)."""
    context_space: str | None = None
    """Context space: a registered space that draws the task's contexts; None: the task's
    default (Multi-Taxi: obstacles; Office: tasks)."""
    resolutions: tuple[str, ...] | None = None
    """RM resolutions to compare, coarse to fine, as the task reads them (Multi-Taxi: sector
    sides in cells or 'whole'); None: the task's (Multi-Taxi: whole 2 1, the paper's 3 / 6 /
    18 states on 4x4)."""
    task_options: Annotated[tuple[str, ...], tyro.conf.arg(name="task-option"),
                            tyro.conf.UseAppendAction] = ()  # fmt: skip
    """The task's and the space's options, each KEY=VALUE (VALUE read as JSON when it is,
    e.g. max_steps=500 or domain_map='"small"') or one JSON object; repeat the flag. The
    space and the task check them and name what is allowed."""
    variants: tuple[str, ...] = ("AS+RS", "AS+RS+GECO")
    """Modification sets, each 'plain' or names joined by '+' (AS, RS, GECO, GECOUPT, CRM); a GECO
    variant may name its readout after '@' (fig8: 'AS+RS+GECO@mean') and its own GNN after
    commas ('AS+RS+GECO,layer=gine,depth=6'; keys layer, depth, hidden, heads)."""
    source_sizes: tuple[int, ...] = (1, 5, 10)
    """Source-set sizes (number of source contexts) to transfer from."""
    num_target: int = 1
    """Target contexts (the paper: one)."""
    context_seed: int = 0
    """Seed of the context draws."""
    context_draws: int = 1
    """Context draws the study runs on: one study per seed ``context_seed``,
    ``context_seed + 1``, ... (each in its own folder, ``draw-<seed>``), summarised together
    with CIs from a hierarchical bootstrap over draws, then seeds (``docs/metrics.md``)."""
    eval_sources: int | None = None
    """Evaluate the source contexts, in every phase, on the first this many of them (the
    draw is random, so they are a random sample: the source curve and the targets' view of
    the sources from far fewer episodes, with hundreds of sources); None: all of them.
    Training always uses every source."""
    target_steps: int = 50_000
    """Environment steps per seed on the target (transfer and scratch); the source runs'
    are --total-steps."""
    transfer_from: TransferFrom = "best"
    """Source weights the transfer starts from: the best evaluation's or the final ones."""
    restart_epsilon: bool = True
    """Restart epsilon at its start value on the target (the original); else keep the end value."""
    carry_buffer: bool = False
    """Carry the source run's replay buffer into the transfer (the original: no)."""
    threshold: float = 0.9
    """Time-to-threshold: this fraction of the way from the worst to the optimal return."""
    jumpstart_evals: int = 1
    """Jumpstart averages the first this many evaluations after transfer."""
    train: Annotated[TrainConfig, tyro.conf.arg(name="")] = STUDY_TRAINING
    """Every run's training configuration (algorithm, GNN, seeds, schedule); the variants
    set the modifications, the phases the lengths."""

    def __post_init__(self) -> None:
        domain_of(self.setting)
        get_context_space(self.space_name, self.setting)
        for size in self.resolution_names:
            parse_resolution(size)
        parse_task_options(self.task_options)
        self.all_variants()
        if not self.source_sizes or min(self.source_sizes) < 1:
            raise ValueError(f"source_sizes {self.source_sizes}: need at least one size >= 1")
        for name in ("num_target", "target_steps", "jumpstart_evals", "context_draws"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}={getattr(self, name)}: must be at least 1")
        if self.eval_sources is not None and (
            not isinstance(self.eval_sources, int) or self.eval_sources < 1
        ):
            raise ValueError(f"eval_sources={self.eval_sources!r}: None (every source context) "
                             "or a number of them, at least 1")  # fmt: skip
        if self.target_steps % self.train.eval_interval:
            raise ValueError(f"target_steps={self.target_steps} must be a multiple of "
                             f"eval_interval={self.train.eval_interval}")  # fmt: skip
        if not 0.0 < self.threshold <= 1.0:
            raise ValueError(f"threshold={self.threshold}: a fraction in (0, 1]")
        for variant in self.all_variants():
            self.train_config(variant, "source")  # each run's config is valid (e.g. CRM+pqn)

    @property
    def space_name(self) -> str:
        """The context space: the one given, else the task's default."""
        return self.context_space or task_defaults(self.setting).context_space

    @property
    def resolution_names(self) -> tuple[str, ...]:
        """The resolutions compared: those given, else the task's defaults."""
        return self.resolutions or task_defaults(self.setting).resolutions

    @property
    def space_options(self) -> dict[str, Any]:
        """``task_options`` as keywords of the space's ``sample``."""
        return parse_task_options(self.task_options)

    def all_variants(self) -> tuple[str, ...]:
        """The variants' canonical names (``"rs+as"`` -> ``"AS+RS"``, see
        :mod:`rmgeco.experiments.variants`)."""
        names = [canonical(variant) for variant in self.variants]
        if len(set(names)) < len(names):
            raise ValueError(f"variants {self.variants} name one variant twice")
        return tuple(names)

    def train_config(self, variant: str, phase: str) -> TrainConfig:
        """The TrainConfig of one run: ``phase`` 'source', 'transfer' or 'scratch'."""
        algo: Any = self.train.algo
        if (phase == "transfer" and not self.restart_epsilon
                and spec_of(algo).supports.decaying_epsilon):  # fmt: skip
            algo = dataclasses.replace(algo, epsilon_start=algo.epsilon_end)
        return dataclasses.replace(
            self.train, algo=algo,
            total_steps=self.train.total_steps if phase == "source" else self.target_steps,
            **parse_variant(variant).train_fields(),
        )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """JSON-able (what the results store hashes), the algorithm's name included; the
        context space and resolutions as run, so a default typed out is the same study."""
        data = {**dataclasses.asdict(self), "train": self.train.to_dict()}
        data |= {"context_space": self.space_name, "resolutions": list(self.resolution_names)}
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExperimentConfig:
        """The config :meth:`to_dict` wrote (e.g. a study's ``manifest.json``; one written
        before 2026-12-21 names the resolutions ``sector_sizes``)."""
        fields = {RENAMED.get(key, key): value for key, value in data.items()}
        train = TrainConfig.from_dict(fields.pop("train", {}))
        return cls(train=train, **config_fields(cls, fields))
