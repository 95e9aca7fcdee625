"""The shipped algorithms by name, and :func:`make_algorithm` (config -> algorithm).

One line per algorithm: its name (the config's ``name``) and the module that defines it
(imported on first use). A module defines ``build(config, freeze_embedding) -> Algorithm``.
"""

from __future__ import annotations

import importlib
from typing import Any

from rmgeco.agents.algorithm import Algorithm

ALGORITHMS: dict[str, str] = {
    "dqn": "rmgeco.agents.algorithms.dqn",
    "qlearning": "rmgeco.agents.algorithms.qlearning",
    "pqn": "rmgeco.agents.algorithms.pqn",
}
"""Algorithm name -> module."""


def make_algorithm(config: Any, freeze_embedding: bool = False) -> Algorithm:
    """The algorithm ``config`` (an algorithm config dataclass) configures;
    ``freeze_embedding``: GECO's GNN kept fixed (GECOUPT)."""
    name = getattr(type(config), "name", None)
    if name not in ALGORITHMS:
        allowed = ", ".join(ALGORITHMS)
        raise ValueError(f"no algorithm for config {type(config).__name__}; allowed: {allowed}")
    module = importlib.import_module(ALGORITHMS[name])
    return module.build(config, freeze_embedding)  # type: ignore[no-any-return]
