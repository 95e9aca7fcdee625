"""Reward machines, independent of any environment: formulas, machines, file formats,
compiled (jittable) form, shaping, and graph form for the GNN."""

from rmgeco.rm.formula import FormulaError, evaluate, parse, to_dnf
from rmgeco.rm.machine import Edge, NoMatch, RewardMachine, RewardMachineError

__all__ = [
    "Edge",
    "FormulaError",
    "NoMatch",
    "RewardMachine",
    "RewardMachineError",
    "evaluate",
    "parse",
    "to_dnf",
]
