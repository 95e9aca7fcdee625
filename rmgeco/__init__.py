"""rmgeco: transfer in deep RL with reward-machine graph embeddings as context."""

__version__ = "0.1.0"

from rmgeco.envs.craft.gym_env import register_craft_env
from rmgeco.envs.office.gym_env import register_office_env
from rmgeco.envs.taxi.gym_env import MultiTaxiGymEnv, register_envs
from rmgeco.envs.taxi.multi_taxi import MultiTaxi, make_env
from rmgeco.envs.taxi.options import TaxiOptions
from rmgeco.envs.taxi.parallel_env import multi_taxi_parallel_env
from rmgeco.envs.taxi.vector_env import MultiTaxiVectorEnv
from rmgeco.envs.water.gym_env import register_water_env

register_envs()
register_office_env()
register_craft_env()
register_water_env()

__all__ = [
    "MultiTaxi",
    "MultiTaxiGymEnv",
    "MultiTaxiVectorEnv",
    "TaxiOptions",
    "__version__",
    "make_env",
    "multi_taxi_parallel_env",
]
