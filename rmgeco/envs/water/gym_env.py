"""Gymnasium adapter: the Water world as a ``gymnasium.Env`` (``rmgeco/Water-v0``)."""

from __future__ import annotations

from rmgeco.envs.labelled_gym import LabelledGymEnv, register_once
from rmgeco.envs.water.env import DEFAULT_MAX_STEPS, make_water

ENV_ID = "rmgeco/Water-v0"


class WaterGymEnv(LabelledGymEnv):
    """The Water world as a Gymnasium env (``rmgeco/Water-v0``).

    Rules, actions, observations, labels and truncation are those of
    :class:`rmgeco.envs.water.env.Water` (see its docstring). The observation is float32[52]
    in ``Box(-1, 1)``; the reward is always 0.0 (a reward machine over ``info["labels"]``,
    the list of the colours whose balls began to touch the agent, pays; the tasks' machines
    are ``rmgeco.envs.water.task_machine("t1")`` ... ``("t10")``) and episodes are never
    terminated, only truncated at ``max_steps``
    (:class:`rmgeco.envs.labelled_gym.LabelledGymEnv`).

    Options: ``map`` (the start state, 0-10, default 1) and ``max_steps`` (default 600).
    ``render_mode``: None, ``"ansi"`` (a string) or ``"rgb_array"`` (uint8[200, 200, 3]).

    >>> env = WaterGymEnv(map=3)
    >>> obs, info = env.reset(seed=0)
    """

    def __init__(
        self, render_mode: str | None = None, map: int = 1, max_steps: int = DEFAULT_MAX_STEPS
    ) -> None:
        super().__init__(*make_water(map, max_steps), render_mode)


def register_water_env() -> None:
    """Register ``rmgeco/Water-v0`` with Gymnasium; idempotent."""
    register_once(ENV_ID, "rmgeco.envs.water.gym_env:WaterGymEnv")
