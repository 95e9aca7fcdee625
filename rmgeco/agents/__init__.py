"""Agents: the algorithms (DQN, tabular Q-learning, PQN) behind one interface, with the
paper's AS / RS / GECO modifications and CRM; their configs, replay buffer and updates."""

from rmgeco.agents.buffer import ReplayBuffer, Transition
from rmgeco.agents.config import (
    ALGO_PRESETS,
    DEFAULT,
    PAPER,
    DQNConfig,
    PQNConfig,
    QLearningConfig,
    algo_preset,
)
from rmgeco.agents.dqn import DQNState, Inputs, Params

__all__ = [
    "ALGO_PRESETS",
    "DEFAULT",
    "PAPER",
    "DQNConfig",
    "DQNState",
    "Inputs",
    "PQNConfig",
    "Params",
    "QLearningConfig",
    "ReplayBuffer",
    "Transition",
    "algo_preset",
]
