"""Algorithm hyperparameters: DQN's (with the presets ``paper``, ``default``, ``office``),
tabular Q-learning's and PQN's. Each is a frozen dataclass whose ``name`` class variable is
its key in :data:`rmgeco.agents.algorithms.ALGORITHMS`.

``PAPER`` holds the original experiment code's values exactly (Stable-Baselines3 1.6 DQN, as
listed in ``reference/original-facts.md``). ``DEFAULT`` is the preset meant to learn. It
differs from ``PAPER`` in four fields, chosen from issue 4's search on another stack (16
seeds, 300,000 steps, one change at a time), where the paper's values did not learn plain
Grid Navigation on the 4x4 map and these did:

- ``reward_scale`` 0.01 instead of 1.0: under the Huber loss the rare +99 TD error of the
  environment's -1 / +100 rewards gets the gradient of an ordinary step.
- ``bootstrap_on_truncation`` True instead of False: timeouts bootstrapped (Gymnasium
  semantics; the original reported them as termination).
- ``learning_rate`` 5e-4 instead of 1e-4.
- ``buffer_size`` 50,000 instead of 1,000,000: the buffer lives in device memory once per
  seed, and 50,000 transitions exceed a 4x4 run's useful history.

Measured in this code (``docs/agent.md``, "Learning curves"; 8 seeds, 100,000 steps), that
search's finding does not hold: ``PAPER`` learns plain GN on one context too (1.00 greedy
success at 100k), the reward scale and the bootstrapping alone made it slower, and
``DEFAULT`` (1.00 at 90k) learns only thanks to the higher learning rate. Both presets learn
as fast with AS+RS. ``DEFAULT`` is kept as it is until a wider search says otherwise.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar, Literal

from rmgeco.agents.field_checks import check_fields

EncoderKind = Literal["mlp", "cnn", "mixed"]
LossKind = Literal["huber", "l2"]


@dataclass(frozen=True)
class DQNConfig:
    """Hyperparameters of the DQN agent and its Q-network (static: hashable, jit-safe)."""

    name: ClassVar[str] = "dqn"

    learning_rate: float = 5e-4
    """Adam step size."""
    batch_size: int = 32
    """Transitions sampled from the replay buffer per gradient step."""
    gamma: float = 0.99
    """Discount factor of the TD target."""
    epsilon_start: float = 1.0
    """Exploration rate at step 0 (epsilon-greedy)."""
    epsilon_end: float = 0.05
    """Exploration rate after the decay, kept until the end."""
    epsilon_decay_steps: int = 50_000
    """Environment steps over which epsilon falls linearly from start to end."""
    target_update_interval: int = 500
    """Environment steps between copies of the online parameters to the target (as SB3)."""
    train_interval: int = 4
    """Environment steps between gradient steps (one gradient step each time)."""
    learning_starts: int = 0
    """Environment steps collected before the first gradient step."""
    buffer_size: int = 50_000
    """Replay buffer capacity in transitions (per seed)."""
    loss: LossKind = "huber"
    """TD loss: 'huber' (delta 1, SB3's smooth L1) or 'l2' (half squared error)."""
    max_grad_norm: float = 10.0
    """Gradients are clipped to this global norm before Adam."""
    double_dqn: bool = False
    """Double DQN: the online network picks the next action, the target network values it."""
    dueling: bool = False
    """Dueling head: Q = V + A - mean(A)."""
    reward_scale: float = 0.01
    """The env's rewards are multiplied by this for learning only (evaluation reports raw
    returns); with RS, ``TrainConfig.rm_reward_scale`` scales the RM's rewards instead."""
    bootstrap_on_truncation: bool = True
    """Bootstrap the TD target through truncation (timeouts); False treats them as terminal."""
    obs_hidden: tuple[int, ...] = (32, 32, 32)
    """Layer widths of the observation encoder's MLP (the last is the feature size)."""
    q_hidden: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the Q head."""
    encoder: EncoderKind = "mlp"
    """Observation encoder: 'mlp' (symbolic), 'cnn' (uint8 images) or 'mixed' (both)."""

    def __post_init__(self) -> None:
        check_fields(
            self, "dqn", counts=("batch_size", "target_update_interval", "train_interval",
                                 "buffer_size"),
            nonnegative_counts=("epsilon_decay_steps", "learning_starts"),
            fractions=("gamma", "epsilon_start", "epsilon_end"),
            positive=("learning_rate", "max_grad_norm"), finite=("reward_scale",),
            widths=("obs_hidden", "q_hidden"),
        )  # fmt: skip


@dataclass(frozen=True)
class QLearningConfig:
    """Tabular Q-learning (the reward-machine literature's baseline): a table over the
    discrete observation x context (task) x RM state, learnt one transition at a time."""

    name: ClassVar[str] = "qlearning"
    learning_rate: float = 0.5
    """Step size alpha of the update Q <- Q + alpha (target - Q). 0.5 is what the published
    Office and Craft runs used (reward_machines' ``rl_agents/qlearning/defaults.py`` for grid
    environments overrides the 0.1 in ``learn``'s signature); at 0.1 the optimistic initial
    values take about five times as many visits to decay."""
    gamma: float = 0.9
    """Discount factor of the TD target."""
    epsilon: float = 0.1
    """Exploration rate (epsilon-greedy, constant)."""
    q_init: float = 2.0
    """Initial value of every table entry (optimistic: above any return of the tasks)."""
    reward_scale: float = 1.0
    """The env's rewards are multiplied by this for learning only (evaluation reports raw
    returns); with RS, ``TrainConfig.rm_reward_scale`` scales the RM's rewards instead."""
    bootstrap_on_truncation: bool = True
    """Bootstrap the TD target through truncation (timeouts); False treats them as terminal."""

    def __post_init__(self) -> None:
        check_fields(self, "qlearning", fractions=("learning_rate", "gamma", "epsilon"),
                     finite=("q_init", "reward_scale"))  # fmt: skip


@dataclass(frozen=True)
class PQNConfig:
    """PQN (Gallici et al. 2024): many envs per seed, no replay buffer, no target network,
    LayerNorm in the Q-network, Q(lambda) returns over each rollout, several epochs of
    minibatches per rollout."""

    name: ClassVar[str] = "pqn"
    learning_rate: float = 5e-4
    """Adam step size (at the start, with ``learning_rate_decay_steps``)."""
    learning_rate_decay_steps: int = 0
    """Env steps of the seed (all its envs) over which the step size falls linearly to 0,
    as in the PQN paper (it then stays 0); 0 keeps it constant."""
    num_envs: int = 50
    """Environments per seed, stepped side by side."""
    rollout_length: int = 4
    """Steps of every env between updates (the rollout holds num_envs x rollout_length)."""
    num_epochs: int = 2
    """Passes over each rollout."""
    num_minibatches: int = 2
    """Minibatches per epoch (they divide the rollout)."""
    gamma: float = 0.99
    """Discount factor."""
    lambda_: float = 0.65
    """Lambda of the Q(lambda) returns (0: one-step targets, 1: Monte Carlo)."""
    epsilon_start: float = 1.0
    """Exploration rate at step 0 (epsilon-greedy)."""
    epsilon_end: float = 0.05
    """Exploration rate after the decay."""
    epsilon_decay_steps: int = 50_000
    """Environment steps of the seed (all its envs) over which epsilon falls linearly."""
    max_grad_norm: float = 10.0
    """Gradients are clipped to this global norm before Adam."""
    reward_scale: float = 0.01
    """The env's rewards are multiplied by this for learning only (evaluation reports raw
    returns); with RS, ``TrainConfig.rm_reward_scale`` scales the RM's rewards instead."""
    bootstrap_on_truncation: bool = True
    """Bootstrap through truncation (timeouts); False treats them as terminal."""
    obs_hidden: tuple[int, ...] = (32, 32, 32)
    """Layer widths of the observation encoder's MLP."""
    q_hidden: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the Q head."""
    layer_norm: bool = True
    """LayerNorm after every hidden layer (PQN's stabiliser in place of a target network)."""

    def __post_init__(self) -> None:
        check_fields(
            self, "pqn", counts=("num_envs", "rollout_length", "num_epochs", "num_minibatches"),
            nonnegative_counts=("learning_rate_decay_steps", "epsilon_decay_steps"),
            fractions=("gamma", "lambda_", "epsilon_start", "epsilon_end"),
            positive=("learning_rate", "max_grad_norm"), finite=("reward_scale",),
            widths=("obs_hidden", "q_hidden"),
        )  # fmt: skip
        if (self.num_envs * self.rollout_length) % self.num_minibatches:
            raise ValueError(
                f"pqn num_minibatches={self.num_minibatches} must divide the rollout's "
                f"num_envs x rollout_length = {self.num_envs * self.rollout_length} samples"
            )


AlgoConfig = DQNConfig | QLearningConfig | PQNConfig
"""The shipped algorithms' configs (``TrainConfig.algo``)."""

DEFAULT = DQNConfig()
PAPER = dataclasses.replace(
    DEFAULT,
    learning_rate=1e-4,
    buffer_size=1_000_000,
    reward_scale=1.0,
    bootstrap_on_truncation=False,
)
OFFICE = dataclasses.replace(DEFAULT, gamma=0.9)
"""``DEFAULT`` with the Office protocol's discount, 0.9 (``reference/office-world-facts.md``)."""
ALGO_CONFIGS: dict[str, type[AlgoConfig]] = {
    c.name: c for c in (DQNConfig, QLearningConfig, PQNConfig)
}  # type: ignore[misc]
"""Each algorithm config class by its algorithm's name (``TrainConfig.from_dict``)."""
AlgoName = Literal["dqn", "dqn-paper", "dqn-office", "qlearning", "pqn"]
ALGO_PRESETS: dict[str, AlgoConfig] = {
    "dqn": DEFAULT, "dqn-paper": PAPER, "dqn-office": OFFICE,
    "qlearning": QLearningConfig(), "pqn": PQNConfig(),
}  # fmt: skip
"""The starting points ``--algo NAME`` picks (each field can then be set: ``--algo.lr``)."""


def algo_preset(name: str) -> AlgoConfig:
    """The named starting point (:data:`ALGO_PRESETS`); ValueError naming the allowed ones."""
    try:
        return ALGO_PRESETS[name]
    except KeyError:
        allowed = ", ".join(ALGO_PRESETS)
        raise ValueError(f"unknown algorithm {name!r}; allowed: {allowed}") from None


def algo_preset_name(config: AlgoConfig) -> str | None:
    """The name of the preset equal to ``config``, if one is."""
    return next((name for name, value in ALGO_PRESETS.items() if value == config), None)
