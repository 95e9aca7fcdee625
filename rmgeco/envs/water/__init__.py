"""The Water world of the reward-machine papers (QRM, CRM, HRM) in pure JAX: coloured balls
bouncing in a box, its 11 published start states and tasks t1-t10."""

from rmgeco.envs.water.env import Water, make_water, water_params
from rmgeco.envs.water.gym_env import ENV_ID, WaterGymEnv, register_water_env
from rmgeco.envs.water.state import WaterParams, WaterState
from rmgeco.envs.water.task import TASKS, WaterTask, task_machine, water_task
from rmgeco.envs.water.world import (
    ACTION_NAMES,
    PROPOSITIONS,
    WORLDS,
    WaterWorld,
    load_world,
    saved_world,
)

__all__ = [
    "ACTION_NAMES",
    "ENV_ID",
    "PROPOSITIONS",
    "TASKS",
    "WORLDS",
    "Water",
    "WaterGymEnv",
    "WaterParams",
    "WaterState",
    "WaterTask",
    "WaterWorld",
    "load_world",
    "make_water",
    "register_water_env",
    "saved_world",
    "task_machine",
    "water_params",
    "water_task",
]
