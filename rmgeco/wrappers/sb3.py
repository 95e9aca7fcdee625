"""Counterfactual experiences (CRM) for Stable-Baselines3's DQN, from
:class:`rmgeco.wrappers.RewardMachineWrapper` (``counterfactual=True, flatten=True``), on one
env or a vector env (``make_vec_env(..., n_envs=4)``).

Needs the ``sb3`` extra (``pip install -e ".[sb3]"``: stable-baselines3 and the CPU torch);
nothing else in rmgeco imports it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3 import DQN
from stable_baselines3.common.buffers import ReplayBuffer

_NOT_TRUNCATED = {"TimeLimit.truncated": False}  # a counterfactual row's done is its own


class CounterfactualReplayBuffer(ReplayBuffer):
    """SB3's replay buffer that stores, at every step and for every sub-env, the real
    transition and then each valid row of that sub-env's ``info["crm"]`` but the real one
    (the step as it would have been from every other non-terminal machine state), as in the
    reward-machine literature's CRM.

    The rows are single transitions in one buffer, whatever the vector env's ``n_envs``
    (sub-envs add different numbers of rows), sampled uniformly; ``buffer_size`` counts
    rows, counterfactual ones included. ``optimize_memory_usage`` is refused: it takes a
    row's next observation from the row after it, which counterfactual rows break."""

    def __init__(
        self,
        buffer_size: int,
        observation_space: Any,
        action_space: Any,
        device: Any = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
    ) -> None:
        if optimize_memory_usage:
            raise ValueError("optimize_memory_usage=True: not with counterfactual rows (a "
                             "row's next observation is not the next row's)")  # fmt: skip
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=1,
                         handle_timeout_termination=handle_timeout_termination)  # fmt: skip
        self.num_envs = n_envs

    def add(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray,
            reward: np.ndarray, done: np.ndarray, infos: list[dict[str, Any]]) -> None:  # fmt: skip
        if len(infos) != self.num_envs:
            raise ValueError(f"{len(infos)} infos for a buffer of {self.num_envs} envs")
        for i, info in enumerate(infos):
            row = slice(i, i + 1)
            super().add(obs[row], next_obs[row], action[row], reward[row], done[row], [info])
            crm = _counterfactuals(info)
            for u in np.flatnonzero(crm["valid"] & ~crm["real"]):
                super().add(crm["obs"][u][None], crm["next_obs"][u][None], action[row],
                            crm["reward"][u : u + 1], crm["terminated"][u : u + 1],
                            [_NOT_TRUNCATED])  # fmt: skip


def _counterfactuals(info: dict[str, Any]) -> dict[str, Any]:
    crm = info.get("crm")
    if crm is None:
        raise KeyError("info has no 'crm': wrap each env in RewardMachineWrapper(..., "
                       "counterfactual=True, flatten=True)")  # fmt: skip
    if not isinstance(crm["obs"], np.ndarray):
        raise TypeError("CounterfactualDQN needs RewardMachineWrapper(..., flatten=True)")
    return crm  # type: ignore[no-any-return]


class CounterfactualDQN(DQN):
    """SB3's DQN with a :class:`CounterfactualReplayBuffer`: CRM as a replay-buffer hook.
    Takes SB3's DQN arguments; one env or a ``VecEnv`` of any ``n_envs``, each sub-env a
    :class:`~rmgeco.wrappers.RewardMachineWrapper` with ``counterfactual=True,
    flatten=True``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        chosen = kwargs.get("replay_buffer_class")
        if chosen not in (None, CounterfactualReplayBuffer):
            raise ValueError(f"replay_buffer_class={chosen.__name__}: CounterfactualDQN "
                             "stores its rows in a CounterfactualReplayBuffer")  # fmt: skip
        if len(args) > 10:  # replay_buffer_class is DQN's 11th positional argument
            raise TypeError("CounterfactualDQN: pass the arguments after gradient_steps by name")
        super().__init__(*args, **{**kwargs, "replay_buffer_class": CounterfactualReplayBuffer})
