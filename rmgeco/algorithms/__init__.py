"""The learning algorithms behind one interface (:mod:`.protocol`), one module each, and the
registry that finds them by name.

One line per shipped algorithm in :data:`ALGORITHMS`: its name and the module whose
``ALGORITHM`` (an :class:`~rmgeco.algorithms.protocol.AlgorithmSpec`) registers it, imported on
first use. An algorithm of your own is registered at run time with :func:`register_algorithm`.
``--algo NAME``, ``--algo.FIELD``, the configuration's checks and the training loop all ask
the registration, never the config's type (``docs/algorithms.md``).
"""

from __future__ import annotations

import functools
import importlib
from typing import Any, cast

from rmgeco.algorithms.protocol import Algorithm, AlgorithmSpec

ALGORITHMS: dict[str, str] = {
    "dqn": "rmgeco.algorithms.dqn",  # DQN; presets dqn-paper, dqn-office, dqn-grid, dqn-water
    "qlearning": "rmgeco.algorithms.qlearning",  # tabular Q-learning
    "pqn": "rmgeco.algorithms.pqn",  # PQN
    "hrm": "rmgeco.algorithms.hrm",  # tabular HRM: options over the RM's edges
    "dhrm": "rmgeco.algorithms.dhrm",  # deep HRM: option and controller DQNs
}
"""Algorithm name -> the module whose ``ALGORITHM`` registers it."""
_REGISTERED: dict[str, AlgorithmSpec] = {}
"""Algorithms added at run time with :func:`register_algorithm`."""


@functools.cache
def _shipped() -> dict[str, AlgorithmSpec]:
    found = {}
    for name, module in ALGORITHMS.items():
        spec = importlib.import_module(module).ALGORITHM
        if spec.name != name or spec.config.name != name:
            raise ValueError(f"{module}: ALGORITHM is {spec.name!r} (config {spec.config.name!r}), "
                             f"registered as {name!r}")  # fmt: skip
        found[name] = spec
    return found


def algorithms() -> dict[str, AlgorithmSpec]:
    """Every algorithm: the shipped ones (imported on first use) and those registered."""
    return {**_shipped(), **_REGISTERED}


def register_algorithm(spec: AlgorithmSpec) -> None:
    """Add an algorithm of your own for this process: ``--algo NAME`` and its fields, saved
    configs and studies then know it. Registering the same name again replaces it; a name or
    preset name that another algorithm has is refused."""
    if spec.name in _shipped():
        raise ValueError(f"algorithm {spec.name!r} is shipped; choose another name")
    if getattr(spec.config, "name", None) != spec.name:
        raise ValueError(f"algorithm {spec.name!r}: its config {spec.config.__name__} must have "
                         f"name = {spec.name!r} (a class variable)")  # fmt: skip
    others = {k for s in algorithms().values() if s.name != spec.name for k in s.starting_points()}
    taken = sorted(others & set(spec.starting_points()))
    if taken:
        raise ValueError(f"algorithm {spec.name!r}: {', '.join(taken)} already taken")
    _REGISTERED[spec.name] = spec


def get_algorithm(name: str) -> AlgorithmSpec:
    """The registration called ``name``; ValueError naming the registered ones otherwise."""
    found = algorithms()
    if name not in found:
        raise ValueError(f"unknown algorithm {name!r}; allowed: {', '.join(found)}")
    return found[name]


def spec_of(config: Any) -> AlgorithmSpec:
    """The registration of an algorithm config (by its ``name``)."""
    name = getattr(type(config), "name", None)
    if name not in algorithms():
        raise ValueError(f"no algorithm for config {type(config).__name__} (name {name!r}); "
                         f"registered: {', '.join(algorithms())}")  # fmt: skip
    spec = get_algorithm(name)
    if not isinstance(config, spec.config):
        raise ValueError(f"{type(config).__name__} is not {spec.name}'s config "
                         f"({spec.config.__name__})")  # fmt: skip
    return spec


def make_algorithm(config: Any, freeze_embedding: bool = False) -> Algorithm:
    """The algorithm ``config`` configures; ``freeze_embedding``: GECO's GNN kept fixed."""
    return cast(Algorithm, spec_of(config).build(config, freeze_embedding))


def algo_presets() -> dict[str, Any]:
    """Every ``--algo NAME`` starting point (each field can then be set: ``--algo.FIELD``)."""
    return {name: config for spec in algorithms().values()
            for name, config in spec.starting_points().items()}  # fmt: skip


def algo_preset(name: str) -> Any:
    """The named starting point; ValueError naming the allowed ones."""
    presets = algo_presets()
    if name not in presets:
        raise ValueError(f"unknown algorithm {name!r}; allowed: {', '.join(presets)}")
    return presets[name]


def algo_preset_name(config: Any) -> str | None:
    """The name of the starting point equal to ``config``, if one is."""
    return next((name for name, value in algo_presets().items() if value == config), None)


def algo_help() -> str:
    """One line per ``--algo`` name, for ``--help``."""
    lines = []
    for spec in algorithms().values():
        names = ", ".join(spec.starting_points())
        lines.append(f"{names}: {spec.summary}")
    return "; ".join(lines)
