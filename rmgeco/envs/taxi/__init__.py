"""Multi-Taxi, whole: the world in pure JAX (maps, static config and params, reset/step,
observations, rendering), its tasks (the paper's settings gn / ap / pd / pdfc as labelling
functions and reward machines on a map's sectors), context spaces, exact optima, and the
Gymnasium / PettingZoo adapters. Registered as the domain ``taxi`` (:mod:`.domain`).

- `multi_taxi`, `types`, `state`, `dynamics`, `reset`, `observe`, `render`: the world.
- `settings`: the four settings of the paper with their env presets.
- `sectors`: a map cut into sectors, the positions a reward machine sees (the resolution).
- `labels`: labelling functions ``labels(state, params) -> bool[P]`` in JAX.
- `machines`: ``build_machine(setting, params, sector_size) -> RewardMachine``.
- `optimum`: exact optimal returns of a context, per start cell.
- `spaces`: the context spaces (obstacles, changing-entities, fixed-entities).
- `gym_env`, `vector_env`, `parallel_env`: the adapters.
"""

from rmgeco.envs.taxi.labels import make_labeller, propositions, true_propositions
from rmgeco.envs.taxi.machines import build_machine
from rmgeco.envs.taxi.maps import MapError, map_names, named_map, parse_map
from rmgeco.envs.taxi.multi_taxi import AutoReset, MultiTaxi, make_env, stack_params
from rmgeco.envs.taxi.optimum import OptimumResult, optimal_return
from rmgeco.envs.taxi.options import TaxiOptions
from rmgeco.envs.taxi.sectors import Sectors, SectorSize, make_sectors, sector_index
from rmgeco.envs.taxi.settings import SETTINGS, TaskSetting, get_setting, setting_names
from rmgeco.envs.taxi.state import EnvState
from rmgeco.envs.taxi.types import EVENT_NAMES, EnvParams, Event, TaxiConfig

__all__ = [
    "EVENT_NAMES",
    "SETTINGS",
    "AutoReset",
    "EnvParams",
    "EnvState",
    "Event",
    "MapError",
    "MultiTaxi",
    "OptimumResult",
    "SectorSize",
    "Sectors",
    "TaskSetting",
    "TaxiConfig",
    "TaxiOptions",
    "build_machine",
    "get_setting",
    "make_env",
    "make_labeller",
    "make_sectors",
    "map_names",
    "named_map",
    "optimal_return",
    "parse_map",
    "propositions",
    "sector_index",
    "setting_names",
    "stack_params",
    "true_propositions",
]
