"""``rmgeco play``: drive taxi 0 (``--env taxi``) on any map, or the agent of the Office
world (``--env office``), of the Craft world (``--env craft``) or of the Water world (``--env
water``), from the keyboard, one key per step.

Keys: arrows or w/a/s/d move; p pickup; o dropoff; space standby; e engine on; f engine off;
r refuel; n new episode; q quit. After each key the map, the reward, the events and the return so far are shown.
In the Office, Craft and Water worlds (no reward of their own) the letters reached and those
seen so far are shown instead; in Water a key pushes the agent (space: no push).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import jax

from rmgeco.envs.craft import make_craft
from rmgeco.envs.office import make_office
from rmgeco.envs.taxi import make_env
from rmgeco.envs.taxi.maps import map_names
from rmgeco.envs.water import make_water

KEY_ACTIONS = {
    "s": "south", "\x1b[B": "south", "w": "north", "\x1b[A": "north",
    "d": "east", "\x1b[C": "east", "a": "west", "\x1b[D": "west",
    "p": "pickup", "o": "dropoff", " ": "standby", "e": "engine_on", "f": "engine_off",
    "r": "refuel",
}  # fmt: skip
GRID_KEY_ACTIONS = {
    "w": "up", "\x1b[A": "up", "d": "right", "\x1b[C": "right",
    "s": "down", "\x1b[B": "down", "a": "left", "\x1b[D": "left", " ": "none",
}  # fmt: skip


@dataclass(frozen=True)
class PlayConfig:
    """Options of an interactive session."""

    env: Literal["taxi", "office", "craft", "water"] = "taxi"
    """World to play: Multi-Taxi, or the Office, Craft or Water world (which read only
    max_steps, seed and, Craft, craft_map, Water, water_map)."""
    craft_map: int = 1
    """The Craft world's map (0-10), with ``--env craft``."""
    water_map: int = 1
    """The Water world's start state (0-10), with ``--env water``."""
    map: str = "SMALL_4X4_RMGECO"
    """Built-in map to drive on (see the list in the error for an unknown name)."""
    num_passengers: int = 1
    """Number of passengers."""
    pickup_only: bool = False
    """Only pick passengers up (no dropoff)."""
    max_steps: int = 100
    """Steps before the episode is truncated."""
    max_fuel: int | None = None
    """Tank size (None: unlimited); finite fuel adds the refuel action."""
    has_standby_action: bool = True
    """Offer the standby action (space)."""
    has_engine_control: bool = False
    """Offer engine on (e) and off (f)."""
    seed: int = 0
    """PRNG seed of the first episode."""

    def check_used(self) -> None:
        """Refuse an option the chosen world would ignore (Multi-Taxi's with the Office or
        Craft world, ``--craft-map`` with any other)."""
        reads = {"taxi": None, "office": ("max_steps", "seed"),
                 "craft": ("max_steps", "seed", "craft_map"),
                 "water": ("max_steps", "seed", "water_map")}[self.env]  # fmt: skip
        maps = ("craft_map", "water_map")
        ignored = [f for f in dataclasses.fields(self)
                   if f.name != "env" and getattr(self, f.name) != f.default
                   and (f.name in maps if reads is None else f.name not in reads)]  # fmt: skip
        if ignored:
            flags = ", ".join(f"--{f.name.replace('_', '-')}" for f in ignored)
            world = {"taxi": "Multi-Taxi", "office": "the Office world",
                     "craft": "the Craft world", "water": "the Water world"}  # fmt: skip
            named = [f"--{name.replace('_', '-')}" for name in reads or ()]
            read = f"{', '.join(named[:-1])} and {named[-1]}" if named else "the taxi options"
            raise ValueError(f"{flags}: not read by {world[self.env]} (--env {self.env}), which "
                             f"reads {read}")  # fmt: skip


def action_for(key: str, names: list[str], keys: Mapping[str, str] = KEY_ACTIONS) -> int | None:
    """The action index a key stands for in this env (``keys``: key -> action name), or None."""
    name = keys.get(key)
    return names.index(name) if name in names else None


def play(config: PlayConfig, keys: Iterable[str], show: Callable[[str], None] = print) -> float:
    """Run a session on a stream of keys; returns the return of the last episode (0 in the
    Office, Craft and Water worlds, which pay no reward of their own)."""
    config.check_used()
    if config.env in ("office", "craft", "water"):
        play_grid(config, keys, show)
        return 0.0
    if config.map not in map_names():
        raise ValueError(f"unknown map {config.map!r}; known maps: {', '.join(map_names())}")
    env, params = make_env(
        domain_map=config.map,
        num_passengers=config.num_passengers,
        pickup_only=config.pickup_only,
        max_steps=config.max_steps,
        max_fuel=float("inf") if config.max_fuel is None else config.max_fuel,
        has_standby_action=config.has_standby_action,
        has_engine_control=config.has_engine_control,
    )
    names, step = env.action_names(), jax.jit(env.step)
    key = jax.random.key(config.seed)
    key, subkey = jax.random.split(key)
    _, state = env.reset(subkey, params)
    total, episode = 0.0, 1
    show(f"{env.render_text(state, params)}\nactions: {', '.join(names)}; q quits, n restarts")
    for pressed in keys:
        if pressed == "q":
            break
        if pressed == "n":
            key, subkey = jax.random.split(key)
            _, state = env.reset(subkey, params)
            total, episode = 0.0, episode + 1
            show(f"episode {episode}\n{env.render_text(state, params)}")
            continue
        action = action_for(pressed, names)
        if action is None:
            show(f"key {pressed!r} does nothing here; actions: {', '.join(names)}")
            continue
        key, subkey = jax.random.split(key)
        _, state, reward, terminated, truncated, info = step(subkey, state, action, params)
        total += float(reward[0])
        events = [env.event_names()[e] for e, flag in enumerate(info["events"][0]) if flag]
        show(
            f"{env.render_text(state, params)}\n{names[action]}: reward {float(reward[0]):+g}, events {', '.join(events)}, return {total:g}"
        )
        if terminated or truncated:
            show(
                f"episode over ({'terminated' if terminated else 'truncated'}); n for a new one, q to quit"
            )
    return total


def play_grid(
    config: PlayConfig, keys: Iterable[str], show: Callable[[str], None] = print
) -> list[str]:
    """Drive the Office, Craft or Water agent (``config.env``) on a stream of keys; returns
    the letters seen in the last episode, in order (a grid world's repeat on the same cell
    counted once; Water's labels are contacts that began)."""
    worlds: dict[str, Callable[[], tuple[Any, Any]]] = {
        "craft": lambda: make_craft(config.craft_map, config.max_steps),
        "water": lambda: make_water(config.water_map, config.max_steps),
        "office": lambda: make_office(max_steps=config.max_steps),
    }
    env, params = worlds[config.env]()
    letters = env.propositions()
    names, step, labels = env.action_names(), jax.jit(env.step), jax.jit(env.labels)
    key = jax.random.key(config.seed)
    _, state = env.reset(key, params)
    seen: list[str] = []
    keys_help = "w up, d right, s down, a left (or arrows)" + (", space none" * ("none" in names))
    show(f"{env.render(state, params)}\nkeys: {keys_help}; q quits, n restarts")
    for pressed in keys:
        if pressed == "q":
            break
        if pressed == "n":
            _, state = env.reset(key, params)
            seen = []
            show(f"new episode\n{env.render(state, params)}")
            continue
        action = action_for(pressed, names, GRID_KEY_ACTIONS)
        if action is None:
            show(f"key {pressed!r} does nothing here; keys: {keys_help}")
            continue
        if int(state.time) >= config.max_steps:
            show("episode over (truncated); n for a new one, q to quit")
            continue
        _, next_state, _, _, truncated, _ = step(key, state, action, params)
        here = [letters[i] for i, flag in enumerate(labels(next_state, params)) if flag]
        # Bumping into a wall on an object's cell is no new visit (grid worlds).
        moved = not hasattr(state, "position") or bool(
            (next_state.position != state.position).any()
        )
        if here and moved:
            seen += here
        state = next_state
        show(f"{env.render(state, params)}\n{names[action]}: seen {' '.join(seen) or '-'}")
        if truncated:
            show("episode over (truncated); n for a new one, q to quit")
    return seen


def terminal_keys() -> Iterator[str]:
    """Keys from the terminal, one at a time (arrow keys as escape sequences); lines of
    characters when standard input is not a terminal."""
    if not sys.stdin.isatty():
        for line in sys.stdin:
            yield from line.rstrip("\n")
        return
    import termios
    import tty

    fd = sys.stdin.fileno()
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        while True:
            char = sys.stdin.read(1)
            if char == "\x1b":
                char += sys.stdin.read(2)
            yield char
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)
