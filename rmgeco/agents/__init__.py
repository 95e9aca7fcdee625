"""DQN agent with the paper's AS / RS / GECO modifications: config, replay buffer, updates."""

from rmgeco.agents.buffer import ReplayBuffer, Transition
from rmgeco.agents.config import DEFAULT, PAPER, PRESETS, DQNConfig, preset
from rmgeco.agents.dqn import DQNState, Inputs, Params

__all__ = [
    "DEFAULT",
    "PAPER",
    "PRESETS",
    "DQNConfig",
    "DQNState",
    "Inputs",
    "Params",
    "ReplayBuffer",
    "Transition",
    "preset",
]
