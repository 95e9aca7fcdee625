"""The Office world of the reward-machine papers (QRM, CRM) in pure JAX, and its adapters."""

from rmgeco.envs.office.env import (
    NO_OBJECT,
    Office,
    OfficeParams,
    OfficeState,
    make_office,
    object_grid,
    office_params,
)
from rmgeco.envs.office.grid import (
    ACTION_NAMES,
    BLOCKED,
    DEFAULT_OBJECTS,
    HEIGHT,
    NEXT_CELL,
    PROPOSITIONS,
    START,
    WIDTH,
)
from rmgeco.envs.office.gym_env import ENV_ID, OfficeGymEnv, register_office_env

__all__ = [
    "ACTION_NAMES",
    "BLOCKED",
    "DEFAULT_OBJECTS",
    "ENV_ID",
    "HEIGHT",
    "NEXT_CELL",
    "NO_OBJECT",
    "PROPOSITIONS",
    "START",
    "WIDTH",
    "Office",
    "OfficeGymEnv",
    "OfficeParams",
    "OfficeState",
    "make_office",
    "object_grid",
    "office_params",
    "register_office_env",
]
