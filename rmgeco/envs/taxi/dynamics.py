"""One step of the Multi-Taxi world, as a pure function.

Taxis act one after the other in index order (so when two taxis try to pick up the same
passenger, the lower index wins, as in the original); collisions, the objective, running dry
and running out of time are checked once all taxis have acted.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.envs.taxi.state import NOT_IN_TAXI, EnvState
from rmgeco.envs.taxi.types import MOVE_DELTAS, UNLIMITED, ActionKind, EnvParams, Event, TaxiConfig

Flags = dict[Event, jax.Array]


def _or(flags: Flags, event: Event, value: jax.Array) -> None:
    flags[event] = flags[event] | value if event in flags else value


def _action_arrays(config: TaxiConfig) -> tuple[jax.Array, jax.Array]:
    table = config.action_table()
    kinds = np.array([int(kind) for _, kind, _ in table], dtype=np.int32)
    passengers = np.array([p for _, _, p in table], dtype=np.int32)
    return jnp.asarray(kinds), jnp.asarray(passengers)


def move_target(params: EnvParams, cell: jax.Array, kind: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The cell a move of ``kind`` leads to, and whether the move is possible."""
    num_rows, num_cols = params.blocked.shape
    target = cell + jnp.asarray(MOVE_DELTAS)[jnp.clip(kind, 0, 3)]
    inside = (target >= 0).all() & (target[0] < num_rows) & (target[1] < num_cols)
    row, col = jnp.clip(target[0], 0, num_rows - 1), jnp.clip(target[1], 0, num_cols - 1)
    wall_east = params.wall_east[cell[0], cell[1]]
    wall_west = params.wall_east[cell[0], jnp.maximum(cell[1] - 1, 0)]
    walled = ((kind == ActionKind.EAST) & wall_east) | ((kind == ActionKind.WEST) & wall_west)
    return target, inside & ~params.blocked[row, col] & ~walled


def _order_allowed(rank: jax.Array, done: jax.Array) -> jax.Array:
    """bool[P]: passenger p is not held back by an earlier passenger of the order."""
    earlier = (rank[None, :] >= 0) & (rank[None, :] < rank[:, None])
    return (rank < 0) | ~(earlier & ~done[None, :]).any(axis=1)


def _move(
    params: EnvParams, state: EnvState, i: int, kind: jax.Array, act: jax.Array, flags: Flags
):
    moving = act & (kind <= ActionKind.WEST)
    engine, empty = state.engine_on[i], state.fuel[i] == 0
    target, passable = move_target(params, state.taxi_cell[i], kind)
    flags[Event.MOVE] = moving
    _or(flags, Event.USE_ENGINE_WHILE_OFF, moving & ~engine)
    _or(flags, Event.USE_ENGINE_WHILE_NO_FUEL, moving & engine & empty)
    flags[Event.HIT_OBSTACLE] = moving & engine & ~empty & ~passable
    moved = moving & engine & ~empty & passable
    cell = jnp.where(moved, target, state.taxi_cell[i])
    carried = state.passenger_taxi == i
    return state.replace(
        taxi_cell=state.taxi_cell.at[i].set(cell),
        passenger_cell=jnp.where(carried[:, None], cell, state.passenger_cell),
    )


def _pickup(
    params: EnvParams, state: EnvState, i: int, act: jax.Array, chosen: jax.Array, flags: Flags
):
    index = jnp.arange(state.passenger_taxi.shape[0])
    here = (state.passenger_cell == state.taxi_cell[i]).all(axis=1)
    waiting = here & (state.passenger_taxi == NOT_IN_TAXI) & ~state.arrived
    candidates = waiting & _order_allowed(params.pickup_rank, state.picked_up)
    candidates &= (chosen < 0) | (index == chosen)
    full = (state.passenger_taxi == i).sum() >= params.max_capacity[i]
    success = act & ~full & candidates.any()
    flags[Event.PICKUP] = success
    flags[Event.BAD_PICKUP] = act & ~success
    taken = success & (index == jnp.argmax(candidates))
    return state.replace(
        passenger_taxi=jnp.where(taken, i, state.passenger_taxi),
        picked_up=state.picked_up | taken,
    )


def _dropoff(
    params: EnvParams, state: EnvState, i: int, act: jax.Array, chosen: jax.Array, flags: Flags
):
    index = jnp.arange(state.passenger_taxi.shape[0])
    aboard = (state.passenger_taxi == i) & ((chosen < 0) | (index == chosen))
    at_destination = aboard & (state.passenger_destination == state.taxi_cell[i]).all(axis=1)
    # Of the passengers at their destination, the first the dropoff order lets arrive.
    deliverable = at_destination & _order_allowed(params.dropoff_rank, state.arrived)
    final = act & deliverable.any()
    intermediate = act & ~at_destination.any() & aboard.any() & ~params.no_intermediate_dropoff
    flags[Event.FINAL_DROPOFF] = final
    flags[Event.INTERMEDIATE_DROPOFF] = intermediate
    flags[Event.BAD_DROPOFF] = act & ~final & ~intermediate
    dropped = jnp.where(final, jnp.argmax(deliverable), jnp.argmax(aboard))
    leaves = (final | intermediate) & (index == dropped)
    gap = jnp.abs(state.passenger_destination[dropped] - state.taxi_cell[i]).sum()
    return gap, state.replace(
        passenger_taxi=jnp.where(leaves, NOT_IN_TAXI, state.passenger_taxi),
        arrived=state.arrived | (leaves & final),
    )


def _engine_and_fuel(
    params: EnvParams, state: EnvState, i: int, kind: jax.Array, alive: jax.Array, flags: Flags
):
    engine, empty = state.engine_on[i], state.fuel[i] == 0
    standby = alive & (kind == ActionKind.STANDBY)
    flags[Event.STANDBY_ENGINE_ON] = standby & engine
    flags[Event.STANDBY_ENGINE_OFF] = standby & ~engine
    turn_on = alive & (kind == ActionKind.ENGINE_ON)
    flags[Event.ENGINE_ALREADY_ON] = turn_on & engine
    _or(flags, Event.USE_ENGINE_WHILE_NO_FUEL, turn_on & ~engine & empty)
    flags[Event.TURN_ENGINE_ON] = turn_on & ~engine & ~empty
    turn_off = alive & (kind == ActionKind.ENGINE_OFF)
    _or(flags, Event.USE_ENGINE_WHILE_OFF, turn_off & ~engine)
    flags[Event.TURN_ENGINE_OFF] = turn_off & engine
    engine = (engine | flags[Event.TURN_ENGINE_ON]) & ~flags[Event.TURN_ENGINE_OFF]

    refuel = alive & (kind == ActionKind.REFUEL)
    station = params.station_type[state.taxi_cell[i, 0], state.taxi_cell[i, 1]]
    flags[Event.BAD_REFUEL] = refuel & (station == 0)
    flags[Event.BAD_FUEL] = refuel & (station != 0) & (station != params.fuel_type[i])
    flags[Event.REFUEL] = refuel & (station == params.fuel_type[i])
    # Every step with the engine on costs one unit, a blocked move too; a refuel costs none.
    finite = params.max_fuel[i] < UNLIMITED
    burns = alive & finite & ~empty & engine & ~flags[Event.REFUEL]
    fuel = jnp.where(
        flags[Event.REFUEL], params.max_fuel[i], state.fuel[i] - burns.astype(jnp.int32)
    )
    engine &= ~((fuel == 0) & params.engine_off_on_empty_tank[i])
    return state.replace(
        fuel=state.fuel.at[i].set(fuel), engine_on=state.engine_on.at[i].set(engine)
    )


def _act(config: TaxiConfig, params: EnvParams, state: EnvState, i: int, action: jax.Array):
    kinds, passengers = _action_arrays(config)
    kind, chosen = kinds[action], passengers[action]
    alive = ~state.dead[i]
    flags: Flags = {Event.DEAD: ~alive, Event.STEP: alive}
    state = _move(params, state, i, kind, alive, flags)
    state = _pickup(params, state, i, alive & (kind == ActionKind.PICKUP), chosen, flags)
    distance, state = _dropoff(
        params, state, i, alive & (kind == ActionKind.DROPOFF), chosen, flags
    )
    state = _engine_and_fuel(params, state, i, kind, alive, flags)
    state = state.replace(steps=state.steps.at[i].add(alive.astype(jnp.int32)))
    return state, flags, distance


def _collisions(params: EnvParams, before: jax.Array, state: EnvState) -> jax.Array:
    """bool[T]: taxis that collide this step (same cell, or two taxis swapping cells)."""
    cell = state.taxi_cell
    same = (cell[:, None] == cell[None, :]).all(-1)
    swap = (before[:, None] == cell[None, :]).all(-1) & (cell[:, None] == before[None, :]).all(-1)
    num_taxis = cell.shape[0]
    pair = (
        params.can_collide[:, None] & params.can_collide[None, :] & ~jnp.eye(num_taxis, dtype=bool)
    )
    pair &= ~(state.collided[:, None] & state.collided[None, :])
    return ((same | swap) & pair).any(axis=1)


def _objective_met(config: TaxiConfig, state: EnvState) -> jax.Array:
    if config.pickup_only:
        return (state.passenger_taxi != NOT_IN_TAXI).all()
    return state.arrived.all()


def _stuck(params: EnvParams, state: EnvState) -> jax.Array:
    """bool[T]: empty tank, and no refuel possible where the taxi stands."""
    station = params.station_type[state.taxi_cell[:, 0], state.taxi_cell[:, 1]]
    can_refuel = (station == params.fuel_type) & params.can_refuel_without_fuel
    return (params.max_fuel < UNLIMITED) & (state.fuel == 0) & ~can_refuel


def _settle(config: TaxiConfig, params: EnvParams, before: jax.Array, state: EnvState):
    """Checks made once every taxi has acted; returns the state and per-taxi event flags."""
    newly_collided = _collisions(params, before, state) & ~state.collided
    state = state.replace(collided=state.collided | newly_collided)
    met = _objective_met(config, state)
    newly_stuck = ~met & ~state.dead & _stuck(params, state)
    newly_late = ~met & ~state.dead & ~newly_stuck & (state.steps >= params.max_steps)
    state = state.replace(
        stuck=state.stuck | newly_stuck, out_of_time=state.out_of_time | newly_late
    )
    fumbling = state.dead & params.passenger_fumble
    drops = (state.passenger_taxi >= 0) & fumbling[jnp.maximum(state.passenger_taxi, 0)]
    state = state.replace(passenger_taxi=jnp.where(drops, NOT_IN_TAXI, state.passenger_taxi))
    flags = {
        Event.COLLISION: newly_collided,
        Event.STUCK_WITHOUT_FUEL: newly_stuck,
        Event.OUT_OF_TIME: newly_late,
        Event.OBJECTIVE: jnp.broadcast_to(met, newly_stuck.shape),
    }
    return state, flags, met


def step_state(
    config: TaxiConfig, key: jax.Array, state: EnvState, actions: jax.Array, params: EnvParams
):
    """Advance the world one step.

    Returns ``(state, reward float32[T], terminated, truncated, info)``; ``info`` holds
    ``events`` bool[T, NUM_EVENTS], ``desired_action`` and ``performed_action`` int32[T].
    """
    actions = jnp.broadcast_to(jnp.asarray(actions, dtype=jnp.int32), (config.num_taxis,))
    performed = actions
    if config.stochastic_actions:
        keys = jax.random.split(key, config.num_taxis)
        noise = params.action_noise[jnp.arange(config.num_taxis), actions]
        performed = jax.vmap(jax.random.categorical)(keys, jnp.log(noise)).astype(jnp.int32)
    before = state.taxi_cell
    taxi_flags, distances = [], []
    for i in range(config.num_taxis):
        state, flags, distance = _act(config, params, state, i, performed[i])
        taxi_flags.append(flags)
        distances.append(distance)
    state, settle_flags, met = _settle(config, params, before, state)
    no = jnp.zeros((), dtype=bool)
    events = jnp.stack(
        [
            jnp.stack(
                [settle_flags[e][i] if e in settle_flags else flags.get(e, no) for e in Event]
            )
            for i, flags in enumerate(taxi_flags)
        ]
    )
    reward = (events * params.reward_table).sum(axis=1)
    # Optionally an intermediate dropoff pays minus its distance to the true destination.
    by_distance = (
        events[:, Event.INTERMEDIATE_DROPOFF] & params.intermediate_dropoff_reward_by_distance
    )
    table_value = params.reward_table[:, Event.INTERMEDIATE_DROPOFF]
    reward += jnp.where(by_distance, -jnp.stack(distances) - table_value, 0.0)
    state = state.replace(time=state.time + 1)
    all_dead = state.dead.all()
    truncated = ~met & all_dead & (state.out_of_time & ~state.collided & ~state.stuck).any()
    terminated = (met | all_dead) & ~truncated
    info = {"events": events, "desired_action": actions, "performed_action": performed}
    return state, reward.astype(jnp.float32), terminated, truncated, info
