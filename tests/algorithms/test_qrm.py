"""Deep QRM: CRM with one DQN network per (machine, state), chosen by the 'machine_state'
one-hot; what it needs is asked for by name, and tabular QRM is CRM."""

from __future__ import annotations

import dataclasses

import pytest

from rmgeco.algorithms.dqn import DEFAULT
from rmgeco.algorithms.qlearning import QLearningConfig
from rmgeco.core.context_sets import make_set
from rmgeco.nn.networks import PerStateQNetwork
from rmgeco.training.mods import mod_fields, parse_mods
from rmgeco.training.setup import make_setup
from rmgeco.training.train_config import TrainConfig


def test_the_qrm_modification_is_crm_with_networks_per_machine_state() -> None:
    assert mod_fields("QRM") == {"counterfactual": True, "state_networks": True,
                                 "abstract_state": True, "abstract_state_kind": "machine_state"}  # fmt: skip
    assert parse_mods("RS+QRM") == ("RS", "QRM")
    config = TrainConfig(**mod_fields("QRM"), progress=False)
    assert config.modifications == ("AS", "CRM", "QRM")
    contexts = make_set("tasks", "water", 1, 0, {}, {}, [{"task": "t1"}, {"task": "t9"}], [])
    setup, *_ = make_setup(config, contexts, ("source",))
    assert isinstance(setup.network, PerStateQNetwork) and setup.network.num_slots == 5
    with pytest.raises(ValueError, match="HRM and QRM exclude each other"):
        parse_mods("HRM+QRM")


def test_what_qrm_needs_is_named() -> None:
    with pytest.raises(ValueError, match="need CRM and AS with abstract_state_kind"):
        TrainConfig(state_networks=True, counterfactual=True, abstract_state=True)
    with pytest.raises(ValueError, match="QRM with GECO"):
        TrainConfig(**mod_fields("QRM"), geco=True)
    with pytest.raises(
        ValueError,
        match=r"QRM needs one network per RM state .*tabular QRM "
        r"is CRM\): qlearning .* algorithms with QRM: dqn",
    ):
        TrainConfig(algo=QLearningConfig(), state_networks=True, counterfactual=True)
    contexts = make_set("tasks", "water", 1, 0, {}, {}, [{"task": "t1"}], [])
    dueling = TrainConfig(algo=dataclasses.replace(DEFAULT, dueling=True), **mod_fields("QRM"))
    with pytest.raises(ValueError, match=r"per-state networks are MLPs .* --algo.no-dueling"):
        make_setup(dueling, contexts, ("source",))
