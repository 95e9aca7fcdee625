"""Exact optimal return of one single-taxi context, per start cell, by dynamic programming.

A context's optimum is the best undiscounted episode return (discount 1, as evaluations
report it) with the env's own reward table (by default -1 a step, +100 per pickup with
``pickup_only`` or per final dropoff otherwise, -100 when the tank runs dry). The world
state that matters is (taxi cell, each passenger's status: waiting / aboard / arrived, fuel);
breadth-first search from the start states finds every reachable one, and backward
induction over the ``max_steps`` horizon gives the exact optimum from each, counting every
action (moves, pickup, dropoff, refuel) and the limits: a task not finished within
``max_steps`` is cut there (return ``-max_steps`` if nothing paid). Moves come from the env's
``move_table``, so the move rule is not copied.

The env's start cell is random (uniform over free cells) unless pinned, so the result holds
the optimum per start cell, their mean (the expected optimum of an episode) and the worst.
Passenger cells (and destinations, unless ``pickup_only``) must be pinned. Supported: one
taxi, no engine control, deterministic actions, and dropoffs only at destinations
(``pickup_only`` or ``no_intermediate_dropoff``: an intermediate dropoff never helps a
single taxi with the default rewards, and forbidding it keeps the state small).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.multi_taxi import make_env
from rmgeco.envs.taxi.navigation import move_table
from rmgeco.envs.taxi.options import TaxiOptions
from rmgeco.envs.taxi.settings import TaskSetting, get_setting
from rmgeco.envs.taxi.types import UNLIMITED, ActionKind, EnvParams, Event, TaxiConfig

Cell = tuple[int, int]
WAITING, ABOARD, ARRIVED = 0, 1, 2
World = tuple[Cell, tuple[int, ...], int]  # (taxi cell, passenger statuses, fuel)


def _cell(values: Any) -> Cell:
    return (int(values[0]), int(values[1]))


@dataclass(frozen=True)
class OptimumResult:
    """Optimal undiscounted returns of one context."""

    mean: float
    """Mean over the start distribution (uniform over free cells, or the pinned start)."""
    per_start: dict[Cell, float]
    """Optimal return from each possible start cell."""
    worst: float
    """The lowest optimal return over start cells."""
    plans: dict[Cell, tuple[int, ...]]
    """One optimal episode's action indices (the env's) from each start cell."""


class _Model:
    """The env's single-taxi rules on host-side world tuples (see the module docstring)."""

    def __init__(self, config: TaxiConfig, params: Any) -> None:
        self.moves = move_table(jax.tree.map(jnp.asarray, params))
        host = jax.tree.map(np.asarray, params)
        self.p, self.pickup_only = host, config.pickup_only
        self.actions = [(kind, chosen) for _, kind, chosen in config.action_table()]
        self.rewards = host.reward_table[0]
        self.finite_fuel = int(host.max_fuel[0]) < UNLIMITED
        self.starts = [_cell(c) for c in host.passenger_start]
        self.goals = [_cell(c) for c in host.passenger_destination]

    def _allowed(self, rank: np.ndarray, done: list[bool]) -> list[bool]:
        """Passenger p is not held back by an earlier passenger of the order (as the env)."""
        return [
            rank[p] < 0 or all(done[q] for q in range(len(done)) if 0 <= rank[q] < rank[p])
            for p in range(len(done))
        ]

    def _pickup(self, cell: Cell, status: list[int], chosen: int) -> bool:
        picked = [s != WAITING for s in status]
        allowed = self._allowed(self.p.pickup_rank, picked)
        aboard = sum(s == ABOARD for s in status)
        for p, s in enumerate(status):
            here = s == WAITING and self.starts[p] == cell and allowed[p]
            if here and chosen in (-1, p) and aboard < int(self.p.max_capacity[0]):
                status[p] = ABOARD
                return True
        return False

    def _dropoff(self, cell: Cell, status: list[int], chosen: int) -> bool:
        allowed = self._allowed(self.p.dropoff_rank, [s == ARRIVED for s in status])
        for p, s in enumerate(status):
            if s == ABOARD and chosen in (-1, p) and self.goals[p] == cell and allowed[p]:
                status[p] = ARRIVED
                return True
        return False

    def _refuel(self, cell: Cell) -> Event:
        station = int(self.p.station_type[cell])
        if station == 0:
            return Event.BAD_REFUEL
        return Event.REFUEL if station == int(self.p.fuel_type[0]) else Event.BAD_FUEL

    def _act(self, world: World, action: int) -> tuple[Cell, list[int], set[Event]]:
        (cell, statuses, _), (kind, chosen) = world, self.actions[action]
        status, events = list(statuses), {Event.STEP}
        if kind <= ActionKind.WEST:
            target = _cell(self.moves[cell][kind])  # the cell itself when the move is blocked
            events.add(Event.MOVE if target != cell else Event.HIT_OBSTACLE)
            cell = target
        elif kind == ActionKind.PICKUP:
            events.add(Event.PICKUP if self._pickup(cell, status, chosen) else Event.BAD_PICKUP)
        elif kind == ActionKind.DROPOFF:
            good = self._dropoff(cell, status, chosen)
            events.add(Event.FINAL_DROPOFF if good else Event.BAD_DROPOFF)
        elif kind == ActionKind.STANDBY:
            events.add(Event.STANDBY_ENGINE_ON)
        elif kind == ActionKind.REFUEL:
            events.add(self._refuel(cell))
        return cell, status, events

    def step(self, world: World, action: int) -> tuple[World, float, bool]:
        """(next world, reward, episode ended) for one action."""
        cell, status, events = self._act(world, action)
        fuel = world[2]
        if self.finite_fuel:
            # Every step burns one unit, a blocked move too; a successful refuel fills the tank.
            fuel = int(self.p.max_fuel[0]) if Event.REFUEL in events else fuel - 1
        met = (
            all(s != WAITING for s in status)
            if self.pickup_only
            else all(s == ARRIVED for s in status)
        )
        own_station = int(self.p.station_type[cell]) == int(self.p.fuel_type[0])
        rescue = own_station and bool(self.p.can_refuel_without_fuel[0])
        stuck = self.finite_fuel and fuel == 0 and not rescue and not met
        events |= {Event.OBJECTIVE} if met else set()
        events |= {Event.STUCK_WITHOUT_FUEL} if stuck else set()
        reward = float(sum(self.rewards[e] for e in events))
        return (cell, tuple(status), fuel), reward, met or stuck


def _check(config: TaxiConfig, params: Any) -> None:
    problems = []
    if config.num_taxis != 1:
        problems.append(f"num_taxis={config.num_taxis} (one taxi only)")
    if config.has_engine_control or config.stochastic_actions:
        problems.append("engine control or stochastic actions")
    if not config.pickup_only and not bool(params.no_intermediate_dropoff):
        problems.append("intermediate dropoffs (set no_intermediate_dropoff=True)")
    if int(params.max_steps[0]) >= UNLIMITED:
        problems.append("unlimited max_steps (give a finite horizon)")
    pins = [params.passenger_start] + ([] if config.pickup_only else [params.passenger_destination])
    if any((np.asarray(cells) < 0).any() for cells in pins):
        problems.append(
            "random passenger cells (pin passenger_start_cells / passenger_destinations)"
        )
    if problems:
        raise ValueError(f"optimal_return does not support: {'; '.join(problems)}")


def _reachable(model: _Model, starts: list[World], horizon: int) -> list[World]:
    """Worlds reachable from the starts within ``horizon - 1`` steps (breadth-first)."""
    seen, frontier = {w: None for w in starts}, list(starts)
    for _ in range(horizon - 1):  # later worlds have no step left to act in
        fresh = []
        for world in frontier:
            for action in range(len(model.actions)):
                nxt, _, done = model.step(world, action)
                if not done and nxt not in seen:
                    seen[nxt] = None
                    fresh.append(nxt)
        if not fresh:
            break
        frontier = fresh
    return list(seen)


def _solve(model: _Model, worlds: list[World], horizon: int, out_of_time: float):
    """Backward induction: (value[S] with ``horizon`` steps left, policy[horizon + 1, S])."""
    index = {w: i for i, w in enumerate(worlds)}
    shape = (len(worlds), len(model.actions))
    nxt, reward, done = np.zeros(shape, int), np.zeros(shape), np.zeros(shape, bool)
    for i, world in enumerate(worlds):
        for a in range(shape[1]):
            after, reward[i, a], done[i, a] = model.step(world, a)
            nxt[i, a] = index.get(after, 0)  # ended episodes do not look at the next state
    value, policy = np.zeros(len(worlds)), np.zeros((horizon + 1, len(worlds)), int)
    for left in range(1, horizon + 1):
        # On the last allowed step a taxi that has not ended runs out of time.
        tail = out_of_time if left == 1 else 0.0
        q = reward + np.where(done, 0.0, value[nxt] + tail)
        policy[left], value = q.argmax(axis=1), q.max(axis=1)
    return value, policy, nxt, done


SettingOrOptions = TaskSetting | str | Mapping[str, Any] | TaxiOptions


def _options(setting_or_options: SettingOrOptions) -> TaxiOptions | dict[str, Any]:
    if isinstance(setting_or_options, TaxiOptions):
        return setting_or_options
    if isinstance(setting_or_options, str | TaskSetting):
        return dict(get_setting(setting_or_options).env_options)
    return dict(setting_or_options)


def optimal_return(
    setting_or_options: SettingOrOptions, params: EnvParams | None = None
) -> OptimumResult:
    """The exact optimum of one context (see the module docstring).

    ``setting_or_options``: a setting name or `TaskSetting` (its env options), a dict of
    `make_env` options, or a `TaxiOptions`; they give the static config (the action set).
    ``params``: the context (unbatched); by default the one those options build.
    """
    options = _options(setting_or_options)
    env, built = make_env(options) if isinstance(options, TaxiOptions) else make_env(**options)
    params = built if params is None else params
    host = jax.tree.map(np.asarray, params)
    _check(env.config, host)
    model = _Model(env.config, params)
    pinned = _cell(host.taxi_start[0])
    cells = (
        [pinned] if pinned[0] >= 0 else [(int(r), int(c)) for r, c in np.argwhere(~host.blocked)]
    )
    fuel = int(host.max_fuel[0]) if model.finite_fuel else 0
    starts = [(cell, (WAITING,) * len(model.starts), fuel) for cell in cells]
    horizon = int(host.max_steps[0])
    worlds = _reachable(model, starts, horizon)
    value, policy, nxt, done = _solve(
        model, worlds, horizon, float(model.rewards[Event.OUT_OF_TIME])
    )
    per_start = {w[0]: float(value[i]) for i, w in enumerate(starts)}
    plans = {w[0]: _plan(i, policy, nxt, done, horizon) for i, w in enumerate(starts)}
    returns = list(per_start.values())
    return OptimumResult(float(np.mean(returns)), per_start, float(min(returns)), plans)


def _plan(state: int, policy: np.ndarray, nxt: np.ndarray, done: np.ndarray, horizon: int):
    actions: list[int] = []
    for left in range(horizon, 0, -1):
        action = int(policy[left, state])
        actions.append(action)
        if done[state, action]:
            break
        state = int(nxt[state, action])
    return tuple(actions)
