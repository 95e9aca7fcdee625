"""Counterfactual experiences (CRM) for Stable-Baselines3's DQN, from
:class:`rmgeco.wrappers.RewardMachineWrapper` (``counterfactual=True, flatten=True``).

Needs the ``sb3`` extra (``pip install -e ".[sb3]"``); nothing else in rmgeco imports it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3 import DQN


class CounterfactualDQN(DQN):
    """SB3's DQN whose replay buffer also gets every step's counterfactual experiences: after
    the real transition, each valid row of ``info["crm"]`` but the real one (the step as it
    would have been from every other non-terminal machine state) is added, as in the
    reward-machine literature's CRM. One env (``n_envs == 1``) and a flattened observation."""

    def _store_transition(self, replay_buffer: Any, buffer_action: np.ndarray,
                          new_obs: Any, reward: np.ndarray, dones: np.ndarray,
                          infos: list[dict[str, Any]]) -> None:  # fmt: skip
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        if len(infos) != 1:
            raise ValueError(f"CounterfactualDQN takes one env, not {len(infos)}")
        crm = infos[0].get("crm")
        if crm is None:
            raise KeyError("info has no 'crm': wrap the env in RewardMachineWrapper("
                           "..., counterfactual=True, flatten=True)")  # fmt: skip
        if not isinstance(crm["obs"], np.ndarray):
            raise TypeError("CounterfactualDQN needs RewardMachineWrapper(..., flatten=True)")
        timeout = [{"TimeLimit.truncated": False}]
        for u in np.flatnonzero(crm["valid"] & ~crm["real"]):
            replay_buffer.add(crm["obs"][u][None], crm["next_obs"][u][None], buffer_action,
                              crm["reward"][u][None], crm["terminated"][u][None], timeout)  # fmt: skip
