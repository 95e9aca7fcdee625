"""Gymnasium adapter: the Multi-Taxi world with one taxi as a ``gymnasium.Env``."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import jax
import numpy as np
from gymnasium import spaces

from rmgeco.envs.adapter_support import RENDER_FPS, RENDER_MODES, check_render_mode, discrete_action
from rmgeco.envs.taxi.bridge import (
    HostObservation,
    Layout,
    event_names,
    observation_space,
    programs,
    render_state,
    seed_words,
    to_host,
)
from rmgeco.envs.taxi.multi_taxi import make_env
from rmgeco.envs.taxi.options import taxi_options

ENV_ID = "rmgeco/MultiTaxi-v0"


# ---------------------------------------------------------------------------------------------
# The Gymnasium env
# ---------------------------------------------------------------------------------------------


class MultiTaxiGymEnv(gym.Env[HostObservation, np.int64]):
    """The Multi-Taxi world with a single taxi, as a Gymnasium env (``rmgeco/MultiTaxi-v0``).

    Rules, actions, observations, rewards and termination are those of
    :class:`rmgeco.envs.taxi.multi_taxi.MultiTaxi` (see its docstring); options are the fields of
    :class:`rmgeco.envs.taxi.options.TaxiOptions`, passed as keywords. ``num_taxis`` must be 1; for
    several taxis use ``rmgeco.multi_taxi_parallel_env``.

    Observations come without the taxi axis: int32[D] (``symbolic``), uint8[H, W, 3]
    (``image``) or a dict of both (``mixed``); they are read-only numpy views of each call's
    fresh transfer (copy one to modify it). ``info`` holds ``events`` (the names, from
    ``EVENT_NAMES``, of what happened this step) and ``performed_action`` (differs from the
    action under ``stochastic_actions``).

    Each ``step`` is one jitted call (the PRNG key is split inside it) and one transfer to the
    host. ``render_mode``: None, ``"ansi"`` (a string) or ``"rgb_array"`` (uint8[H, W, 3]).

    >>> env = MultiTaxiGymEnv(domain_map="SMALL_4X4_RMGECO", pickup_only=True, max_steps=100)
    >>> obs, info = env.reset(seed=0)
    """

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": RENDER_FPS}  # noqa: RUF012

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        check_render_mode(render_mode)
        taxi = taxi_options(options)
        if taxi.num_taxis != 1:
            raise ValueError(
                f"num_taxis={taxi.num_taxis}: MultiTaxiGymEnv has one taxi; for several taxis use rmgeco.multi_taxi_parallel_env(num_taxis=..., ...)"
            )
        self.env, self.params = make_env(taxi)
        self.render_mode = render_mode
        self.observation_space = observation_space(self.env, self.params)
        self.action_space = spaces.Discrete(self.env.num_actions)
        self._programs = programs(self.env, self.params)
        self._layout = Layout.of(self.env)
        self._key: jax.Array | None = None
        self._state: Any = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[HostObservation, dict[str, Any]]:
        """A new episode; its PRNG key is drawn from ``self.np_random``."""
        super().reset(seed=seed)
        self._key, self._state, (symbolic, image) = self._programs.reset(seed_words(self.np_random))
        return self._layout.observation(np.asarray(symbolic)[0], _first(to_host(image))), {}

    def step(self, action: Any) -> tuple[HostObservation, float, bool, bool, dict[str, Any]]:
        """One step of the taxi; ``info`` holds ``events`` and ``performed_action``."""
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        # A Python int keeps one jit signature whatever integer type the caller passes.
        self._key, self._state, (rows, image) = self._programs.step(
            self._key, self._state, discrete_action(action, self.env.num_actions)
        )
        out = self._layout.step(np.asarray(rows)[0], _first(to_host(image)))
        info = {
            "events": event_names(out.events),
            "performed_action": int(out.performed_action),
        }
        return out.obs, float(out.reward), bool(out.terminated), bool(out.truncated), info

    def render(self) -> str | np.ndarray | None:  # type: ignore[override]
        """The ANSI string or the RGB array of the current state, per ``render_mode``."""
        return render_state(self.env, self._state, self.params, self.render_mode)

    def observation_meanings(self) -> list[str]:
        """Name of every entry of the symbolic observation."""
        return self.env.observation_meanings()

    def action_names(self) -> list[str]:
        """Name of every action index."""
        return self.env.action_names()


def _first(image: np.ndarray | None) -> np.ndarray | None:
    return None if image is None else image[0]


def register_envs() -> None:
    """Register ``rmgeco/MultiTaxi-v0`` (single env and vector entry points); idempotent."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="rmgeco.envs.taxi.gym_env:MultiTaxiGymEnv",
        vector_entry_point="rmgeco.envs.taxi.vector_env:MultiTaxiVectorEnv",
    )
