"""The Water world as pure functions over (state, params), in the gymnax style."""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.step_limit import check_max_steps
from rmgeco.envs.water.render import render_ansi, render_rgb
from rmgeco.envs.water.state import WaterParams, WaterState
from rmgeco.envs.water.world import (
    ACTION_DELTAS,
    ACTION_NAMES,
    BALL_SPEED,
    BOX,
    CONTACT,
    DT,
    MAX_SPEED,
    PROPOSITIONS,
    RADIUS,
    WaterWorld,
    load_world,
)

DEFAULT_MAX_STEPS = 600
"""The reference's time limit (``reward_machines/envs/__init__.py``)."""
RELATIVE_SPEED = BALL_SPEED + MAX_SPEED
"""120: the largest speed of a ball relative to the agent, per component (the scale)."""


def water_params(world: WaterWorld | int = 1, max_steps: int = DEFAULT_MAX_STEPS) -> WaterParams:
    """The params of one context: a start state (a :class:`WaterWorld`, or the number of a
    shipped one, default 1, loaded with every ball inside the box) and the step limit.

    >>> params = water_params(3, max_steps=300)
    """
    steps = check_max_steps(max_steps)
    start = load_world(world) if not isinstance(world, WaterWorld) else world
    return WaterParams(
        start_positions=jnp.asarray(start.positions, jnp.float32),
        start_velocities=jnp.asarray(start.velocities, jnp.float32),
        max_steps=jnp.asarray(steps, jnp.int32),
    )


def _touching(positions: jax.Array) -> jax.Array:
    """bool[12]: which balls the agent touches (centres at most 30 apart)."""
    # Per axis, not a sum over the last axis of 2: XLA's CPU reductions over tiny axes are
    # slow (this and the label's slices doubled the batched steps/s).
    dx, dy = positions[1:, 0] - positions[0, 0], positions[1:, 1] - positions[0, 1]
    return dx * dx + dy * dy <= CONTACT * CONTACT


@dataclass(frozen=True)
class Water:
    """Water: the world of coloured balls of the reward-machine papers (QRM, CRM, HRM), in
    pure JAX.

    Description:
        A 400 x 400 box (x rightward, y upward) with 12 balls, two of each colour a-f (red,
        green, blue, yellow, cyan, magenta), and the agent, a ball too; all of radius 15.
        Balls move in straight lines at speed 30 and bounce off the walls: a centre that
        comes within 15 of a wall is put back at 15 from it, and that velocity component
        flips. Balls pass through each other and through the agent (no collisions), and a
        touched ball stays. A context is a :class:`WaterParams` (a start state and the step
        limit): every reset restores it, so the world is deterministic. The object holds no
        configuration: one compiled ``step`` serves any batch of contexts.

    Actions (``Discrete(5)``, see ``action_names()``):
        0 none, 1 up (+y), 2 right (+x), 3 down (-y), 4 left (-x): add 30 to (or take 30
        from) one component of the agent's velocity, then clip each to [-90, 90]. There is
        no drag. Then every ball and the agent move by 0.1 x velocity, and the walls act.

    Observation:
        float32[52]: the agent's position / 400 and velocity / 90, then for each ball (in the
        order a, a, b, b, ..., f, f) its position minus the agent's / 400 and its velocity
        minus the agent's / 120. ``labels`` gives the proposition vector.

    Rewards:
        Always 0.0: the task's reward machine pays, reading ``labels``.

    Labels:
        The colours of the balls that began to touch the agent (centres at most 30 apart)
        on this step: touching on this state and not on the one before (a rising edge).
        Several can hold at once; balls touching at the reset are not reported.

    Termination:
        Never terminated (the reward machine ends episodes); ``truncated`` once ``time``
        reaches ``params.max_steps`` (600 in the reference).

    Version history:
        v0: first release; the reference's world and start states with its defects fixed
        (``docs/water.md``: balls start inside the box, every episode starts from the saved
        start, labels on the step that makes the contact).
    """

    @property
    def num_actions(self) -> int:
        """5: none, up, right, down, left."""
        return len(ACTION_NAMES)

    def action_names(self) -> list[str]:
        """Name of every action index."""
        return list(ACTION_NAMES)

    def propositions(self) -> tuple[str, ...]:
        """The colour letters of ``labels``' entries."""
        return PROPOSITIONS

    def reset(self, key: jax.Array, params: WaterParams) -> tuple[jax.Array, WaterState]:
        """A new episode from the context's start state, time 0: ``(obs, state)`` (``key``
        unused)."""
        positions = params.start_positions
        state = WaterState(
            positions=positions, velocities=params.start_velocities,
            contacts=_touching(positions), label=jnp.zeros(len(PROPOSITIONS), bool),
            time=jnp.zeros((), jnp.int32),
        )  # fmt: skip
        return self.observation(state), state

    def step(
        self, key: jax.Array, state: WaterState, action: jax.Array, params: WaterParams
    ) -> tuple[jax.Array, WaterState, jax.Array, jax.Array, jax.Array, dict[str, jax.Array]]:
        """One time step: ``(obs, state, reward 0.0, terminated False, truncated, {})``."""
        agent = jnp.clip(state.velocities[0] + jnp.asarray(ACTION_DELTAS)[action],
                         -MAX_SPEED, MAX_SPEED)  # fmt: skip
        velocities = state.velocities.at[0].set(agent)
        positions = state.positions + DT * velocities
        out = (positions < RADIUS) | (positions > BOX - RADIUS)
        positions = jnp.clip(positions, RADIUS, BOX - RADIUS)
        velocities = jnp.where(out, -velocities, velocities)
        contacts = _touching(positions)
        # Balls come in colour pairs (a, a, b, b, ...): even and odd balls, colour by colour.
        new = contacts & ~state.contacts
        began = new[0::2] | new[1::2]
        time = state.time + 1
        state = WaterState(positions, velocities, contacts, began, time)
        obs = self.observation(state)
        return obs, state, jnp.float32(0.0), jnp.bool_(False), time >= params.max_steps, {}

    def observation(self, state: WaterState) -> jax.Array:
        """float32[52] (see the class docstring)."""
        agent_position, agent_velocity = state.positions[0], state.velocities[0]
        relative = jnp.concatenate([(state.positions[1:] - agent_position) / BOX,
                                    (state.velocities[1:] - agent_velocity) / RELATIVE_SPEED],
                                   axis=1)  # fmt: skip
        return jnp.concatenate([agent_position / BOX, agent_velocity / MAX_SPEED,
                                relative.reshape(-1)])  # fmt: skip

    def max_steps(self, params: WaterParams) -> jax.Array:
        """The step limit of the context (int32)."""
        return params.max_steps

    def labels(self, state: WaterState, params: WaterParams) -> jax.Array:
        """bool[6]: the colours of the balls that began to touch the agent on the last step
        (all False after a reset)."""
        del params
        return state.label

    def render(
        self, state: WaterState, params: WaterParams, mode: str = "ansi"
    ) -> str | np.ndarray:
        """``"ansi"``: a 20 x 20 text grid (letters for balls, ``@`` the agent);
        ``"rgb_array"``: uint8[200, 200, 3]."""
        del params
        positions = np.asarray(state.positions)
        if mode == "ansi":
            return render_ansi(positions)
        if mode == "rgb_array":
            return render_rgb(positions)
        raise ValueError(f"render mode {mode!r}; allowed: 'ansi', 'rgb_array'")


def make_water(
    world: WaterWorld | int = 1, max_steps: int = DEFAULT_MAX_STEPS
) -> tuple[Water, WaterParams]:
    """The env and the params of one context (see :func:`water_params`).

    >>> env, params = make_water(2)
    >>> obs, state = env.reset(jax.random.key(0), params)
    """
    return Water(), water_params(world, max_steps)
