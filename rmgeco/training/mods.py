"""The paper's modifications by name (AS, RS, GECO, GECOUPT), CRM, and the TrainConfig fields
they set.

``AS``: the abstract state appended to the observation; ``RS``: learning from the shaped RM
reward; ``GECO``: the GNN embedding of the RM appended, trained with the Q-network;
``GECOUPT``: GECO with the GNN kept fixed (the paper's name for its pretrained variant);
``CRM``: counterfactual experiences of every RM state (``rmgeco.training.counterfactual``);
``HRM``: the algorithm becomes its hierarchical counterpart (:func:`hierarchical`), an option
per RM edge: tabular HRM with its published hyperparameters for a table
(:mod:`rmgeco.algorithms.hrm`), deep HRM whose options share the DQN's settings for a DQN
(:mod:`rmgeco.algorithms.dhrm`); ``--algo hrm`` / ``--algo dhrm`` set them by hand.
A variant's name is its modifications joined by ``+`` in this order, or ``plain``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from rmgeco.algorithms import spec_of
from rmgeco.algorithms.dhrm import options_like
from rmgeco.algorithms.dqn import DQNConfig
from rmgeco.algorithms.hrm import HRMConfig
from rmgeco.algorithms.qlearning import QLearningConfig

MODS = ("AS", "RS", "GECO", "GECOUPT", "CRM", "QRM", "HRM")
_FIELDS: dict[str, dict[str, Any]] = {
    "AS": {"abstract_state": True},
    "RS": {"reward_shaping": True},
    "GECO": {"geco": True},
    "GECOUPT": {"geco": True, "geco_frozen": True},
    "CRM": {"counterfactual": True},
    # QRM is CRM with a network per (machine, state), found by their one-hot.
    "QRM": {
        "counterfactual": True,
        "state_networks": True,
        "abstract_state": True,
        "abstract_state_kind": "machine_state",
    },
    "HRM": {},  # the algorithm: hierarchical(algo)
}


def parse_mods(mods: str | Iterable[str]) -> tuple[str, ...]:
    """Modifications from names (``["AS", "RS"]``) or a variant name (``"AS+RS"``,
    ``"plain"``), case-insensitive, in canonical order; ValueError for unknown names."""
    names = mods.split("+") if isinstance(mods, str) else list(mods)
    upper = {name.strip().upper() for name in names if name.strip()} - {"PLAIN"}
    unknown = sorted(upper - set(MODS))
    if unknown:
        raise ValueError(f"unknown modifications {unknown}; allowed: {', '.join(MODS)}")
    if {"GECO", "GECOUPT"} <= upper:
        raise ValueError("GECO and GECOUPT exclude each other (GECOUPT is GECO, frozen)")
    if {"HRM", "QRM"} <= upper:
        raise ValueError("HRM and QRM exclude each other (HRM learns options, QRM one network "
                         "per RM state)")  # fmt: skip
    if {"HRM", "CRM"} <= upper:
        raise ValueError("HRM and CRM exclude each other (HRM learns every option from every "
                         "RM state's counterfactual already)")  # fmt: skip
    return tuple(name for name in MODS if name in upper)


def mod_fields(mods: str | Iterable[str], algo: Any = None) -> dict[str, Any]:
    """The TrainConfig fields the modifications set (pass to ``dataclasses.replace``);
    ``algo``: the algorithm config they modify (HRM replaces it, :func:`hierarchical`)."""
    fields: dict[str, Any] = {}
    for name in parse_mods(mods):
        fields |= _FIELDS[name]
        if name == "HRM":
            fields["algo"] = hierarchical(algo)
    return fields


def hierarchical(algo: Any = None) -> Any:
    """What HRM makes of ``algo``: itself when it learns options already, tabular HRM for
    Q-learning (and for None), deep HRM on the DQN's settings for a DQN
    (:func:`~rmgeco.algorithms.dhrm.options_like`); ValueError for the others."""
    if algo is None or isinstance(algo, QLearningConfig):
        return HRMConfig()
    if spec_of(algo).supports.options:
        return algo
    if isinstance(algo, DQNConfig):
        return options_like(algo)
    raise ValueError(f"HRM on {algo.name}: the options are learnt by Q-learning (tabular HRM) "
                     "or DQN (deep HRM); give --algo qlearning, dqn, hrm or dhrm")  # fmt: skip


def variant_name(mods: str | Iterable[str]) -> str:
    """``"AS+RS+GECO"``, or ``"plain"`` without modifications."""
    return "+".join(parse_mods(mods)) or "plain"
