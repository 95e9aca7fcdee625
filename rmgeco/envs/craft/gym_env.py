"""Gymnasium adapter: the Craft world as a ``gymnasium.Env`` (``rmgeco/Craft-v0``)."""

from __future__ import annotations

from rmgeco.envs.craft.env import DEFAULT_MAX_STEPS, make_craft
from rmgeco.envs.labelled_gym import LabelledGymEnv, register_once

ENV_ID = "rmgeco/Craft-v0"


class CraftGymEnv(LabelledGymEnv):
    """The Craft world as a Gymnasium env (``rmgeco/Craft-v0``).

    Rules, actions, observations and truncation are those of
    :class:`rmgeco.envs.craft.env.Craft` (see its docstring). The observation is the agent's
    cell (row, col), int64[2] in ``MultiDiscrete([41, 41])``; the reward is always 0.0 (a
    reward machine over ``info["labels"]``, the list of the true proposition letters, pays;
    the tasks' machines are ``rmgeco.envs.craft.task_machine("t1")`` ... ``("t10")``) and
    episodes are never terminated, only truncated at ``max_steps``
    (:class:`rmgeco.envs.labelled_gym.LabelledGymEnv`).

    Options: ``map`` (0-10, default 1: the reference's maps) and ``max_steps`` (default
    1000). ``render_mode``: None, ``"ansi"`` (a string) or ``"rgb_array"``
    (uint8[328, 328, 3]).

    >>> env = CraftGymEnv(map=3)
    >>> obs, info = env.reset(seed=0)
    """

    def __init__(
        self, render_mode: str | None = None, map: int = 1, max_steps: int = DEFAULT_MAX_STEPS
    ) -> None:
        super().__init__(*make_craft(map, max_steps), render_mode)


def register_craft_env() -> None:
    """Register ``rmgeco/Craft-v0`` with Gymnasium; idempotent."""
    register_once(ENV_ID, "rmgeco.envs.craft.gym_env:CraftGymEnv")
