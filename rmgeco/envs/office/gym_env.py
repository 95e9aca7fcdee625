"""Gymnasium adapter: the Office world as a ``gymnasium.Env`` (``rmgeco/Office-v0``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from rmgeco.envs.labelled_gym import LabelledGymEnv, register_once
from rmgeco.envs.office.env import Cell, make_office

ENV_ID = "rmgeco/Office-v0"


class OfficeGymEnv(LabelledGymEnv):
    """The Office world as a Gymnasium env (``rmgeco/Office-v0``).

    Rules, actions, observations and truncation are those of
    :class:`rmgeco.envs.office.env.Office` (see its docstring). The observation is the
    agent's cell, int64[2] in ``MultiDiscrete([12, 9])``; the reward is always 0.0 (a reward
    machine over ``info["labels"]``, the list of the true proposition letters, pays) and
    episodes are never terminated, only truncated at ``max_steps``
    (:class:`rmgeco.envs.labelled_gym.LabelledGymEnv`).

    Options: ``objects`` (letter -> cells, default the published map) and ``max_steps``
    (default 1000). Each ``step`` is one jitted call and one transfer to the host.
    ``render_mode``: None, ``"ansi"`` (a string) or ``"rgb_array"`` (uint8[144, 192, 3]).

    >>> env = OfficeGymEnv(max_steps=100)
    >>> obs, info = env.reset(seed=0)
    """

    def __init__(
        self,
        render_mode: str | None = None,
        objects: Mapping[str, Sequence[Cell]] | None = None,
        max_steps: int = 1000,
    ) -> None:
        super().__init__(*make_office(objects, max_steps), render_mode)


def register_office_env() -> None:
    """Register ``rmgeco/Office-v0`` with Gymnasium; idempotent."""
    register_once(ENV_ID, "rmgeco.envs.office.gym_env:OfficeGymEnv")
