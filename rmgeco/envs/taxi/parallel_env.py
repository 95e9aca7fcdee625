"""PettingZoo adapter: every taxi of the Multi-Taxi world as an agent of a ``ParallelEnv``."""

from __future__ import annotations

from typing import Any

import jax
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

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


class MultiTaxiParallelEnv(ParallelEnv[str, HostObservation, int]):
    """The Multi-Taxi world (see :class:`rmgeco.envs.taxi.multi_taxi.MultiTaxi`) with agents
    ``taxi_0`` .. ``taxi_{T-1}`` acting at once.

    Options are the fields of :class:`rmgeco.envs.taxi.options.TaxiOptions`. Every taxi has the same
    observation and action spaces. Termination and truncation are the env's, given to every
    agent: a taxi that dies while others drive on stays an agent (it earns the ``dead`` reward
    each step) until the episode ends, when every agent leaves ``agents``. Infos hold, per
    agent, ``events`` (event names) and ``performed_action``. Each ``step`` is one jitted call.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "name": "multi_taxi_v0",
        "render_modes": list(RENDER_MODES),
        "render_fps": RENDER_FPS,
        "is_parallelizable": True,
    }

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        check_render_mode(render_mode)
        self.env, self.params = make_env(taxi_options(options))
        self.render_mode = render_mode
        self.possible_agents = [f"taxi_{t}" for t in range(self.env.config.num_taxis)]
        self.agents: list[str] = []
        # One space object per agent, so seeding one agent's space leaves the others alone.
        self.observation_spaces = {
            a: observation_space(self.env, self.params) for a in self.possible_agents
        }
        self.action_spaces = {
            a: spaces.Discrete(self.env.num_actions) for a in self.possible_agents
        }
        self._programs = programs(self.env, self.params)
        self._layout = Layout.of(self.env)
        self._np_random: np.random.Generator | None = None
        self._key: jax.Array | None = None
        self._state: Any = None

    def observation_space(self, agent: str) -> spaces.Space:
        """``agent``'s observation space (the same object on every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        """``agent``'s action space (the same object on every call)."""
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, HostObservation], dict[str, dict[str, Any]]]:
        """A new episode with every taxi; ``seed`` reseeds the env's generator."""
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        self._key, self._state, (symbolic, image) = self._programs.reset(
            seed_words(self._np_random)
        )
        self.agents = list(self.possible_agents)
        obs = self._layout.observation(np.asarray(symbolic), to_host(image))
        return self._per_agent(obs), {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict[str, Any], ...]:
        """All taxis act at once; returns (obs, rewards, terminations, truncations, infos)."""
        if not self.agents:
            raise RuntimeError("the episode is over (no agents); call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for {missing}; every live agent acts each step")
        count = self.env.num_actions
        action_array = np.asarray([discrete_action(actions[a], count) for a in self.possible_agents],
                                  np.int32)  # fmt: skip
        self._key, self._state, (rows, image) = self._programs.step(
            self._key, self._state, action_array
        )
        out = self._layout.step(np.asarray(rows), to_host(image))
        agents = self.agents
        obs = self._per_agent(out.obs)
        rewards = {a: float(out.reward[t]) for t, a in enumerate(agents)}
        terminated = {a: bool(out.terminated[t]) for t, a in enumerate(agents)}
        truncated = {a: bool(out.truncated[t]) for t, a in enumerate(agents)}
        infos = {
            a: {
                "events": event_names(out.events[t]),
                "performed_action": int(out.performed_action[t]),
            }
            for t, a in enumerate(agents)
        }
        if out.terminated[0] or out.truncated[0]:
            self.agents = []
        return obs, rewards, terminated, truncated, infos

    def _per_agent(self, obs: HostObservation) -> dict[str, HostObservation]:
        if isinstance(obs, dict):
            return {a: {k: v[t] for k, v in obs.items()} for t, a in enumerate(self.agents)}
        return {a: obs[t] for t, a in enumerate(self.agents)}

    def render(self) -> str | np.ndarray | None:
        """The ANSI string or the RGB array of the current state, per ``render_mode``."""
        return render_state(self.env, self._state, self.params, self.render_mode)

    def close(self) -> None:
        """Nothing to release: no window, no worker."""

    def observation_meanings(self, agent: str = "taxi_0") -> list[str]:
        """Name of every entry of ``agent``'s symbolic observation."""
        return self.env.observation_meanings(self.possible_agents.index(agent))

    def action_names(self) -> list[str]:
        """Name of every action index (shared by all agents)."""
        return self.env.action_names()


def multi_taxi_parallel_env(render_mode: str | None = None, **options: Any) -> MultiTaxiParallelEnv:
    """A PettingZoo ``ParallelEnv`` of the Multi-Taxi world; options as in ``TaxiOptions``.

    >>> env = multi_taxi_parallel_env(num_taxis=2, domain_map="SMALL_4X4_RMGECO")
    >>> observations, infos = env.reset(seed=0)
    """
    return MultiTaxiParallelEnv(render_mode=render_mode, **options)
