"""The Craft world of the reward-machine papers (CRM, HRM) in pure JAX: its 11 maps, moves,
labels and tasks t1-t10."""

from rmgeco.envs.craft.env import Craft, CraftParams, CraftState, craft_params, make_craft
from rmgeco.envs.craft.grid import ACTION_NAMES, MAPS, PROPOSITIONS, CraftMap, load_map, parse_map
from rmgeco.envs.craft.gym_env import ENV_ID, CraftGymEnv, register_craft_env
from rmgeco.envs.craft.task import TASKS, CraftTask, craft_task, optimal_steps, task_machine

__all__ = [
    "ACTION_NAMES",
    "ENV_ID",
    "MAPS",
    "PROPOSITIONS",
    "TASKS",
    "Craft",
    "CraftGymEnv",
    "CraftMap",
    "CraftParams",
    "CraftState",
    "CraftTask",
    "craft_params",
    "craft_task",
    "load_map",
    "make_craft",
    "optimal_steps",
    "parse_map",
    "register_craft_env",
    "task_machine",
]
