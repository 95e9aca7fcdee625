"""rmgeco: transfer in deep RL with reward-machine graph embeddings as context."""

__version__ = "0.1.0"

from rmgeco.env.gym_env import MultiTaxiGymEnv, register_envs
from rmgeco.env.multi_taxi import MultiTaxi, make_env
from rmgeco.env.options import TaxiOptions
from rmgeco.env.parallel_env import multi_taxi_parallel_env
from rmgeco.env.vector_env import MultiTaxiVectorEnv
from rmgeco.envs.office.gym_env import register_office_env

register_envs()
register_office_env()

__all__ = [
    "MultiTaxi",
    "MultiTaxiGymEnv",
    "MultiTaxiVectorEnv",
    "TaxiOptions",
    "__version__",
    "make_env",
    "multi_taxi_parallel_env",
]
