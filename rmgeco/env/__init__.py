"""The Multi-Taxi world in pure JAX: maps, config and params, reset/step, observations, rendering."""

from rmgeco.env.config import EVENT_NAMES, EnvParams, Event, TaxiConfig
from rmgeco.env.maps import MapError, map_names, named_map, parse_map
from rmgeco.env.multi_taxi import AutoReset, MultiTaxi, make_env, stack_params
from rmgeco.env.options import TaxiOptions
from rmgeco.env.state import EnvState

__all__ = [
    "EVENT_NAMES",
    "AutoReset",
    "EnvParams",
    "EnvState",
    "Event",
    "MapError",
    "MultiTaxi",
    "TaxiConfig",
    "TaxiOptions",
    "make_env",
    "map_names",
    "named_map",
    "parse_map",
    "stack_params",
]
