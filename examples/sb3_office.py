"""Stable-Baselines3 DQN on the Office world's task t1 (coffee to the office) through
:class:`rmgeco.wrappers.RewardMachineWrapper`, with and without counterfactual experiences.

    pip install -e ".[sb3]"
    python examples/sb3_office.py --total-steps 60000 --seeds 0 1

Prints, per seed, the first evaluation step at which the greedy policy delivers the coffee
(the Office world is deterministic: one greedy episode tells), for plain DQN and for
:class:`rmgeco.wrappers.sb3.CounterfactualDQN`. ``tests/test_sb3_examples.py`` runs it.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import torch
import tyro
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback

from rmgeco.envs.office.gym_env import OfficeGymEnv
from rmgeco.envs.office.task import task_machine
from rmgeco.wrappers import RewardMachineWrapper, info_labels
from rmgeco.wrappers.sb3 import CounterfactualDQN


@dataclass
class Args:
    """The example's settings."""

    task: str = "t1"
    """Office task: t1, t2, t3 or t4."""
    total_steps: int = 60_000
    """Environment steps per run (at most: a run stops at its first success)."""
    eval_interval: int = 2_000
    """Steps between greedy evaluations."""
    seeds: tuple[int, ...] = (0, 1)
    """One run per seed and algorithm, the same seeds for both."""
    max_steps: int = 100
    """Episode length before truncation."""
    torch_threads: int = 1
    """PyTorch's CPU threads: an MLP this small runs fastest on one (more threads contend,
    many times slower beside other work)."""


def make_env(task: str, max_steps: int, counterfactual: bool) -> gym.Env:
    """Office with the task's machine: a flat observation (cell one-hot, RM state one-hot)."""
    return RewardMachineWrapper(OfficeGymEnv(max_steps=max_steps), info_labels(),
                                task_machine(task), counterfactual=counterfactual,
                                flatten=True)  # fmt: skip


def greedy_success(model: DQN, env: gym.Env) -> bool:
    """Whether one greedy episode reaches the machine's reward."""
    obs, _ = env.reset(seed=0)
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, _ = env.step(action)
        if reward > 0:
            return True
        if terminated or truncated:
            return False


class FirstSuccess(BaseCallback):
    """Evaluates greedily every ``interval`` steps; stops at the first success."""

    def __init__(self, env: gym.Env, interval: int) -> None:
        super().__init__()
        self.env, self.interval, self.step_found = env, interval, None

    def _on_step(self) -> bool:
        if self.num_timesteps % self.interval or not greedy_success(self.model, self.env):
            return True
        self.step_found = self.num_timesteps
        return False  # stop training


def steps_to_success(args: Args, seed: int, counterfactual: bool) -> int | None:
    """The first evaluation step with a successful greedy episode (None: never)."""
    algorithm = CounterfactualDQN if counterfactual else DQN
    model = algorithm("MlpPolicy", make_env(args.task, args.max_steps, counterfactual),
                      learning_rate=1e-3, buffer_size=50_000, learning_starts=500,
                      batch_size=64, gamma=0.9, train_freq=1, target_update_interval=500,
                      exploration_fraction=0.2, exploration_final_eps=0.1,
                      policy_kwargs={"net_arch": [64, 64]}, seed=seed, device="cpu")  # fmt: skip
    callback = FirstSuccess(make_env(args.task, args.max_steps, False), args.eval_interval)
    model.learn(args.total_steps, callback=callback)
    return callback.step_found


def main(args: Args) -> dict[str, list[int | None]]:
    """Steps to success per seed, for plain DQN and with CRM."""
    torch.set_num_threads(args.torch_threads)
    results = {name: [steps_to_success(args, seed, crm) for seed in args.seeds]
               for name, crm in (("dqn", False), ("dqn+crm", True))}  # fmt: skip
    for name, steps in results.items():
        print(f"{name:8s} steps to a successful greedy episode per seed: {steps}")
    return results


if __name__ == "__main__":
    main(tyro.cli(Args))
