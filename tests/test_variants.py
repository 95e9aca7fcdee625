"""Variant names: parsing, canonical form, the fields they set, and their errors."""

from __future__ import annotations

import pytest

from rmgeco.experiments.study_config import ExperimentConfig
from rmgeco.experiments.variants import Variant, baseline_name, canonical, parse_variant
from rmgeco.training.train_config import TrainConfig


def test_names_are_canonical() -> None:
    assert canonical("rs+as") == "AS+RS"
    assert canonical("plain") == "plain"
    assert canonical("geco+rs+as@mean") == "AS+RS+GECO@mean"
    assert canonical("AS+RS+GECO, depth=6 ,layer=gine") == "AS+RS+GECO,layer=gine,depth=6"
    assert canonical("GECO@both,heads=2,hidden=64") == "GECO@both,hidden=64,heads=2"


def test_a_variant_sets_its_train_fields() -> None:
    variant = parse_variant("AS+RS+GECO@both,layer=gatv2,depth=5")
    assert variant == Variant(("AS", "RS", "GECO"), "both", "gatv2", 5)
    assert variant.train_fields() == {
        "abstract_state": True, "reward_shaping": True, "geco": True,
        "gnn_readout": "both", "gnn_layer": "gatv2", "gnn_depth": 5,
    }  # fmt: skip
    assert parse_variant("AS").train_fields() == {"abstract_state": True}
    config = ExperimentConfig(
        variants=("AS+RS", "AS+RS+GECO,depth=6"), train=TrainConfig(gnn_depth=3)
    )
    assert config.train_config("AS+RS+GECO,depth=6", "source").gnn_depth == 6
    assert config.train_config("AS+RS+GECO", "source").gnn_depth == 3  # the study's
    pretrained = parse_variant("AS+RS+GECOUPT@successors,encoder=taxi-ways,skip=residual")
    assert pretrained.name == "AS+RS+GECOUPT@successors,skip=residual,encoder=taxi-ways"
    assert pretrained.train_fields() == {
        "abstract_state": True, "reward_shaping": True, "geco": True, "geco_frozen": True,
        "gnn_readout": "successors", "gnn_skip": "residual", "gnn_encoder": "taxi-ways",
    }  # fmt: skip


def test_baselines_drop_geco_and_its_gnn() -> None:
    assert baseline_name("AS+RS+GECO@mean,depth=6") == "AS+RS"
    assert baseline_name("GECOUPT") == "plain"
    assert parse_variant("AS+RS+GECO").is_default_gnn
    assert parse_variant("AS+RS+GECO@current").is_default_gnn
    assert not parse_variant("AS+RS+GECO@mean").is_default_gnn
    assert not parse_variant("AS+RS+GECO,layer=gine").is_default_gnn
    assert not parse_variant("AS+RS").is_default_gnn


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("AS+RS@mean", "a readout or GNN option needs GECO"),
        ("AS+RS,depth=4", "a readout or GNN option needs GECO"),
        ("GECO@max", "readout 'max'; allowed: current, mean, both"),
        ("GECO,layer=gcn", "layer 'gcn'; allowed: gat, gatv2, gine"),
        ("GECO,depth=0", "depth='0'; allowed: a positive integer"),
        ("GECO,depth=-2", "depth='-2'; allowed: a positive integer"),
        ("GECO,depth=²", "allowed: a positive integer"),
        ("GECO,width=4", "option 'width=4'; allowed: layer=..., depth=..., hidden=..., heads=..."),
        ("GECO,depth", "option 'depth'; allowed"),
        ("GECO,depth=4,depth=5", "depth given twice"),
        ("GECO,skip=dense", "skip 'dense'; allowed: none, residual"),
        ("GECO,encoder=", "encoder=''; allowed: a shipped encoder's name or a file path"),
        ("AS+XYZ", "variant 'AS\\+XYZ': unknown modifications \\['XYZ'\\]"),
    ],
)
def test_bad_names_are_named(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_variant(text)


def test_two_spellings_of_one_variant_are_refused() -> None:
    with pytest.raises(ValueError, match="name one variant twice"):
        ExperimentConfig(
            variants=("AS+RS+GECO,depth=6,layer=gine", "AS+RS+GECO,layer=gine,depth=6")
        )
