"""Configuration of a training run: :class:`TrainConfig` (configuration only; the run's
setup resolved from it is `rmgeco.training.setup`).

:class:`TrainConfig`: the DQN preset, the modifications, the GNN, the loop. Every field has a
one-line docstring, which ``tyro`` turns into ``--help``. It is frozen (hashable): the jitted
training program is built from it once.

Abstract state (AS). The paper appends "the current abstract state in the RM"; its code
appended the proposition vector (the label ``L(s)`` of the current env state), which is the
default here (``abstract_state_kind="labels"``). ``"rm_state"`` appends the one-hot of the
current RM state instead (padded to the largest machine of the run), the reading of the
paper's text; for the sector RMs of Grid Navigation both carry the taxi's sector.
``"machine_state"`` appends a one-hot over every non-terminal (machine, state) pair of the
source contexts' distinct machines: the reward-machine literature's RM one-hot, which says
which task is on as well (Water's and Craft's multi-task protocols; zeros for a machine the
source set lacks, so it does not transfer).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal, TypeVar

import tyro

from rmgeco.algorithms import algorithms, get_algorithm, spec_of
from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.config_json import config_fields
from rmgeco.field_checks import check_fields

AbstractStateKind = Literal["labels", "rm_state", "machine_state"]
GraphFeatures = Literal["all", "paper", "placed", "places"]
GNNSkip = Literal["none", "residual"]
Readout = Literal["current", "mean", "both", "successors"]
GNNLayer = Literal["gat", "gatv2", "gine"]
GNNBackend = Literal["dense", "segment", "incidence"]
DropoutImpl = Literal["hash", "threefry"]
GNNEncode = Literal["bank", "rows"]
ContextOrder = Literal["uniform", "round_robin"]
T = TypeVar("T")
SetByCommand = Annotated[T, tyro.conf.Suppress]
"""A field the commands set from their own options (``--mods``, ``--variants``, ``--out``,
``--resume``): left out of the command line, so that no option exists twice."""


@dataclass(frozen=True)
class TrainConfig:
    """One training configuration: algorithm, modifications, GNN, schedule, checkpoints."""

    # Any, not AlgorithmConfig: tyro then reads --algo.FIELD from the default's own class, which
    # is any registered algorithm's config (a Protocol annotation makes it one opaque flag).
    algo: Any = field(default_factory=lambda: DEFAULT)
    """The algorithm and its hyperparameters: a registered algorithm's config
    (`rmgeco.algorithms`; default DQN's DEFAULT)."""
    abstract_state: SetByCommand[bool] = False
    """AS: append the current abstract state (see abstract_state_kind) to the Q-net input."""
    abstract_state_kind: AbstractStateKind = "labels"
    """AS vector: 'labels' (the current proposition vector, as the original), 'rm_state' (the
    RM state's one-hot) or 'machine_state' (one-hot over the source machines' states)."""
    reward_shaping: SetByCommand[bool] = False
    """RS: learn from the shaped RM reward instead of the environment's reward."""
    rm_reward_scale: float = 1.0
    """With RS, the learning reward's scale (algo.reward_scale is the env reward's)."""
    counterfactual: SetByCommand[bool] = False
    """CRM: learn from every RM state's counterfactual experience of each step (DQN, Q-learning)."""
    state_networks: SetByCommand[bool] = False
    """QRM (with CRM and AS 'machine_state'): one Q-network per (machine, state) pair, each
    learnt from its own counterfactuals (DQN); without it CRM trains one network for all."""
    geco: SetByCommand[bool] = False
    """GECO: append the GNN embedding of the context's RM; the GNN trains with the Q-net."""
    geco_frozen: SetByCommand[bool] = False
    """GECO-frozen: GECO with the GNN weights kept fixed (initial or pretrained ones)."""
    gnn_layer: GNNLayer = "gat"
    """GNN message-passing layer: 'gat' (PyG GATConv, the paper's), 'gatv2' or 'gine'."""
    gnn_depth: int = 3
    """Number of GNN layers."""
    gnn_hidden: int = 32
    """Width of every GNN layer (the embedding size with the 'current' readout)."""
    gnn_heads: int = 1
    """Attention heads of the GAT layers."""
    gnn_skip: GNNSkip = "none"
    """'residual': every GNN layer adds its output to its input where the widths match
    (x + layer(x)), so a deep GNN, as deep as the machine's diameter, keeps its features."""
    gnn_readout: Readout = "current"
    """GNN readout: the current RM state's node, the mean of all nodes, both, or
    'successors' (the current node, then the mean of its successors that lie up, down, left,
    right: machines whose states have places, Multi-Taxi's)."""
    gnn_dropout: float = 0.5
    """Dropout between GNN layers during updates (acting and evaluation are deterministic)."""
    gnn_backend: GNNBackend = "dense"
    """GNN edge operations: 'dense' (a receiver x sender grid: fastest for many seeds on CPU),
    'segment' or 'incidence' (see docs/gnn.md)."""
    gnn_dropout_impl: DropoutImpl = "hash"
    """GNN dropout masks: 'hash' (a counter hash: cheap on CPU) or 'threefry' (nn.Dropout)."""
    gnn_encode: GNNEncode = "bank"
    """Which machines the GNN encodes in training: the 'bank' (every context's, once per
    update and once after it for acting: cheapest for a few contexts) or the 'rows' (only
    the sampled experiences' machines, and the acting context's at each step: for hundreds
    of contexts, where the bank's cost grows with their number)."""
    gnn_features: GraphFeatures = "all"
    """Graph features: 'all' (rmgeco.rm.graph's columns), 'paper' (labels; shaped reward) or
    'placed' (all, with each state's place and potential and each edge's move: machines
    whose states have places, Multi-Taxi's) or 'places' (no proposition columns and no
    potential: the states' places and the edges' rewards and moves, the same columns for
    any alphabet, what a pretrained encoder reads)."""
    gnn_encoder: str | None = None
    """A pretrained encoder (``rmgeco encoder pretrain``): a file, or the name of one shipped
    in the package (``rmgeco encoder list``); the GNN starts from its weights, fine-tuned
    (GECO) or kept fixed (GECOUPT). Its layer, depth, hidden, heads, skip and features must
    be this run's. None: the GNN starts from a random initialisation."""
    context_order: ContextOrder = "uniform"
    """Training contexts per episode: drawn 'uniform'ly (the paper's Algorithm 1) or in turn,
    'round_robin' (the reward-machine literature's multi-task protocol)."""
    shaping_gamma: float = 0.9
    """Discount of the RM potentials for RS and the graphs' shaped rewards (paper: 0.9)."""
    total_steps: int = 100_000
    """Environment steps per seed; a multiple of eval_interval (in a study: the source runs';
    target_steps sets the transfer and scratch runs')."""
    eval_interval: int = 1_000
    """Environment steps per jitted chunk; the agent is evaluated after each one (with
    ``late_eval_interval``: only during the first ``dense_eval_steps``)."""
    dense_eval_steps: int = 0
    """With ``late_eval_interval``: the first steps, evaluated after every chunk."""
    late_eval_interval: int | None = None
    """After ``dense_eval_steps``, evaluate every this many steps (a multiple of
    eval_interval), e.g. every 250 steps for the first 5,000, then every 2,500; None:
    after every chunk throughout. The final step is always evaluated."""
    eval_episodes: int = 10
    """Greedy evaluation episodes per context and context set."""
    recent_episodes: int = 0
    """Keep each seed's last this many training episodes (context, reward per step) and
    every context's best one, read at every chunk end (``Results.episode_rows``): the
    reward-machine literature's published metric averages the last 1,000 (multi-task) or
    100 (single task). 0: none kept."""
    num_seeds: int = 1
    """Independent runs trained together (vmap; split over host devices when they divide)."""
    seed: int = 0
    """Root seed; run i uses jax.random.fold_in(jax.random.key(seed), i)."""
    early_stopping_patience: int | None = None
    """Stop after this many evaluations without a better mean source return (original: 10)."""
    early_stopping_min_steps: int = 50_000
    """Early stopping only from this many environment steps on (the original's 50,000)."""
    checkpoint_dir: SetByCommand[str | None] = None
    """Folder for checkpoints; None saves none."""
    checkpoint_interval: SetByCommand[int | None] = None
    """Environment steps between checkpoints (a multiple of eval_interval); None: at the end."""
    resume: SetByCommand[bool] = False
    """Resume from the checkpoint in checkpoint_dir when there is one."""
    progress: SetByCommand[bool] = True
    """Show a rich progress bar with steps/s and ETA."""

    def __post_init__(self) -> None:
        check_fields(
            self, "train", counts=("total_steps", "eval_interval", "eval_episodes", "num_seeds",
                                   "gnn_depth", "gnn_hidden", "gnn_heads"),
            nonnegative_counts=("early_stopping_min_steps", "dense_eval_steps",
                                "recent_episodes"),
            fractions=("shaping_gamma",), finite=("rm_reward_scale",),
        )  # fmt: skip
        self._check_modifications()  # what was asked for first, before the defaults' sizes
        if not 0.0 <= self.gnn_dropout < 1.0:
            raise ValueError(f"train gnn_dropout={self.gnn_dropout!r}: a number in [0, 1)")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise ValueError(f"train seed={self.seed!r}: a whole number")
        patience = self.early_stopping_patience
        if patience is not None and (not isinstance(patience, int) or patience < 1):
            raise ValueError(f"train early_stopping_patience={patience!r}: None (no early "
                             "stopping) or a number of evaluations, at least 1")  # fmt: skip
        if self.total_steps % self.eval_interval:
            raise ValueError(
                f"total_steps={self.total_steps} must be a positive multiple of "
                f"eval_interval={self.eval_interval} (every chunk has the same length, so "
                "the training program compiles once)"
            )
        interval = self.checkpoint_interval
        if interval is not None and (interval < 1 or interval % self.eval_interval):
            raise ValueError(f"checkpoint_interval={interval}: a multiple of eval_interval")
        late = self.late_eval_interval
        if late is not None and (
            not isinstance(late, int) or late < 1 or late % self.eval_interval
        ):
            raise ValueError(f"train late_eval_interval={late!r}: None or a multiple of "
                             f"eval_interval={self.eval_interval}")  # fmt: skip
        if self.geco_frozen and not self.geco:
            raise ValueError("geco_frozen needs geco=True (it freezes the GECO embedding)")
        self._check_update_size()

    def _check_modifications(self) -> None:
        check_modifications(self.algo, geco=self.geco, counterfactual=self.counterfactual,
                            abstract_state=self.abstract_state,
                            state_networks=self.state_networks)  # fmt: skip
        if self.state_networks and not (
            self.counterfactual
            and self.abstract_state
            and self.abstract_state_kind == "machine_state"
        ):
            raise ValueError("QRM's per-state networks learn from every state's counterfactual "
                             "and find their network by the (machine, state) one-hot: they "
                             "need CRM and AS with abstract_state_kind 'machine_state' (the "
                             "QRM modification sets all three)")  # fmt: skip
        if self.state_networks and self.geco:
            raise ValueError("QRM with GECO: a per-state network reads no embedding (it is "
                             "its state's own already); leave GECO out")  # fmt: skip

    def _check_update_size(self) -> None:
        """Chunks end on an update: the evaluation interval is a whole number of them."""
        spec = spec_of(self.algo)
        steps = spec.env_steps_per_update(self.algo)
        if self.eval_interval % steps:
            fits = -(-self.eval_interval // steps) * steps
            raise ValueError(f"eval_interval={self.eval_interval} must be a multiple of "
                             f"{spec.name}'s {steps} env steps per update: give "
                             f"--eval-interval {fits} (and --total-steps a multiple of it), "
                             "or another update size")  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """JSON-able, with the algorithm's name beside its fields (``algo.name``)."""
        data = dataclasses.asdict(self)
        data["algo"] = {"name": self.algo.name, **data["algo"]}
        if not self.recent_episodes:  # added 2026-12-24: older folders' configs still match
            del data["recent_episodes"]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """The config :meth:`to_dict` wrote (fields it lacks keep their defaults, e.g. the
        run options ``run.json`` leaves out); unknown fields and algorithms are named."""
        fields = dict(data)
        algo = dict(fields.pop("algo", {"name": DEFAULT.name}))
        name = algo.pop("name", None)
        if name not in algorithms():
            raise ValueError(f"algo.name {name!r}; allowed: {', '.join(algorithms())}")
        algo_class = get_algorithm(name).config
        return cls(algo=algo_class(**config_fields(algo_class, algo, "algo.")),
                   **config_fields(cls, fields))  # fmt: skip

    @property
    def learning_reward_scale(self) -> float:
        """What the learning reward is multiplied by before it is stored: with RS
        ``rm_reward_scale`` (RM rewards are of order 1), else ``algo.reward_scale`` (sized
        for the env's rewards, e.g. Multi-Taxi's -1 / +100)."""
        return self.rm_reward_scale if self.reward_shaping else self.algo.reward_scale

    def is_eval_step(self, step: int) -> bool:
        """Whether the run evaluates after the chunk that ends at ``step`` (step 0 always)."""
        late = self.late_eval_interval
        if late is None or step <= self.dense_eval_steps or step >= self.total_steps:
            return True
        return (step - self.dense_eval_steps) % late == 0

    @property
    def counterfactual_batch(self) -> bool:
        """Whether the loop builds every step's counterfactual batch: for CRM, or for an
        algorithm of options over the RM's edges (HRM) that learns them all from it."""
        return self.counterfactual or spec_of(self.algo).supports.options

    @property
    def num_chunks(self) -> int:
        """Jitted chunks per run."""
        return self.total_steps // self.eval_interval

    @property
    def modifications(self) -> tuple[str, ...]:
        """The modifications in use, by the paper's names (AS, RS, GECO, GECOUPT), CRM and
        HRM (the algorithm)."""
        names = [("AS", self.abstract_state), ("RS", self.reward_shaping)]
        names.append(("GECOUPT" if self.geco_frozen else "GECO", self.geco))
        names.append(("CRM", self.counterfactual))
        names.append(("QRM", self.state_networks))
        names.append(("HRM", spec_of(self.algo).supports.options))
        return tuple(name for name, used in names if used)


def check_modifications(
    algo: Any, *, geco: bool = False, counterfactual: bool = False, abstract_state: bool = False,
    state_networks: bool = False, **_: Any,
) -> None:  # fmt: skip
    """What the modifications ask of the algorithm ``algo`` (a config), asked of its
    registration: ValueError naming the modification and the algorithms that can do it.
    Other :func:`~rmgeco.training.mods.mod_fields` (shaping, frozen GECO) ask nothing."""
    spec = spec_of(algo)
    wanted = [("GECO", geco, "geco", "needs a network that reads the embedding"),
              ("CRM", counterfactual, "counterfactual",
               "needs an off-policy learner of counterfactual experience"),
              ("AS", abstract_state, "abstract_state",
               "needs an input it could add to (a table indexes the RM state already)"),
              ("QRM", state_networks, "state_networks",
               "needs one network per RM state (a table has one row per state already: "
               "tabular QRM is CRM)")]  # fmt: skip
    if counterfactual and spec.supports.options:
        raise ValueError(f"CRM with {spec.name}: it learns every option from every RM state's "
                         "counterfactual already; leave CRM out")  # fmt: skip
    for label, used, ability, why in wanted:
        if used and not getattr(spec.supports, ability):
            able = [s.name for s in algorithms().values() if getattr(s.supports, ability)]
            raise ValueError(f"{label} {why}: {spec.name} ({spec.summary}) has none; "
                             f"algorithms with {label}: {', '.join(able)}")  # fmt: skip
