"""Tasks: what the taxi is asked to do, as settings, labelling functions and reward machines.

- `settings`: the four settings of the paper (gn, ap, pd, pdfc) with their env presets.
- `sectors`: a map cut into sectors, the positions a reward machine sees.
- `labels`: labelling functions ``labels(state, params) -> bool[P]`` in JAX.
- `machines`: ``build_machine(setting, params, sector_size) -> RewardMachine``.
- `optimum`: exact optimal returns of a context, per start cell.
"""

from rmgeco.tasks.labels import make_labeller, propositions, true_propositions
from rmgeco.tasks.machines import build_machine
from rmgeco.tasks.optimum import OptimumResult, optimal_return
from rmgeco.tasks.sectors import Sectors, SectorSize, make_sectors, sector_index
from rmgeco.tasks.settings import SETTINGS, TaskSetting, get_setting, setting_names

__all__ = [
    "SETTINGS",
    "OptimumResult",
    "SectorSize",
    "Sectors",
    "TaskSetting",
    "build_machine",
    "get_setting",
    "make_labeller",
    "make_sectors",
    "optimal_return",
    "propositions",
    "sector_index",
    "setting_names",
    "true_propositions",
]
