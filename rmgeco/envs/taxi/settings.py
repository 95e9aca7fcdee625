"""The paper's four task settings (Appendix C), each as env options, propositions and an RM.

- ``gn``, Grid Navigation: drive to the single passenger and pick it up (the pickup is the
  "done" action). The paper's experiments: ``SMALL_4X4_RMGECO``, one passenger,
  ``pickup_only=True``, ``max_steps=100``; 5 actions (4 moves and pickup; no dropoff).
  Reward +100 on the pickup, -1 a step.
- ``ap``, Apple Picking: three passengers (apples) on the 4x4 map, ``pickup_only=True``,
  ``max_steps=100``; the episode ends when all are picked up, each pickup pays +100. No
  long-term dependency: apples can be picked in any order.
- ``pd``, Pickup and Drop-off: one passenger (give ``num_passengers`` with
  ``pickup_order=(0, 1, ...)`` and ``max_capacity=1`` for several, served in turn) on the 4x4
  map, driven to its destination; ``no_intermediate_dropoff=True`` (a dropoff away from the
  destination is refused, so a passenger is only ever waiting, aboard or arrived),
  ``max_steps=150``. +100 on the final dropoff.
- ``pdfc``, PD with Fuel Constraints: PD on ``SMALL_4X4_FUEL`` (the 4x4 map with an F station
  and a G station, defined below), ``max_fuel=10`` (every action costs one unit, so tasks
  longer than that need a refuel at the F station; the G station is the wrong fuel) and the
  paper's eight actions: south, north, east, west, pickup, dropoff, standby, refuel
  (``has_standby_action=True``). An empty tank off a station ends the episode with -100.

Contexts (see `rmgeco.envs.taxi.spaces`) pin passenger cells and destinations or change walls;
these presets leave the cells random. ``get_setting(name)`` returns a :class:`TaskSetting`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from rmgeco.envs.taxi.labels import PROPOSITIONS, LabelFn, make_labeller
from rmgeco.envs.taxi.machines import build_machine
from rmgeco.envs.taxi.multi_taxi import MultiTaxi, make_env
from rmgeco.envs.taxi.sectors import SectorSize
from rmgeco.envs.taxi.types import EnvParams, TaxiConfig
from rmgeco.rm.machine import RewardMachine

SMALL_4X4_FUEL = (
    "+-------+",
    "| : | :G|",
    "| :F: : |",
    "| : | | |",
    "| | | : |",
    "+-------+",
)
"""The paper's 4x4 map (``SMALL_4X4_RMGECO``: same walls) with an F station at (1, 1) and a
G station at (0, 3). With ``max_fuel=10`` every context is feasible from every start, and
about half of them need a refuel from some start (checked with `optimum`)."""


@dataclass(frozen=True, eq=False)
class TaskSetting:
    """One task setting: what the agent must do, the env preset, propositions and RMs."""

    name: str
    """Short name: ``gn``, ``ap``, ``pd`` or ``pdfc``."""
    description: str
    """What the agent must do, in one sentence."""
    default_map: str | tuple[str, ...]
    """The preset's map: a built-in map name or ASCII rows."""
    env_options: Mapping[str, Any]
    """The preset, as keywords of `make_env` (read-only)."""
    proposition_names: Callable[[int, int, int, SectorSize], tuple[str, ...]]
    """(num_rows, num_cols, num_passengers, sector_size) -> proposition names."""
    labeller: Callable[[int, int, int, SectorSize], LabelFn]
    """(num_rows, num_cols, num_passengers, sector_size) -> ``labels(state, params)``."""
    machine_builder: Callable[[EnvParams, SectorSize], RewardMachine]
    """(one context's params, sector_size) -> its reward machine."""

    def make_env(self, **overrides: Any) -> tuple[MultiTaxi, EnvParams]:
        """``make_env`` with the preset, keywords overriding it."""
        return make_env(**{**self.env_options, **overrides})

    def propositions(self, config: TaxiConfig, sector_size: SectorSize) -> tuple[str, ...]:
        """Proposition names for an env's static config at a sector size."""
        return self.proposition_names(
            config.num_rows, config.num_cols, config.num_passengers, sector_size
        )

    def labels(self, config: TaxiConfig, sector_size: SectorSize) -> LabelFn:
        """The jittable labelling function for an env's static config at a sector size."""
        return self.labeller(config.num_rows, config.num_cols, config.num_passengers, sector_size)

    def machine(self, params: EnvParams, sector_size: SectorSize) -> RewardMachine:
        """The reward machine of one context."""
        return self.machine_builder(params, sector_size)


def _setting(
    name: str, description: str, default_map: str | tuple[str, ...], **options: Any
) -> TaskSetting:
    return TaskSetting(
        name=name,
        description=description,
        default_map=default_map,
        env_options=MappingProxyType({"domain_map": default_map, **options}),
        proposition_names=PROPOSITIONS[name],
        labeller=lambda rows, cols, passengers, size: make_labeller(
            name, rows, cols, passengers, size
        ),
        machine_builder=lambda params, size: build_machine(name, params, size),
    )


_PD_OPTIONS: dict[str, Any] = {
    "num_passengers": 1,
    "pickup_only": False,
    "no_intermediate_dropoff": True,
    "max_steps": 150,
}

SETTINGS: dict[str, TaskSetting] = {
    s.name: s
    for s in (
        _setting(
            "gn",
            "Grid Navigation: drive to the passenger and pick it up.",
            "SMALL_4X4_RMGECO",
            num_passengers=1,
            pickup_only=True,
            max_steps=100,
        ),
        _setting(
            "ap",
            "Apple Picking: pick up every passenger (apple), in any order.",
            "SMALL_4X4_RMGECO",
            num_passengers=3,
            pickup_only=True,
            max_steps=100,
        ),
        _setting(
            "pd",
            "Pickup and Drop-off: pick the passenger up and drop it at its destination.",
            "SMALL_4X4_RMGECO",
            **_PD_OPTIONS,
        ),
        _setting(
            "pdfc",
            "PD with Fuel Constraints: deliver the passenger, refuelling at an F station when needed.",
            SMALL_4X4_FUEL,
            **_PD_OPTIONS,
            max_fuel=10,
            fuel_type="F",
            has_standby_action=True,
        ),
    )
}


def setting_names() -> list[str]:
    """The setting names, in the paper's order."""
    return list(SETTINGS)


def get_setting(name: str | TaskSetting) -> TaskSetting:
    """The setting of that name (a TaskSetting is returned as is); ValueError naming the
    allowed names otherwise."""
    if isinstance(name, TaskSetting):
        return name
    if name not in SETTINGS:
        raise ValueError(f"unknown setting {name!r}; allowed: {', '.join(SETTINGS)}")
    return SETTINGS[name]
